"""A pair's lockstep rate with and without a stranger flooding its targets topic, one run.

    python benchmarks/flood.py [--genomes 4] [--steps 600] [--rate 5000] [--physics physics_v1]

One authenticated sim/brain pair, as evolve spawns it, scores the same genomes
(termination rules off, so every episode runs its full length) three times:
unflooded, while a foreign process publishes junk ``Float64MultiArray``
messages at ``--rate`` Hz to the pair's ``biped/target_angles`` (untagged
arrays, NaN arrays with a forged tag, and well-formed ones without the MAC:
everything a stranger on the domain can send), and unflooded again.  Prints
control steps/s of each, the flood's achieved rate, the flooded/unflooded ratio
(issue #14's goal: >= 0.5 at 5 kHz) and whether the fitness values stayed the
same.  The flooder is a process of its own, as a stranger would be, so it also
takes CPU from the pair on this 2-core machine: that is part of the attack.
Last, what the flood costs the pair's process while no episode runs (its CPU over 5 s
of flood): the price of each junk sample, taken in and dropped.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from graph_throughput import benchmark_config, benchmark_genomes, timed  # noqa: E402
from evolution_manager.run_config import override  # noqa: E402
from evolution_manager.validate import with_physics  # noqa: E402


def junk_messages() -> list:
    """Return what the stranger sends, in turn: untagged, NaN with a forged tag, unsigned."""
    from msg_config import ros as ros_contract
    return [ros_contract.tagged_array([0.3] * 11),
            ros_contract.tagged_array([float("nan")] * 11, "lockstep:x-1:3"),
            ros_contract.lockstep_array([0.1] * 11, "x-9", 0)]


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used so far (/proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start_flooder(namespace: str, rate: float, seconds: float | None = None):
    """Start the stranger's process; return it once it has begun to publish."""
    extra = [] if seconds is None else ["--seconds", str(seconds)]
    flooder = subprocess.Popen([sys.executable, __file__, "--flooder", namespace,
                                "--rate", str(rate), *extra], stdout=subprocess.PIPE, text=True)
    assert flooder.stdout.readline().strip() == "publishing"
    return flooder


def idle_cost(pair_pid: int, namespace: str, rate: float, seconds: float = 5.0) -> float:
    """Share of a core the idle pair spends taking in and dropping the flood."""
    flooder = start_flooder(namespace, rate, seconds)
    begin, cpu = time.perf_counter(), cpu_seconds(pair_pid)
    flooder.communicate()
    return (cpu_seconds(pair_pid) - cpu) / (time.perf_counter() - begin)


def flood(namespace: str, rate: float, seconds: float) -> None:
    """Publish junk to the pair's targets at ``rate`` Hz until killed (the flooder process)."""
    import rclpy
    from msg_config import ros as ros_contract
    rclpy.init()
    node = rclpy.create_node("stranger")
    msg_type, name, qos = ros_contract.topic("target_angles")
    publisher = node.create_publisher(msg_type, f"{namespace}/{name}", qos)
    junk = junk_messages()
    stopped = []
    signal.signal(signal.SIGTERM, lambda *_: stopped.append(True))
    period, sent = 1.0 / rate, 0
    print("publishing", flush=True)
    start = time.perf_counter()
    while not stopped and time.perf_counter() - start < seconds:
        publisher.publish(junk[sent % len(junk)])
        sent += 1
        pause = start + sent * period - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
    print(sent / (time.perf_counter() - start), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--genomes", type=int, default=4)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--rate", type=float, default=5000.0, help="junk messages per second")
    parser.add_argument("--physics", help="a physics fragment over the defaults (physics_v1: "
                                          "cheap steps, the graph's own cost shows)")
    parser.add_argument("--flooder", metavar="NAMESPACE", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=3600.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "89")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.flooder:
        flood(args.flooder, args.rate, args.seconds)
        return 0

    import rclpy
    from evolution_manager.graph_evaluator import GraphEvaluator
    from evolution_manager.workers import WorkerPair, stop_all
    from msg_config import ros as ros_contract
    config = benchmark_config(args.steps)
    if args.physics:
        config = with_physics(config, args.physics)
    # A stranger's messages only slow the episodes: no deadline may restart the pair.
    config = override(config, **{"graph.episode_timeout_s": 3600.0})
    genomes = benchmark_genomes(args.genomes)
    ros_contract.init_for_command()
    node = rclpy.create_node("flood_benchmark")
    pair = WorkerPair("/flooded")
    pair.start()
    evaluator = GraphEvaluator(node, config, [pair.namespace], [pair], log=lambda *_: None)
    try:
        evaluator.evaluate(genomes[:1])   # warm-up: discovery, configuration
        quiet, reference = timed(evaluator.evaluate, genomes)
        flooder = start_flooder(pair.namespace, args.rate)
        try:
            flooded, results = timed(evaluator.evaluate, genomes)
        finally:
            flooder.terminate()
            achieved = float(flooder.communicate()[0].strip() or "nan")
        after, _ = timed(evaluator.evaluate, genomes)
        idle = idle_cost(pair.processes[0].pid, pair.namespace, args.rate)
        rejected = {k: v for k, v in evaluator.counts.items() if "reject" in k or "drop" in k}
    finally:
        stop_all([pair])
        evaluator.close()
        node.destroy_node()
        rclpy.shutdown()
    same = all(a.fitness == b.fitness and a.info["steps"] == b.info["steps"]
               for a, b in zip(reference, results))
    print(f"{args.genomes} genomes x {args.steps} control steps, 1 pair, "
          f"physics {args.physics or 'default (v2)'}, flood {args.rate:.0f} Hz requested, "
          f"{achieved:.0f} Hz sent")
    print(f"  unflooded          {quiet:8.0f} control steps/s")
    print(f"  flooded            {flooded:8.0f} control steps/s")
    print(f"  unflooded again    {after:8.0f} control steps/s")
    ratio = flooded / ((quiet + after) / 2)
    print(f"  flooded / unflooded: {ratio:.2f}   (goal >= 0.50)")
    print(f"  counted, not acted on: {rejected}")
    print(f"  fitness identical with and without the flood: {same}")
    print(f"  the idle pair's CPU to take in and drop the flood: {idle:.0%} of a core "
          f"({idle / args.rate * 1e6:.0f} us a sample)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
