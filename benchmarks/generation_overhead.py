"""Generations of an experiment preset in process and through the graph, side by side.

    python benchmarks/generation_overhead.py [--config paper_exp1] [--generations 2]
                                             [--workers W] [--max-steps N]
                                             [--backends inprocess,graph,dask]

Runs the real ``evolve`` on the same seed with each of ``--backends`` (default
in-process and the node graph; ``dask`` too if installed), and prints per
generation: evaluations per second, and the share of the generation's wall time
spent outside evaluation (speciation and reproduction: the stats rows'
``evolve_time``; goal at most 5 %), with a check that every backend gave the
first one's fitness rows.  Nothing is written outside a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = ("inprocess", "graph", "dask")
COMPARED = ("best_fitness", "mean_fitness", "num_species", "termination_reasons")


def run(backend: str, args, out: Path) -> list[dict]:
    command = [sys.executable, "-m", "evolution_manager.evolve", "--config", args.config,
               "--generations", str(args.generations), "--backend", backend,
               "--output-dir", str(out), "--name", backend, "--no-render", "--quiet"]
    if args.workers:
        command += ["--workers", str(args.workers)]
    if args.max_steps:
        command += ["--max-steps", str(args.max_steps)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.setdefault("ROS_DOMAIN_ID", "87")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    subprocess.run(command, cwd=ROOT, env=env, check=True)
    return [json.loads(line) for line in (out / backend / "stats.jsonl").read_text().splitlines()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="paper_exp1")
    parser.add_argument("--generations", type=int, default=2)
    parser.add_argument("--workers", type=int, default=0, help="default: the core count")
    parser.add_argument("--max-steps", type=int, default=0, help="default: the preset's")
    parser.add_argument("--backends", default="inprocess,graph",
                        help=f"comma-separated, the first is the reference; of {BACKENDS}")
    args = parser.parse_args(argv)
    backends = args.backends.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        rows = {backend: run(backend, args, Path(tmp)) for backend in backends}
    print(f"{args.config}, {args.generations} generation(s), {os.cpu_count()} cores")
    print(f"  {'backend':<10} {'gen':>3} {'evals':>6} {'eval s':>8} {'evals/s':>8} "
          f"{'reproduce s':>11} {'share':>6}")
    for backend, table in rows.items():
        for row in table:
            share = row["evolve_time"] / row["wall_time"] if row["wall_time"] else 0.0
            print(f"  {backend:<10} {row['generation']:>3} {row['evaluations']:>6} "
                  f"{row['eval_time']:8.1f} {row['evaluations'] / row['eval_time']:8.2f} "
                  f"{row['evolve_time']:11.3f} {share:6.1%}")
    reference = rows[backends[0]]
    same = all({k: a[k] for k in COMPARED} == {k: b[k] for k in COMPARED}
               for table in rows.values() for a, b in zip(reference, table))
    rate = {backend: sum(r["evaluations"] for r in table) / sum(r["eval_time"] for r in table)
            for backend, table in rows.items()}
    for backend in backends[1:]:
        print(f"  {backend} / {backends[0]} evaluations per second: "
              f"{rate[backend] / rate[backends[0]]:.2f}")
    print(f"  the same fitness rows on every backend: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
