"""Child processes of `evolve`: one sim + brain pair per worker namespace.

No ROS import: the pairs are plain `python -m biped_sim.node` / `python -m
neat_brain.node` processes with `--ros-args`; what they talk about is the
graph evaluator's business.  Children die with their parent (PR_SET_PDEATHSIG),
so even a `kill -9` of `evolve` leaves no orphans.

Each start of a pair draws a fresh secret (msg_config.auth) and hands it to
the children in their environment only: never on a topic or in a parameter,
so no other process on the DDS domain can authenticate as this pair or its
manager.  A run's pairs live in namespaces of their own (:func:`run_namespaces`),
so two runs on one domain never share one.
"""

from __future__ import annotations

import ctypes
import json
import os
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from msg_config import auth
from msg_config.config import flatten, unflatten
from msg_config.files import write_text_atomic
from msg_config.interface import EXECUTORS

PR_SET_PDEATHSIG = 1
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def _libc_prctl():
    """Return libc's prctl (None without it), looked up once, in the parent.

    Looked up in the child, between fork and exec, it would be a dlopen in the copy
    of a process with DDS threads: one of them may have held the loader's lock at
    the fork, and the child would wait for it forever.
    """
    try:
        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except OSError:
        return None


_PRCTL = _libc_prctl()


def _die_with_parent() -> None:  # runs in the child between fork and exec
    if _PRCTL is not None:
        _PRCTL(PR_SET_PDEATHSIG, signal.SIGKILL)


def new_run_id() -> str:
    """Return a random run id (8 hex digits) naming one run's namespaces (run_namespaces)."""
    return secrets.token_hex(4)


def run_namespaces(prefix: str, count: int, run_id: str) -> list[str]:
    """Namespaces of a run's worker pairs: /r<run id>_<prefix>0, ... (one run's own)."""
    return [f"/r{run_id}_{prefix}{k}" for k in range(count)]


def child_environment(secret: bytes | None = None) -> dict:
    env = dict(os.environ)
    env.pop(auth.SECRET_ENV, None)  # a child gets its own pair's secret or none
    if secret is not None:
        env[auth.SECRET_ENV] = auth.secret_to_text(secret)
    # The children import this source tree, whatever the caller's working directory.
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PROJECT_ROOT), env.get("PYTHONPATH", ""))
                                        if p)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def node_command(module: str, namespace: str, parameters: dict | None = None,
                 extra_ros_args: list[str] | None = None, log_level: str = "warn") -> list[str]:
    """Give the command line of one node; a pool's nodes log warnings only (many episodes)."""
    cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={namespace}"]
    for name, value in (parameters or {}).items():
        cmd += ["-p", f"{name}:={_param_literal(value)}"]
    cmd += ["--log-level", log_level] + (extra_ros_args or [])
    return cmd


def params_file_text(parameters: dict, node: str = "/**") -> str:
    """Give the text of a ROS 2 params YAML file (flat dotted names nest, as ROS reads them)."""
    import yaml
    # ROS params files have no null, and [] has no type: leave those out (keep defaults)
    nested = unflatten({name: list(value) if isinstance(value, tuple) else value
                        for name, value in parameters.items()
                        if value is not None and value != []})
    return yaml.safe_dump({node: {"ros__parameters": nested}}, sort_keys=False)


def write_params_file(path: Path, parameters: dict, node: str = "/**") -> Path:
    """Write a ROS 2 params YAML file (flat dotted names nest, the way ROS reads them)."""
    write_text_atomic(path, params_file_text(parameters, node))
    return Path(path)


def genome_sim_parameters(metadata: dict) -> dict:
    """Flat sim parameters of the settings a genome was evolved with (metadata.sim_settings)."""
    settings = dict(metadata.get("sim_settings", {}))
    settings.pop("fitness", None)  # scored by the manager, not a sim setting
    return flatten(settings)


def sim_params_path(genome_file: Path) -> Path:
    """Return where a genome's sim params file goes: walker.json -> walker.params.yaml."""
    genome_file = Path(genome_file)
    return genome_file.with_name(f"{genome_file.stem}.params.yaml")


def sim_params_text(genome_file: Path) -> str:
    """Give the sim params file of a genome file: the sim settings it was evolved with."""
    genome_file = Path(genome_file)
    metadata = json.loads(genome_file.read_text()).get("metadata", {})
    header = (f"# The sim settings {genome_file.name} was evolved with "
              f"(its metadata.sim_settings):\n"
              f"#   ros2 run biped_sim sim --ros-args --params-file "
              f"{sim_params_path(genome_file).name}\n"
              f"# Written by `python -m evolution_manager.deploy --write-params --genome "
              f"{genome_file.name}`; do not edit.\n")
    return header + params_file_text(genome_sim_parameters(metadata))


def write_sim_params(genome_file: Path) -> Path:
    """Write a genome's sim params file beside it (see :func:`sim_params_path`)."""
    out = sim_params_path(genome_file)
    write_text_atomic(out, sim_params_text(genome_file))
    return out


def _param_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@dataclass
class WorkerPair:
    """The sim and brain processes of one namespace."""

    namespace: str
    log_dir: Path | None = None
    processes: list = field(default_factory=list)
    starts: int = 0
    composed: bool = True              # both nodes in one process (evolution_manager.pair)
    authenticated: bool = True         # a fresh secret per start (no: as a user's nodes)
    secret: bytes | None = field(default=None, repr=False)
    past_pids: set = field(default_factory=set)  # of earlier starts: their late messages
    executor: str = EXECUTORS[0]       # the nodes' executor (one of EXECUTORS)

    def start(self) -> None:
        self.stop()
        self.starts += 1
        self.secret = auth.new_secret() if self.authenticated else None
        # The run's settings come later, as parameters (GraphEvaluator): the same path
        # as for external workers.
        sim_params = {"mode": "lockstep", "autostart": False, "executor": self.executor}
        if self.composed:
            self.processes = [self._spawn(node_command("evolution_manager.pair", self.namespace,
                                                       sim_params), "pair", self.secret)]
            return
        sim = node_command("biped_sim.node", self.namespace, sim_params)
        brain = node_command("neat_brain.node", self.namespace, {"executor": self.executor})
        self.processes = [self._spawn(sim, "sim", self.secret),
                          self._spawn(brain, "brain", self.secret)]

    def _spawn(self, cmd: list[str], role: str, secret: bytes | None = None) -> subprocess.Popen:
        out = subprocess.DEVNULL
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            name = self.namespace.strip("/").replace("/", "_")
            out = open(self.log_dir / f"{name}-{role}.log", "ab")
        # A new session: Ctrl-C in the terminal reaches `evolve` only, which then
        # stops the children in order instead of racing them.
        return subprocess.Popen(cmd, env=child_environment(secret), stdin=subprocess.DEVNULL,
                                stdout=out, stderr=subprocess.STDOUT,
                                preexec_fn=_die_with_parent, start_new_session=True)

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self.processes]

    def alive(self) -> bool:
        return bool(self.processes) and all(p.poll() is None for p in self.processes)

    def stop(self, grace_s: float = 3.0) -> None:
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for proc in self.processes:
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.past_pids.update(self.pids)
        self.processes = []


def stop_all(pairs: list[WorkerPair]) -> None:
    for pair in pairs:
        for proc in pair.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
    for pair in pairs:
        pair.stop()
