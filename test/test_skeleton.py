"""The PyBullet skeleton: standing, collapse, planarity, collision layers, isolation."""

import dataclasses

import numpy as np
import pybullet as p

from biped_sim.config import EpisodeConfig, SimConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.render import RandomController, StandController
from biped_sim.model import load_model
from biped_sim.skeleton import Skeleton, body_layer
from msg_config.interface import BODY_NAMES, JOINT_NAMES


def test_root_chain_is_two_translations_and_one_rotation():
    sk = Skeleton()
    try:
        kinds = [p.getJointInfo(sk.robot, j, physicsClientId=sk.client)[2] for j in sk.root_ids]
        assert kinds == [p.JOINT_PRISMATIC, p.JOINT_PRISMATIC, p.JOINT_REVOLUTE]
        axes = [p.getJointInfo(sk.robot, j, physicsClientId=sk.client)[13] for j in sk.root_ids]
        assert axes == [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)]
        for j in sk.joint_ids:   # every muscle joint turns about y only
            info = p.getJointInfo(sk.robot, j, physicsClientId=sk.client)
            assert info[2] == p.JOINT_REVOLUTE and abs(info[13][1]) == 1.0
        assert len(sk.joint_ids) == len(JOINT_NAMES) and len(sk.body_links) == len(BODY_NAMES)
    finally:
        sk.close()


def test_standing_pose_is_held_for_20_seconds():
    runner = EpisodeRunner(episode=EpisodeConfig(max_steps=1200))   # 20 s, every rule on
    start = runner.observation
    result = runner.run(StandController(runner))
    end = runner.observation
    assert result.reason == "max_steps" and result.sim_time >= 20.0
    assert abs(end.com[2] - start.com[2]) < 0.02
    assert abs(end.torso_pitch) < 0.05
    assert (end.flags == 1.0).all()
    runner.close()


def test_all_muscles_off_collapses():
    runner = EpisodeRunner(sim=SimConfig(muscle_strength_scale=0.0),
                           episode=EpisodeConfig(max_steps=300).only_rules())
    start_height = runner.observation.com[2]
    runner.run(StandController(runner))
    assert runner.observation.com[2] < 0.5 * start_height
    runner.close()


def test_random_targets_never_leave_the_plane_nor_touch_left_with_right():
    runner = EpisodeRunner(episode=EpisodeConfig(max_steps=10000).only_rules())
    sk = runner.skeleton
    start_y = runner.observation.body_positions[:, 1].copy()
    controller = RandomController(runner, seed=3, hold=20)
    obs = runner.reset()
    controller.reset()
    worst_y = worst_angle = 0.0
    while not runner.done:
        obs = runner.step(controller(obs))
        if obs.step % 50 == 0:
            worst_y = max(worst_y, np.abs(obs.body_positions[:, 1] - start_y).max())
            worst_angle = max(worst_angle, sk.out_of_plane_tilt().max())
            for a, b in sk.self_contacts():
                layers = {body_layer(a), body_layer(b)}
                assert len(layers) == 1, f"{a} touches {b}"
    assert runner.step_count == 10000
    assert worst_y < 1e-6 and worst_angle < 1e-6
    assert np.isfinite(obs.body_positions).all()
    runner.close()


def test_left_and_right_limbs_are_layers_even_when_they_overlap():
    # With no sideways offsets both legs and both arms occupy the same boxes in
    # space, as in a 2D game: only the collision layers keep them apart.
    model = dataclasses.replace(load_model(), arm_y=0.0, leg_y=0.0)
    sk = Skeleton(model=model)
    try:
        hips = [sk.joint_ids[JOINT_NAMES.index(n)] for n in ("left_hip", "right_hip")]
        p.resetJointState(sk.robot, hips[0], 0.3, physicsClientId=sk.client)
        p.performCollisionDetection(physicsClientId=sk.client)
        assert sk.self_contacts() == []
        # Same world without the layer masks: the overlapping limbs do touch.
        for link in sk.body_links:
            p.setCollisionFilterGroupMask(sk.robot, link, 0xFF, 0xFF, physicsClientId=sk.client)
        p.performCollisionDetection(physicsClientId=sk.client)
        pairs = sk.self_contacts()
        assert ("left_thigh", "right_thigh") in pairs or ("left_shank", "right_shank") in pairs
    finally:
        sk.close()


def test_every_body_collides_with_the_ground():
    sk = Skeleton()
    try:
        for name, link in sk.link_of.items():
            data = p.getCollisionShapeData(sk.robot, link, physicsClientId=sk.client)
            assert data, f"{name} has no collision shape"
        p.resetJointState(sk.robot, sk.root_ids[1], 0.05, physicsClientId=sk.client)  # sunk
        p.resetJointState(sk.robot, sk.root_ids[2], np.pi / 2, physicsClientId=sk.client)  # lying
        p.performCollisionDetection(physicsClientId=sk.client)
        touching = sk.ground_contact_links()
        for name in ("torso", "head", "left_thigh", "right_thigh", "left_shank", "right_shank"):
            assert sk.link_of[name] in touching, name
    finally:
        sk.close()


def test_two_worlds_in_one_process_do_not_interfere():
    def trajectory(runners):
        controllers = [RandomController(r, seed=1) for r in runners]
        obs = [r.reset() for r in runners]
        out = [[] for _ in runners]
        for _ in range(120):
            for i, r in enumerate(runners):
                obs[i] = r.step(controllers[i](obs[i]))
                out[i].append(obs[i].body_positions.copy())
        return [np.array(o) for o in out]
    cfg = EpisodeConfig(max_steps=10000).only_rules()
    a, b = EpisodeRunner(episode=cfg), EpisodeRunner(episode=cfg)
    together = trajectory([a, b])
    b.close()
    alone = trajectory([a])
    assert np.array_equal(together[0], together[1]) and np.array_equal(together[0], alone[0])
    a.close()


def test_muscle_pid_is_torque_limited_with_bounded_integral():
    from biped_sim.muscles import Muscles
    m = Muscles(kp=[100.0, 10.0], ki=[50.0, 0.0], kd=[5.0, 1.0], strength=[20.0, 30.0],
                dt=1 / 240, integral_limit=0.5)
    for _ in range(10000):   # a large error held for 40 s: would wind up without the clamp
        torque = m.compute(np.array([1.0, 0.1]), np.zeros(2), np.zeros(2))
    assert torque.tolist() == [20.0, 1.0]          # saturated; unsaturated = kp * e
    assert m.integral_torque.tolist() == [10.0, 0.0]   # clamped at 0.5 * strength, ki = 0 stays 0
    # Error reversed: the muscle pushes back at once (an unclamped integral of
    # 50 * 40 s = 2000 N m would have held it saturated the wrong way for ages).
    assert m.compute(np.array([-0.2, 0.0]), np.zeros(2), np.zeros(2))[0] < 0
    # Damping acts on the measured velocity only.
    m.reset()
    assert m.compute(np.zeros(2), np.zeros(2), np.array([1.0, -2.0])).tolist() == [-5.0, 2.0]
