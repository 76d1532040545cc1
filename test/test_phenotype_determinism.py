"""Phenotype arithmetic: fixed exp, compiled == interpreted, plain floats, same bits.

The same bits whatever numpy's CPU features or OpenBLAS's kernels (docs/neat.md,
"Phenotype arithmetic"); what outside the network still depends on them is
recorded as expected failures.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
from decimal import Decimal, localcontext
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from graph_helpers import V1_WALKER  # noqa: E402
from neat_brain import network  # noqa: E402
from neat_brain.genome import ConnectionGene, Genome, load_genome  # noqa: E402
from msg_config import fixed_math  # noqa: E402
from msg_config.fixed_math import EXP_LIMIT, fixed_exp  # noqa: E402
from neat_brain.network import (FeedForwardNetwork, RecurrentNetwork,  # noqa: E402
                                steepened_sigmoid)

WALKER = ROOT / "neat_brain" / "champions" / "walker.json"
EXP_ULP_EXACT = 1.5       # documented bound against the exact value
EXP_ULP_LIBM = 2.0        # and against math.exp (itself within 1 ulp)


def ulps(value: float, reference: float) -> float:
    return abs(value - reference) / math.ulp(reference)


def exact_exp(x: float) -> Decimal:
    with localcontext() as ctx:
        ctx.prec = 50
        return Decimal(x).exp()


# --------------------------------------------------------------------------- fixed exp

def wide_arguments() -> list[float]:
    rng = random.Random(3)
    xs = [rng.uniform(-EXP_LIMIT, EXP_LIMIT) for _ in range(20000)]
    xs += [rng.uniform(-1.0, 1.0) for _ in range(5000)]
    xs += [rng.uniform(-40.0, 40.0) for _ in range(5000)]
    step = math.log(2.0) / 256                  # table boundaries and their neighbours
    xs += [k * step + d for k in range(-3000, 3000, 7) for d in (-1e-13, 0.0, 1e-13)]
    xs += [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-17, -1e-17, 0.5, 1.0, -1.0,
           EXP_LIMIT, -EXP_LIMIT, math.nextafter(EXP_LIMIT, 0.0), 709.0 - 9.0]
    return xs


def test_fixed_exp_against_math_exp_over_a_wide_range():
    worst = max(ulps(fixed_exp(x), math.exp(x)) for x in wide_arguments())
    assert worst <= EXP_ULP_LIBM


def test_fixed_exp_against_the_exact_value():
    rng = random.Random(5)
    xs = [rng.uniform(-EXP_LIMIT, EXP_LIMIT) for _ in range(3000)]
    xs += [rng.uniform(-0.5, 0.5) for _ in range(3000)] + [0.0, 1.0, -1.0, EXP_LIMIT]
    worst = 0.0
    for x in xs:
        exact = exact_exp(x)
        worst = max(worst, float(abs(Decimal(fixed_exp(x)) - exact)) / math.ulp(float(exact)))
    assert worst <= EXP_ULP_EXACT
    assert fixed_exp(0.0) == 1.0 and fixed_exp(-0.0) == 1.0


def test_fixed_exp_clips_and_propagates_nan():
    assert fixed_exp(1e6) == fixed_exp(math.inf) == fixed_exp(EXP_LIMIT)
    assert fixed_exp(-1e6) == fixed_exp(-math.inf) == fixed_exp(-EXP_LIMIT)
    assert ulps(fixed_exp(EXP_LIMIT), math.exp(EXP_LIMIT)) <= EXP_ULP_LIBM
    assert ulps(fixed_exp(-EXP_LIMIT), math.exp(-EXP_LIMIT)) <= EXP_ULP_LIBM
    assert math.isnan(fixed_exp(math.nan))
    assert type(fixed_exp(np.float64(1.0))) is float


def test_table_is_correctly_rounded():
    with localcontext() as ctx:
        ctx.prec = 60
        ln2 = Decimal(2).ln()
        for j, value in enumerate(fixed_math._TABLE):
            assert value == float((Decimal(j) / 256 * ln2).exp()), j
    # the Cody-Waite split: C_HI has at most 32 significant bits, C_HI + C_LO ~ ln2/256
    mantissa, _ = math.frexp(fixed_math._STEP_HI)
    assert (mantissa * 2 ** 32).is_integer()
    assert abs(fixed_math._STEP_HI + fixed_math._STEP_LO - math.log(2) / 256) < 1e-18


def test_sigmoid_scalar_array_and_extremes():
    assert steepened_sigmoid(0.0, 4.9) == 0.5 and type(steepened_sigmoid(0.3, 4.9)) is float
    xs = np.linspace(-3.0, 3.0, 61).reshape(61, 1)
    ys = steepened_sigmoid(xs, 4.9)
    assert ys.shape == xs.shape and ys.dtype == np.float64
    assert np.allclose(ys, 1.0 / (1.0 + np.exp(-4.9 * xs)), rtol=1e-15, atol=0.0)
    assert steepened_sigmoid(1e6, 4.9) == 1.0 and 0.0 < steepened_sigmoid(-1e6, 4.9) < 1e-300
    assert math.isnan(steepened_sigmoid(math.nan, 4.9))


# --------------------------------------------------------------------------- networks

def random_genome(seed: int, num_inputs: int = 3, num_outputs: int = 2, hidden: int = 4,
                  links: int = 20, recurrent: bool = True, scale: float = 4.0) -> Genome:
    """Make a random genome; recurrent ones include self-loops and cycles."""
    rng = random.Random(seed)
    g = Genome(seed, num_inputs, num_outputs)
    hidden_ids = [g.first_hidden_id + k for k in range(hidden)]
    for node in hidden_ids:
        g.add_hidden_node(node)
    sources = [*g.input_ids, g.bias_id, *g.output_ids, *hidden_ids]
    targets = [*g.output_ids, *hidden_ids]
    innovations = rng.sample(range(1000), links)        # creation order != innovation order
    seen = set()
    for innovation in innovations:
        src, dst = rng.choice(sources), rng.choice(targets)
        if not recurrent and not (src < g.first_hidden_id or src < dst) or (src, dst) in seen:
            continue
        if not recurrent and src in g.output_ids:
            continue
        seen.add((src, dst))
        g.add_connection(ConnectionGene(innovation, src, dst, rng.uniform(-scale, scale),
                                        enabled=rng.random() > 0.1))
    return g


def input_rows(num_inputs: int, steps: int, seed: int = 0) -> list[list[float]]:
    rng = random.Random(seed)
    return [[rng.uniform(-2.0, 2.0) for _ in range(num_inputs)] for _ in range(steps)]


def hexes(values) -> list[str]:
    return [float(v).hex() for v in values]


@pytest.mark.parametrize("seed", range(12))
def test_compiled_step_equals_interpreted_reference_bit_for_bit(seed):
    g = random_genome(seed, scale=[1.0, 4.0, 60.0][seed % 3])    # 60: saturated neurons
    fast, slow = RecurrentNetwork.from_genome(g), RecurrentNetwork.from_genome(g)
    fast.compile()
    for row in input_rows(g.num_inputs, 60, seed):
        assert hexes(fast.step(row)) == hexes(slow._reference_step(row))
        assert fast.state == slow.state


def test_compilation_is_deferred_and_changes_no_bit():
    g = load_genome(WALKER)
    lazy, eager = RecurrentNetwork.from_genome(g), RecurrentNetwork.from_genome(g)
    eager.compile()
    for step, row in enumerate(input_rows(g.num_inputs, 3 * network.COMPILE_AFTER)):
        assert (lazy._step is network._interpreting_step) == (step < network.COMPILE_AFTER)
        assert hexes(lazy.step(row)) == hexes(eager.step(row))
    lazy.reset()
    assert lazy._step is eager._step                    # compiled once, shared by source


def test_sum_order_is_innovation_order():
    """Terms whose rounded sum depends on the order: the network adds by innovation number."""
    g = Genome(0, 3, 1)
    g.activation["slope"] = 1e16                 # makes a net input of 1e-17 visible
    for innovation, src, weight in ((5, 0, 1.0), (9, 1, -1.0), (2, 2, 1e-17)):
        g.add_connection(ConnectionGene(innovation, src, 4, weight))
    out = RecurrentNetwork.from_genome(g).step([1.0, 1.0, 1.0])[0]
    by_innovation = (1e-17 + 1.0) + -1.0         # innovations 2, 5, 9: 0.0
    by_source = (1.0 + -1.0) + 1e-17             # sources 0, 1, 2: 1e-17
    assert out == steepened_sigmoid(by_innovation, 1e16) == 0.5
    assert out != steepened_sigmoid(by_source, 1e16)


def test_feed_forward_equals_settled_recurrent_bit_for_bit_and_batches():
    for seed in range(6):
        g = random_genome(100 + seed, recurrent=False)
        ff, rec = FeedForwardNetwork.from_genome(g), RecurrentNetwork.from_genome(g)
        rows = input_rows(g.num_inputs, 5, seed)
        batch = ff.activate(np.array(rows))
        assert batch.shape == (5, g.num_outputs) and batch.dtype == np.float64
        for i, row in enumerate(rows):
            rec.reset()
            for _ in range(g.num_hidden() + 2):
                settled = rec.step(row)
            single = ff.activate(row)
            assert hexes(single) == hexes(batch[i]) == hexes(settled)


@pytest.mark.parametrize("make", [list, tuple, np.array, lambda r: [np.float64(v) for v in r],
                                  lambda r: np.array(r, dtype=np.float32).astype(np.float64)])
def test_outputs_are_a_list_of_plain_floats(make):
    g = load_genome(WALKER)
    net = RecurrentNetwork.from_genome(g)
    net.compile()
    reference = RecurrentNetwork.from_genome(g)        # interpreted
    for row in input_rows(g.num_inputs, 5):
        out = net.step(make(row))
        assert type(out) is list and all(type(v) is float for v in out)
        assert hexes(out) == hexes(reference.step([float(v) for v in make(row)]))
    assert all(type(v) is float for v in net.activations.values())
    ff = FeedForwardNetwork.from_genome(random_genome(7, recurrent=False))
    single = ff.activate(make(input_rows(3, 1)[0]))
    assert type(single) is list and all(type(v) is float for v in single)


def test_nan_inputs_propagate_and_bad_lengths_are_refused():
    g = load_genome(V1_WALKER)
    net = RecurrentNetwork.from_genome(g)
    net.compile()                                       # NaN makes it fall back
    net.step([1.0, -1.0, 0.0, 0.0])
    out = net.step([math.nan, -1.0, 0.0, 0.0])
    assert type(out) is list and any(math.isnan(v) for v in out)
    assert net.step(np.array([1.0, -1.0, math.inf, 0.0])) is not None   # clipped, no error
    for bad in ([1.0, 2.0], [1.0] * 5, np.zeros((2, 3))):
        with pytest.raises(ValueError, match="expected 4 inputs"):
            net.step(bad)
    net.reset()
    assert net.step(np.array([[1.0, -1.0, 0.1, 0.2]])) == \
        RecurrentNetwork.from_genome(g).step([1.0, -1.0, 0.1, 0.2])        # (1, I) accepted


def test_copies_keep_state_and_bits():
    import copy
    net = RecurrentNetwork.from_genome(load_genome(WALKER))
    rows = input_rows(net.num_inputs, 2 * network.COMPILE_AFTER + 20)
    for row in rows[:-10]:
        net.step(row)
    twins = [copy.copy(net), copy.deepcopy(net)]
    for row in rows[-10:]:
        out = hexes(net.step(row))
        assert all(hexes(t.step(row)) == out for t in twins)


def test_generated_source_is_only_numbers_and_fixed_names():
    """The compiled step is made of ints, floats and a fixed vocabulary (no genome text)."""
    import re
    g = random_genome(3)
    net = RecurrentNetwork.from_genome(g)
    source = network._step_source(net.num_inputs, net.num_outputs, net.links, -net.slope)
    words = set(re.findall(r"[A-Za-z_][A-Za-z_0-9]*", source))
    allowed = {"def", "_step", "self", "inputs", "_float", "float", "try", "if", "elif",
               "__class__", "is", "_ndarray", "reshape", "tolist", "map", "_state", "z",
               "kf", "r", "k", "t", "e", "_T", "_P", "_floor", "except", "ValueError",
               "TypeError", "OverflowError", "return", "_reference_step", "_inputs", "_"}
    names = {w for w in words if not re.fullmatch(r"[inp]\d+|e\d*", w)}
    assert names <= allowed, names - allowed


# --------------------------------------------------------------------------- determinism

PROBE = r"""
import hashlib, json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
try:
    from numpy._core._multiarray_umath import __cpu_features__ as features
