"""Model YAML and config sections: defaults, scaling, and errors that name file and key."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_sim.config import EpisodeConfig, InputsConfig, SimConfig
from biped_sim.model import DEFAULT_MODEL_FILE, load_model
from msg_config.config import ConfigError, from_mapping
from msg_config.interface import BODY_NAMES, JOINT_NAMES


def test_default_model_matches_the_anthropometric_table():
    model = load_model()
    assert model.mass.shape == (len(BODY_NAMES),) and model.kp.shape == (len(JOINT_NAMES),)
    assert model.mass.sum() == pytest.approx(75.0, rel=1e-3)
    thigh = model.body("left_thigh")
    assert (thigh["mass"] == pytest.approx(7.5)
            and thigh["length"] == pytest.approx(0.429, abs=1e-3))
    assert model.hip_height == pytest.approx(0.93, abs=0.005)
    assert (model.joint_lower <= model.joint_upper).all()
    knee = JOINT_NAMES.index("left_knee")
    assert np.degrees(model.joint_upper[knee]) == pytest.approx(135)


def test_stature_and_mass_overrides_scale_the_body():
    small = load_model(stature=1.5, body_mass=50.0)
    assert small.mass.sum() == pytest.approx(50.0, rel=1e-3)
    assert small.body("torso")["length"] == pytest.approx(0.288 * 1.5)
    ref = load_model()
    assert (small.strength < ref.strength).all()


def _write_model(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(DEFAULT_MODEL_FILE.read_text())
    edit(data)
    path = tmp_path / "bad_model.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit, key, expected", [
    (lambda d: d["segments"]["thigh"].pop("mass"), "segments.thigh.mass", "value"),
    (lambda d: d["joints"]["knee"].__setitem__("strength", "strong"), "joints.knee.strength",
     "a number"),
    (lambda d: d["segments"]["shank"].__setitem__("mass", -0.1), "segments.shank.mass", "> 0"),
    (lambda d: d["joints"]["hip"].__setitem__("lower", 130), "joints.hip.lower", "upper limit"),
    (lambda d: d.pop("joints"), "joints", "value"),
    (lambda d: d["segments"].__setitem__("tail", dict(d["segments"]["head"])), "segments.tail",
     "known keys"),
])
def test_bad_model_yaml_names_file_and_key(tmp_path, edit, key, expected):
    path = _write_model(tmp_path, edit)
    with pytest.raises(ConfigError) as info:
        load_model(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and expected in str(info.value)


def test_sim_config_rejects_physics_rate_not_a_multiple_of_control():
    with pytest.raises(ConfigError) as info:
        from_mapping(SimConfig, {"physics_hz": 250, "control_hz": 60}, source="run.yaml",
                     prefix="sim")
    assert info.value.key == "sim.physics_hz" and "run.yaml" in str(info.value)
    assert from_mapping(SimConfig, {"physics_hz": 480}).substeps == 8


def test_inputs_and_episode_configs_validate_names():
    with pytest.raises(ConfigError) as info:
        from_mapping(InputsConfig, {"extra": ["torso_pitch", "knee_pain"]}, source="r.yaml",
                     prefix="inputs")
    assert info.value.key == "inputs.extra[1]"
    with pytest.raises(ConfigError) as info:
        from_mapping(EpisodeConfig, {"fall": {"bodies": ["tail"]}}, source="r.yaml",
                     prefix="episode")
    assert info.value.key == "episode.fall.bodies[0]"
    with pytest.raises(ConfigError) as info:
        from_mapping(EpisodeConfig, {"both_feet_off": {"grace_steps": -1}}, source="r.yaml",
                     prefix="episode")
    assert info.value.key == "episode.both_feet_off.grace_steps"
    config = from_mapping(InputsConfig, {"extra": ["torso_pitch", "joint_angles"]})
    names = config.names()
    assert names[:3] == ("left_foot", "right_foot", "torso_pitch") and len(names) == 14
    assert InputsConfig.from_input_names(names) == config
