"""The skeleton for RViz / Foxglove: biped/markers (visualization_msgs/MarkerArray).

The boxes are checked against what PyBullet itself says of the bodies (each
collision box's bounding-box centre, each visual box's dimensions, each link's
orientation), so the marker geometry is not checked against its own formula.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from biped_sim.bullet import pybullet as p
from biped_sim.markers import body_boxes, marker_every
from biped_sim.skeleton import Skeleton
from msg_config.interface import BODY_NAMES, JOINT_NAMES, QOS_PROFILES, TOPICS

ROOT = Path(__file__).resolve().parents[1]
HANG_GUARD_S = 120.0  # only reached when something is broken; nothing waits on it otherwise
AABB_TOLERANCE = 1e-6  # Bullet keeps bounding boxes and cached link states in single precision


def bullet_boxes(skeleton: Skeleton) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(size, centre, orientation) of each body as PyBullet reports it, BODY_NAMES order."""
    cid = skeleton.client
    sizes = {shape[1]: np.array(shape[3])
             for shape in p.getVisualShapeData(skeleton.robot, physicsClientId=cid)}
    out = []
    for link in skeleton.body_links:
        low, high = p.getAABB(skeleton.robot, link, physicsClientId=cid)
        # A box's bounding box is symmetric about its centre however it is turned.
        centre = (np.array(low) + np.array(high)) / 2
        orientation = np.array(p.getLinkState(skeleton.robot, link, physicsClientId=cid)[5])
        out.append((sizes[link], centre, orientation))
    return out


def assert_boxes_match(boxes, expected) -> None:
    assert [box.name for box in boxes] == list(BODY_NAMES)
    for box, (size, centre, orientation) in zip(boxes, expected):
        np.testing.assert_allclose(box.size, size, rtol=0, atol=1e-12, err_msg=box.name)
        np.testing.assert_allclose(box.position, centre, rtol=0, atol=AABB_TOLERANCE,
                                   err_msg=box.name)
        sign = 1.0 if np.dot(box.orientation, orientation) >= 0 else -1.0  # q and -q: one turn
        np.testing.assert_allclose(sign * np.array(box.orientation), orientation,
                                   atol=AABB_TOLERANCE, err_msg=box.name)


# ------------------------------------------------------------------------ the core

def test_boxes_are_the_bodies_in_the_standing_pose_and_bent():
    skeleton = Skeleton()
    try:
        skeleton.restore()
        assert_boxes_match(body_boxes(skeleton), bullet_boxes(skeleton))
        # Bent: every box turned and moved (the standing pose has them all upright).
        cid = skeleton.client
        for jid, angle in zip(skeleton.joint_ids, np.linspace(0.2, 0.6, len(JOINT_NAMES))):
            p.resetJointState(skeleton.robot, jid, float(angle), 0.0, physicsClientId=cid)
        p.resetJointState(skeleton.robot, skeleton.root_ids[2], 1.2, 0.0, physicsClientId=cid)
        skeleton.refresh()
        bent = body_boxes(skeleton)
        assert all(abs(box.orientation[1]) > 0.1 for box in bent)  # about y: planar
        assert_boxes_match(bent, bullet_boxes(skeleton))
    finally:
        skeleton.close()


def test_the_markers_core_imports_without_ros():
    script = ("import sys\nfor name in ('rclpy', 'visualization_msgs', 'std_msgs'):\n"
              "    sys.modules[name] = None\nimport biped_sim.markers\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("rate_hz, control_hz, every", [
    (0.0, 60, 0), (30.0, 60, 2), (60.0, 60, 1), (1000.0, 60, 1), (25.0, 60, 2), (1.0, 60, 60)])
def test_the_marker_rate_is_a_whole_number_of_control_steps(rate_hz, control_hz, every):
    assert marker_every(rate_hz, control_hz) == every


def test_the_topic_is_in_the_contract():
    endpoint = TOPICS["markers"]
    assert endpoint.name == "biped/markers"
    assert endpoint.type == "visualization_msgs/msg/MarkerArray"
    assert QOS_PROFILES[endpoint.qos].durability == "transient_local"  # late viewers draw it


# ------------------------------------------------------------- the node's parameters

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from visualization_msgs.msg import Marker  # noqa: E402

from biped_sim.node import SimNode  # noqa: E402
from evolution_manager.workers import WorkerPair  # noqa: E402
from graph_helpers import private_context  # noqa: E402
from msg_config import ros as ros_contract  # noqa: E402


