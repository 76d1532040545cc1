"""Muscle models: pid_v1 is the paper's PID bit for bit; hill adds activation, Hill, ligaments."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_sim.config import EpisodeConfig, SimConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.model import DEFAULT_MODEL_FILE, load_model
from biped_sim.muscles import HillMuscles, Muscles, make_muscles
from biped_sim.render import RandomController, StandController
from evolution_manager.run_config import load_run_config
from msg_config.config import ConfigError, from_mapping
from msg_config.interface import JOINT_NAMES

ROOT = Path(__file__).resolve().parent.parent
DT = 1.0 / 240
N = len(JOINT_NAMES)


@pytest.fixture(scope="module")
def model():
    return load_model()


def hill_muscles(model) -> HillMuscles:
    muscles = make_muscles("hill", model, DT)
    assert isinstance(muscles, HillMuscles)
    return muscles


def test_pid_v1_is_the_unchanged_pid_and_physics_v1s_muscles(model):
    assert SimConfig().muscle_model == "hill"
    assert load_run_config("physics_v1").sim.muscle_model == "pid_v1"
    muscles = make_muscles("pid_v1", model, DT)
    assert type(muscles) is Muscles
    rng = np.random.default_rng(0)
    integral = np.zeros(N)
    high = model.integral_limit * model.strength
    for _ in range(200):
        target, q, qd = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N), rng.normal(0, 3, N)
        error = target - q
        integral = np.minimum(np.maximum(integral + model.ki * DT * error, -high), high)
        expected = np.minimum(np.maximum(model.kp * error + integral - model.kd * qd,
                                         -model.strength), model.strength)
        assert np.array_equal(muscles.compute(target, tuple(q), tuple(qd)), expected)


def test_hill_torque_never_exceeds_the_per_direction_peak(model):
    muscles = hill_muscles(model)
    rng = np.random.default_rng(2)
    mid = 0.5 * (model.joint_lower + model.joint_upper)
    for _ in range(3000):
        qd = rng.normal(0, 8, N)
        muscles.compute(rng.uniform(model.joint_lower, model.joint_upper), mid, qd)
        active = muscles.active_torque
        assert (active >= 0).all()
        assert (active <= muscles.plateau * muscles.peak + 1e-9).all()
        # Not lengthening: never above the isometric peak.
        shortening = np.vstack([qd >= 0, qd <= 0])
        assert (active[shortening] <= muscles.peak[shortening] + 1e-9).all()
    assert muscles.plateau == pytest.approx(1.5)


def test_hill_episode_torques_stay_within_peak_plus_passive():
    with EpisodeRunner(sim=SimConfig(muscle_model="hill"),
                       episode=EpisodeConfig(max_steps=300).only_rules()) as r:
        m = r.muscles
        controller = RandomController(r, seed=4, hold=15)
        obs = r.reset()
        controller.reset()
        while not r.done:
            obs = r.step(controller(obs))
            active = obs.joint_torques - m.passive_torque
            assert (active <= m.plateau * m.peak[0] + 1e-9).all()
            assert (-active <= m.plateau * m.peak[1] + 1e-9).all()


def _saturate(muscles, steps, sign=1.0):
    """Drive every flexor (sign +1) or extensor (-1) with a full excitation, at rest."""
    target = sign * np.full(N, 10.0)   # far from 0: the command saturates
    history = []
    for _ in range(steps):
        muscles.compute(target, np.zeros(N), np.zeros(N))
        history.append(muscles.activation.copy())
    return np.array(history)


def test_activation_rises_and_decays_with_the_stated_time_constants(model):
    muscles = hill_muscles(model)
    rise = _saturate(muscles, 40)[:, 0]                   # flexors, (steps, joints)
    assert (muscles.activation[0] > 0.99).all() and (muscles.activation[1] == 0).all()
    times = DT * np.arange(1, 41)
    for k in (2, 4, 8):   # tau from a(t) = 1 - exp(-t / tau)
        tau = -times[k] / np.log(1.0 - rise[k])
        assert tau == pytest.approx(muscles.activation_time, rel=0.05)
    # Time to 63.2 %: within 5 % of the activation time constant.
    t63 = np.interp(1 - math.exp(-1), rise[:, 0], times)
    assert t63 == pytest.approx(model.hill.activation_time, rel=0.05)
    muscles.integral_torque = np.zeros(N)   # the servo's integral would keep commanding
    start = muscles.activation[0].copy()
    decay = []
    for _ in range(60):   # target = angle: no command, no excitation
        muscles.compute(np.zeros(N), np.zeros(N), np.zeros(N))
        decay.append(muscles.activation[0].copy())
    decay = np.array(decay) / start
    times = DT * np.arange(1, 61)
    t37 = np.interp(-math.exp(-1), -decay[:, 0], times)
    assert t37 == pytest.approx(model.hill.deactivation_time, rel=0.05)
    assert 0.010 <= muscles.activation_time <= 0.020 <= 0.030 <= muscles.deactivation_time


def test_torque_falls_to_zero_at_the_maximum_shortening_speed(model):
    muscles = hill_muscles(model)
    flex_speed, ext_speed = model.hill.flexion_speed, model.hill.extension_speed
    factors = muscles.torque_velocity(flex_speed)          # flexors shortening at max speed
    assert np.allclose(factors[0], 0.0, atol=1e-12)
    assert np.allclose(muscles.torque_velocity(-ext_speed)[1], 0.0, atol=1e-12)
    assert np.allclose(muscles.torque_velocity(2 * flex_speed)[0], 0.0)   # never negative
    assert np.allclose(muscles.torque_velocity(0.5 * flex_speed)[0], model.hill.flexion_half)
    assert np.array_equal(muscles.torque_velocity(np.zeros(N)), np.ones((2, N)))
    # Lengthening: above isometric, toward the eccentric plateau.
    slow, fast = muscles.torque_velocity(-0.1 * flex_speed)[0], \
        muscles.torque_velocity(-50 * flex_speed)[0]
    assert (1 < slow).all() and (slow < fast).all() and (fast < muscles.plateau).all()
    assert np.allclose(fast, muscles.plateau, atol=0.01)
    # In the loop: a fully active flexor at max shortening speed gives no active torque.
    _saturate(muscles, 60)
    muscles.compute(np.full(N, 10.0), np.zeros(N), flex_speed)
    assert np.allclose(muscles.active_torque[0], 0.0, atol=1e-9)


def test_passive_torque_grows_beyond_the_limits_and_is_zero_mid_range(model):
    muscles = hill_muscles(model)
    lower, upper = model.joint_lower, model.joint_upper
    mid = 0.5 * (lower + upper)
    assert (np.abs(muscles.passive(mid)) < 0.05).all()
    assert (np.abs(muscles.passive(model.standing_pose)) < 0.2).all()
    five = math.radians(5)
    at_upper, past_upper = muscles.passive(upper), muscles.passive(upper + five)
    at_lower, past_lower = muscles.passive(lower), muscles.passive(lower - five)
    assert (past_upper < at_upper).all() and (at_upper < 0).all()    # pushes back: extension
    assert (past_lower > at_lower).all() and (at_lower > 0).all()    # pushes back: flexion
    knee = JOINT_NAMES.index("left_knee")
    assert past_lower[knee] > 2 * at_lower[knee]
    assert np.isfinite(muscles.passive(upper + 10.0)).all()           # capped, no overflow


def test_hill_muscles_stand_for_5_seconds():
    with EpisodeRunner(sim=SimConfig(muscle_model="hill"),
                       episode=EpisodeConfig(max_steps=300)) as r:   # every rule on
        start = r.observation
        result = r.run(StandController(r))
        end = r.observation
    assert result.reason == "max_steps" and result.sim_time >= 5.0
    assert abs(end.com[2] - start.com[2]) < 0.02 and abs(end.torso_pitch) < 0.05
    assert (end.flags == 1.0).all()


def test_muscle_strength_scale_zero_switches_hill_muscles_off():
    with EpisodeRunner(sim=SimConfig(muscle_model="hill", muscle_strength_scale=0.0),
                       episode=EpisodeConfig(max_steps=300).only_rules()) as r:
        start = r.observation.com[2]
        r.run(StandController(r))
        assert (r.muscles.active_torque == 0).all()
        assert r.observation.com[2] < 0.5 * start


def _write_model(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(DEFAULT_MODEL_FILE.read_text())
    edit(data)
    path = tmp_path / "bad_model.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(*keys_value):
    *keys, value = keys_value

    def edit(data):
        node = data["hill"]
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return edit


@pytest.mark.parametrize("edit, key, expected", [
    (_set("joints", "knee", "flexion", "peak", -10.0), "hill.joints.knee.flexion.peak", ">= 0"),
    (_set("activation_time", 0.0), "hill.activation_time", "> 0"),
    (_set("deactivation_time", -0.05), "hill.deactivation_time", "> 0"),
    (_set("joints", "ankle", "extension", "max_speed", "fast"),
     "hill.joints.ankle.extension.max_speed", "a number"),
    (_set("joints", "hip", "passive", "flexion_torque", -1.0),
     "hill.joints.hip.passive.flexion_torque", ">= 0"),
    (_set("joints", "hip", "flexion", "half_speed_torque", 0.5),
     "hill.joints.hip.flexion.half_speed_torque", "< 0.5"),
    (_set("eccentric_plateau", 0.8), "hill.eccentric_plateau", ">= 1"),
    (_set("joints", "neck", "flexion", "strength", 20), "hill.joints.neck.flexion.strength",
     "known keys"),
])
def test_bad_hill_parameters_fail_at_load_naming_file_and_key(tmp_path, edit, key, expected):
    path = _write_model(tmp_path, edit)
    with pytest.raises(ConfigError) as info:
        load_model(path)
    assert info.value.key == key
    assert str(path) in str(info.value) and expected in str(info.value)


def test_hill_needs_a_hill_section_and_a_known_model_name(tmp_path):
    path = _write_model(tmp_path, lambda d: d.pop("hill"))
    assert load_model(path).hill is None          # pid_v1 still runs such a file
    with pytest.raises(ConfigError) as info:
        EpisodeRunner(sim=SimConfig(model_file=str(path), muscle_model="hill"))
    assert info.value.key == "hill" and str(path) in str(info.value)
    with pytest.raises(ConfigError) as info:
        from_mapping(SimConfig, {"muscle_model": "hull"}, source="run.yaml", prefix="sim")
    assert info.value.key == "sim.muscle_model" and "run.yaml" in str(info.value)


HILL_PROBE = """
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from biped_sim.config import EpisodeConfig
from biped_sim.episode import EpisodeRunner
from numpy._core import _multiarray_umath as umath
runner = EpisodeRunner(episode=EpisodeConfig().only_rules())   # v2: hill muscles, 960 Hz
runner.reset()
digest = hashlib.sha256()
swing = np.array([0, 0, 0, 0, 0, 1, 1, 0, -1, 0, 0.0])
for step in range(120):
    obs = runner.step(runner.standing_pose + 0.3 * np.sin(step / 7.0) * swing)
    digest.update(obs.joint_angles.tobytes() + runner.muscles.torque.tobytes())
