"""Novelty search: the archive and novelty rule, selection, checkpoints, the biped behaviour.

The novelty of each genome is checked against a brute-force computation from the
definition (Lehman & Stanley 2011, eq. 1); the archive's threshold rule against
Lehman & Stanley 2008; a run with novelty selection resumes bit for bit; and the
biped's behaviour (a frame a second) comes out of a real episode, crosses the ROS
summary exactly and is padded as documented.
"""

from __future__ import annotations

import json
import math
import random
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from neat_brain.checkpoint import CheckpointError, load_checkpoint, save_checkpoint  # noqa: E402
from neat_brain.config import NeatConfig  # noqa: E402
from neat_brain.evaluators import EvalResult, SerialEvaluator  # noqa: E402
from neat_brain.genome import Genome, genome_to_dict  # noqa: E402
from neat_brain.network import RecurrentNetwork  # noqa: E402
from neat_brain.novelty import (BehaviourError, NoveltyArchive, behaviours_of,  # noqa: E402
                                distances, selection_scores)
from neat_brain.population import Population  # noqa: E402
from neat_brain.reproduction import _ranked  # noqa: E402
from neat_brain.species import Species  # noqa: E402

PROBES = [-1.0, -0.3, 0.0, 0.4, 1.0]


def response(genome) -> EvalResult:
    """Behaviour: the network's output at five inputs; fitness: the output at 1.0 only."""
    net = RecurrentNetwork.from_genome(genome)
    outputs = []
    for x in PROBES:
        net.reset()
        outputs.append(net.step([x])[0])
    return EvalResult(outputs[-1], {"behaviour": outputs})


def brute_novelty(behaviours, archive, k):
    scores = []
    for i, b in enumerate(behaviours):
        others = [math.sqrt(sum((x - y) ** 2 for x, y in zip(b, o)))
                  for j, o in enumerate(behaviours + archive) if j != i]
        nearest = sorted(others)[:k]
        scores.append(math.fsum(nearest) / len(nearest))
    return scores


NOVELTY = NeatConfig(population_size=30, selection="novelty", novelty_neighbours=5,
                     novelty_archive_threshold=0.05, add_node_rate=0.2, add_connection_rate=0.3,
                     target_species=3)


# ------------------------------------------------------------------ the rule

def test_distances_are_the_plain_sum_of_squares_in_coordinate_order():
    rng = random.Random(4)
    rows = [[rng.uniform(-50, 50) for _ in range(37)] for _ in range(6)]
    refs = rows + [[rng.gauss(0, 1e-3) for _ in range(37)] for _ in range(4)]
    table = distances(rows, refs)
    for i, row in enumerate(rows):
        for j, ref in enumerate(refs):
            total = 0.0
            for x, y in zip(row, ref):
                total += (x - y) * (x - y)
            assert table[i, j] == math.sqrt(total)   # bit for bit


def test_novelty_is_the_mean_distance_to_the_k_nearest_of_generation_and_archive():
    archive = NoveltyArchive(1.0, [[10.0, 0.0], [0.0, 0.5]])
    behaviours = [[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], None]
    scores = archive.novelty(behaviours, neighbours=2)
    present = [b for b in behaviours if b is not None]
    assert scores[:3] == brute_novelty(present, archive.behaviours, 2)
    assert scores[0] == (0.5 + 1.0) / 2      # its archive neighbour and (1, 0); not itself
    assert scores[3] == 0.0                  # no behaviour (a refused genome): never chosen


def test_the_archive_threshold_rises_after_a_crowded_generation_and_falls_when_idle():
    config = NeatConfig(novelty_archive_raise_above=2, novelty_archive_patience=3)
    archive = NoveltyArchive(1.0)
    many = [[float(i)] for i in range(4)]
    assert archive.update(many, [2.0, 0.5, 3.0, 1.5], config) == 3   # novelty > 1.0 joins
    assert archive.behaviours == [[0.0], [2.0], [3.0]]
    assert archive.threshold == 1.2                                  # 3 > 2 added: +20 %
    for generation in range(3):
        assert archive.update(many, [0.1] * 4, config) == 0
    assert archive.threshold == 1.2 * 0.95 and archive.generations_without_addition == 0


def test_blend_scales_fitness_and_novelty_over_the_generation():
    config = NeatConfig(selection="blend", novelty_weight=0.25)
    assert selection_scores(config, [1.0, 3.0, 2.0], [0.0, 0.0, 8.0]) == [0.0, 0.75, 0.625]
    assert selection_scores(config.replace(selection="novelty"), [1.0], [4.0]) == [4.0]


def test_behaviours_that_do_not_fit_are_a_clear_error():
    with pytest.raises(BehaviourError, match="no result of this generation"):
        behaviours_of([EvalResult(1.0), EvalResult(2.0)])
    with pytest.raises(BehaviourError, match="result 1: behaviour of 2 values"):
        behaviours_of([EvalResult(1.0, {"behaviour": [1.0]}),
                       EvalResult(1.0, {"behaviour": [1.0, 2.0]})])
    with pytest.raises(BehaviourError, match="non-finite"):
        behaviours_of([EvalResult(1.0, {"behaviour": [float("nan")]})])


def test_reproduction_ranks_by_the_selection_score_when_there_is_one():
    low, high = Genome(1, 1, 1), Genome(2, 1, 1)
    low.fitness, high.fitness = 5.0, 1.0
    species = Species(0, 0, low)
    species.members = [low, high]
    assert _ranked(species) == [low, high]
    low.selection, high.selection = 0.1, 0.9
    assert _ranked(species) == [high, low]


