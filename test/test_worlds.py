"""Scoring over several worlds, latency, a start push and the energy term (issue #10, item 6).

Each world is one change to the run's configuration (evolution_manager.worlds); a
genome's fitness is its worst (or mean) world's; both backends give the same bits.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biped_sim.config import EpisodeConfig, SimConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.joint_power import high_frequency_share
from biped_sim.skeleton import GRAVITY
from evolution_manager.biped_task import (InProcessEvaluator, controller_for, make_runner,
                                          replay_episode, score_summary)
from evolution_manager.run_config import (WORLDS, RunConfig, config_digest, load_run_config,
                                          override)
from evolution_manager.validate import SubstepRecorder, Thresholds, genome_settings
from evolution_manager.worlds import (combine_world_results, draw_seed, draws_vary, world_config,
                                      world_configs)
from graph_helpers import domain_for
from msg_config.config import ConfigError
from neat_brain.checkpoint import CheckpointMismatch, load_checkpoint
from neat_brain.evaluators import EvalResult
from neat_brain.genome import load_genome

ROOT = Path(__file__).resolve().parent.parent
PROBE = ROOT / "results" / "probes" / "walker_v2"
TWO_WORLDS = ROOT / "results" / "probes" / "walker_worlds_v2" / "champions" / "gen-0004.json"


def swing(step: int, pose: np.ndarray) -> np.ndarray:
    """Give a fixed open-loop motion: the hips swing in opposition, the knees bend."""
    phase = math.sin(step / 9.0)
    targets = pose.copy()
    targets[[5, 8]] += (0.3 * phase, -0.3 * phase)
    targets[[6, 9]] += (0.3 * max(phase, 0.0), 0.3 * max(-phase, 0.0))
    return targets


def run_open_loop(runner: EpisodeRunner, steps: int, delay: int = 0):
    """Observations of ``steps`` swing steps; ``delay`` steps of the standing pose first."""
    runner.reset()
    pose = runner.standing_pose
    sequence = [pose] * delay + [swing(k, pose) for k in range(steps)]
    observations = []
    for targets in sequence[:steps]:
        if runner.done:   # a termination rule (the same in both runs compared)
            break
        observations.append(runner.step(targets))
    return observations


# ------------------------------------------------------------------ the worlds

def test_each_world_is_the_run_with_one_change():
    config = override(RunConfig(), **{"seed": 7, "worlds.push_velocity": 0.3})
    base = config.to_dict()
    expected = {"default": {}, "physics_2x": {("sim", "physics_hz"): 1920},
                "friction_low": {("sim", "ground_friction"): 0.9 * 0.8},
                "friction_high": {("sim", "ground_friction"): 1.1 * 0.8},
                "latency": {("sim", "action_delay_steps"): 1},
                "late_targets": {("sim", "late_target_share"): 0.03,
                                 ("sim", "late_target_seed"): 7},
                "push": {("episode", "start_velocity_noise"): 0.3,
                         ("episode", "start_noise_seed"): 7}}
    assert set(expected) == set(WORLDS)
    for name, changes in expected.items():
        changed = world_config(config, name).to_dict()
        for (section, key), value in changes.items():
            assert changed[section][key] == pytest.approx(value)
            changed[section][key] = base[section][key]
        assert changed == base, name
    assert [n for n, _ in world_configs(config)] == ["default"]
    assert world_configs(config)[0][1] is config


def test_per_generation_draws_change_only_the_seeded_worlds_and_only_between_generations():
    fixed = override(RunConfig(), **{"seed": 7, "worlds.names": list(WORLDS)})
    varying = override(fixed, **{"worlds.draws": "per_generation"})
    assert [draw_seed(fixed, g) for g in (0, 1, 50)] == [7, 7, 7]
    seeds = [draw_seed(varying, g) for g in range(200)]
    assert len(set(seeds)) == 200 and all(0 <= s < 2**31 - 1 for s in seeds)
    assert seeds == [draw_seed(varying, g) for g in range(200)]      # a pure function
    assert draw_seed(override(varying, seed=8), 0) not in seeds[:5]   # another run, others
    assert not draws_vary(fixed) and draws_vary(varying)
    assert not draws_vary(override(varying, **{"worlds.names": ["default", "physics_2x"]}))
    for name in WORLDS:
        first, later = (world_config(varying, name, g).to_dict() for g in (3, 4))
        if name == "late_targets":
            assert first["sim"]["late_target_seed"] != later["sim"]["late_target_seed"]
            first["sim"]["late_target_seed"] = later["sim"]["late_target_seed"]
        if name == "push":
            assert first["episode"]["start_noise_seed"] != later["episode"]["start_noise_seed"]
            first["episode"]["start_noise_seed"] = later["episode"]["start_noise_seed"]
        assert first == later, name
        assert world_config(fixed, name, 3) == world_config(fixed, name, 4) \
            == world_config(fixed, name), name
    results = [EvalResult(1.0, {}) for _ in WORLDS]
    metadata = combine_world_results(varying, results, 9).info["genome_metadata"]
    assert metadata["world_draw_seed"] == draw_seed(varying, 9)
    assert "world_draw_seed" not in combine_world_results(fixed, results).info["genome_metadata"]


def test_the_in_process_backend_scores_each_generation_in_its_own_draw():
    """A genome meets generation g's late steps whichever generation the pool saw before."""
    genome = load_genome(TWO_WORLDS)
    config = override(genome_settings(genome), **{
        "worlds.names": ["late_targets"], "worlds.late_target_share": 0.3,
        "worlds.draws": "per_generation", "episode.max_steps": 300})
    evaluator = InProcessEvaluator(config, workers=1)
    try:
        scores = {}
        for generation in (0, 1, 0):
            evaluator.start_generation(generation)
            result = evaluator.evaluate([genome])[0]
            scores.setdefault(generation, []).append(result.fitness)
            assert result.info["genome_metadata"]["world_draw_seed"] == draw_seed(config,
                                                                                  generation)
    finally:
        evaluator.close()
    alone = {}
    for g in (0, 1):
        world = world_config(config, "late_targets", g)
        alone[g] = score_summary(replay_episode(genome, world), world)
    assert scores == {0: [alone[0]] * 2, 1: [alone[1]]}
    assert alone[0] != alone[1]   # two draws, two episodes