print(digest.hexdigest(), sorted(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__[f]))
"""


def _hill_probe(**env_changes) -> tuple[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    env.update(env_changes)
    done = subprocess.run([sys.executable, "-c", HILL_PROBE, str(ROOT)], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    digest, features = done.stdout.strip().splitlines()[-1].split(" ", 1)
    return digest, features


def test_hill_episodes_have_the_same_bits_without_numpy_simd_kernels():
    """np.exp's kernels differ by CPU feature; the muscles use fixed_exp, so no bit moves."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        from numpy.core import _multiarray_umath as umath
    features = [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]
    if not features:
        pytest.skip("this CPU has none of numpy's dispatched SIMD targets")
    default, _ = _hill_probe()
    plain, left_on = _hill_probe(NPY_DISABLE_CPU_FEATURES=" ".join(features))
    assert left_on == "[]"   # the setting took effect
    assert plain == default


@pytest.mark.parametrize("kind", ["pid_v1", "hill"])
def test_the_unrolled_law_gives_the_reference_loops_bits(model, kind):
    """The muscles run their law unrolled with its constants written in: same bits as the loop.

    Random states over the whole range, velocities that saturate the Hill curve
    both ways, angles past the passive limits and a NaN now and then: every
    torque, integral, activation and diagnostic equal, bit for bit.
    """
    from biped_sim import muscles as laws
    fast, slow = make_muscles(kind, model, 1 / 960), make_muscles(kind, model, 1 / 960)
    rng = np.random.default_rng(7)
    for step in range(3000):
        target = rng.uniform(-2.5, 2.5, N).tolist()
        angle = rng.uniform(-3.5, 3.5, N).tolist()
        velocity = (rng.normal(0.0, 25.0, N) * rng.choice([0.01, 1.0, 10.0])).tolist()
        if step % 301 == 0:
            angle[step % N] = math.nan
        got = fast.compute_list(target, tuple(angle), tuple(velocity))
        if kind == "pid_v1":
            want = laws._pid_law(slow._gains, slow._integral, target, angle, velocity)
            pairs = [(got, want), (fast._integral, slow._integral)]
        else:
            want = laws._hill_law(slow._joints, slow._rise, slow._fall, slow._plateau_gain,
                                  slow._integral, target, angle, velocity, *slow._activation,
                                  *slow._active, slow._passive, slow._command)
            pairs = [(got, want), (fast._integral, slow._integral),
                     (fast._passive, slow._passive), (fast._command, slow._command),
                     *zip(fast._activation, slow._activation), *zip(fast._active, slow._active)]
        for a, b in pairs:
            assert [x.hex() for x in a] == [x.hex() for x in b], step


