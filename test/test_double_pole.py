"""Double pole balancing (benchmarks/cartpole.py).

Physics, Gruau's fitness, the grid, batched networks and a tiny evolution run.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import cartpole as cp  # noqa: E402
from neat_brain.config import NeatConfig  # noqa: E402
from neat_brain.genome import Genome  # noqa: E402
from neat_brain.innovation import InnovationTracker  # noqa: E402
from neat_brain.mutation import mutate_add_connection, mutate_add_node  # noqa: E402
from neat_brain.network import RecurrentNetwork  # noqa: E402
from neat_brain.population import Population  # noqa: E402

UPRIGHT = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def unforced(start, steps):
    """Trajectory (steps, 6) under zero force (network output 0.5)."""
    state, rows = tuple(float(v) for v in start), []
    for _ in range(steps):
        state = cp.act_scalar(state, 0.5)
        rows.append(state)
    return np.array(rows)


def random_genomes(count, num_inputs, seed=0, structure=4):
    """Minimal genomes with a few hidden nodes and (recurrent) links added."""
    config = NeatConfig(add_connection_attempts=50)
    rng = random.Random(seed)
    pop = Population(config.replace(population_size=count), num_inputs, 1, seed)
    tracker = InnovationTracker(next_innovation=1000, next_node_id=100)
    for genome in pop.genomes:
        for _ in range(structure):
            mutate_add_node(genome, rng, tracker)
            mutate_add_connection(genome, config, rng, tracker)
    return pop.genomes


def test_exact_upright_is_an_equilibrium_and_a_tilt_falls():
    assert np.all(unforced(UPRIGHT, 500) == 0.0)
    tilted = unforced(cp.STANDARD_START, 500)
    fall = int(np.argmax([cp.failed(s) for s in tilted]))
    assert 10 < fall < 200                          # the long pole falls within seconds
    assert cp.failed(tilted[fall]) and not cp.failed(tilted[fall - 1])
    assert tilted[fall, 2] > 2 * cp.STANDARD_START[2]     # the long pole fell its own way
    idle = Genome(0, 3, 1)                           # no links: output f(0) = 0.5, no force
    assert cp.single_episode(idle, UPRIGHT, 1000) == 1000
    assert cp.single_episode(idle, cp.STANDARD_START, 1000) == fall


def test_mirrored_start_and_force_give_a_mirrored_trajectory():
    start = np.array([0.3, -0.2, 0.05, 0.1, -0.02, 0.3])
    state, mirror = tuple(start), tuple(-start)
    for t in range(50):
        out = 0.5 + 0.4 * np.sin(t / 7.0)
        state, mirror = cp.act_scalar(state, out), cp.act_scalar(mirror, 1.0 - out)
        assert np.allclose(mirror, -np.array(state), rtol=1e-9, atol=1e-12)
    assert cp.failed(state) and cp.failed(mirror)          # it has moved a lot by then


def test_scalar_and_vector_physics_agree():
    rng = np.random.default_rng(1)
    starts = rng.uniform(-0.2, 0.2, size=(5, 6))
    forces = rng.uniform(-10, 10, size=5)
    vector = cp.rk4(tuple(starts.T), forces)
    for i in range(5):
        assert np.allclose(cp.rk4_scalar(tuple(starts[i]), forces[i]),
                           [v[i] for v in vector], rtol=0, atol=1e-13)
    assert np.allclose(cp.rk4(tuple(starts[0]), forces[0], lib=__import__("math")),
                       cp.rk4_scalar(tuple(starts[0]), forces[0]), rtol=0, atol=1e-13)


def test_small_steps_converge():
    # RK4 at tau = 0.01 vs 0.001 over 0.3 s from a tilt: the same motion to ~1e-6
    coarse, fine = tuple(cp.STANDARD_START), tuple(cp.STANDARD_START)
    for _ in range(30):
        coarse = cp.rk4_scalar(coarse, 1.0)
    for _ in range(300):
        fine = cp.rk4_scalar(fine, 1.0, tau=0.001)
    assert np.allclose(coarse, fine, atol=1e-6)


def test_gruau_fitness_on_hand_made_trajectories():
    assert cp.gruau_fitness(0, np.zeros(1000)) == 0.0
    assert cp.gruau_fitness(50, np.ones(1000)) == pytest.approx(0.1 * 0.05)
    assert cp.gruau_fitness(99, np.ones(1000)) == pytest.approx(0.1 * 0.099)
    assert cp.gruau_fitness(1000, np.full(1000, 0.01)) == pytest.approx(0.1 + 0.9 * 0.75)
    jiggles = np.concatenate([np.full(50, 100.0), np.full(100, 0.5), np.zeros(850)])
    assert cp.gruau_fitness(150, jiggles) == pytest.approx(0.1 * 0.15 + 0.9 * 0.75 / 50)
    state = (-1.0, 2.0, -0.5, 0.25, 9.0, 9.0)        # the short pole does not count
    assert cp.jiggle(state) == pytest.approx(3.75)


def test_gruau_evaluator_records_the_last_hundred_steps():
    idle = Genome(0, 3, 1)
    episodes = cp.run_episodes([idle], [cp.STANDARD_START], 1000, record_jiggle=True)
    steps = int(episodes.steps[0])
    trajectory = unforced(cp.STANDARD_START, steps)
    expected = [cp.jiggle(s) for s in trajectory]
    assert np.allclose(episodes.jiggles[:steps, 0], expected)
    fitness = cp.GruauEvaluator().evaluate([idle])[0].fitness
    assert fitness == pytest.approx(cp.gruau_fitness(steps, expected))


def test_generalisation_grid():
    starts = cp.generalisation_starts()
    assert starts.shape == (625, 6)
    assert len({tuple(row) for row in starts}) == 625
    assert np.all(starts[:, 4:] == 0.0)
    for column, half in enumerate(cp.GRID_HALF_RANGES):
        assert np.allclose(sorted(set(starts[:, column])),
                           [-0.9 * half, -0.5 * half, 0.0, 0.5 * half, 0.9 * half])
    assert starts[:, 2].max() == pytest.approx(0.9 * 3.6 * np.pi / 180, rel=1e-5)
    # without force only the 5 starts at rest with both poles upright stay up
    assert cp.generalisation_score(Genome(0, 3, 1)) == 5
    assert cp.generalisation_score(Genome(0, 3, 1), give_up_after=425) == 0


def test_network_batch_matches_recurrent_network():
    genomes = random_genomes(6, 3)
    assert any(g.num_hidden() for g in genomes)
    batch = cp.NetworkBatch(genomes, 3)
    nets = [RecurrentNetwork.from_genome(g) for g in genomes]
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.normal(size=(6, 3))
        expected = [net.step(x[i])[0] for i, net in enumerate(nets)]
        assert np.allclose(batch.step(x), expected, rtol=0, atol=1e-12)


def test_batch_and_scalar_episodes_agree():
    genomes = random_genomes(12, 6, seed=3, structure=2)
    starts = cp.generalisation_starts()[::53, :][:12]
    batch = cp.run_episodes(genomes, starts, 300, cp.MARKOV_INPUTS, scalar_below=0)
    scalar = cp.run_episodes(genomes, starts, 300, cp.MARKOV_INPUTS, scalar_below=100)
    assert np.array_equal(batch.steps, scalar.steps)


def test_tiny_evolution_runs():
    config = NeatConfig(population_size=40, add_connection_rate=0.3)
    dpnv = cp.run_neat(config, 3, cp.GruauEvaluator(), seed=1, generations=3)
    assert dpnv.generations == 3 and dpnv.evaluations == 120 and not dpnv.solved
    assert len(dpnv.species) == 3
    dpv = cp.run_neat(config, 6, cp.MarkovEvaluator(20), seed=1, generations=10,
                      threshold=20.0)                     # an easy goal: 20 steps
    assert dpv.solved and dpv.evaluations <= 10 * 40
    assert dpv.evaluations % 40 != 0 or dpv.evaluations == 40 * dpv.generations
    assert "dpnv" not in cp.table([("x", cp.summarize([dpnv, dpv]))])


def test_only_the_generation_champion_is_tested():
    evaluator = cp.GruauEvaluator(trial_steps=50, solve_steps=100, min_starts=1)
    genomes = random_genomes(20, 3, seed=2, structure=1)
    results = evaluator.evaluate(genomes)
    best = int(np.argmax([r.fitness for r in results]))
    others = [g for i, g in enumerate(genomes) if i != best]
    assert not any(evaluator.is_solution(g) for g in others)
    assert evaluator.log["balanced_trial"] <= 1          # the champion, if it balanced


def test_test_top_rules_and_their_record():
    # every genome that balances the trial passes (no grid starts needed, short run)
    genomes = random_genomes(20, 3, seed=2, structure=1)
    evaluator = cp.GruauEvaluator(trial_steps=6, solve_steps=6, min_starts=0,
                                  test_top=3, record_top=20)
    results = evaluator.evaluate(genomes)
    order = sorted(range(20), key=lambda i: -results[i].fitness)
    balanced = [i for i in range(20) if results[i].info["steps"] >= 6]
    assert balanced and len(balanced) < 20
    for k in range(1, 21):
        indices = [i for i in order[:k] if i in balanced]
        expected = (0, min(indices) + 1) if indices else None
        assert evaluator.first_solved.get(k) == expected
    winners = {i for i in order[:3] if i in balanced}
    assert [evaluator.is_solution(g) for g in genomes] == [i in winners for i in range(20)]


def test_species_champions_are_tested_and_top_k_recorded_beside_them():
    genomes = random_genomes(20, 3, seed=2, structure=1)
    membership = {g.key: i % 4 for i, g in enumerate(genomes)}      # four species
    evaluator = cp.GruauEvaluator(trial_steps=6, solve_steps=6, min_starts=0,
                                  test_species=True, record_top=5)
    evaluator.species_of = lambda: membership
    results = evaluator.evaluate(genomes)
    order = sorted(range(20), key=lambda i: -results[i].fitness)
    balanced = {i for i in range(20) if results[i].info["steps"] >= 6}
    champions = {}
    for i in order:
        champions.setdefault(membership[genomes[i].key], i)
    tested_species = {i for i in champions.values() if i in balanced}
    assert tested_species
    assert evaluator.first_solved["species"] == (0, min(tested_species) + 1)
    for k in range(1, 6):
        indices = [i for i in order[:k] if i in balanced]
        assert evaluator.first_solved.get(k) == ((0, min(indices) + 1) if indices else None)
    assert evaluator.first_solved["species or top 5"] == min(
        evaluator.first_solved["species"], evaluator.first_solved.get(5, (99, 99)))
    # the winners are the species rule's; a genome in both sets was tested once
    assert [evaluator.is_solution(g) for g in genomes] == \
        [i in tested_species for i in range(20)]
    tested = tested_species | {i for i in order[:5] if i in balanced}
    assert evaluator.log["balanced_trial"] == len(tested)


def test_run_seeds_in_a_pool_matches_serial_runs():
    config = NeatConfig(population_size=30)
    serial = list(cp.run_seeds(config, 3, cp.GruauEvaluator, [3, 4], 2))
    pooled = sorted(cp.run_seeds(config, 3, cp.GruauEvaluator, [3, 4], 2, workers=2),
                    key=lambda r: r.seed)
    assert [(r.seed, r.evaluations, r.species) for r in serial] == \
        [(r.seed, r.evaluations, r.species) for r in pooled]
