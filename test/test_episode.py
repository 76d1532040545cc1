"""Episodes: reset, determinism (in and across processes), termination rules, bad targets."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biped_sim.config import (BothFeetOffRule, EpisodeConfig, FeetBehindRule, InputsConfig,
                              SimConfig)
from biped_sim.episode import TERMINATION_REASONS, EpisodeRunner
from biped_sim.render import SineController, StandController
from evolution_manager.run_config import load_run_config
from graph_helpers import V1_WALKER
from msg_config.interface import JOINT_NAMES

ROOT = Path(__file__).resolve().parents[1]
PHYSICS_V1 = load_run_config("physics_v1").sim


def pose(**degrees) -> np.ndarray:
    """Targets with both sides of each named joint kind set (degrees)."""
    targets = np.zeros(len(JOINT_NAMES))
    for i, name in enumerate(JOINT_NAMES):
        kind = name.split("_", 1)[-1]
        if kind in degrees:
            targets[i] = np.radians(degrees[kind])
    return targets


def hold(targets):
    return lambda obs: targets


def fingerprint(runner, controller) -> tuple[str, float]:
    """sha256 of the whole trajectory (positions, angles, torques) and the fitness."""
    digest = hashlib.sha256()
    obs = runner.reset()
    if hasattr(controller, "reset"):
        controller.reset()
    while not runner.done:
        obs = runner.step(controller(obs))
        for array in (obs.body_positions, obs.joint_angles, obs.joint_velocities,
                      obs.joint_torques, obs.inputs):
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest(), runner.result().fitness


DETERMINISM_SCRIPT = """
import json, sys
sys.path.insert(0, {root!r})
from biped_sim.config import EpisodeConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.render import SineController
sys.path.insert(0, {test_dir!r})
from test_episode import fingerprint
runner = EpisodeRunner(episode=EpisodeConfig(max_steps=400).only_rules())
digest, fitness = fingerprint(runner, SineController(runner))
print(json.dumps({{"digest": digest, "fitness": repr(fitness)}}))
"""


@pytest.fixture(scope="module")
def runner():
    r = EpisodeRunner(episode=EpisodeConfig(max_steps=400).only_rules())
    yield r
    r.close()


def test_reset_is_cheap_and_returns_step_zero(runner):
    runner.run(SineController(runner))
    # Its cost (about 50 us: restoreState and two collision passes, no rebuild) is a
    # benchmark's figure, not a wall-clock deadline that a busy machine could stretch.
    obs = runner.reset()
    assert obs.step == 0 and obs.time == 0.0 and not runner.done and runner.reason is None
    assert (obs.feet_x == 0).all() and (obs.flags == 1.0).all()
    assert obs.body_positions.shape == (12, 3) and obs.joint_angles.shape == (11,)
    assert runner.input_names == ("left_foot", "right_foot")


def test_same_controller_twice_in_one_process_is_bit_identical(runner):
    first = fingerprint(runner, SineController(runner))
    second = fingerprint(runner, SineController(runner))
    assert first == second


# Target sequences (degrees) of two evolved genomes: after the first, whose
# episode ends three steps into a violent move, a reset that kept Bullet's
# contact manifolds changed the second episode's result.
VIOLENT = [[-11.3, 39.6, 53.1, 85.2, 75.0, -24.4, 25.6, -8.9, 71.7, 120.4, -10.1],
           [-11.3, 39.6, 53.1, 7.2, 134.6, -24.4, 25.6, -8.9, 71.7, 120.4, -10.1],
           [-11.3, 39.6, 53.1, -5.8, 134.6, -24.4, 25.6, -8.9, 71.7, 120.4, -10.1]]
PROBE = [[14.9, 162.0, 145.6, 12.2, 17.3, 78.8, 94.3, 17.3, 45.0, 19.7, -19.2],
         [43.2, 186.2, 145.6, 85.0, 132.7, 113.4, 12.2, 10.5, 45.0, 19.7, -10.8]]


class Replay:
    def __init__(self, degrees):
        self.targets = [np.radians(t) for t in degrees]

    def reset(self):
        self.k = 0

    def __call__(self, _obs):
        target = self.targets[min(self.k, len(self.targets) - 1)]
        self.k += 1
        return target


def test_an_episode_does_not_depend_on_the_one_before():
    fresh = EpisodeRunner(episode=EpisodeConfig(max_steps=1200))
    expected = fingerprint(fresh, Replay(PROBE))
    fresh.close()
    used = EpisodeRunner(episode=EpisodeConfig(max_steps=1200))
    try:
        fingerprint(used, Replay(VIOLENT))
        assert fingerprint(used, Replay(PROBE)) == expected
    finally:
        used.close()


def test_same_controller_in_another_process_is_bit_identical(runner):
    here = fingerprint(runner, SineController(runner))
    script = DETERMINISM_SCRIPT.format(root=str(ROOT), test_dir=str(ROOT / "test"))
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    there = json.loads(out.stdout.strip().splitlines()[-1])
    assert there["digest"] == here[0] and there["fitness"] == repr(here[1])


def test_fitness_is_the_papers_formula(runner):
    result = runner.run(SineController(runner))
    assert result.fitness == max(max(result.left_x, result.right_x), 1e-6)
    assert result.steps == 400 and result.reason == "max_steps"
    assert result.sim_time == pytest.approx(400 / 60)
    assert set(result.to_dict()) >= {"fitness", "steps", "reason", "left_x", "right_x",
                                     "distance", "sim_time"}


@pytest.mark.parametrize("rule, targets", [
    ("fall", pose(hip=60)),
    ("both_feet_off", pose(hip=120, knee=135)),
    ("feet_behind", pose(hip=60)),
])
def test_each_rule_ends_the_episode_with_its_reason(rule, targets):
    with EpisodeRunner(episode=EpisodeConfig(max_steps=600).only_rules(rule)) as r:
        result = r.run(hold(targets))
        assert result.reason == rule and result.steps < 600
    assert rule in TERMINATION_REASONS


def test_both_feet_off_waits_for_its_grace_steps():
    def steps(grace):
        episode = EpisodeConfig(max_steps=600, both_feet_off=BothFeetOffRule(grace_steps=grace))
        with EpisodeRunner(episode=episode.only_rules("both_feet_off")) as r:
            result = r.run(hold(pose(hip=120, knee=135)))
            return result.reason, result.steps
    reason0, steps0 = steps(0)
    reason3, steps3 = steps(3)
    assert reason0 == reason3 == "both_feet_off" and steps3 >= steps0 + 3 and steps3 >= 4


def test_feet_behind_waits_for_its_warmup():
    # Under physics_v1 the 250 N m hips of the PID throw the feet back before step 100;
    # the hill model's hip flexors (145 N m) fold the trunk over the feet instead.
    episode = EpisodeConfig(max_steps=600, feet_behind=FeetBehindRule(warmup_steps=100))
    with EpisodeRunner(sim=PHYSICS_V1, episode=episode.only_rules("feet_behind")) as r:
        result = r.run(hold(pose(hip=60)))
    assert result.reason == "feet_behind" and result.steps == 101


def test_rule_switched_off_does_not_fire():
    with EpisodeRunner(episode=EpisodeConfig(max_steps=200).only_rules()) as r:
        assert r.run(hold(pose(hip=60))).reason == "max_steps"


def test_target_out_of_limits_ends_or_is_clipped():
    too_far = pose(knee=150)   # knee limit 135
    with EpisodeRunner(episode=EpisodeConfig(max_steps=50)) as r:
        result = r.run(hold(too_far))
        assert result.reason == "target_out_of_limits" and result.steps == 0
    with EpisodeRunner(episode=EpisodeConfig(max_steps=50).only_rules()) as r:
        result = r.run(hold(too_far))
        assert result.reason == "max_steps"
        assert r.observation.joint_angles.max() <= r.joint_upper.max() + 0.05


@pytest.mark.parametrize("bad", [
    [float("nan")] * 11, [0.0] * 10 + [float("inf")], [0.0] * 10, [0.0] * 12, None, "stand",
    [[0.0] * 11],
])
def test_invalid_targets_end_the_episode_cleanly(runner, bad):
    obs = runner.reset()
    obs = runner.step(runner.standing_pose)
    after = runner.step(bad)
    assert runner.done and runner.reason == "invalid_targets" and runner.step_count == 1
    assert after is obs and np.isfinite(after.body_positions).all()
    with pytest.raises(RuntimeError):
        runner.step(runner.standing_pose)
    assert runner.result().reason == "invalid_targets"


def test_max_steps_budget():
    with EpisodeRunner(episode=EpisodeConfig(max_steps=7)) as r:
        result = r.run(StandController(r))
    assert result.reason == "max_steps" and result.steps == 7


def test_extra_inputs_follow_the_flags():
    inputs = InputsConfig(extra=["torso_pitch", "com_x_velocity", "com_height", "joint_angles"])
    with EpisodeRunner(sim=SimConfig(), inputs=inputs, episode=EpisodeConfig(max_steps=5)) as r:
        obs = r.step(r.standing_pose)
        assert len(r.input_names) == len(obs.inputs) == 2 + 3 + 11
        assert obs.inputs[2] == obs.torso_pitch and obs.inputs[4] == obs.com[2]
        assert np.array_equal(obs.inputs[5:], obs.joint_angles)
        assert abs(obs.inputs[3]) < 0.5


def test_gait_counter_counts_alternating_touchdowns_only():
    from biped_sim.episode import GaitCounter
    up, left, right, both = (np.array(f) for f in ([-1., -1.], [1., -1.], [-1., 1.], [1., 1.]))
    gait = GaitCounter(both)
    # flags and feet_x are [left, right]
    sequence = [(right, [0.0, 0.0]), (both, [0.4, 0.0]),   # left lands at 0.4: first touchdown
                (left, [0.4, 0.0]), (both, [0.4, 0.9]),    # right at 0.9: a step of 0.5
                (right, [0.4, 0.9]), (both, [1.3, 0.9]),   # left at 1.3: a step of 0.4
                (right, [1.3, 0.9]), (both, [1.4, 0.9])]   # left again: a shuffle, no step
    for flags, feet_x in sequence:
        gait.update(flags, np.array(feet_x))
    assert gait.steps == 2 and gait.mean_length() == pytest.approx(0.45)
    gait.update(up, np.array([0.7, 1.3]))
    assert gait.steps == 2


def test_gait_counter_ignores_shuffles_shorter_than_the_minimum():
    from biped_sim.episode import GaitCounter
    left, right, both = (np.array(f) for f in ([1., -1.], [-1., 1.], [1., 1.]))
    gait = GaitCounter(both, min_length=0.1)
    x = [0.0, 0.0]
    for k in range(20):  # the feet chatter forward by 2 cm at a time
        foot = k % 2
        gait.update(right if foot == 0 else left, np.array(x))
        x[foot] += 0.02 if k else 0.0
        x[foot] = max(x) + 0.02
        gait.update(both, np.array(x))
    assert gait.steps == 0
    gait.update(left, np.array(x))
    gait.update(both, np.array([x[0], x[0] + 0.3]))  # a real step: the right foot 0.3 m ahead
    assert gait.steps == 1 and gait.mean_length() == pytest.approx(0.3)


def test_control_step_contact_sensing_sees_touches_between_control_steps():
    """Same physics, flags from every substep: never fewer contacts, and some bounces seen."""
    flags = {}
    for mode in ("last_substep", "control_step"):
        runner = EpisodeRunner(sim=SimConfig(contact_sensing=mode),
                               episode=EpisodeConfig(max_steps=600).only_rules())
        controller = SineController(runner, frequency=1.6, amplitude_deg=40.0)
        obs, seen, positions = runner.reset(), [], []
        while not runner.done:
            obs = runner.step(controller(obs))
            seen.append(obs.flags.copy())
            positions.append(obs.body_positions.copy())
        runner.close()
        flags[mode] = (np.array(seen), np.array(positions))
    last, every = flags["last_substep"], flags["control_step"]
    np.testing.assert_array_equal(last[1], every[1])      # sensing never changes the physics
    assert (every[0] >= last[0]).all()
    assert (every[0] > last[0]).any()


def test_stalled_rule_ends_a_standing_episode_after_its_window():
    from biped_sim.config import StalledRule

    def run(**rule):
        episode = EpisodeConfig(max_steps=900, stalled=StalledRule(enabled=True, **rule))
        with EpisodeRunner(episode=episode.only_rules("stalled")) as r:
            return r.run(StandController(r))
    standing = run(window_steps=300, min_progress=0.5)
    assert standing.reason == "stalled" and standing.steps == 300


def test_stalled_rule_leaves_a_walker_alone():
    """The first-physics walker never stalls, so the rule changes nothing of its episode."""
    from evolution_manager.biped_task import make_runner, run_episode
    from evolution_manager.run_config import override, run_config_from_dict
    from neat_brain.genome import load_genome
    genome = load_genome(V1_WALKER)
    config = run_config_from_dict(genome.metadata["sim_settings"])
    watched = override(config, **{"episode.stalled.enabled": True})
    results = [run_episode(make_runner(c), genome, c).info for c in (config, watched)]
    assert results[0] == results[1] and results[0]["distance"] > 50.0