def test_unknown_or_repeated_worlds_are_refused_naming_the_key(tmp_path):
    for names in ("[default, moon]", "[push, push]"):
        bad = tmp_path / "bad.yaml"
        bad.write_text(f"worlds:\n  names: {names}\n")
        with pytest.raises(ConfigError) as caught:
            load_run_config(bad)
        assert "bad.yaml" in str(caught.value) and "worlds.names" in str(caught.value)
    with pytest.raises(ConfigError, match="worlds.combine"):
        override(RunConfig(), **{"worlds.combine": "best"})


def test_worst_and_mean_combine_the_worlds_in_order():
    config = override(RunConfig(), **{"worlds.names": ["default", "latency", "push"]})
    results = [EvalResult(2.0, {"reason": "fall", "counters": {"dropped_messages": 1}}),
               EvalResult(0.5, {"reason": "max_steps", "counters": {"dropped_messages": 2}}),
               EvalResult(1.0, {"reason": "fall"})]
    worst = combine_world_results(config, results)
    assert worst.fitness == 0.5 and worst.info["reason"] == "fall"
    assert worst.info["worlds"] == {"default": 2.0, "latency": 0.5, "push": 1.0}
    assert worst.info["genome_metadata"] == {"world_fitness": worst.info["worlds"]}
    assert worst.info["counters"] == {"dropped_messages": 3}
    mean = combine_world_results(override(config, **{"worlds.combine": "mean"}), results)
    assert mean.fitness == math.fsum([2.0, 0.5, 1.0]) / 3
    single = results[:1]
    assert combine_world_results(RunConfig(), single) is single[0]


