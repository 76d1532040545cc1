"""The engine end to end.

Determinism, resume, checkpoints, statistics, config validation, evaluators
(process pool == serial), and XOR solved on a budget.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.xor import XOR_CONFIG, XorEvaluator, run_engine, xor_fitness  # noqa: E402
from neat_brain.checkpoint import (Checkpointer, CheckpointError, load_checkpoint,  # noqa: E402
                                   save_checkpoint)
from neat_brain.reporters import FunctionReporter, Reporter, StatisticsReporter  # noqa: E402
from neat_brain.evaluators import (EvalResult, ProcessPoolEvaluator,  # noqa: E402
                                   SerialEvaluator)
from neat_brain.config import DEFAULT_YAML, NeatConfig, load_neat_config  # noqa: E402
from neat_brain.population import Population  # noqa: E402
from neat_brain.statistics import STATS_KEYS, TIME_KEYS, read_stats  # noqa: E402
from msg_config.config import ConfigError  # noqa: E402
from neat_brain.genome import genome_to_dict  # noqa: E402
from neat_brain.network import RecurrentNetwork  # noqa: E402

XOR = NeatConfig.from_dict(XOR_CONFIG)


def sequence_fitness(genome) -> EvalResult:
    """Score a small recurrent task (needs memory): output the previous step's input."""
    net = RecurrentNetwork.from_genome(genome)
    pattern = [1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0]
    error, previous = 0.0, 0.0
    for x in pattern:
        error += abs(net.step([x])[0] - previous)
        previous = x
    reason = "good" if error < 4.0 else "poor"
    return EvalResult(len(pattern) - error, {"reason": reason})


def bad_fitness(genome) -> float:
    return [float("nan"), -1.0, float("inf"), 2.0][genome.key % 4]


def strip_times(rows):
    return [{k: v for k, v in r.items() if k not in TIME_KEYS} for r in rows]


def genome_dicts(population):
    return [genome_to_dict(g) for g in population.genomes]


RECURRENT = NeatConfig(population_size=40, initial_population="random",
                       initial_speciation="kmeans", kmeans_species=4, dynamic_threshold=True,
                       target_species=4, add_node_rate=0.2, add_connection_rate=0.3,
                       toggle_enable_rate=0.05, crossover_average_prob=0.4)


def test_default_yaml_holds_every_key_with_defaults():
    assert load_neat_config() == NeatConfig()
    import yaml
    assert set(yaml.safe_load(DEFAULT_YAML.read_text())) == set(NeatConfig().to_dict())


@pytest.mark.parametrize("text, key", [
    ("population_size: -5\n", "population_size"),
    ("add_node_rate: 1.5\n", "add_node_rate"),
    ("crossover_rate: -0.1\n", "crossover_rate"),
    ("compatibilty_threshold: 3.0\n", "compatibilty_threshold"),     # typo: unknown key
    ("initial_population: grown\n", "initial_population"),
    ("allow_recurrent: 1\n", "allow_recurrent"),
    ("survival_threshold: 0\n", "survival_threshold"),
    ("population_size: 10\nkmeans_species: 11\n", "kmeans_species"),
    ("allow_recurrent: false\ninitial_output_self_loops: true\n", "initial_output_self_loops"),
])
def test_bad_config_is_refused_at_load(tmp_path, text, key):
    path = tmp_path / "neat.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        NeatConfig.load(path)
    assert key in str(info.value) and str(path) in str(info.value)


def test_same_seed_same_run_and_other_seed_differs():
    def run(seed):
        pop = Population(RECURRENT, 1, 1, seed)
        rows = [pop.run_generation(SerialEvaluator(sequence_fitness)) for _ in range(6)]
        return strip_times(rows), genome_dicts(pop)
    assert run(3) == run(3)
    assert run(3) != run(4)


@pytest.mark.parametrize("config, fitness, inputs", [
    (XOR, xor_fitness, 2), (RECURRENT, sequence_fitness, 1)])