def hanging_hip_swing(start_deg: float, end_deg: float, knee_deg: float) -> float:
    """Seconds a hanging leg's hip takes to cover 90 % of a step of its target (default sim).

    The trunk is held 1.6 m up by stiff velocity motors on the planar root (the
    feet hang clear of the ground); the left hip settles at ``start_deg`` for 2 s,
    then its target jumps to ``end_deg`` with the knee's to ``knee_deg``.
    """
    import pybullet as p
    from biped_sim.skeleton import Skeleton
    sim = SimConfig()
    skeleton = Skeleton(sim)
    try:
        muscles = make_muscles(sim.muscle_model, skeleton.model, skeleton.dt)
        cid, robot = skeleton.client, skeleton.robot
        for joint, height in zip(skeleton.root_ids, (0.0, 1.6, 0.0)):
            p.resetJointState(robot, joint, height, 0.0, physicsClientId=cid)
            p.setJointMotorControl2(robot, joint, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                    force=1e6, physicsClientId=cid)
        skeleton.refresh()
        hip, knee = JOINT_NAMES.index("left_hip"), JOINT_NAMES.index("left_knee")
        targets = np.zeros(N)
        targets[hip] = math.radians(start_deg)
        for _ in range(2 * sim.control_hz):
            skeleton.step(muscles, targets)
        start = float(skeleton.q[hip])
        targets[hip], targets[knee] = math.radians(end_deg), math.radians(knee_deg)
        mark = start + 0.9 * (math.radians(end_deg) - start)
        for step in range(1, sim.control_hz + 1):
            skeleton.step(muscles, targets)
            if (skeleton.q[hip] - mark) * (end_deg - start_deg) >= 0.0:
                return step / sim.control_hz
        return math.inf
    finally:
        skeleton.close()


@pytest.mark.parametrize("start, end, knee", [(-20, 30, 60), (30, -20, 0)])
def test_the_muscles_swing_a_hanging_leg_faster_than_a_human_swing_phase(start, end, knee):
    # A human swing phase at 1.3 m/s lasts about 0.4 s.  The hip muscles move a leg
    # through 50 degrees in 0.22 s forward (knee bent) and 0.23 s back (measured on
    # 2026-12-24): cadence is not capped by muscle speed, only by the controller.
    assert hanging_hip_swing(start, end, knee) <= 0.3
