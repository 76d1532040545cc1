"""The physical-validity report (evolution_manager/validate.py) and the stated physics.

Under physics_v1 (today's physics, every Bullet setting stated) the report flags the
committed champions with the criteria the audit found, and passes a body holding the
standing pose.  Episodes are capped where the criterion already shows (numbers and
the full-episode reports: docs/physics.md, "Physical validity").
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from biped_sim.bullet import pybullet as p  # noqa: E402
from biped_sim.config import BULLET_DAMPING, EngineConfig, SimConfig  # noqa: E402
from biped_sim.joint_power import high_frequency_share  # noqa: E402
from biped_sim.render import StandController  # noqa: E402
from biped_sim.skeleton import Skeleton  # noqa: E402
from evolution_manager.biped_task import replay_episode  # noqa: E402
from evolution_manager.run_config import (CONFIG_DIR, RunConfig, load_run_config,  # noqa: E402
                                          override, physics_name, resolve_extends)
from evolution_manager.validate import (format_report, genome_settings,  # noqa: E402
                                        lead_changes, main, validate_controller,
                                        validate_genome, with_physics)
from neat_brain.controller import MissingOutputMap  # noqa: E402
from neat_brain.genome import load_genome  # noqa: E402
from graph_helpers import V1_WALKER  # noqa: E402

RESULTS = ROOT / "results"
WALKER = ROOT / "neat_brain" / "champions" / "walker.json"


def champion(experiment: str, seed: int):
    """Return a committed champion and its run config under physics_v1."""
    config = load_run_config(RESULTS / experiment / "config.yaml")
    genome = load_genome(RESULTS / experiment / f"seed{seed}" / "champion.json")
    return genome, with_physics(config, "physics_v1")


# ------------------------------------------------------------------ part A: stated physics

def test_physics_v1_states_every_engine_setting_at_bullets_defaults():
    data = resolve_extends(CONFIG_DIR / "physics_v1.yaml")
    assert set(data["sim"]["engine"]) == {f.name for f in dataclasses.fields(EngineConfig)}
    # The first physics: 240 Hz, the PID muscles every champion had, touch-sensing feet,
    # Bullet's velocity clamp and link damping (what the engine did before they were set).
    sim = load_run_config("physics_v1").sim
    v1_engine = dataclasses.replace(EngineConfig(), max_joint_velocity=100.0,
                                    linear_damping=BULLET_DAMPING, angular_damping=BULLET_DAMPING)
    assert sim == dataclasses.replace(SimConfig(), physics_hz=240, muscle_model="pid_v1",
                                      foot_sensing="contact", engine=v1_engine)


def test_every_committed_result_states_its_physics():
    # The defaults moved to v2: a result that left a physics setting to the defaults
    # would replay under other physics, and a table must name the physics it was made with.
    v1 = resolve_extends(CONFIG_DIR / "physics_v1.yaml")["sim"]
    assert physics_name(load_run_config("physics_v1").sim) == "v1"
    assert physics_name(SimConfig()) == "v2"
    assert physics_name(dataclasses.replace(SimConfig(), physics_hz=480)) == "custom"
    for path in sorted(RESULTS.glob("*/config.yaml")):
        stated = yaml.safe_load(path.read_text())["sim"]
        assert set(v1) <= set(stated), f"{path} leaves physics settings to the defaults"
        name = physics_name(load_run_config(path).sim)
        assert name in ("v1", "v2"), path
        rows = json.loads((path.parent / "table.json").read_text())
        assert {row.get("physics", "v1") for row in rows} == {name}, path
        for champion in sorted(path.parent.glob("seed*/champion.json")):
            assert physics_name(genome_settings(load_genome(champion)).sim) == name, champion
    assert physics_name(genome_settings(load_genome(V1_WALKER)).sim) == "v1"
    assert physics_name(genome_settings(load_genome(WALKER)).sim) == "v2"    # the shipped one


def test_engine_settings_reach_bullet():
    engine = EngineConfig(link_friction=0.7, restitution=0.3, rolling_friction=0.01,
                          max_joint_velocity=50.0)
    sk = Skeleton(SimConfig(ground_friction=0.6, engine=engine))
    try:
        cid, foot = sk.client, sk.link_of["left_foot"]
        info = p.getDynamicsInfo(sk.robot, foot, physicsClientId=cid)
        assert (info[1], info[5], info[6]) == (0.7, 0.3, 0.01)
        assert p.getDynamicsInfo(sk.plane, -1, physicsClientId=cid)[1] == 0.6
        # The clamp: a root slide started at 200 m/s ends its first step at 50.
        p.resetJointState(sk.robot, sk.root_ids[1], 5.0, 0.0, physicsClientId=cid)
        p.resetJointState(sk.robot, sk.root_ids[0], 0.0, 200.0, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        assert p.getJointState(sk.robot, sk.root_ids[0], physicsClientId=cid)[1] <= 50.0
    finally:
        sk.close()


def test_the_substep_observer_sees_every_substep_and_changes_nothing():
    genome = load_genome(WALKER)
    config = override(genome_settings(genome), **{"episode.max_steps": 120})
    seen = []
    from evolution_manager.biped_task import controller_for, make_runner
    with make_runner(config) as runner:
        runner.substep_observer = lambda skeleton, torque: seen.append(np.array(torque))
        watched = runner.run(controller_for(genome, config)).to_dict()
    substeps = config.sim.physics_hz // config.sim.control_hz
    assert len(seen) == substeps * watched["steps"] and seen[0].shape == (11,)
    assert watched == replay_episode(genome, config)


# ------------------------------------------------------------------ measures

def test_high_frequency_share_separates_gait_from_chatter():
    t = np.arange(2400) / 240.0
    slow = np.sin(2 * np.pi * 2.0 * t)[:, None] * [100.0, 50.0]
    fast = np.sin(2 * np.pi * 60.0 * t)[:, None] * [100.0, 50.0]
    assert high_frequency_share(slow, 1 / 240.0, 30.0)[0] < 1e-6
    share, rms = high_frequency_share(fast, 1 / 240.0, 30.0)
    assert share > 0.999 and rms == pytest.approx(np.sqrt((100 ** 2 + 50 ** 2) / 2), rel=1e-3)


def test_lead_changes_count_the_feet_passing_each_other():
    assert lead_changes([0.0, 0.01, -0.01, 0.005]) == 0          # side by side
    assert lead_changes([0.1, 0.05, -0.1, -0.2, 0.3, 0.01]) == 2


# ------------------------------------------------------------------ the standing pose

@pytest.mark.parametrize("physics, sink_mm", [("physics_v1", 1.0), ("default", 0.2)])
def test_standing_pose_for_20_s_is_physically_valid(physics, sink_mm):
    config = load_run_config("physics_v1") if physics == "physics_v1" else RunConfig()
    config = override(config, **{"episode.max_steps": 1200})
    report = validate_controller(config, StandController)
    m = report["measures"]
    assert all(run["steps"] == 1200 for run in report["runs"].values()), report["runs"]
    assert m["mean_vertical_force_bw"] == pytest.approx(1.0, abs=0.02)
    assert abs(m["unexplained_support_bw"]) < 0.002
    assert m["clamp_substeps"] == 0 and m["saturation_substeps"] == 0
    # Rigid contacts with ERP 0.08 let the soles sink 0.8 mm at 240 Hz, 0.06 at 960 (measured).
    assert m["penetration_p99_mm"] < sink_mm
    # Both feet loaded throughout but for the first substep after the reset (measured).
    assert m["lead_changes"] == 0 and min(m["duty_factor"]) >= 1.0 - 1.5 / m["substeps"]
    assert report["valid"] and format_report(report)[-1] == "physically valid: yes"


# ------------------------------------------------------------------ the committed champions

def test_the_v1_walker_fails_the_time_step_the_velocity_clamp_and_free_support():
    genome = load_genome(V1_WALKER)
    config = with_physics(genome_settings(genome), "physics_v1")
    report = validate_genome(genome, config, max_steps=300)
    runs, m = report["runs"], report["measures"]
    assert runs["default"]["steps"] == 300 and runs["physics_2x"]["steps"] == 52
    assert m["unexplained_support_bw"] > 0.05          # 0.062 BW in 300 steps, 0.068 in all
    assert m["clamp_share"] > 0.15 and m["penetration_p99_mm"] > 40
    assert set(report["failed"]) == {"time_step", "free_support", "penetration",
                                     "velocity_clamp", "chatter"}


@pytest.mark.parametrize("experiment, seed, steps_at_480_hz",
                         [("paper_exp1", 2, 3), ("paper_exp2", 1, 84)])
def test_paper_champions_fail_the_time_step_and_penetration(experiment, seed, steps_at_480_hz):
    genome, config = champion(experiment, seed)
    report = validate_genome(genome, config, max_steps=120)
    assert report["runs"]["default"]["steps"] == 120
    assert report["runs"]["physics_2x"]["steps"] == steps_at_480_hz
    assert report["measures"]["penetration_p99_mm"] > 5.0
    assert report["measures"]["clamp_substeps"] == 0
    assert {"time_step", "penetration"} <= set(report["failed"]) and not report["valid"]


# ------------------------------------------------------------------ bad input

def test_a_genome_without_output_map_is_refused_before_any_physics(tmp_path):
    data = json.loads(WALKER.read_text())
    del data["output_map"]
    path = tmp_path / "no_map.json"
    path.write_text(json.dumps(data))
    genome = load_genome(path)
    with pytest.raises(MissingOutputMap):
        validate_genome(genome, genome_settings(genome))


@pytest.mark.parametrize("content, message", [
    ('{"format": "neat-genome", "version": 1', "valid JSON"),
    (None, "output_map"),
])
def test_the_command_names_bad_input_and_exits_2(tmp_path, capsys, content, message):
    path = tmp_path / "genome.json"
    if content is None:
        data = json.loads(WALKER.read_text())
        del data["output_map"]
        content = json.dumps(data)
    path.write_text(content)
    with pytest.raises(SystemExit) as exc:
        main([str(path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("validate: ") and message in err, err


def test_the_command_prints_the_report_and_its_verdict(capsys):
    assert main([str(WALKER), "--physics", "physics_v1", "--max-steps", "60"]) == 1
    lines = capsys.readouterr().out.splitlines()
    # the v2 walker under the first physics: it falls within a few steps, invalid
    assert len(lines) == 15 and lines[1].startswith("physics at 480 Hz")
    assert lines[-1].startswith("physically valid: no (") and lines[-1].endswith(")")
