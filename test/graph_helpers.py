"""Shared pieces of the node-graph tests: isolated ROS domains, genomes, process checks."""

from __future__ import annotations

import contextlib
import os
import random
import signal
from pathlib import Path

from neat_brain.genome import ConnectionGene, Genome, fully_connected

# The first physics model's walker (neat_brain/champions/walker.json until the v2 walker
# replaced it): four inputs (the foot flags + torso pitch and its velocity), v1 verdicts.
V1_WALKER = Path(__file__).resolve().parents[1] / "results" / "walker_long" / "seed3" / \
    "champion.json"

# Each test module that starts nodes takes its own ROS domain (0-101 are safe on
# Linux) so parallel test runs and other graphs on this machine never cross-talk.
_DOMAIN_BASE = 20 + (os.getpid() % 40)


def domain_for(offset: int) -> int:
    return (_DOMAIN_BASE + offset) % 100 + 1


def isolate(monkeypatch, offset: int) -> int:
    domain = domain_for(offset)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@contextlib.contextmanager
def private_context(monkeypatch, offset: int):
    """Yield an rclpy context of its own in the private ROS domain ``offset`` picks."""
    import rclpy
    domain = isolate(monkeypatch, offset)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def small_weight_genomes(count: int, seed: int = 3, stdev: float = 0.05,
                         hidden: bool = False) -> list[Genome]:
    """Minimal fully connected genomes (optionally with a recurrent hidden node)."""
    rng = random.Random(seed)
    genomes = []
    for key in range(count):
        genome = fully_connected(key, 2, 11, lambda *_: rng.gauss(0, stdev))
        innovation = max(genome.connections)
        if hidden:
            node = genome.first_hidden_id
            genome.add_hidden_node(node)
            for source, target in ((0, node), (node, node), (node, genome.output_ids[6])):
                innovation += 1
                genome.add_connection(ConnectionGene(innovation, source, target,
                                                     rng.gauss(0, 1.0), True))
        genomes.append(genome)
    return genomes


NODE_MODULES = ("biped_sim.node", "neat_brain.node", "evolution_manager.pair")


def node_children_of(pid: int) -> list[int]:
    """Return the live child processes of ``pid`` that run a sim, brain or pair node.

    Other children (multiprocessing's resource tracker, left by an earlier test's
    process pool, say) are not node processes and live as long as the interpreter.
    """
    def is_node(child: int) -> bool:
        try:
            with open(f"/proc/{child}/cmdline", "rb") as handle:
                command = handle.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            return False
        return any(module in command for module in NODE_MODULES)
    return [child for child in children_of(pid) if is_node(child)]


def _stat_fields(pid) -> list[str] | None:
    """/proc/<pid>/stat after the command name (state, parent, ...); None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()
    except OSError:
        return None


def children_of(pid: int) -> list[int]:
    """Live descendant processes (for 'no process left behind' checks)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        fields = _stat_fields(entry)
        if fields is not None and int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(entry))
    return out


def is_running(pid: int) -> bool:
    """Whether a process exists and is not a zombie (an orphan waits for init to reap it)."""
    fields = _stat_fields(pid)
    return fields is not None and fields[0] != "Z"


def as_at_a_terminal() -> None:
    """Give the child the default SIGINT a terminal gives (preexec_fn).

    Run from a background job (``make test &``, ``nohup``), the test inherits
    SIGINT ignored, and so would the command: Python then keeps it ignored,
    as it should for a background job, and a Ctrl-C test could not test anything.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def standing_genomes(config, count: int, seed: int = 5, stdev: float = 0.004,
                     hidden: bool = True) -> list[Genome]:
    """Genomes whose bias links hold the standing pose, with small random input weights.

    They stand, sway and eventually fall or step in varied ways: long enough
    episodes to exercise the graph, different enough to tell genomes apart.
    """
    import math

    import numpy as np

    from evolution_manager.biped_task import make_runner
    from evolution_manager.run_config import output_map_for
    runner = make_runner(config)
    output_map = output_map_for(config)
    # Aim a little inside the limits: the standing pose has knees and elbows at 0,
    # their limit, and any noise there would trip the target-limits rule at once.
    stand = np.clip(runner.standing_pose, runner.joint_lower + 0.12, runner.joint_upper - 0.12)
    runner.close()
    genomes = small_weight_genomes(count, seed=seed, stdev=stdev, hidden=hidden)
    for genome in genomes:
        slope = genome.slope
        for gene in genome.connections.values():
            if gene.in_node == genome.first_hidden_id:
                gene.weight *= 0.1  # the recurrent hidden node only nudges one hip
            if gene.in_node == genome.bias_id:
                j = gene.out_node - genome.output_ids[0]
                y = (stand[j] - output_map.lower[j]) / (output_map.upper[j] - output_map.lower[j])
                gene.weight = math.log(y / (1 - y)) / slope
    return genomes
