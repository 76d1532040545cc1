"""Control steps per second through the node graph vs in-process, measured side by side.

    python benchmarks/graph_throughput.py [--genomes 8] [--steps 1500] [--workers W]
                                         [--physics physics_v1]

Same genomes, same episodes (termination rules off so every episode runs its
full length): in-process serial (one core), in-process pool of W processes,
the graph with one sim/brain pair under rclpy's SingleThreadedExecutor and under
its EventsExecutor (the default), and the graph with W pairs.  Prints steps/s and
the ratios the project tracks: graph(1 pair)/in-process >= 0.6 and
graph(W pairs)/graph(1 pair) >= 0.9 W.  It also checks the fitness values
are identical across backends.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from evolution_manager.biped_task import InProcessEvaluator  # noqa: E402
from evolution_manager.run_config import RunConfig, override  # noqa: E402
from evolution_manager.validate import with_physics  # noqa: E402
from neat_brain.genome import Genome, fully_connected  # noqa: E402


def benchmark_genomes(count: int, seed: int = 7) -> list[Genome]:
    """Fully connected minimal genomes with small weights (they stay inside the limits)."""
    rng = random.Random(seed)
    return [fully_connected(key, 2, 11, lambda *_: rng.gauss(0, 0.05)) for key in range(count)]


def benchmark_config(steps: int) -> RunConfig:
    return override(RunConfig(), **{
        "episode.max_steps": steps,
        "episode.both_feet_off.enabled": False, "episode.feet_behind.enabled": False,
        "episode.target_out_of_limits.enabled": False, "episode.fall.enabled": False})


def timed(evaluate, genomes):
    started = time.perf_counter()
    results = evaluate(genomes)
    elapsed = time.perf_counter() - started
    steps = sum(int(r.info["steps"]) for r in results)
    return steps / elapsed, results


def graph_rate(config, genomes, workers: int, executor: str = "events"):
    import rclpy
    from evolution_manager.graph_evaluator import GraphEvaluator
    from evolution_manager.workers import WorkerPair, stop_all
    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node(f"graph_benchmark_{workers}_{executor}")
    pairs = [WorkerPair(f"/bench{workers}_{executor}_{k}", executor=executor)
             for k in range(workers)]
    for pair in pairs:
        pair.start()
    evaluator = GraphEvaluator(node, config, [p.namespace for p in pairs], pairs,
                               log=lambda *_: None)
    try:
        evaluator.evaluate(genomes[:workers])  # warm-up: discovery, configuration
        return timed(evaluator.evaluate, genomes)
    finally:
        stop_all(pairs)
        evaluator.close()
        node.destroy_node()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--genomes", type=int, default=8)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--physics", help="a physics fragment over the defaults, e.g. "
                                          "physics_v1 (cheap steps: the graph's own cost shows)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "88")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    config = benchmark_config(args.steps)
    if args.physics:
        config = with_physics(config, args.physics)
    genomes = benchmark_genomes(args.genomes)
    print(f"{args.genomes} genomes x {args.steps} control steps, {args.workers} workers, "
          f"{os.cpu_count()} cores, physics {args.physics or 'default (v2)'}")

    serial = InProcessEvaluator(config, workers=1)
    inproc_1, reference = timed(serial.evaluate, genomes)
    pool = InProcessEvaluator(config, workers=args.workers)
    pool.evaluate(genomes[:args.workers])
    inproc_w, _ = timed(pool.evaluate, genomes)
    pool.close()
    classic_1, results_c = graph_rate(config, genomes, 1, "single_threaded")
    graph_1, results_1 = graph_rate(config, genomes, 1)
    graph_w, results_w = graph_rate(config, genomes, args.workers)

    identical = all(a.fitness == b.fitness == c.fitness == d.fitness
                    and a.info["steps"] == b.info["steps"] == d.info["steps"]
                    for a, b, c, d in zip(reference, results_1, results_w, results_c))
    rows = [("in-process, 1 process", inproc_1),
            (f"in-process, {args.workers} processes", inproc_w),
            ("graph, 1 pair, SingleThreaded", classic_1),
            ("graph, 1 sim/brain pair", graph_1), (f"graph, {args.workers} pairs", graph_w)]
    for label, rate in rows:
        print(f"  {label:<28} {rate:9.0f} control steps/s")
    print(f"  graph 1 pair / in-process 1 process : {graph_1 / inproc_1:5.2f}   (goal >= 0.60)")
    print(f"  EventsExecutor / SingleThreaded     : {graph_1 / classic_1:5.2f}   (1 pair)")
    print(f"  graph {args.workers} pairs / graph 1 pair       : {graph_w / graph_1:5.2f}   "
          f"(goal >= {0.9 * args.workers:.2f})")
    print(f"  in-process {args.workers} / in-process 1        : {inproc_w / inproc_1:5.2f}   "
          "(for scale)")
    print(f"  fitness identical across backends   : {identical}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