# ------------------------------------------------------------------ in a population

def test_novelty_selection_scores_every_genome_and_keeps_the_fitness_for_the_rest():
    population = Population(NOVELTY, 1, 1, seed=3)
    evaluator = SerialEvaluator(response)
    for _generation in range(4):
        archive_before = [list(b) for b in population.novelty.behaviours]
        stats = population.evaluate_generation(evaluator)
        behaviours = [response(g).info["behaviour"] for g in population.genomes]
        expected = brute_novelty(behaviours, archive_before, NOVELTY.novelty_neighbours)
        assert [g.selection for g in population.genomes] == pytest.approx(expected, rel=1e-12)
        assert stats["archive_size"] == len(population.novelty.behaviours)
        best = max(population.genomes, key=lambda g: g.fitness)
        assert stats["best_fitness"] == best.fitness        # the task's fitness, not novelty
        assert population.best_genome.fitness >= best.fitness
        population.reproduce_generation(stats, 0.0)
    assert population.novelty.behaviours, "nothing was ever novel enough to archive"


def test_a_novelty_run_resumes_bit_for_bit_from_its_checkpoint(tmp_path):
    evaluator = SerialEvaluator(response)
    straight = Population(NOVELTY.replace(selection="blend"), 1, 1, seed=5)
    resumed = Population(NOVELTY.replace(selection="blend"), 1, 1, seed=5)
    for _ in range(3):
        straight.run_generation(evaluator)
        resumed.run_generation(evaluator)
    path = save_checkpoint(tmp_path / "gen-0003.json", resumed)
    resumed = load_checkpoint(path)
    assert resumed.novelty.to_dict() == straight.novelty.to_dict()
    for _ in range(3):
        a, b = straight.run_generation(evaluator), resumed.run_generation(evaluator)
        assert {k: a[k] for k in ("best_fitness", "novelty_mean", "archive_threshold")} == \
            {k: b[k] for k in ("best_fitness", "novelty_mean", "archive_threshold")}
    assert [genome_to_dict(g) for g in straight.genomes] == \
        [genome_to_dict(g) for g in resumed.genomes]


def test_a_checkpoints_archive_is_checked_before_it_is_used(tmp_path):
    population = Population(NOVELTY, 1, 1, seed=2)
    population.run_generation(SerialEvaluator(response))
    path = save_checkpoint(tmp_path / "gen-0001.json", population)
    data = json.loads(path.read_text())
    for archive, words in [({"threshold": -1.0, "behaviours": [],
                             "generations_without_addition": 0}, "threshold"),
                           ({"threshold": 1.0, "behaviours": [[1.0], [1.0, 2.0]],
                             "generations_without_addition": 0}, "behaviours\\[1\\]"),
                           ({"threshold": 1.0, "behaviours": [["x"]],
                             "generations_without_addition": 0}, "behaviours\\[0\\]"),
                           ({"threshold": 1.0, "behaviours": [],
                             "generations_without_addition": True}, "generations_without")]:
        path.write_text(json.dumps({**data, "novelty": archive}))
        with pytest.raises(CheckpointError, match=words):
            load_checkpoint(path)
    path.write_text(json.dumps({**data, "config": {**data["config"], "selection": "fitness"}}))
    with pytest.raises(CheckpointError, match="selection is 'fitness'"):
        load_checkpoint(path)


# ------------------------------------------------------------------ the biped's behaviour

def test_an_episode_records_a_frame_a_second_and_the_task_pads_it():
    from biped_sim.episode import BEHAVIOUR_FRAME, EpisodeRunner
    from biped_sim.config import EpisodeConfig
    from evolution_manager.biped_task import gait_behaviour
    from evolution_manager.run_config import override, run_config_from_dict
    width = len(BEHAVIOUR_FRAME)
    with EpisodeRunner(episode=EpisodeConfig(max_steps=130)) as runner:
        runner.reset()
        while not runner.done:
            runner.step(runner.standing_pose)
        frames = list(runner.result().behaviour)
    assert len(frames) == 3 * width       # steps 60, 120, and the last 10 steps
    for start in range(0, len(frames), width):
        com_x, com_z, left, right = frames[start:start + width]
        assert abs(com_x) < 0.05 and abs(com_z) < 0.05   # standing: the body stays put
        assert (left, right) == (1.0, 1.0)               # on both feet all the time
    config = override(run_config_from_dict({}), **{"fitness.behaviour_seconds": 5})
    padded = gait_behaviour({"behaviour": frames}, config)
    assert padded == frames + frames[-width:] * 2
    assert gait_behaviour({"behaviour": padded * 2}, config) == padded   # the first 5 s only
    with pytest.raises(ValueError, match="frames of 4 values"):
        gait_behaviour({"behaviour": frames[:-1]}, config)


def test_the_behaviour_crosses_the_episode_summary_exactly():
    from msg_config import ros as ros_contract
    values = [0.1, -2.5e-17, 1.0 / 3.0, 12345.678901234567]
    status = ros_contract.episode_status({"episode_id": "e-1", "behaviour": tuple(values),
                                          "steps": 3})
    parsed = ros_contract.parse_episode_status(status)
    assert parsed["behaviour"] == values and parsed["steps"] == 3
    status.values[1].value = "[NaN, 1.0]"     # not a list of finite numbers: text, untouched
    assert ros_contract.parse_episode_status(status)["behaviour"] == "[NaN, 1.0]"