# --------------------------------------------------------- latency and push

def test_latency_applies_each_target_one_step_late():
    with EpisodeRunner(sim=SimConfig(action_delay_steps=1)) as late, EpisodeRunner() as now:
        delayed = run_open_loop(late, 40)
        by_hand = run_open_loop(now, 40, delay=1)   # the standing pose, then the same targets
    assert len(delayed) == len(by_hand) > 20
    for a, b in zip(delayed, by_hand):
        assert np.array_equal(a.joint_angles, b.joint_angles)
        assert np.array_equal(a.com, b.com)
    assert not np.array_equal(delayed[-1].com, run_open_loop(EpisodeRunner(), 40)[-1].com)


def test_late_targets_hold_the_last_acting_targets_on_seeded_random_steps():
    """A drawn step acts on what acted the step before, the same draws at every reset.

    That is sim.late_target_share: the realtime mode's answer that came after the tick.
    """
    share, seed, steps = 0.3, 5, 40
    late_sim = SimConfig(late_target_share=share, late_target_seed=seed)
    with EpisodeRunner(sim=late_sim) as late, EpisodeRunner() as now:
        first = run_open_loop(late, steps)
        again = run_open_loop(late, steps)
        draws = np.random.default_rng(seed).random(steps) < share
        now.reset()
        acting, by_hand = now.standing_pose, []
        for k in range(len(first)):
            acting = acting if draws[k] else swing(k, now.standing_pose)
            by_hand.append(now.step(acting))
    assert 0 < draws[:len(first)].sum() < len(first) > 20
    for a, b, c in zip(first, again, by_hand):
        assert np.array_equal(a.joint_angles, b.joint_angles)
        assert np.array_equal(a.joint_angles, c.joint_angles) and np.array_equal(a.com, c.com)
    assert not np.array_equal(first[-1].com, run_open_loop(EpisodeRunner(), steps)[-1].com)


def test_the_push_is_seeded_the_same_at_every_reset_and_off_by_default():
    pushed = EpisodeConfig(start_velocity_noise=0.2, start_noise_seed=3)
    with EpisodeRunner(episode=pushed) as runner, EpisodeRunner() as still:
        first = runner.reset().joint_velocities.copy()
        run_open_loop(runner, 20)
        again = runner.reset().joint_velocities
        assert np.array_equal(first, again) and 0.05 < np.std(first) < 0.5
        assert np.all(still.reset().joint_velocities == 0.0)
    other = EpisodeConfig(start_velocity_noise=0.2, start_noise_seed=4)
    with EpisodeRunner(episode=other) as runner:
        assert not np.array_equal(runner.reset().joint_velocities, first)


# ------------------------------------------------------------- energy term

class PowerProbe:
    """Substep observer: each joint's torque times its velocity read after the substep."""

    def __init__(self):
        self.rows = []

    def __call__(self, skeleton, torque) -> None:
        _, qd = skeleton.joint_states_now()
        self.rows.append(np.asarray(torque, dtype=float) * qd[3:])


def test_the_joint_power_log_gives_the_positive_work_and_the_chatter_share():
    with EpisodeRunner() as runner:
        probe = PowerProbe()
        runner.substep_observer = probe
        run_open_loop(runner, 90)
        result = runner.result()
        logged = runner.skeleton.power_log.powers().copy()
    power = np.asarray(probe.rows)
    assert len(power) == result.steps * runner.sim.substeps and result.steps > 30
    assert np.array_equal(logged, power)   # every substep, tau * qd after it, bit for bit
    expected = float(np.clip(power, 0.0, None).sum() * runner.skeleton.dt)
    assert result.positive_work == pytest.approx(expected, rel=1e-9) and expected > 1.0
    assert result.body_weight == pytest.approx(runner.skeleton.total_mass * GRAVITY)
    share, _ = high_frequency_share(power, runner.skeleton.dt)
    assert result.high_frequency_share == share and 0.0 < share < 1.0
    assert result.to_dict()["high_frequency_share"] == share
    with EpisodeRunner() as again:
        run_open_loop(again, 30)   # a shorter episode: the log starts afresh at every reset
        run_open_loop(again, 10)
        assert len(again.skeleton.power_log.powers()) == 10 * again.sim.substeps