def test_resume_continues_exactly(tmp_path, config, fitness, inputs):
    evaluator = SerialEvaluator(fitness)
    straight = Population(config, inputs, 1, seed=11)
    rows_straight = [straight.run_generation(evaluator) for _ in range(10)]

    first = Population(config, inputs, 1, seed=11)
    first.run(evaluator, 5, [StatisticsReporter(tmp_path / "stats", first),
                             Checkpointer(tmp_path / "ck", every=5)])
    resumed = load_checkpoint(tmp_path / "ck" / "gen-0005.json")
    assert resumed.generation == 5
    resumed.run(evaluator, 5, [StatisticsReporter(tmp_path / "stats", resumed)])

    assert strip_times(read_stats(tmp_path / "stats")) == strip_times(
        json.loads(json.dumps(rows_straight)))
    assert genome_dicts(resumed) == genome_dicts(straight)
    assert genome_to_dict(resumed.best_genome) == genome_to_dict(straight.best_genome)
    assert resumed.rng.getstate() == straight.rng.getstate()
    assert genome_to_dict(resumed.generation_champion) == genome_to_dict(
        straight.generation_champion)
    assert resumed.generation_champion.metadata["generation"] == 9


def test_stats_rows_have_the_contract_keys(tmp_path):
    pop = Population(RECURRENT, 1, 1, seed=2)
    seen = []
    best = pop.run(SerialEvaluator(sequence_fitness), 3, [
        StatisticsReporter(tmp_path, pop),
        FunctionReporter(lambda p, s: seen.append(s["generation"]))])
    rows = read_stats(tmp_path)
    assert seen == [0, 1, 2] and [r["generation"] for r in rows] == [0, 1, 2]
    assert all(tuple(r) == STATS_KEYS for r in rows)
    row = rows[-1]
    assert sum(row["species_sizes"].values()) == RECURRENT.population_size == row["evaluations"]
    assert row["total_evaluations"] == 3 * RECURRENT.population_size
    assert sum(row["termination_reasons"].values()) == RECURRENT.population_size
    assert best.fitness == max(r["best_fitness"] for r in rows)
    header = (tmp_path / "stats.csv").read_text().splitlines()[0].split(",")
    assert "best_fitness" in header and "species_sizes" not in header
    assert len((tmp_path / "stats.csv").read_text().splitlines()) == 4


def test_fitness_threshold_and_callback_stop_the_run():
    pop = Population(XOR.replace(fitness_threshold=0.0), 2, 1, seed=1)
    pop.run(SerialEvaluator(xor_fitness), 50)
    # stopped inside generation 0: not reproduced, the first genome scored is the solution
    assert pop.generation == 0 and pop.solution.generation == 0
    assert pop.solution.evaluations == 1 and pop.solution.genome.key == pop.genomes[0].key
    pop = Population(XOR, 2, 1, seed=1)
    pop.run(SerialEvaluator(xor_fitness), 50,
            [FunctionReporter(lambda p, s: s["generation"] == 2)])
    assert pop.generation == 3 and pop.solution is None


def test_solution_counts_evaluations_per_genome_and_reporters_see_every_hook():
    calls = []

    class Spy(Reporter):
        def start_generation(self, population):
            calls.append(("start", population.generation))

        def post_evaluate(self, population, stats):
            calls.append(("evaluated", stats["generation"]))

        def end_generation(self, population, stats):
            calls.append(("end", population.generation))

        def found_solution(self, population, solution):
            calls.append(("solution", solution.generation))

        def end_run(self, population):
            calls.append(("run", population.generation))

    pop = Population(XOR, 2, 1, seed=1)

    def is_solution(genome):   # the 8th genome of generation 2 is "the" solution
        return pop.generation == 2 and genome.key == pop.genomes[7].key

    pop.run(SerialEvaluator(xor_fitness), 10, [Spy()], fitness_threshold=None,
            is_solution=is_solution)
    assert pop.solution.generation == 2 == pop.generation
    assert pop.solution.evaluations == 2 * XOR.population_size + 8
    assert pop.total_evaluations == 3 * XOR.population_size
    assert calls == [("start", 0), ("evaluated", 0), ("end", 1), ("start", 1),
                     ("evaluated", 1), ("end", 2), ("start", 2), ("evaluated", 2),
                     ("end", 2), ("solution", 2), ("run", 2)]


def test_invalid_fitness_is_clamped_and_flagged():
    results = SerialEvaluator(bad_fitness).evaluate(Population(XOR, 2, 1, 0).genomes[:4])
    assert [r.fitness for r in results] == [0.0, 0.0, 0.0, 2.0]
    assert all("invalid_fitness" in r.info for r in results[:3])
    pop = Population(XOR.replace(population_size=20), 2, 1, 0)
    stats = pop.run_generation(SerialEvaluator(bad_fitness))
    assert math.isfinite(stats["mean_fitness"]) and stats["best_fitness"] == 2.0


