"""The stance/swing frame (``brain.frame: stance_swing``): roles, translation, files.

The network sees (stance flag, swing flag) and drives the stance side as "left";
the roles swap when the swing foot lands after at least ``min_swing_steps`` steps
off the ground.  Checked against hand-worked flag sequences, the controller
against the network stepped by hand, the genome file format, the config rule,
and episodes in process (the brain node runs the same BrainController).
"""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from evolution_manager.biped_task import (controller_for, genome_payload,  # noqa: E402
                                          make_runner, replay_episode)
from evolution_manager.run_config import (load_run_config, network_input_names,  # noqa: E402
                                          output_map_for, override)
from msg_config.config import ConfigError  # noqa: E402
from msg_config.interface import JOINT_NAMES  # noqa: E402
from neat_brain.controller import (BrainController, OutputMap, StanceSwingFrame,  # noqa: E402
                                   mirrored_joints)
from neat_brain.genome import (GenomeFormatError, fully_connected, genome_from_dict,  # noqa: E402
                               genome_to_dict)
from neat_brain.network import RecurrentNetwork  # noqa: E402

UP, DOWN = -1.0, 1.0     # a foot's flag: -1 off the ground, +1 on it


def stance_swing(**changes):
    return override(load_run_config("walker_flags"),
                    **{"brain.frame": "stance_swing", **changes})


def test_the_mirror_swaps_left_and_right_and_keeps_the_neck():
    mirror = mirrored_joints()
    assert [mirror[mirror[i]] for i in range(len(mirror))] == list(range(len(mirror)))
    swapped = {"left": "right", "right": "left"}
    for i, name in enumerate(JOINT_NAMES):
        side, _, joint = name.partition("_")
        assert JOINT_NAMES[mirror[i]] == (f"{swapped[side]}_{joint}" if joint else name)
    assert mirror[JOINT_NAMES.index("neck")] == JOINT_NAMES.index("neck")


def test_roles_swap_only_when_the_swing_foot_lands_after_a_real_swing():
    frame = StanceSwingFrame(min_swing_steps=3)
    seen = []
    # (left, right): right (the first swing leg) dips for 2 steps: flicker, no swap;
    # then 3 steps up and down again: the right foot landed, it is the stance foot now.
    for flags in [(DOWN, DOWN), (DOWN, UP), (DOWN, UP), (DOWN, DOWN),
                  (DOWN, UP), (DOWN, UP), (DOWN, UP), (DOWN, DOWN),
                  (UP, DOWN), (UP, DOWN), (UP, DOWN), (DOWN, DOWN)]:
        inputs = frame.inputs([*flags, 0.25])
        seen.append((frame.stance_is_right, inputs))
    roles = [right for right, _ in seen]
    assert roles == [False] * 7 + [True] * 4 + [False]
    # Inputs in (stance, swing) order, extras untouched.
    assert seen[5][1] == [DOWN, UP, 0.25]
    assert seen[8][1] == [DOWN, UP, 0.25]          # right in stance: its flag comes first
    frame.reset()
    assert not frame.stance_is_right and frame.swing_off_steps == 0


def test_the_controller_drives_the_stance_side_as_left():
    genome = fully_connected(1, 2, 11, lambda source, target: 0.1 * (source + 1) - 0.03 * target)
    config = stance_swing(**{"brain.min_swing_steps": 1})
    controller = controller_for(genome, config)
    network = RecurrentNetwork.from_genome(genome)
    output_map = output_map_for(config)
    mirror = mirrored_joints()
    flags = [(DOWN, DOWN), (DOWN, UP), (DOWN, DOWN), (UP, DOWN), (DOWN, DOWN)]
    stance_right = [False, False, True, True, False]
    for (left, right), is_right in zip(flags, stance_right):
        ordered = [right, left] if is_right else [left, right]
        outputs = np.asarray(network.step(ordered))
        expected = output_map(outputs[mirror] if is_right else outputs)
        assert controller([left, right]).tolist() == expected.tolist()
        assert controller.frame.stance_is_right == is_right
    controller.reset()
    assert not controller.frame.stance_is_right