def test_the_energy_term_takes_weight_times_work_over_body_weight_off_the_gait_score():
    summary = {"left_x": 3.0, "right_x": 3.2, "distance": 3.0, "steps": 600, "gait_steps": 6,
               "positive_work": 1471.5, "body_weight": 735.75}   # 2 m of lift
    gait = override(RunConfig(), **{"fitness.mode": "gait"})
    costly = override(gait, **{"fitness.energy_weight": 0.25})
    assert score_summary(summary, costly) == pytest.approx(score_summary(summary, gait) - 0.5)
    paper = override(RunConfig(), **{"fitness.energy_weight": 0.25})
    assert score_summary(summary, paper) == 3.2   # the paper's fitness has no energy term
    old = {k: v for k, v in summary.items() if k not in ("positive_work", "body_weight")}
    assert score_summary(old, costly) == score_summary(old, gait)


# ------------------------------------------------------------- flight term

FIRST_V2_WALKER = ROOT / "results" / "probes" / "walker_frame_seed2" / "champions" / \
    "gen-0029.json"


def run_capped(path: Path, steps: int, on_step=None):
    """Run a committed champion for ``steps`` control steps with the report's recorder on.

    Returns (result, recorder, config); ``on_step(obs)`` sees every observation.
    """
    genome = load_genome(path)
    config = override(genome_settings(genome), **{"episode.max_steps": steps})
    runner, brain = make_runner(config), controller_for(genome, config)
    try:
        recorder = SubstepRecorder(runner.skeleton)
        runner.substep_observer = recorder
        obs = runner.reset()
        brain.reset()
        while not runner.done:
            obs = runner.step(brain(obs))
            if on_step is not None:
                on_step(obs)
        return runner.result(), recorder, config
    finally:
        runner.close()


def test_flight_steps_count_the_control_steps_with_both_flags_off():
    # the first v2 walker has a short flight in most of its strides
    both_off = []
    result, _, _ = run_capped(FIRST_V2_WALKER, 300,
                              lambda obs: both_off.append(bool((obs.flags < 0).all())))
    assert result.steps == 300 and result.flight_steps == sum(both_off) > 0


def test_unloaded_substeps_are_the_validity_reports_flight_and_more_than_the_flags_see():
    # fitness.flight_measure load scores the report's own count, substep by substep
    result, recorder, config = run_capped(FIRST_V2_WALKER, 300)
    weight = np.asarray(recorder.force) / (result.body_weight)
    assert result.substeps == 300 * config.sim.substeps == len(weight)
    assert result.unloaded_substeps == int((weight <= Thresholds().load_share).sum()) > 0
    assert result.to_dict()["unloaded_substeps"] == result.unloaded_substeps
    # a flag averages a foot's load over its control step: bounces within one read as support
    assert result.unloaded_substeps / result.substeps > result.flight_steps / result.steps


def test_the_flight_measure_picks_the_count_the_flight_term_scores():
    summary = {"left_x": 3.0, "right_x": 3.2, "distance": 3.0, "steps": 600, "gait_steps": 6,
               "flight_steps": 0, "substeps": 9600, "unloaded_substeps": 960}   # 10 % by load
    gait = override(RunConfig(), **{"fitness.mode": "gait"})
    flags = override(gait, **{"fitness.flight_weight": 5.0})
    load = override(flags, **{"fitness.flight_measure": "load"})
    assert score_summary(summary, flags) == score_summary(summary, gait)
    assert score_summary(summary, load) == pytest.approx(0.5 * score_summary(summary, gait))
    assert score_summary({**summary, "flight_steps": 60}, load) == score_summary(summary, load)