def test_process_pool_equals_serial():
    genomes = Population(RECURRENT, 1, 1, seed=5).genomes
    serial = SerialEvaluator(sequence_fitness).evaluate(genomes)
    with ProcessPoolEvaluator(sequence_fitness, workers=2) as pool:
        parallel = pool.evaluate(genomes)
        assert pool.evaluate([]) == []
    assert parallel == serial
    pop_a, pop_b = Population(XOR, 2, 1, seed=8), Population(XOR, 2, 1, seed=8)
    with ProcessPoolEvaluator(xor_fitness, workers=2) as pool:
        rows_a = [pop_a.run_generation(pool) for _ in range(3)]
    rows_b = [pop_b.run_generation(SerialEvaluator(xor_fitness)) for _ in range(3)]
    assert strip_times(rows_a) == strip_times(rows_b)


def test_random_start_with_kmeans_species():
    pop = Population(RECURRENT.replace(population_size=60, kmeans_species=5), 2, 3, seed=1)
    assert 1 < len(pop.species) <= 5
    assert sum(len(s.members) for s in pop.species.values()) == 60
    assert len({len(g.connections) for g in pop.genomes}) > 1      # topologies differ
    assert any(g.num_hidden() > 0 for g in pop.genomes)
    # equal structures share innovation numbers from generation 0 on
    links = {}
    for g in pop.genomes:
        for c in g.connections.values():
            assert (links.setdefault(c.innovation, (c.in_node, c.out_node))
                    == (c.in_node, c.out_node))


def test_outputs_can_start_with_a_self_loop_and_the_default_start_is_unchanged():
    plain = NeatConfig(population_size=20)
    looped = plain.replace(initial_output_self_loops=True)
    before, after = Population(plain, 3, 2, seed=4), Population(looped, 3, 2, seed=4)
    for g, h in zip(before.genomes, after.genomes):
        links = {(c.in_node, c.out_node): c for c in g.connections.values()}
        loops = {(c.in_node, c.out_node): c for c in h.connections.values()}
        assert set(loops) == set(links) | {(o, o) for o in h.output_ids}
        assert all(c.enabled for c in loops.values())
        assert not any(i == o for i, o in links)                 # NEAT's start: none
    # one innovation per output's loop, shared by the whole population
    innovations = {c.innovation for h in after.genomes for c in h.connections.values()
                   if c.in_node == c.out_node}
    assert len(innovations) == 2
    assert [genome_to_dict(g) for g in before.genomes] == \
        [genome_to_dict(g) for g in Population(plain, 3, 2, seed=4).genomes]


def test_bad_checkpoint_is_refused(tmp_path):
    path = tmp_path / "ck.json"
    save_checkpoint(path, Population(XOR.replace(population_size=10), 2, 1, 0))
    data = json.loads(path.read_text())
    path.write_text(path.read_text()[:100])
    with pytest.raises(CheckpointError, match="truncated"):
        load_checkpoint(path)
    data["version"] = 7
    path.write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match="version"):
        load_checkpoint(path)


def test_xor_is_solved_within_a_bounded_budget():
    """3 seeds, 100 generations each (15,000 evaluations): a wrong NEAT fails this."""
    results = [run_engine(seed, max_generations=100) for seed in range(3)]
    assert all(r.solved for r in results), results
    evaluator = XorEvaluator()
    pop = Population(XOR, 2, 1, seed=0)
    pop.run(evaluator, 100, fitness_threshold=None, is_solution=evaluator.is_solution)
    solution = pop.solution.genome
    assert xor_fitness(solution).info["solved"]
    assert solution.num_hidden() >= 1                  # XOR needs a hidden node


def test_a_checkpoint_from_before_threshold_control_resumes_with_the_step_rule(tmp_path):
    path = tmp_path / "old.json"
    save_checkpoint(path, Population(XOR.replace(population_size=10), 2, 1, 0))
    data = json.loads(path.read_text())
    del data["config"]["threshold_control"]
    path.write_text(json.dumps(data))
    assert load_checkpoint(path).config.threshold_control == "step"


RESTART = XOR.replace(population_size=30, restart_generations=3)


def never_solved(genome) -> bool:
    return False


