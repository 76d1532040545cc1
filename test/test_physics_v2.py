"""The default physics (v2): hill muscles at 960 Hz, loaded-foot flags, no engine clamp.

docs/physics.md, "Convergence study", has the measurements these tests pin down:
the default's motion agrees with itself at twice the physics rate where physics_v1's
does not, a foot flag means a loaded foot, and the hill servo's ankle damping is its own.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from biped_sim.config import EpisodeConfig, SimConfig  # noqa: E402
from biped_sim.episode import EpisodeRunner  # noqa: E402
from biped_sim.model import DEFAULT_MODEL_FILE, load_model  # noqa: E402
from biped_sim.muscles import make_muscles  # noqa: E402
from biped_sim.render import SineController, StandController  # noqa: E402
from evolution_manager.run_config import load_run_config  # noqa: E402
from msg_config.config import ConfigError, from_mapping  # noqa: E402
from msg_config.interface import JOINT_NAMES  # noqa: E402

PHYSICS_V1 = load_run_config("physics_v1").sim


def com_path(sim: SimConfig, controller, steps: int) -> np.ndarray:
    """Return the centre of mass (x, z) after every control step, every rule off."""
    with EpisodeRunner(sim=sim, episode=EpisodeConfig(max_steps=steps).only_rules()) as r:
        control = controller(r)
        obs, path = r.reset(), []
        while not r.done:
            obs = r.step(control(obs))
            path.append(obs.com[[0, 2]].copy())
        return np.array(path)


def twice_the_rate(sim: SimConfig) -> SimConfig:
    return dataclasses.replace(sim, physics_hz=2 * sim.physics_hz)


def test_the_default_is_physics_v2():
    sim = SimConfig()
    assert (sim.physics_hz, sim.control_hz, sim.muscle_model) == (960, 60, "hill")
    assert (sim.foot_sensing, sim.contact_sensing) == ("load", "control_step")
    # No hidden engine default shapes the motion: no drag, a clamp no muscle reaches.
    assert sim.engine.linear_damping == sim.engine.angular_damping == 0.0
    assert sim.engine.max_joint_velocity == 1000.0


def test_an_open_loop_motion_agrees_with_itself_at_twice_the_physics_rate():
    # 5 s of the built-in sine gait (it falls: impacts included).  Measured: v2 0.8 cm
    # apart at most, physics_v1 126 cm (it falls the other way at 480 Hz).
    v2 = com_path(SimConfig(), SineController, 300)
    v2_fine = com_path(twice_the_rate(SimConfig()), SineController, 300)
    assert np.linalg.norm(v2 - v2_fine, axis=1).max() < 0.03
    v1 = com_path(PHYSICS_V1, SineController, 300)
    v1_fine = com_path(twice_the_rate(PHYSICS_V1), SineController, 300)
    assert np.linalg.norm(v1 - v1_fine, axis=1).max() > 0.5


@pytest.mark.parametrize("threshold, loaded", [(0.4, True), (0.6, False)])
def test_a_foot_flag_means_the_foot_carries_load(threshold, loaded):
    # Standing, each foot carries half the body weight: a threshold of 0.4 body weights
    # reads both feet loaded, 0.6 neither, while touch sensing reads both touching.
    expected = 1.0 if loaded else -1.0
    for sensing in ("last_substep", "control_step"):
        sim = SimConfig(foot_load_threshold=threshold, contact_sensing=sensing)
        with EpisodeRunner(sim=sim, episode=EpisodeConfig(max_steps=30).only_rules()) as r:
            stand = StandController(r)
            obs = r.reset()
            assert (obs.flags == 1.0).all()     # step 0: no force computed yet, contacts
            for _ in range(30):
                obs = r.step(stand(obs))
                assert (obs.flags == expected).all(), (sensing, r.step_count, obs.flags)
    touch = dataclasses.replace(SimConfig(), foot_sensing="contact", foot_load_threshold=0.6)
    with EpisodeRunner(sim=touch, episode=EpisodeConfig(max_steps=30).only_rules()) as r:
        assert (r.run(StandController(r)).steps == 30) and (r.observation.flags == 1.0).all()


def test_an_unloaded_foot_in_the_air_reads_minus_one_under_both_sensors():
    knee = JOINT_NAMES.index("left_knee")
    hip = JOINT_NAMES.index("left_hip")
    for foot_sensing in ("load", "contact"):
        sim = dataclasses.replace(SimConfig(), foot_sensing=foot_sensing)
        with EpisodeRunner(sim=sim, episode=EpisodeConfig(max_steps=20).only_rules()) as r:
            targets = r.standing_pose.copy()
            targets[hip], targets[knee] = np.radians(30), np.radians(60)
            obs = r.reset()
            for _ in range(20):
                obs = r.step(targets)
            assert obs.flags[0] == -1.0 and obs.flags[1] == 1.0, foot_sensing


def test_the_hill_servo_has_its_own_ankle_damping():
    model = load_model()
    ankle = JOINT_NAMES.index("left_ankle")
    assert model.kd[ankle] == 4.0 and model.hill.servo_kd[ankle] == 12.0
    assert model.hill.servo_kp[ankle] == model.kp[ankle]
    assert make_muscles("hill", model, 1 / 960).kd[ankle] == 12.0
    assert make_muscles("pid_v1", model, 1 / 240).kd[ankle] == 4.0


@pytest.mark.parametrize("key, value, expected", [
    ("foot_load_threshold", 0.0, "> 0"),
    ("foot_load_threshold", 1.5, "<= 1"),
    ("foot_sensing", "pressure", "one of"),
])
def test_bad_sensor_settings_name_the_key(key, value, expected):
    with pytest.raises(ConfigError) as info:
        from_mapping(SimConfig, {key: value}, source="run.yaml", prefix="sim")
    assert f"sim.{key}" in str(info.value) and expected in str(info.value)
    assert "run.yaml" in str(info.value)


def test_a_negative_servo_gain_fails_at_load_naming_file_and_key(tmp_path):
    data = yaml.safe_load(Path(DEFAULT_MODEL_FILE).read_text())
    data["hill"]["servo"]["ankle"]["kd"] = -1.0
    path = tmp_path / "model.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_model(path)
    assert "hill.servo.ankle.kd" in str(info.value) and str(path) in str(info.value)