def test_the_flight_allowance_lets_its_share_pass_and_charges_only_what_is_above_it():
    summary = {"left_x": 3.0, "right_x": 3.2, "distance": 3.0, "steps": 600, "gait_steps": 6,
               "flight_steps": 0, "substeps": 10000, "unloaded_substeps": 150}   # 1.5 %
    gait = override(RunConfig(), **{"fitness.mode": "gait"})
    charged = override(gait, **{"fitness.flight_weight": 30.0, "fitness.flight_measure": "load"})
    allowed = override(charged, **{"fitness.flight_allowance": 0.015})
    free = score_summary(summary, gait)
    assert score_summary(summary, charged) == pytest.approx(0.55 * free)
    assert score_summary(summary, allowed) == free   # at the allowance: nothing charged
    assert score_summary({**summary, "unloaded_substeps": 10}, allowed) == free
    above = {**summary, "unloaded_substeps": 200}   # 2 %: 0.5 % above the allowance
    assert score_summary(above, allowed) == pytest.approx(0.85 * score_summary(above, gait))


# ------------------------------------------------------- penetration term

SEED1_WALK = ROOT / "results" / "probes" / "walker_frame_long_seed1" / "champions" / \
    "gen-0003.json"


def test_deep_contacts_are_counted_as_the_validity_report_measures_them():
    # seed 1's walk fails the report on penetration (p99 5.8 mm): hard landings
    result, recorder, config = run_capped(SEED1_WALK, 300)
    touching = np.asarray(recorder.touching)
    depth = np.asarray(recorder.penetration)[touching]
    assert result.steps == 300 and len(touching) == 300 * config.sim.substeps
    assert result.touching_substeps == int(touching.sum()) > 0
    assert result.deep_contact_substeps == int((depth > 0.005).sum()) > 0
    assert result.to_dict()["deep_contact_substeps"] == result.deep_contact_substeps


# ------------------------------------------------ the gait terms, each a share

# (setting, weight, the summary's share at which the score halves, summaries with no
# share: the term leaves the score alone, a summary with a share that zeroes it)
GAIT_TERMS = [
    ("fitness.flight_weight", 5.0, {"flight_steps": 60},          # 10 % in flight
     [{"flight_steps": 0}], {"flight_steps": 600}),
    ("fitness.penetration_weight", 10.0,                           # 5 % deep
     {"flight_steps": 0, "touching_substeps": 9000, "deep_contact_substeps": 450},
     [{"deep_contact_substeps": 0}, {"touching_substeps": 0, "deep_contact_substeps": 0}],
     {"deep_contact_substeps": 9000}),
    ("fitness.chatter_weight", 5.0, {"high_frequency_share": 0.1},  # 10 % above 30 Hz
     [{"high_frequency_share": 0.0}], {"high_frequency_share": 0.5}),
]


@pytest.mark.parametrize("key, weight, half, clean, zero", GAIT_TERMS,
                         ids=[term[0].split(".")[1] for term in GAIT_TERMS])
def test_each_gait_term_multiplies_the_score_by_one_minus_weight_times_its_share(
        key, weight, half, clean, zero):
    summary = {"left_x": 3.0, "right_x": 3.2, "distance": 3.0, "steps": 600, "gait_steps": 6,
               **half}
    gait = override(RunConfig(), **{"fitness.mode": "gait"})
    weighted = override(gait, **{key: weight})
    assert score_summary(summary, weighted) == pytest.approx(0.5 * score_summary(summary, gait))
    for changes in clean:
        plain = {**summary, **changes}
        assert score_summary(plain, weighted) == score_summary(plain, gait)
    paper = override(RunConfig(), **{key: weight})
    assert score_summary(summary, paper) == 3.2   # the paper's fitness has no such term
    assert score_summary({**summary, **zero}, weighted) == gait.episode.fitness_eps


# ----------------------------------------------- the closed-loop time-step check