def test_a_run_that_misses_its_goal_restarts_from_a_fresh_population():
    pop = Population(RESTART, 2, 1, seed=4)
    first_keys = {g.key for g in pop.genomes}
    rows = []
    pop.run(SerialEvaluator(xor_fitness), 7, [FunctionReporter(lambda p, r: rows.append(r))],
            fitness_threshold=None, is_solution=never_solved)
    # generations 0-2 are attempt 1, 3-5 attempt 2, 6 begins attempt 3
    assert [bool(r.get("restarted")) for r in rows] == [False, False, True] * 2 + [False]
    assert pop.restarts == 2 and pop.attempt_start == 6 and pop.generation == 7
    assert pop.total_evaluations == 7 * 30
    fresh = Population(RESTART, 2, 1, seed=4)
    fresh.run(SerialEvaluator(xor_fitness), 3, fitness_threshold=None, is_solution=never_solved)
    # a fresh start is NEAT's minimal genome again, under new keys, in new species
    assert all(g.num_hidden() == 0 and len(g.connections) == 3 for g in fresh.genomes)
    assert min(g.key for g in fresh.genomes) > max(first_keys)
    assert min(fresh.species) > max(s for r in rows[:3] for s in map(int, r["species_sizes"]))
    assert pop.best_genome.fitness == max(r["best_fitness"] for r in rows)


def test_restarts_need_a_goal_and_leave_a_run_solved_in_time_unchanged():
    plain = Population(XOR.replace(population_size=30), 2, 1, seed=4)
    plain.run(SerialEvaluator(xor_fitness), 5, fitness_threshold=None)
    restart = Population(RESTART, 2, 1, seed=4)
    restart.run(SerialEvaluator(xor_fitness), 5, fitness_threshold=None)
    assert restart.restarts == 0 and genome_dicts(restart) == genome_dicts(plain)
    evaluator = XorEvaluator()
    solved = []
    for config in (XOR, XOR.replace(restart_generations=100)):
        pop = Population(config, 2, 1, seed=0)
        pop.run(evaluator, 100, fitness_threshold=None, is_solution=evaluator.is_solution)
        solved.append((pop.solution.evaluations, genome_to_dict(pop.solution.genome)))
    assert solved[0] == solved[1]


def test_a_run_resumed_across_a_restart_is_bit_identical(tmp_path):
    straight = Population(RESTART, 2, 1, seed=6)
    straight.run(SerialEvaluator(xor_fitness), 8, fitness_threshold=None,
                 is_solution=never_solved)
    split = Population(RESTART, 2, 1, seed=6)
    split.run(SerialEvaluator(xor_fitness), 4, fitness_threshold=None, is_solution=never_solved)
    save_checkpoint(tmp_path / "ck.json", split)
    resumed = load_checkpoint(tmp_path / "ck.json")
    assert (resumed.restarts, resumed.attempt_start) == (1, 3)
    resumed.run(SerialEvaluator(xor_fitness), 4, fitness_threshold=None,
                is_solution=never_solved)
    assert resumed.restarts == straight.restarts == 2
    assert genome_dicts(resumed) == genome_dicts(straight)


def test_a_checkpoint_from_before_restarts_resumes_with_none_made(tmp_path):
    path = tmp_path / "old.json"
    save_checkpoint(path, Population(RESTART, 2, 1, 0))
    data = json.loads(path.read_text())
    del data["restarts"]
    path.write_text(json.dumps(data))
    assert (load_checkpoint(path).restarts, load_checkpoint(path).attempt_start) == (0, 0)
    for bad in ({"count": 5, "attempt_start": 9},       # beyond generation 0
                {"count": 0, "attempt_start": 0, "attempt_best": "NaN"}):
        data["restarts"] = bad
        path.write_text(json.dumps(data))
        with pytest.raises(CheckpointError, match="restarts"):
            load_checkpoint(path)
    with pytest.raises(ConfigError, match="restart_generations"):
        NeatConfig.from_dict({"restart_generations": 0})


def test_an_attempt_whose_best_fitness_stalls_restarts():
    """Every genome scores 1.0: the best never improves after generation 0."""
    config = XOR.replace(population_size=20, restart_stall_generations=2)
    pop = Population(config, 2, 1, seed=3)
    rows = []
    pop.run(SerialEvaluator(lambda genome: 1.0), 7,
            [FunctionReporter(lambda p, r: rows.append(r))],
            fitness_threshold=None, is_solution=never_solved)
    # attempts: generations 0-2, 3-5, 6: each stalls 2 generations after its first
    assert [bool(r.get("restarted")) for r in rows] == [False, False, True] * 2 + [False]
    assert (pop.restarts, pop.attempt_start, pop.attempt_improved) == (2, 6, 6)
    improving = Population(config, 2, 1, seed=3)
    improving.run(SerialEvaluator(lambda genome: float(genome.key)), 7,
                  fitness_threshold=None, is_solution=never_solved)
    assert improving.restarts == 0          # new keys score higher: the best improves