def test_marker_parameters_are_described_and_validated_on_set(monkeypatch):
    with private_context(monkeypatch, 61) as context:
        sim = SimNode(context=context, parameter_overrides=[Parameter("autostart", value=False)])
        try:
            published = []
            monkeypatch.setattr(sim.pub_markers, "publish", published.append)
            assert "MarkerArray" in sim.describe_parameter("markers.rate_hz").description
            assert sim.marker_rate_hz == 0.0, "lockstep publishes no markers by default"
            sim.start_episode()
            assert not published
            for wrong in (-1.0, 2000.0, "fast", 30):
                result = sim.set_parameters([Parameter("markers.rate_hz", value=wrong)])[0]
                assert not result.successful, wrong
            result = sim.set_parameters([Parameter("markers.in_lockstep", value=1)])[0]
            assert not result.successful
            assert sim.set_parameters([Parameter("markers.in_lockstep", value=True),
                                       Parameter("markers.rate_hz", value=20.0)])[0].successful
            assert sim.marker_rate_hz == 20.0
            for _ in range(6):   # 60 Hz control, 20 Hz markers: steps 0, 3, 6
                sim._on_targets(ros_contract.lockstep_array(
                    sim.runner.standing_pose, sim.episode_id, sim.pending_obs.step))
            assert len(published) == 2
            sim.start_episode()
            assert len(published) == 3 and len(published[-1].markers) == len(BODY_NAMES)
        finally:
            sim.destroy_node()


# ------------------------------------------------------------------ a real sim process

@pytest.fixture
def listener(monkeypatch, tmp_path):
    """Give a node in a private domain, and the sim processes it starts (stopped at the end)."""
    with private_context(monkeypatch, 60) as context:
        node = rclpy.create_node("markers_test", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        pairs: list[WorkerPair] = []

        def start(namespace: str, *ros_args: str) -> WorkerPair:
            pair = WorkerPair(namespace, log_dir=tmp_path)
            pair.processes = [pair._spawn([sys.executable, "-m", "biped_sim.node", "--ros-args",
                                           "-r", f"__ns:={namespace}", *ros_args], "sim")]
            pairs.append(pair)
            return pair

        def collect(namespace: str) -> list:
            msg_type, name, qos = ros_contract.topic("markers")
            got: list = []
            node.create_subscription(msg_type, f"{namespace}/{name}", got.append, qos)
            return got

        def spin_until(predicate) -> None:
            deadline = time.monotonic() + HANG_GUARD_S
            while not predicate():
                assert all(pair.alive() for pair in pairs), "the sim process exited"
                assert time.monotonic() < deadline, "timed out waiting on the sim"
                executor.spin_once(timeout_sec=0.05)

        try:
            yield start, collect, spin_until
        finally:
            for pair in pairs:
                pair.stop()
            executor.shutdown()
            node.destroy_node()


def test_a_sim_process_publishes_the_standing_skeleton_as_12_cubes(listener):
    """Lockstep with markers.in_lockstep: step 0's markers, latched, while it waits for a brain."""
    start, collect, spin_until = listener
    got = collect("/mk")
    start("/mk", "-p", "markers.in_lockstep:=true", "-p", "markers.rate_hz:=30.0",
          "-p", "sim.stature:=1.6")
    spin_until(lambda: got)
    markers = got[0].markers
    assert len(markers) == len(BODY_NAMES)
    assert [(m.ns, m.id) for m in markers] == [("biped", i) for i in range(len(BODY_NAMES))]
    assert all(m.type == Marker.CUBE and m.action == Marker.ADD and not m.frame_locked
               and m.header.frame_id == "world" and m.color.a == 1.0 for m in markers)
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (0, 0) for m in markers)
    from biped_sim.config import SimConfig
    skeleton = Skeleton(SimConfig(stature=1.6))   # the same settings as the sim's
    try:
        skeleton.restore()
        expected = bullet_boxes(skeleton)
    finally:
        skeleton.close()
    for marker, (size, centre, orientation) in zip(markers, expected):
        scale, pose = marker.scale, marker.pose
        np.testing.assert_allclose([scale.x, scale.y, scale.z], size, atol=1e-12)
        np.testing.assert_allclose([pose.position.x, pose.position.y, pose.position.z], centre,
                                   atol=AABB_TOLERANCE)
        q = pose.orientation
        np.testing.assert_allclose([q.x, q.y, q.z, q.w], orientation, atol=AABB_TOLERANCE)
    assert markers[0].scale.z < 0.504, "the 1.6 m skeleton's torso, not the default 1.75 m's"


def test_a_realtime_sim_publishes_markers_at_the_rate_in_sim_time(listener):
    start, collect, spin_until = listener
    got = collect("/rt")
    start("/rt", "-p", "mode:=realtime", "-p", "markers.rate_hz:=20.0")
    spin_until(lambda: len(got) >= 3)
    stamps = [m.markers[0].header.stamp.sec + m.markers[0].header.stamp.nanosec * 1e-9
              for m in got]
    steps = [round(s * 60) for s in stamps]   # 60 Hz control
    assert all(step % 3 == 0 for step in steps), steps   # every round(60 / 20) steps
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
