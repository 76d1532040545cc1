"""Double pole balancing without velocities (DPNV): this engine vs the NEAT paper.

Stanley & Miikkulainen (2002), section 4.2, after Gruau et al. (1996): the network
sees the cart position and the two pole angles (scaled: x / 4.8, theta / 0.52), not
the velocities, so it has to remember.  Fitness (Gruau's damping fitness, one trial
of 1,000 steps from the standard start): f = 0.1 t/1000 + 0.9 f2 with f2 = 0 for
t < 100, else 0.75 / (sum over the last 100 steps of |x| + |x_dot| + |theta1| +
|theta1_dot|).  A run is solved in the first generation whose champion balances
100,000 steps from the standard start and keeps both poles up for 1,000 steps from
at least 200 of the 625 grid starts.  Population 1,000, at most 150 generations.
Physics and scaling: benchmarks/cartpole.py.

    .venv/bin/python benchmarks/dpnv.py --runs 20 --seed 0
    .venv/bin/python benchmarks/dpnv.py --runs 1 --generations 3 --population 150  # smoke

    .venv/bin/python benchmarks/dpnv.py --runs 20 --test-top 5    # test the 5 best

The best recipe measured (docs/neat.md, "What a failing run lacks"): outputs that start
with a self-loop and a restart of an attempt unsolved after 100 generations; 77 of 77
seeds solved at 28,252 evaluations on average under the "species or top 5" rule (76 of
77 at 27,071 without the restart; held-out seeds 40-59: 20 of 20 at 29,930), against the
paper's 20 of 20 at 33,184:

    .venv/bin/python benchmarks/dpnv.py --runs 40 --test-species --record-top 5 --set \
        add_connection_rate=0.05 compatibility_weight_coefficient=3.0 \
        compatibility_threshold=4.0 recurrent_link_share=0.2 \
        initial_output_self_loops=true restart_generations=100

Evaluations are ``Population.solution.evaluations`` (fitness evaluations, genomes
scored one by one, up to the solution); the generalisation and 100,000-step tests
are not counted, under any ``--test-top``.  Failed runs are reported apart and the
evaluation figures are over solved runs, as in the paper.  ``--record-top K`` also
records when each test-top rule k <= K would have stopped the same run
(GruauEvaluator in benchmarks/cartpole.py).
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.cartpole import (GruauEvaluator, parse_overrides, per_run_lines,  # noqa: E402
                                 rule_results, run_seeds, summarize, table)
from neat_brain.config import NeatConfig  # noqa: E402

NUM_INPUTS = 3
# On top of neat_default.yaml (the paper's parameters): the population of the paper's
# DPNV runs.  Everything else is the library default; --set changes any key.
DPNV_CONFIG = {"population_size": 1000, "allow_recurrent": True}

PAPER = {"runs": 20, "solved": 20, "mean": 33184, "median": None, "worst": None,
         "gens": None, "hidden": None, "seconds": None}


def make_config(population: int, overrides: dict) -> NeatConfig:
    """DPNV_CONFIG with the population and any ``--set`` overrides."""
    data = {**DPNV_CONFIG, "population_size": population, **overrides}
    return NeatConfig.from_dict(data, source="benchmarks/dpnv.py")


def main(argv=None) -> int:
    """Run the study and print the per-run lines (as each run ends) and the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="first seed; run i uses seed+i")
    parser.add_argument("--generations", type=int, default=150, help="budget per run")
    parser.add_argument("--population", type=int, default=1000)
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="NeatConfig overrides, e.g. --set add_connection_rate=0.3")
    parser.add_argument("--species", action="store_true",
                        help="print the species count per generation of each run")
    parser.add_argument("--workers", type=int, default=1, help="processes, one run each")
    parser.add_argument("--test-top", type=int, default=1,
                        help="test the k best genomes of each generation (paper: 1)")
    parser.add_argument("--test-species", action="store_true",
                        help="test the best genome of each species instead of the top k")
    parser.add_argument("--record-top", type=int, default=None,
                        help="also record when each test-top rule up to K would have stopped")
    args = parser.parse_args(argv)
    config = make_config(args.population, parse_overrides(args.set))
    results = []
    evaluator = partial(GruauEvaluator, test_top=args.test_top, record_top=args.record_top,
                        test_species=args.test_species)
    for result in run_seeds(config, NUM_INPUTS, evaluator,
                            range(args.seed, args.seed + args.runs), args.generations,
                            workers=args.workers):
        results.append(result)
        print(per_run_lines([result]), flush=True)
        if args.species:
            print(f"  seed {result.seed} species:", result.species, flush=True)
    results.sort(key=lambda r: r.seed)
    tested = "species champions" if args.test_species else f"top {args.test_top}"
    print(table([(f"this engine, test {tested}", summarize(results)),
                 ("NEAT paper (2002)", PAPER)]))
    rules = rule_results(results)
    if rules:
        print("\nThe same runs under each test-top rule (recorded):")
        print(table([(f"test top {k}", summarize(runs)) for k, runs in rules.items()]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
