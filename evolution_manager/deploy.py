"""`deploy`: walk a champion through the node graph and render its walk.

    make deploy                                   # the best champion shipped in the repo
    python -m evolution_manager.deploy --genome runs/<run>/champion.json
    python -m evolution_manager.deploy --bag runs/deploy/bag   # and record it (rosbag2, MCAP)
    python -m evolution_manager.deploy --realtime              # as walk.launch.py mode:=realtime

Starts a real sim node and a real brain node (the same processes as `ros2 run
biped_sim sim` and `ros2 run neat_brain brain --ros-args -p genome_file:=...`)
in lockstep, with the sim settings the genome was evolved under (stored in the
champion file), runs one episode, prints the distance next to the score
recorded in the genome file, prints the genome's physical-validity report
(``evolution_manager.validate``, in process, over the same episode length;
``--no-validate`` skips it) and renders walk.png / walk.gif.

With ``--realtime`` the sim runs in its realtime mode instead, as ``ros2 launch
biped_sim walk.launch.py mode:=realtime`` runs it: stepped by a wall-clock timer
with whatever targets have arrived, so the episode takes its sim time in wall
time and the brain's answers come with the latency the machine gives them.  The
summary then says how many steps took late targets; the distance is no replay
of the recorded score (lockstep is), but what a user watching the walker sees.

With ``--bag DIR`` it records the episode's topics (foot contacts, targets,
the episode summary and the skeleton markers) as a rosbag2 in MCAP storage,
written with the ``rosbags`` package (no ROS install needed), which ``ros2 bag
play`` and Foxglove open.  Each message is stamped with the episode's sim time
(from the start of the recording), so the bag plays at the speed the biped
moves, not at the speed lockstep computed it.

A pair whose episode stops moving (the sim's status reports its step about
every 0.5 s while it advances; ``--stall-timeout``, 30 s by default, without a
new one), or whose sim leaves the reset unanswered, is stopped and a fresh one
runs the episode again, at most PAIR_ATTEMPTS pairs in all: the episode is
deterministic, so the second pair's summary is the one the first would have
sent.  Rare on a loaded machine, but seen: a sample lost for good between two
processes (the episode's summary, after the sim had ended the episode), which no
re-send over the same DDS match brings back, while a fresh pair's does.

Ordinary failures (a missing or broken genome file, an output folder that
cannot be written, a sim/brain pair that does not answer) print one line and
exit non-zero: 2 for what the command line names, 1 for what happened running.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from biped_sim.markers import marker_every
from evolution_manager.biped_task import recorded_settings, render_walk, score_summary
from evolution_manager.validate import format_report, validate_genome
from evolution_manager.workers import (WorkerPair, genome_sim_parameters, node_command,
                                       write_params_file, write_sim_params)
from msg_config import interrupts
from msg_config.interface import QOS_PROFILES, TOPICS
from neat_brain.controller import OutputMap
from neat_brain.genome import load_genome

SHIPPED_CHAMPIONS = Path(__file__).resolve().parent.parent / "neat_brain" / "champions"
BAG_TOPICS = ("foot_contacts", "target_angles", "episode")   # and "markers" when they are on
BAG_VERSION = 9        # rosbag2 metadata version that Jazzy writes
# Deep enough for any backlog: the DDS reader queues what arrives while this
# process's Python is busy, so a slow recorder loses nothing.
RECORDER_DEPTH = 10000
ROSBAGS_MISSING = ("--bag needs the rosbags package (it writes rosbag2 files without ROS): "
                   "pip install rosbags")


PAIR_ATTEMPTS = 3       # sim/brain pairs deploy starts at most for one episode
STALL_TIMEOUT_S = 30.0  # no progress for this long: the pair is restarted (the evolution's too)


class DeployError(Exception):
    """An ordinary failure: one line for the user, no traceback."""


class PairStalled(DeployError):
    """The pair stopped answering while alive: a fresh pair runs the episode again."""


def default_genome() -> Path:
    for name in ("walker.json",):
        if (SHIPPED_CHAMPIONS / name).exists():
            return SHIPPED_CHAMPIONS / name
    found = sorted(SHIPPED_CHAMPIONS.glob("*.json"))
    if not found:
        raise FileNotFoundError(f"no champion shipped in {SHIPPED_CHAMPIONS}; pass --genome")
    return found[0]


def deployable(genome_path: Path):
    """Load a champion file's genome; MissingOutputMap if it lacks its output map.

    A champion carries the map its run scored it with; deploy never builds one, so
    the brain node and the pictures show exactly the motion that was scored.
    """
    genome = load_genome(genome_path)
    OutputMap.of_genome(genome, source=str(genome_path))
    return genome


def sim_settings_parameters(genome) -> dict:
    """Return the flat sim parameters of the settings the genome was evolved with."""
    return genome_sim_parameters(genome.metadata)


def run_through_graph(genome_path: Path, namespace: str = "/deploy", timeout_s: float = 600.0,
                      max_steps: int | None = None, bag: Path | None = None,
                      markers_hz: float = 0.0, start_timeout_s: float = 60.0,
                      mode: str = "lockstep", keep_logs: Path | None = None,
                      stall_timeout_s: float = STALL_TIMEOUT_S) -> tuple:
    """One episode on a fresh sim/brain pair: (the sim's summary, bag counts).

    ``mode`` is the sim's: lockstep (the evolution's exact episode) or realtime.

    With ``bag`` the episode's topics are recorded there (counts: topic -> messages
    written; empty without a bag); ``markers_hz`` > 0 has the sim publish markers.
    A pair that stalls (PairStalled) is replaced, up to PAIR_ATTEMPTS pairs.
    If the episode fails (DeployError), the nodes' logs (every pair's, in order) are
    copied to ``keep_logs`` (when given) and the error says where: the pairs run in
    a temporary folder.
    """
    genome = deployable(genome_path)
    params = sim_settings_parameters(genome)
    if max_steps is not None:
        params["episode.max_steps"] = max_steps
    if markers_hz > 0:
        params.update({"markers.rate_hz": float(markers_hz), "markers.in_lockstep": True})
    keys = () if bag is None else BAG_TOPICS + (("markers",) if markers_hz > 0 else ())
    control_hz = recorded_settings(genome).sim.control_hz
    timeouts = (timeout_s, start_timeout_s, stall_timeout_s)
    # rclpy calls and forks hold a Ctrl-C until the next poll (msg_config.interrupts).
    with tempfile.TemporaryDirectory() as tmp, interrupts.deferred():
        import rclpy
        from msg_config import ros as ros_contract
        params_file = write_params_file(Path(tmp) / "sim.yaml", params)
        ros_contract.init_for_command()
        try:
            for attempt in range(1, PAIR_ATTEMPTS + 1):
                try:
                    pair = _start_pair(namespace, genome_path, params_file, Path(tmp), mode)
                    return _episode_on(pair, namespace, timeouts, keys, (control_hz, markers_hz),
                                       bag)
                except PairStalled as exc:
                    if attempt == PAIR_ATTEMPTS:
                        raise DeployError(f"{exc} ({PAIR_ATTEMPTS} pairs tried)") from None
                    print(f"[deploy] {exc}: restarting the sim/brain pair (pair {attempt + 1} "
                          f"of at most {PAIR_ATTEMPTS})", file=sys.stderr)
        except DeployError as exc:
            if keep_logs is None:
                raise
            raise DeployError(f"{exc}; the nodes' logs: {_copy_logs(Path(tmp), keep_logs)}") \
                from None
        finally:
            if rclpy.ok():
                rclpy.shutdown()


def _episode_on(pair, namespace: str, timeouts: tuple, keys: tuple, rates: tuple,
                bag: Path | None) -> tuple:
    """Run the episode on ``pair`` with a node of its own; stop the pair whatever happens."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    node = rclpy.create_node("deploy")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        recorder = EpisodeRecorder(node, namespace, keys, *rates)
        summary = _one_episode(node, executor, namespace, timeouts, pair, recorder)
        return summary, (recorder.write(bag) if bag is not None else {})
    finally:
        pair.stop()   # before the logs are copied: they are complete only then
        executor.shutdown()
        node.destroy_node()