except ImportError:
    from numpy.core._multiarray_umath import __cpu_features__ as features
from evolution_manager.biped_task import controller_for, make_runner
from evolution_manager.run_config import override, run_config_from_dict
from neat_brain.genome import load_genome
from neat_brain.network import RecurrentNetwork

def digest(lines):
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()

def hexify(value):
    return value.hex() if isinstance(value, float) else value

genome = load_genome(sys.argv[2])
net = RecurrentNetwork.from_genome(genome)
outputs = []
for t in range(600):
    row = [1.0 if (t // 20) % 2 == 0 else -1.0, -1.0 if (t // 20) % 2 == 0 else 1.0,
           0.3 * ((t % 37) / 37.0 - 0.5), 0.01 * ((t * 7919) % 101 - 50)][:genome.num_inputs]
    outputs.append(" ".join(v.hex() for v in net.step(row)))
config = override(run_config_from_dict(genome.metadata["sim_settings"]),
                  **{"episode.max_steps": 600})
runner = make_runner(config)
controller = controller_for(genome, config)
trace = []
def traced(obs):
    targets = controller(obs)
    trace.append(" ".join(float(v).hex() for v in [*obs.inputs, *targets]))
    return targets
traced.reset = controller.reset
summary = runner.run(traced).to_dict()
runner.close()
x = np.random.default_rng(0).uniform(-30.0, 30.0, 4096)
print(json.dumps({"network": digest(outputs), "last_outputs": outputs[-1],
                  "trace": digest(trace), "trace_steps": len(trace),
                  "summary": {k: hexify(v) for k, v in summary.items()},
                  "numpy_exp": hashlib.sha256(np.exp(x).tobytes()).hexdigest(),
                  "features_on": sorted(k for k, v in features.items() if v)}))
"""


def cpu_dispatch_features() -> list[str]:
    """List the runtime-dispatched numpy SIMD targets this CPU has (what can be switched off)."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        from numpy.core import _multiarray_umath as umath
    return [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]


def run_probe(**env_changes) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES",
                        "OPENBLAS_CORETYPE", "GLIBC_TUNABLES")}
    env.update(env_changes)
    done = subprocess.run([sys.executable, "-c", PROBE, str(ROOT), str(WALKER)], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def default_probe() -> dict:
    return run_probe()


def test_probe_runs_the_walker_for_600_control_steps(default_probe):
    assert default_probe["trace_steps"] == 600
    assert default_probe["summary"]["reason"] == "max_steps"


def test_same_bits_without_numpy_simd_dispatch(default_probe):
    features = cpu_dispatch_features()
    if not features:
        pytest.skip("this CPU has none of numpy's dispatched SIMD targets")
    probe = run_probe(NPY_DISABLE_CPU_FEATURES=" ".join(features))
    assert not set(features) & set(probe["features_on"])      # the setting took effect
    for key in ("network", "last_outputs", "trace", "summary"):
        assert probe[key] == default_probe[key], key


@pytest.fixture(scope="module")
def prescott_probe() -> dict:
    return run_probe(OPENBLAS_CORETYPE="Prescott")


def test_same_bits_with_openblas_prescott_kernels(default_probe, prescott_probe):
    for key in ("network", "last_outputs", "trace"):
        assert prescott_probe[key] == default_probe[key], key
    summary = {k: v for k, v in prescott_probe["summary"].items() if k != "distance"}
    assert summary == {k: v for k, v in default_probe["summary"].items() if k != "distance"}


def test_reported_distance_with_openblas_prescott_kernels(default_probe, prescott_probe):
    """Outside the network: the reported distance's last bits follow OpenBLAS's kernel."""
    if prescott_probe["summary"]["distance"] != default_probe["summary"]["distance"]:
        pytest.xfail("biped_sim/episode.py computes the COM as self._masses @ positions, a "
                     "BLAS product whose last bits follow OpenBLAS's kernel (the reported "
                     "distance, not the motion)")


def test_same_episode_without_glibc_fma_variants(default_probe):
    """The network's bits survive glibc's non-FMA libm; PyBullet's episode does not."""
    probe = run_probe(GLIBC_TUNABLES="glibc.cpu.hwcaps=-AVX2,-FMA")
    assert probe["network"] == default_probe["network"]
    assert probe["last_outputs"] == default_probe["last_outputs"]
    # A two-flag walker's trace (flags and targets) can survive the change while the
    # physics under it does not: the summary's positions show it.
    if probe["trace"] != default_probe["trace"] or probe["summary"] != default_probe["summary"]:
        pytest.xfail("PyBullet calls glibc's libm (sin, cos, ...), whose FMA variants glibc "
                     "picks by CPU feature: the episode's motion changes")
