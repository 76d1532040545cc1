"""Phenotype speed: our RecurrentNetwork.step vs neat-python 2.0.0's RecurrentNetwork.activate.

    .venv/bin/python benchmarks/network.py [--steps 600] [--repeats 15]

Both libraries run the SAME network on the SAME input sequence:

* ``walker``: the largest biped champion, the first physics model's walker
  (results/walker_long/seed3/champion.json: 4 in, 11 out, 10 hidden, 55 links);
* ``small``: a double-pole-sized recurrent genome (6 inputs + bias, 1 output,
  2 hidden, a self-loop and an output -> hidden loop), fixed weights.

The genome is translated into neat-python's own ``neat.nn.RecurrentNetwork``
(``node_evals`` built by hand): our node ids as its keys, our bias node as one
more input that is always fed 1.0, bias 0 and response 1 on every node,
neat-python's ``sum_aggregation`` and its stock ``sigmoid_activation``
(1 / (1 + exp(-5 z)), 5 z clamped to [-60, 60]) with every weight scaled by
4.9 / 5 = 0.98, so that 5 z = 4.9 sum(w a) up to rounding (our slope; the clamp
only touches activations below 1e-26).  Each node's links are in our
summation order (innovation number), and every hidden/output node gets an
entry, also one without links (f(0) = 0.5 in both).  neat-python's update is
synchronous like ours (it reads the previous step's values), so the outputs
agree to rounding; the script checks them to 1e-12 over every step, then
times ``--steps`` calls per repeat on each side, the sides taking turns (best
repeat, microseconds per call), and prints the ratio.  Both get their inputs as
lists of Python floats; a third column times our step fed a numpy array (what
BrainController does).  The check runs first, so our network is compiled (after
``COMPILE_AFTER`` steps) before anything is timed.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from neat_brain.genome import ConnectionGene, Genome, load_genome  # noqa: E402
from neat_brain.network import RecurrentNetwork  # noqa: E402

WALKER = ROOT / "results" / "walker_long" / "seed3" / "champion.json"
SLOPE = 4.9
NEAT_PYTHON_SLOPE = 5.0
TOLERANCE = 1e-12


def small_genome() -> Genome:
    """6 inputs + bias -> 2 hidden -> 1 output, with recurrent links (fixed weights)."""
    rng = random.Random(7)
    genome = Genome(0, 6, 1)
    out, h1, h2 = 7, 8, 9
    genome.add_hidden_node(h1)
    genome.add_hidden_node(h2)
    links = [(i, out) for i in range(7)] + [(0, h1), (3, h1), (6, h1), (h1, out),
                                            (h1, h1), (out, h2), (2, h2), (h2, out)]
    for innovation, (src, dst) in enumerate(links):
        genome.add_connection(ConnectionGene(innovation, src, dst, rng.uniform(-3.0, 3.0)))
    return genome


def neat_python_network(genome: Genome):
    """Build the same network as a neat-python 2.0.0 RecurrentNetwork (module docstring)."""
    from neat.activations import sigmoid_activation
    from neat.aggregations import sum_aggregation
    from neat.nn import RecurrentNetwork as NeatPythonRecurrent
    scale = genome.slope / NEAT_PYTHON_SLOPE
    links: dict[int, list[tuple[int, float]]] = {}
    for innovation in sorted(genome.connections):
        gene = genome.connections[innovation]
        if gene.enabled:
            links.setdefault(gene.out_node, []).append((gene.in_node, gene.weight * scale))
    nodes = [*genome.output_ids, *sorted(genome.hidden_ids)]
    node_evals = [(node, sigmoid_activation, sum_aggregation, 0.0, 1.0, links.get(node, []))
                  for node in nodes]
    inputs = [*genome.input_ids, genome.bias_id]
    return NeatPythonRecurrent(inputs, list(genome.output_ids), node_evals)


def input_sequence(genome: Genome, steps: int) -> list[list[float]]:
    """Deterministic inputs: two foot flags (+1/-1, alternating) then smooth extras."""
    sequence = []
    for t in range(steps):
        left = 1.0 if (t // 20) % 2 == 0 else -1.0
        values = [left, -left] + [0.3 * math.sin(0.05 * t * (k + 1)) + 0.1 * k
                                  for k in range(genome.num_inputs - 2)]
        sequence.append(values[:genome.num_inputs])
    return sequence


def max_difference(ours: RecurrentNetwork, theirs, sequence) -> float:
    """Largest |difference| of any output over the whole sequence, both reset first."""
    ours.reset()
    theirs.reset()
    worst = 0.0
    for values in sequence:
        a = ours.step(values)
        b = theirs.activate(values + [1.0])
        worst = max(worst, max(abs(x - y) for x, y in zip(a, b)))
    return worst


def time_calls(calls, sequences, repeats: int) -> list[float]:
    """Best microseconds per call of each ``calls[i](inputs)`` over ``sequences[i]``.

    The candidates take turns within every repeat, so a change of load on a
    shared machine hits all of them alike; the best repeat of each is kept.
    """
    best = [math.inf] * len(calls)
    for _ in range(repeats):
        for i, (call, sequence) in enumerate(zip(calls, sequences)):
            start = time.perf_counter()
            for values in sequence:
                call(values)
            best[i] = min(best[i], time.perf_counter() - start)
    return [b / len(seq) * 1e6 for b, seq in zip(best, sequences)]


def bench(name: str, genome: Genome, steps: int, repeats: int) -> dict:
    """Check agreement, then time both libraries on ``genome``."""
    ours, theirs = RecurrentNetwork.from_genome(genome), neat_python_network(genome)
    sequence = input_sequence(genome, steps)
    worst = max_difference(ours, theirs, sequence)
    if not worst <= TOLERANCE:
        raise SystemExit(f"{name}: outputs differ by {worst:.3g} (> {TOLERANCE})")
    with_bias = [values + [1.0] for values in sequence]
    arrays = [np.array(values) for values in sequence]
    ours.reset()
    theirs.reset()
    ours_us, theirs_us, array_us = time_calls([ours.step, theirs.activate, ours.step],
                                              [sequence, with_bias, arrays], repeats)
    return {"network": name, "inputs": genome.num_inputs, "outputs": genome.num_outputs,
            "hidden": genome.num_hidden(), "connections": genome.num_enabled(),
            "max_diff": worst, "ours_us": ours_us, "neat_python_us": theirs_us,
            "ours_array_us": array_us}


def cpu_name() -> str:
    """Return the CPU's model name from /proc/cpuinfo (or the platform's word for it)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform
    return platform.processor() or platform.machine()


def main(argv: list[str] | None = None) -> int:
    """Run both benchmarks and print one table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=600, help="calls per timed repeat")
    parser.add_argument("--repeats", type=int, default=15, help="timed repeats (best kept)")
    args = parser.parse_args(argv)
    import neat
    rows = [bench("walker", load_genome(WALKER), args.steps, args.repeats),
            bench("small", small_genome(), args.steps, args.repeats)]
    print(f"CPU: {cpu_name()}; Python {sys.version.split()[0]}; "
          f"neat-python {getattr(neat, '__version__', '?')}")
    print("| network | in | out | hidden | conns | max diff | ours us/step | "
          "neat-python us/step | neat-python / ours | ours, ndarray in |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['network']} | {r['inputs']} | {r['outputs']} | {r['hidden']} | "
              f"{r['connections']} | {r['max_diff']:.1e} | {r['ours_us']:.2f} | "
              f"{r['neat_python_us']:.2f} | {r['neat_python_us'] / r['ours_us']:.2f}x | "
              f"{r['ours_array_us']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