def _copy_logs(log_dir: Path, to: Path) -> str:
    """Copy the pair's node logs from ``log_dir`` to the folder ``to``; say where they are."""
    try:
        to.mkdir(parents=True, exist_ok=True)
        copied = [shutil.copy(log, to / log.name) for log in sorted(log_dir.glob("*.log"))]
    except OSError as exc:
        return f"not kept ({to}: {exc.strerror or exc})"
    return ", ".join(map(str, copied)) or f"none written (the pair left no log in {log_dir})"


def _start_pair(namespace: str, genome_path: Path, params_file: Path, log_dir: Path,
                mode: str = "lockstep"):
    pair = WorkerPair(namespace, log_dir=log_dir)   # logs: why a node died, if one does
    pair.processes = [
        # One episode: the nodes log at info, so kept logs tell where the pair was.
        pair._spawn(node_command("biped_sim.node", namespace,
                                 {"mode": mode, "autostart": False},
                                 ["--params-file", str(params_file)], log_level="info"), "sim"),
        pair._spawn(node_command("neat_brain.node", namespace,
                                 {"genome_file": str(Path(genome_path).resolve())},
                                 log_level="info"), "brain"),
    ]
    return pair


def _one_episode(node, executor, namespace, timeouts, pair, recorder) -> dict:
    from msg_config import ros as ros_contract
    timeout_s, start_timeout_s, stall_timeout_s = timeouts
    srv_type, srv_name = ros_contract.service("reset")
    reset = node.create_client(srv_type, f"{namespace}/{srv_name}")
    summaries: dict = {}
    msg_type, topic_name, qos = ros_contract.topic("episode")

    def keep(msg):
        summary = ros_contract.parse_episode_status(msg)
        summaries.setdefault(str(summary.get("episode_id")), summary)

    node.create_subscription(msg_type, f"{namespace}/{topic_name}", keep, qos)
    progress = SimProgress(node, namespace, pair.pids[0])
    inputs_name = ros_contract.topic("target_angles")[1]

    def up() -> bool:
        return (reset.service_is_ready() and recorder.ready()
                and node.count_publishers(f"{namespace}/{inputs_name}") > 0)

    discovery = ", ".join(f"{name}={os.environ.get(name, '(unset)')}"
                          for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"))
    _spin_until(executor, up, start_timeout_s, pair,
                f"the sim/brain pair did not answer within {start_timeout_s:g} s "
                f"(--start-timeout; no {namespace}/{srv_name} service seen with {discovery})")
    for attempt in range(1, EPISODE_ATTEMPTS + 1):
        recorder.start()
        future = reset.call_async(srv_type.Request())
        _spin_until(executor, future.done, start_timeout_s, pair,
                    f"the sim did not answer {namespace}/{srv_name} within {start_timeout_s:g} s",
                    stalled=PairStalled)
        episode_id = future.result().message
        progress.follow(episode_id)
        _spin_until(executor, lambda: episode_id in summaries, timeout_s, pair,
                    f"the episode did not finish within {timeout_s:g} s (--timeout)",
                    stall=lambda: progress.stalled(stall_timeout_s))
        summary = summaries[episode_id]
        # Each topic has its own DDS reader: the summary may come before the recorder's
        # copy of it, or before the last answers and markers.  The bag waits for them all,
        # unless some can never come (a reader the writer matched only after the start).
        _spin_until(executor, lambda: not recorder.missing(summary)
                    or recorder.joined_late(summary), start_timeout_s,
                    pair, lambda: "the recorder still misses messages ("
                    f"{', '.join(recorder.missing(summary))}) "
                    f"{start_timeout_s:g} s after the episode's end")
        late = recorder.joined_late(summary)
        if not late:
            recorder.keep_only(episode_id)
            return summary
        if attempt < EPISODE_ATTEMPTS:
            print(f"[deploy] the recorder was matched late by {', '.join(late)} (discovery "
                  f"is per reader): recording the episode again (attempt {attempt + 1})",
                  file=sys.stderr)
    raise DeployError(f"the recorder missed the start of {EPISODE_ATTEMPTS} episodes")


def _spin_until(executor, predicate, timeout_s: float, pair, why, stall=None,
                stalled: type = DeployError) -> None:
    """Spin until ``predicate()``; DeployError when a node exits or ``timeout_s`` passes.

    Running out of time raises ``stalled`` (PairStalled: the pair is worth replacing);
    ``stall()``, when given, returns why the pair stalled early, or "" while it moves.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        interrupts.check()
        if not pair.alive():
            raise DeployError(f"a node of the sim/brain pair exited: {_last_words(pair)}")
        stuck = stall() if stall is not None else ""
        if stuck:
            raise PairStalled(stuck)
        if time.monotonic() > deadline:
            # What each live node said last tells a stalled pair from a slow one.
            why = why() if callable(why) else why
            raise stalled(f"{why}; {_last_words(pair, lines=3, exited_only=False)}")
        executor.spin_once(timeout_sec=0.1)


class SimProgress:
    """The last step of the current episode that the pair's own sim reported on its status.

    The sim publishes its step on ``biped/status`` about every ``resend_period_s``
    while the episode advances (the evolution's deadline uses the same signal);
    statuses of another process (another pid) do not count.
    """

    def __init__(self, node, namespace: str, sim_pid: int):
        from msg_config import ros as ros_contract
        msg_type, name, qos = ros_contract.topic("status")
        self.sim_pid = sim_pid
        self.episode_id = ""
        self.step = -1
        self.heard_at = time.monotonic()
        node.create_subscription(msg_type, f"{namespace}/{name}", self._on_status, qos)

    def follow(self, episode_id: str) -> None:
        """Count progress of ``episode_id`` from now (its reset was just answered)."""
        self.episode_id, self.step, self.heard_at = episode_id, -1, time.monotonic()

    def _on_status(self, msg) -> None:
        from msg_config import ros as ros_contract
        values = ros_contract.parse_worker_status(msg)
        step = ros_contract.progress_step(values, self.episode_id, self.step)
        if values["role"] == "sim" and values.get("pid") == self.sim_pid and step is not None:
            self.step, self.heard_at = step, time.monotonic()

    def stalled(self, timeout_s: float) -> str:
        """Say why the episode has stopped moving; "" while it moved within ``timeout_s``."""
        if time.monotonic() - self.heard_at <= timeout_s:
            return ""
        last = f"last step heard {self.step}" if self.step >= 0 else "no step heard"
        return (f"episode {self.episode_id} made no progress for {timeout_s:g} s "
                f"(--stall-timeout; {last})")


def _last_words(pair, lines: int = 1, exited_only: bool = True) -> str:
    """Give the last lines each (exited) node wrote to its log: how it died, or where it is."""
    words = []
    for process, role in zip(pair.processes, ("sim", "brain")):
        code = process.poll()
        if code is None and exited_only:
            continue
        log = pair.log_dir / f"{pair.namespace.strip('/').replace('/', '_')}-{role}.log"
        text = log.read_text(errors="replace").strip().splitlines() if log.exists() else []
        state = "running" if code is None else f"exit {code}"
        words.append(f"{role} ({state}): {' | '.join(text[-lines:]) or 'no output'}")
    return "; ".join(words)


# ------------------------------------------------------------------------- the bag

EPISODE_ATTEMPTS = 3   # episodes deploy --bag runs at most to record one from its start


class EpisodeRecorder:
    """Every message of an episode's topics, each with the episode's sim time (ns).

    Typed subscriptions, serialized (CDR, exactly what DDS carried) when written:
    the sim time comes from the message (its step tag, stamp or summary).
    """

    def __init__(self, node, namespace: str, keys: tuple, control_hz: float,
                 markers_hz: float = 0.0):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from msg_config import ros as ros_contract
        self.control_hz = control_hz
        self.markers_every = marker_every(markers_hz, control_hz)
        self.topics: dict[str, tuple[str, str]] = {}     # key -> (full name, type)
        self.messages: list[tuple[int, int, str, object]] = []   # (sim ns, order, key, msg)
        self.recording = False
        self._subscriptions = []
        for key in keys:
            msg_type, name, _qos = ros_contract.topic(key)
            self.topics[key] = (f"{namespace}/{name}", TOPICS[key].type)
            deep = QoSProfile(depth=RECORDER_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
            self._subscriptions.append(node.create_subscription(
                msg_type, self.topics[key][0], lambda msg, key=key: self._keep(key, msg), deep))

    def ready(self) -> bool:
        """Every recorded topic's publisher is matched (nothing of the episode is missed)."""
        return all(sub.get_publisher_count() > 0 for sub in self._subscriptions)

    def start(self) -> None:
        """Record from now on, starting empty."""
        self.messages = []
        self.recording = True

    def keep_only(self, episode_id: str) -> None:
        """Drop what a previous attempt's episode left arriving late."""
        from msg_config import ros as ros_contract

        def ours(key, msg) -> bool:
            if key == "episode":
                return str(ros_contract.parse_episode_status(msg).get("episode_id")) == episode_id
            if key == "markers":   # sim time only: a stray one of an earlier attempt would stay
                return True
            tag = ros_contract.array_step(msg)
            return bool(tag) and tag[0] == episode_id
        self.messages = [m for m in self.messages if ours(m[2], m[3])]

    def _keep(self, key: str, msg) -> None:
        if self.recording:
            self.messages.append((self._sim_ns(key, msg), len(self.messages), key, msg))

    def _sim_ns(self, key: str, msg) -> int:
        from msg_config import ros as ros_contract
        if key == "episode":
            return round(float(ros_contract.parse_episode_status(msg).get("sim_time", 0.0)) * 1e9)
        if key == "markers":
            stamp = msg.markers[0].header.stamp if msg.markers else None
            return stamp.sec * 1_000_000_000 + stamp.nanosec if stamp else 0
        tag = ros_contract.array_step(msg)   # the step it observes or answers
        return round(tag[1] / self.control_hz * 1e9) if tag else 0

    def missing(self, summary: dict) -> list[str]:
        """Name what of the finished episode ``summary`` is not here yet ([]: nothing).

        Every step's observation and answer, the summary itself and, with markers on,
        one marker set every ``markers_every`` steps from step 0 to the last.
        """
        return [f"{len(wanted - held)} on {self.topics[key][0]}"
                for key, wanted, held in self._steps(summary) if wanted - held]

    def _steps(self, summary: dict):
        """(key, wanted, held) per recorded topic: steps (or the episode id) of ``summary``."""
        from msg_config import ros as ros_contract
        steps = int(summary.get("steps", 0))
        episode_id = str(summary.get("episode_id"))
        held: dict[str, set] = {key: set() for key in self.topics}
        for _ns, _order, key, msg in self.messages:
            if key == "episode":
                held[key].add(str(ros_contract.parse_episode_status(msg).get("episode_id")))
            elif key == "markers":
                held[key].add(round(self._sim_ns(key, msg) * 1e-9 * self.control_hz))
            else:
                tag = ros_contract.array_step(msg)
                if tag and tag[0] == episode_id:
                    held[key].add(tag[1])
        wanted = {"episode": {episode_id}, "foot_contacts": set(range(steps)),
                  "target_angles": set(range(steps)),
                  "markers": set(range(0, steps + 1, self.markers_every or steps + 1))}
        return [(key, wanted[key], held[key]) for key in self.topics]

    def joined_late(self, summary: dict) -> list[str]:
        """Name the topics whose start of the episode can never arrive now ([]: none).

        A writer delivers reliably and in order, but only to the readers it has matched:
        a step missing below one that is here was sent before this reader was matched.
        """
        late = []
        for key, wanted, held in self._steps(summary):
            if key != "episode" and held and any(step < max(held) for step in wanted - held):
                late.append(self.topics[key][0])
        return late

    def counts(self) -> dict[str, int]:
        """Messages kept per topic name."""
        out = {name: 0 for name, _type in self.topics.values()}
        for _ns, _order, key, _msg in self.messages:
            out[self.topics[key][0]] += 1
        return out

    def write(self, path: Path) -> dict[str, int]:
        """Write the rosbag2 (MCAP storage) at ``path``; return messages written per topic."""
        from rosbags.rosbag2 import WriterError
        try:
            self._write(path)
        except WriterError as exc:
            raise DeployError(f"cannot write the bag {path}: {exc}") from None
        return self.counts()

    def _write(self, path: Path) -> None:
        from rclpy.serialization import serialize_message
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        typestore = get_typestore(Stores.ROS2_JAZZY)   # the definitions written into the bag
        start_ns = time.time_ns()
        with Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as writer:
            connections = {key: writer.add_connection(name, msgtype, typestore=typestore,
                                                      offered_qos_profiles=[bag_qos(key)])
                           for key, (name, msgtype) in self.topics.items()}
            for sim_ns, _order, key, msg in sorted(self.messages, key=lambda m: m[:2]):
                writer.write(connections[key], start_ns + sim_ns, serialize_message(msg))


def bag_qos(key: str):
    """Give the QoS the nodes offer on a topic, as rosbag2 metadata (for `ros2 bag play`)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    spec = QOS_PROFILES[TOPICS[key].qos]
    infinite = QosTime(9223372036, 854775807)   # how rosbag2 writes "no deadline"
    return Qos(QosHistory.KEEP_LAST, spec.depth,
               QosReliability.RELIABLE if spec.reliability == "reliable"
               else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if spec.durability == "transient_local"
               else QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


# -------------------------------------------------------------------- the command

def render(genome_path: Path, out_dir: Path, max_steps: int) -> dict:
    genome = deployable(genome_path)
    return render_walk(genome, recorded_settings(genome), out_dir, max_steps)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="deploy", description=__doc__.split("\n\n")[0])
    parser.add_argument("--genome", type=Path, help="champion JSON (default: the shipped walker)")
    parser.add_argument("--out", type=Path, default=Path("runs/deploy"),
                        help="where walk.gif goes (and, if the episode fails, the nodes' "
                             "logs, in logs/)")
    parser.add_argument("--max-steps", type=int, help="cap the episode (default: as evolved)")
    parser.add_argument("--render-steps", type=int, default=1200, help="steps rendered to the GIF")
    parser.add_argument("--no-render", action="store_true")
    parser.add_argument("--no-validate", action="store_true",
                        help="skip the physical-validity report (in process, after the walk)")
    parser.add_argument("--realtime", action="store_true",
                        help="run the sim in realtime mode (a wall-clock timer, the targets "
                             "that have arrived), as walk.launch.py mode:=realtime; the summary "
                             "counts the steps that took late targets")
    parser.add_argument("--bag", type=Path, metavar="DIR",
                        help="record the episode's topics as a rosbag2 (MCAP) in DIR (a new "
                             "folder; needs the rosbags package)")
    parser.add_argument("--markers-hz", type=float, default=30.0, metavar="HZ",
                        help="with --bag: the skeleton markers' rate in sim time (default 30; "
                             "0: no markers)")
    parser.add_argument("--start-timeout", type=float, default=60.0, metavar="S",
                        help="give up if the sim/brain pair does not answer within S seconds")
    parser.add_argument("--timeout", type=float, default=600.0, metavar="S",
                        help="give up if the episode has not ended within S seconds")
    parser.add_argument("--stall-timeout", type=float, default=STALL_TIMEOUT_S, metavar="S",
                        help="restart the sim/brain pair (at most %d pairs) when the episode "
                             "makes no progress for S seconds (default %%(default)g)"
                             % PAIR_ATTEMPTS)
    parser.add_argument("--write-params", action="store_true",
                        help="only write <genome>.params.yaml beside the genome (its sim "
                             "settings, for `ros2 run biped_sim sim --ros-args --params-file`)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    interrupts.install()   # Ctrl-C and SIGTERM: a KeyboardInterrupt, raised where safe
    if not 0.0 <= args.markers_hz <= 1000.0:   # the sim's markers.rate_hz range
        parser.error(f"--markers-hz must be in [0, 1000], got {args.markers_hz:g}")
    if min(args.start_timeout, args.timeout, args.stall_timeout) <= 0:
        parser.error("--start-timeout, --timeout and --stall-timeout must be > 0")
    if args.realtime and args.bag is not None:
        parser.error("--bag records a lockstep episode (every step's observation and "
                     "answer); leave out --realtime")
    try:
        genome_path = args.genome or default_genome()
        if args.write_params:
            print(f"[deploy] wrote {write_sim_params(genome_path)}")
            return 0
        genome = deployable(genome_path)
        recorded_settings(genome)   # settings a sim would refuse: say so before starting one
        check_outputs(args)
    except (ValueError, OSError) as exc:   # GenomeFormatError, MissingOutputMap, ConfigError
        parser.exit(2, f"deploy: {exc}\n")
    try:
        deploy(args, genome_path, genome)
    except (DeployError, OSError) as exc:
        print(f"deploy: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


def check_outputs(args) -> None:
    """Refuse, before any episode runs, outputs that cannot be written (OSError)."""
    if not args.no_render:
        writable_folder(args.out)
    if args.bag is not None:
        try:
            import rosbags.rosbag2  # noqa: F401  (optional: only --bag needs it)
        except ImportError:
            raise OSError(ROSBAGS_MISSING) from None
        if args.bag.exists():
            raise OSError(f"--bag {args.bag} already exists (a bag goes into a new folder)")
        writable_folder(args.bag.parent)


def writable_folder(folder: Path) -> None:
    """Create ``folder`` if needed and check a file can be written in it."""
    blocker = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        raise OSError(f"cannot write to {folder}: {blocker} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OSError(f"cannot write to {folder}: {exc.strerror or exc}") from None


def deploy(args, genome_path: Path, genome) -> None:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"[deploy] {genome_path}: genome {genome.key}, {genome.num_hidden()} hidden nodes, "
          f"{genome.num_enabled()} enabled connections")
    summary, counts = run_through_graph(
        genome_path, max_steps=args.max_steps, bag=args.bag,
        markers_hz=args.markers_hz if args.bag is not None else 0.0,
        timeout_s=args.timeout, start_timeout_s=args.start_timeout,
        stall_timeout_s=args.stall_timeout, mode="realtime" if args.realtime else "lockstep",
        keep_logs=args.out / "logs")
    report(summary, genome, args.max_steps)
    if args.bag is not None:
        print(f"[deploy] wrote {args.bag} (rosbag2, MCAP): "
              + ", ".join(f"{name} {count}" for name, count in counts.items()))
    if not args.no_validate:
        print_validity(genome, args.max_steps)
    if not args.no_render:
        steps = min(args.render_steps, int(summary["steps"]))
        for path in render(genome_path, args.out, steps).values():
            print(f"[deploy] wrote {path}")


def print_validity(genome, max_steps: int | None) -> None:
    """Print the genome's physical-validity report over the episode deploy just walked."""
    print("[deploy] physical-validity report (in process, the variants of "
          "`ros2 run evolution_manager validate`):", flush=True)
    report = validate_genome(genome, recorded_settings(genome), max_steps)
    for line in format_report(report):
        print(f"[deploy]   {line}")


def report(summary: dict, genome, max_steps: int | None) -> None:
    """Print the episode and its score beside what the genome file records."""
    config = recorded_settings(genome)
    score = score_summary(summary, config)
    realtime = "late_targets" in summary   # only a realtime sim counts them
    print(f"[deploy] through the graph{' in realtime mode' * realtime}: distance "
          f"{summary['fitness']:.4f} m (max(L_x, R_x); centre of mass "
          f"{summary['distance']:.4f} m) in {summary['steps']} steps "
          f"({summary['sim_time']:.1f} s), ended by {summary['reason']}; "
          f"{summary['gait_steps']} alternating steps of {summary['mean_step_length']:.3f} m")
    if realtime:
        print(f"[deploy] realtime: {summary['late_targets']} of {summary['steps']} steps took "
              "late targets (the brain's answer to the previous observation had not arrived); "
              "not a replay of the recorded score (lockstep, without --realtime, is)")
        return
    recorded, where = genome.fitness, "recorded in the genome file"
    worlds = genome.metadata.get("world_fitness")
    if isinstance(worlds, dict):   # evolved over several worlds: this episode is the default's
        recorded = worlds.get("default")
        where = (f"its default world's score of {len(worlds)} worlds (fitness "
                 f"{genome.fitness:.6f}: {', '.join(worlds)})")
    if recorded is not None and max_steps is None:
        same = "identical" if score == float(recorded) else "DIFFERENT"
        print(f"[deploy] fitness ({config.fitness.mode}) {score:.6f}; {where}: "
              f"{float(recorded):.6f} ({same})")
    elif worlds is not None and max_steps is None:
        print(f"[deploy] fitness ({config.fitness.mode}) {score:.6f}; it was evolved in "
              f"other worlds ({', '.join(worlds)}), not the default one replayed here")
        evolved = genome.metadata.get("evolved")
        if isinstance(evolved, dict) and "fitness" in evolved:
            print(f"[deploy] when evolved it scored {evolved['fitness']:.6f}: "
                  f"{evolved.get('note', '')}")


if __name__ == "__main__":
    sys.exit(main())