def test_the_frame_travels_in_the_genome_file_and_hostile_frames_are_refused():
    genome = fully_connected(1, 2, 11, lambda *_: 0.2)
    data = genome_payload(genome, stance_swing())
    assert data["output_map"]["frame"] == {"kind": "stance_swing", "min_swing_steps": 6}
    loaded = genome_from_dict(json.loads(json.dumps(data)), source="file")
    assert BrainController.from_genome(loaded).frame is not None
    # The paper's frame writes nothing new: every earlier champion file is unchanged.
    assert "frame" not in genome_payload(genome, load_run_config("walker_flags"))["output_map"]
    for frame, problem in [({"kind": "backwards", "min_swing_steps": 6}, "'kind'"),
                           ({"kind": "stance_swing", "min_swing_steps": 0}, ">= 1"),
                           ({"kind": "stance_swing", "min_swing_steps": True}, "integer"),
                           ({"kind": "stance_swing", "min_swing_steps": 6, "x": 1}, "unknown"),
                           ("stance_swing", "JSON object")]:
        bad = json.loads(json.dumps(data))
        bad["output_map"]["frame"] = frame
        with pytest.raises(GenomeFormatError, match=problem):
            genome_from_dict(bad, source="hostile.json")
    with pytest.raises(ValueError, match="needs 11 joints"):
        OutputMap([0.0, 0.0], [1.0, 1.0], "stance_swing")
    assert genome_to_dict(loaded)["output_map"] == data["output_map"]


def test_per_joint_inputs_are_refused_with_the_frame():
    with pytest.raises(ConfigError, match="inputs.extra"):
        stance_swing(**{"inputs.extra": ["joint_angles"]})
    assert stance_swing(**{"inputs.extra": ["torso_pitch"]}).brain.frame == "stance_swing"


def test_an_episode_in_the_frame_swaps_roles_deterministically():
    rng = random.Random(26)           # a genome whose feet leave the ground within 1 s
    genome = fully_connected(1, 2, 11, lambda *_: rng.gauss(0, 1.5))
    config = stance_swing(**{"episode.max_steps": 120, "brain.min_swing_steps": 2})
    with make_runner(config) as runner:
        controller = controller_for(genome, config)
        first = runner.run(controller).to_dict()
        assert controller.frame.swaps == 4
        assert runner.run(controller).to_dict() == first and controller.frame.swaps == 4
        sides = runner.run(controller_for(genome, override(config, **{"brain.frame": "sides"})))
    assert sides.to_dict() != first
    assert replay_episode(genome, config) == first


def test_the_phase_clock_runs_from_each_landing_and_only_when_asked():
    frame = StanceSwingFrame(min_swing_steps=2, phase_steps=4)
    phases = []
    # (left, right): the right foot swings 3 steps and lands at step 4 (the roles swap).
    for flags in [(DOWN, DOWN), (DOWN, UP), (DOWN, UP), (DOWN, UP), (DOWN, DOWN),
                  (UP, DOWN), (UP, DOWN), (UP, DOWN), (UP, DOWN), (UP, DOWN), (UP, DOWN)]:
        values = frame.inputs([*flags, 0.25])
        assert values[2] == 0.25                  # the sensors' extras keep their place
        phases.append(values[-1])
    # 2 min(1, n / 4) - 1 with n the steps since the start, then since the landing at step 4.
    assert phases == [-1.0, -0.5, 0.0, 0.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.0, 1.0]
    assert len(StanceSwingFrame(min_swing_steps=2).inputs([DOWN, UP])) == 2   # no clock
    frame.reset()
    assert frame.inputs([DOWN, DOWN])[-1] == -1.0