def test_a_controller_evolved_in_two_worlds_moves_the_same_at_twice_the_physics_rate():
    """Issue #10, item 4, closed loop: the same distance within 10 % at 960 and 1920 Hz."""
    genome = load_genome(TWO_WORLDS)
    config = genome_settings(genome)
    assert config.worlds.names == [] and config.episode.max_steps == 600   # what it replays
    runs = {name: replay_episode(genome, world_config(config, name))
            for name in ("default", "physics_2x")}
    base, fine = runs["default"], runs["physics_2x"]
    assert base["steps"] == fine["steps"] == 600, runs   # both last the episode
    assert abs(fine["distance"] - base["distance"]) <= 0.10 * max(abs(base["distance"]), 1.0)
    assert base["distance"] > 0.5, runs


# ----------------------------------------------------- runs and checkpoints

def test_new_settings_at_their_defaults_keep_old_checkpoints_resumable():
    latest = sorted((PROBE / "checkpoints").glob("gen-*.json"))[-1]
    config = load_run_config(PROBE / "config.yaml")
    load_checkpoint(latest, config_digest(config))   # CheckpointMismatch if not
    with pytest.raises(CheckpointMismatch):
        load_checkpoint(latest, config_digest(override(config, **{"worlds.names": ["push"]})))


def test_runs_over_worlds_are_bit_identical_in_process_and_through_the_graph(tmp_path):
    preset = tmp_path / "worlds.yaml"
    preset.write_text("extends: quick\nfitness:\n  mode: gait\n  energy_weight: 0.1\n"
                      "worlds:\n  names: [default, physics_2x, latency, late_targets, push]\n"
                      "  late_target_share: 0.2\n  draws: per_generation\n")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(80)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    common = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(tmp_path),
              "--config", str(preset), "--population", "12", "--max-steps", "240",
              "--workers", "2", "--no-render", "--quiet", "--generations", "2"]
    for name, backend in (("graph", "graph"), ("inproc", "inprocess")):
        done = subprocess.run(common + ["--name", name, "--backend", backend], env=env,
                              cwd=ROOT, capture_output=True, text=True, timeout=400)
        assert done.returncode == 0, done.stdout + done.stderr
    rows = {name: [json.loads(line) for line in
                   (tmp_path / name / "stats.jsonl").read_text().splitlines()]
            for name in ("graph", "inproc")}
    assert [(r["best_fitness"], r["mean_fitness"]) for r in rows["graph"]] == \
        [(r["best_fitness"], r["mean_fitness"]) for r in rows["inproc"]]
    champion = tmp_path / "graph" / "champion.json"
    assert champion.read_text() == (tmp_path / "inproc" / "champion.json").read_text()
    data = json.loads(champion.read_text())
    worlds = data["metadata"]["world_fitness"]
    assert list(worlds) == ["default", "physics_2x", "latency", "late_targets", "push"]
    assert data["fitness"] == min(worlds.values())
    # the draws of the generation it was scored in (each generation has its own)
    config = load_run_config(tmp_path / "graph" / "config.yaml")
    assert data["metadata"]["world_draw_seed"] in {draw_seed(config, g) for g in (0, 1)}
    # deploy replays the default world and compares it with that world's score
    done = subprocess.run([sys.executable, "-m", "evolution_manager.deploy", "--no-render",
                           "--genome", str(champion), "--timeout", "240"], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=400)
    assert done.returncode == 0 and "(identical)" in done.stdout, done.stdout + done.stderr


@pytest.mark.parametrize("probe", sorted(p.parent.parent for p in
                                         ROOT.glob("results/probes/*/checkpoints/gen-*.json")),
                         ids=lambda p: p.name)
def test_every_committed_unfinished_run_resumes_under_its_config(probe):
    """What a fresh machine needs to continue a committed run: its checkpoint matches."""
    latest = sorted((probe / "checkpoints").glob("gen-*.json"))[-1]
    load_checkpoint(latest, config_digest(load_run_config(probe / "config.yaml")))