def test_a_clocked_genome_wants_two_flags_and_sees_three_inputs():
    config = stance_swing(**{"brain.min_swing_steps": 1, "brain.phase_steps": 3})
    assert network_input_names(config) == ["left_foot", "right_foot", "stance_phase"]
    assert network_input_names(stance_swing()) == ["left_foot", "right_foot"]
    genome = fully_connected(1, 3, 11, lambda source, target: 0.1 * (source + 1) - 0.03 * target)
    controller = controller_for(genome, config)
    assert controller.sensor_inputs == 2
    network, output_map = RecurrentNetwork.from_genome(genome), output_map_for(config)
    mirror = mirrored_joints()
    # Landings at steps 2 (right) and 4 (left), then the right foot swings 3 steps.
    flags = [(DOWN, DOWN), (DOWN, UP), (DOWN, DOWN), (UP, DOWN), (DOWN, DOWN),
             (DOWN, UP), (DOWN, UP), (DOWN, UP)]
    stance_right = [False, False, True, True, False, False, False, False]
    steps_since_landing = [0, 1, 0, 1, 0, 1, 2, 3]
    for (left, right), is_right, n in zip(flags, stance_right, steps_since_landing):
        ordered = [right, left] if is_right else [left, right]
        outputs = np.asarray(network.step([*ordered, 2.0 * min(1.0, n / 3) - 1.0]))
        expected = output_map(outputs[mirror] if is_right else outputs)
        assert controller([left, right]).tolist() == expected.tolist()
        assert controller.frame.stance_is_right == is_right
    # A map whose frame adds more inputs than the genome has is refused, not half-run.
    with pytest.raises(ValueError, match="adds 1 input"):
        BrainController(fully_connected(2, 0, 11, lambda *_: 0.1), output_map)


def test_the_phase_travels_in_the_genome_file_and_hostile_phases_are_refused():
    genome = fully_connected(1, 3, 11, lambda *_: 0.2)
    data = genome_payload(genome, stance_swing(**{"brain.phase_steps": 45}))
    assert data["output_map"]["frame"] == {"kind": "stance_swing", "min_swing_steps": 6,
                                           "phase_steps": 45}
    assert data["metadata"]["input_names"] == ["left_foot", "right_foot"]   # the sensors
    loaded = genome_from_dict(json.loads(json.dumps(data)), source="file")
    assert BrainController.from_genome(loaded).frame.phase_steps == 45
    assert genome_to_dict(loaded)["output_map"] == data["output_map"]
    for frame, problem in [({"kind": "stance_swing", "min_swing_steps": 6, "phase_steps": 0},
                            ">= 1"),
                           ({"kind": "stance_swing", "min_swing_steps": 6, "phase_steps": 601},
                            "<= 600"),
                           ({"kind": "stance_swing", "min_swing_steps": 6, "phase_steps": 2.5},
                            "integer"),
                           ({"kind": "sides", "min_swing_steps": 6, "phase_steps": 5},
                            "needs the kind")]:
        bad = json.loads(json.dumps(data))
        bad["output_map"]["frame"] = frame
        with pytest.raises(GenomeFormatError, match=problem):
            genome_from_dict(bad, source="hostile.json")
    with pytest.raises(ConfigError, match="brain.phase_steps"):
        override(load_run_config("walker_flags"), **{"brain.phase_steps": 45})
    with pytest.raises(ValueError, match="phase_steps needs"):
        OutputMap([0.0] * 11, [1.0] * 11, "sides", 6, 5)


def test_a_clocked_genome_names_its_sensors_to_the_user_and_its_clock_in_pictures():
    from neat_brain.node import input_mismatch_message
    from neat_brain.pictures.network import node_labels
    genome = genome_from_dict(genome_payload(fully_connected(7, 3, 11, lambda *_: 0.2),
                                             stance_swing(**{"brain.phase_steps": 60})))
    text = input_mismatch_message(BrainController.from_genome(genome), 3, "walker.json")
    assert "needs 2 inputs (left_foot, right_foot) but the sim sends 3" in text
    assert node_labels(genome).inputs == ["left_foot", "right_foot", "stance_phase"]
