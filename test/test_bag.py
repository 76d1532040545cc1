"""`deploy --bag DIR`: an episode recorded as a rosbag2 (MCAP), and deploy's ordinary errors.

The bag is read back with rosbags' own reader and checked against what the
episode produced (every step's observation and answer, the summary, the
markers at their rate) and against the in-process sim and brain (step 0's
values).  The errors run the real command and look for one line, no traceback.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from graph_helpers import domain_for

ROOT = Path(__file__).resolve().parents[1]
CHAMPION = ROOT / "neat_brain" / "champions" / "walker.json"
STEPS = 90
MARKERS_HZ = 20.0   # at 60 Hz control: every 3 steps
HANG_GUARD_S = 300  # only reached by a hung command; nothing waits on it otherwise


def deploy(*args: str, domain_offset: int, discovery: str = "LOCALHOST",
           python: str = "") -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(domain_offset)),
               ROS_AUTOMATIC_DISCOVERY_RANGE=discovery, PYTHONPATH=str(ROOT))
    command = ([sys.executable, "-c", python, *args] if python
               else [sys.executable, "-m", "evolution_manager.deploy", *args])
    return subprocess.run(command, env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=HANG_GUARD_S)


# ------------------------------------------------------------------------- the bag

rosbags = pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """(bag folder, deploy's stdout): the champion's first STEPS steps, recorded."""
    folder = tmp_path_factory.mktemp("bag") / "episode"
    done = deploy("--genome", str(CHAMPION), "--max-steps", str(STEPS), "--no-render",
                  "--bag", str(folder), "--markers-hz", str(MARKERS_HZ), domain_offset=70)
    assert done.returncode == 0, done.stdout + done.stderr
    return folder, done.stdout


def read_bag(folder: Path) -> tuple[dict, dict, dict]:
    """({topic: [(time ns, message)]}, {topic: type}, {topic: type hash}) via rosbags."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    typestore = get_typestore(Stores.ROS2_JAZZY)
    messages: dict[str, list] = {}
    with Reader(folder) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        hashes = {c.topic: c.digest for c in reader.connections}
        for connection, stamp, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            messages.setdefault(connection.topic, []).append((stamp, msg))
    return messages, types, hashes


def test_the_bag_is_a_jazzy_rosbag2_in_mcap_storage(bag):
    import yaml
    folder, _out = bag
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["version"], info["storage_identifier"]) == (9, "mcap")
    assert [f.name for f in folder.glob("*.mcap")] == info["relative_file_paths"]
    assert (folder / info["relative_file_paths"][0]).read_bytes()[:5] == b"\x89MCAP"


def test_the_bag_holds_every_message_of_the_episode(bag):
    folder, out = bag
    messages, types, _hashes = read_bag(folder)
    ns = "/deploy/biped"
    assert types == {f"{ns}/foot_contacts": "std_msgs/msg/Float64MultiArray",
                     f"{ns}/target_angles": "std_msgs/msg/Float64MultiArray",
                     f"{ns}/episode": "diagnostic_msgs/msg/DiagnosticStatus",
                     f"{ns}/markers": "visualization_msgs/msg/MarkerArray"}
    # What deploy says it wrote is what is in the bag.
    said = dict(re.findall(r"(/\S+) (\d+)", out.split("(rosbag2, MCAP):")[1].splitlines()[0]))
    assert {topic: int(n) for topic, n in said.items()} == {t: len(m) for t, m in messages.items()}
    [(_stamp, status)] = messages[f"{ns}/episode"]
    summary = {kv.key: kv.value for kv in status.values}
    assert (status.message, summary["steps"]) == ("max_steps", str(STEPS))
    episode = summary["episode_id"]
    every_step = {f"lockstep:{episode}:{k}" for k in range(STEPS)}
    for topic in ("foot_contacts", "target_angles"):   # re-sent steps may repeat, none is missing
        labels = [msg.layout.dim[0].label for _t, msg in messages[f"{ns}/{topic}"]]
        assert set(labels) == every_step, topic
    steps = [round((msg.markers[0].header.stamp.sec + msg.markers[0].header.stamp.nanosec * 1e-9)
                   * 60) for _t, msg in messages[f"{ns}/markers"]]
    assert steps == list(range(0, STEPS + 1, 3))   # step 0 to the last, every 3 steps
    assert all(len(msg.markers) == 12 for _t, msg in messages[f"{ns}/markers"])


def test_the_bag_is_stamped_with_sim_time_and_holds_the_episodes_values(bag):
    """Step 0's observation and answer equal the in-process sim's and brain's, bit for bit."""
    from biped_sim.markers import body_boxes
    from evolution_manager.biped_task import make_runner
    from evolution_manager.deploy import recorded_settings
    from neat_brain.controller import BrainController
    from neat_brain.genome import load_genome
    folder, _out = bag
    messages, _types, _hashes = read_bag(folder)
    ns = "/deploy/biped"
    stamp0, observation = messages[f"{ns}/foot_contacts"][0]
    answers = {msg.layout.dim[0].label: (t, msg) for t, msg in messages[f"{ns}/target_angles"]}
    genome = load_genome(CHAMPION)
    runner = make_runner(recorded_settings(genome))
    try:
        expected = runner.reset().inputs
        boxes = body_boxes(runner.skeleton)
    finally:
        runner.close()
    assert observation.layout.dim[0].label.endswith(":0")
    assert list(observation.data) == list(expected)
    controller = BrainController.from_genome(genome)
    controller.reset()
    assert list(answers[observation.layout.dim[0].label][1].data) == list(controller(expected))
    label_30 = observation.layout.dim[0].label[:-1] + "30"
    assert answers[label_30][0] - stamp0 == 500_000_000   # step 30 at 60 Hz: 0.5 s of sim time
    _t, first_markers = messages[f"{ns}/markers"][0]
    for marker, box in zip(first_markers.markers, boxes):
        assert (marker.pose.position.x, marker.pose.position.y,
                marker.pose.position.z) == box.position
        assert (marker.scale.x, marker.scale.y, marker.scale.z) == box.size


def test_the_bags_type_definitions_are_the_installed_ones(bag):
    """Each topic's type hash (RIHS01) equals the one ROS installed for that type."""
    folder, _out = bag
    _messages, types, hashes = read_bag(folder)
    # A ROS install's prefixes, or the venv's (the PyPI wheels install share/ there).
    prefixes = [*filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)),
                sys.prefix]
    for topic, msgtype in types.items():
        package, kind, name = msgtype.split("/")
        description = next(path for prefix in prefixes
                           if (path := Path(prefix, "share", package, kind, f"{name}.json"))
                           .is_file())
        installed = json.loads(description.read_text())["type_hashes"][0]["hash_string"]
        assert hashes[topic] == installed, topic


# ----------------------------------------------------------------- deploy's errors

def assert_one_clear_line(done: subprocess.CompletedProcess, code: int, *words: str) -> None:
    assert done.returncode == code, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("deploy: "), done.stderr
    assert all(word in lines[0] for word in words), lines[0]


def test_a_missing_or_broken_genome_file_is_one_line(tmp_path):
    missing = tmp_path / "nothing.json"
    assert_one_clear_line(deploy("--genome", str(missing), domain_offset=71), 2,
                          str(missing), "cannot read")
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "neat-genome", "version": 1, ')
    assert_one_clear_line(deploy("--genome", str(broken), domain_offset=71), 2, str(broken))


def test_an_unwritable_output_folder_is_refused_before_the_episode(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    done = deploy("--out", str(blocker / "walk"), domain_offset=71)
    assert_one_clear_line(done, 2, "cannot write", str(blocker))
    assert "[deploy]" not in done.stdout, "refused before any episode ran"
    done = deploy("--no-render", "--bag", str(blocker / "bag"), domain_offset=71)
    assert_one_clear_line(done, 2, "cannot write", str(blocker))
    existing = tmp_path / "old_bag"
    existing.mkdir()
    assert_one_clear_line(deploy("--no-render", "--bag", str(existing), domain_offset=71), 2,
                          "already exists")


def test_without_rosbags_bag_says_what_to_install(tmp_path):
    python = ("import sys; sys.modules['rosbags'] = None\n"
              "from evolution_manager.deploy import main\nsys.exit(main(sys.argv[1:]))")
    done = deploy("--no-render", "--bag", str(tmp_path / "bag"), python=python, domain_offset=71)
    assert_one_clear_line(done, 2, "pip install rosbags")


def test_a_sim_that_does_not_answer_is_one_line_and_its_logs_are_kept(tmp_path):
    """Discovery off: the sim and brain run, but nothing can reach them.

    The pair ran in a temporary folder: a failed deploy copies the nodes' logs to
    ``--out``/logs and names them, so a hang seen once can be read afterwards.
    """
    done = deploy("--no-render", "--max-steps", "10", "--start-timeout", "15",
                  "--out", str(tmp_path), discovery="OFF", domain_offset=71)
    brain, sim = tmp_path / "logs" / "deploy-brain.log", tmp_path / "logs" / "deploy-sim.log"
    assert_one_clear_line(done, 1, "did not answer within 15 s",
                          "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF", f"the nodes' logs: {brain}, {sim}")
    assert sorted((tmp_path / "logs").iterdir()) == [brain, sim], done.stderr
    # The pair logs at info: its start-up lines are there (15 s is long enough to start).
    assert "sim ready" in sim.read_text() and "loaded" in brain.read_text(), done.stderr


def test_a_pair_that_stalls_is_replaced_and_the_episode_is_the_same(tmp_path):
    """A live pair whose episode stops moving is stopped, and a fresh pair runs it again.

    Here the first pair's brain is frozen (SIGSTOP) just before the reset: its sim
    waits at step 0 for good, as a pair does when a sample is lost between them for
    good (a CI run once waited out its whole --timeout for a summary the sim had
    sent).  The second pair's episode is the one the first would have run.
    """
    from evolution_manager.biped_task import override, recorded_settings, replay_episode
    from evolution_manager.deploy import deployable
    python = ("import os, signal, sys\n"
              "from evolution_manager import deploy as d\n"
              "pairs, start_pair, start = [], d._start_pair, d.EpisodeRecorder.start\n"
              "def started(*args, **kwargs):\n"
              "    pairs.append(start_pair(*args, **kwargs))\n"
              "    return pairs[-1]\n"
              "def recording(self):\n"
              "    if len(pairs) == 1:\n"
              "        os.kill(pairs[0].pids[1], signal.SIGSTOP)   # the first pair's brain\n"
              "    start(self)\n"
              "d._start_pair, d.EpisodeRecorder.start = started, recording\n"
              "sys.exit(d.main(sys.argv[1:]))")
    done = deploy("--no-render", "--no-validate", "--max-steps", str(STEPS),
                  "--stall-timeout", "10", "--out", str(tmp_path), python=python,
                  domain_offset=74)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "made no progress for 10 s (--stall-timeout" in done.stderr, done.stderr
    assert "restarting the sim/brain pair (pair 2 of at most 3)" in done.stderr, done.stderr
    genome = deployable(CHAMPION)
    expected = replay_episode(genome, override(recorded_settings(genome),
                                               **{"episode.max_steps": STEPS}))
    assert (f"distance {expected['fitness']:.4f} m (max(L_x, R_x); centre of mass "
            f"{expected['distance']:.4f} m) in {STEPS} steps") in done.stdout, done.stdout


# ------------------------------------------------------------ the recorder's wait

def test_the_recorder_waits_for_every_message_of_the_episode_not_only_the_summary(monkeypatch):
    """The bag is written only when ``missing`` is [], not when the summary came.

    Each topic is its own DDS reader: the summary can arrive before the last answer,
    the last marker set or the recorder's own copy of the summary (a CI run once bagged
    no summary).
    """
    import rclpy
    from builtin_interfaces.msg import Time
    from visualization_msgs.msg import Marker, MarkerArray
    from evolution_manager.deploy import BAG_TOPICS, EpisodeRecorder
    from graph_helpers import private_context
    from msg_config import ros as ros_contract

    def markers_at(step: int) -> MarkerArray:
        marker = Marker()
        marker.header.stamp = Time(sec=step // 60, nanosec=round((step % 60) / 60 * 1e9))
        return MarkerArray(markers=[marker])

    with private_context(monkeypatch, 73) as ctx:
        node = rclpy.create_node("recorder_test", context=ctx)
        try:
            recorder = EpisodeRecorder(node, "/t", BAG_TOPICS + ("markers",), 60.0, 20.0)
            recorder.start()
            summary = {"episode_id": "e-1", "steps": 6, "reason": "max_steps"}
            for step in range(5):
                recorder._keep("foot_contacts", ros_contract.lockstep_array([1.0], "e-1", step))
                recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-1", step))
            # Another episode's step 5 is not this one's.
            recorder._keep("foot_contacts", ros_contract.lockstep_array([1.0], "e-0", 5))
            for step in (0, 3):
                recorder._keep("markers", markers_at(step))
            assert recorder.missing(summary) == ["1 on /t/biped/foot_contacts",
                                                 "1 on /t/biped/target_angles",
                                                 "1 on /t/biped/episode",
                                                 "1 on /t/biped/markers"]
            recorder._keep("foot_contacts", ros_contract.lockstep_array([1.0], "e-1", 5))
            recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-1", 5))
            recorder._keep("episode", ros_contract.episode_status(summary))
            recorder._keep("markers", markers_at(6))
            assert recorder.missing(summary) == []
        finally:
            node.destroy_node()


def test_a_recorder_matched_after_the_start_is_told_from_a_slow_one(monkeypatch):
    """Steps missing below one that came can never come: deploy records the episode again.

    A writer sends reliably and in order, but only to the readers it has matched, and
    discovery is per reader: a fresh-clone CI run once bagged an episode whose first 6
    answers the brain had sent before it knew the recorder.
    """
    import rclpy
    from evolution_manager.deploy import BAG_TOPICS, EpisodeRecorder
    from graph_helpers import private_context
    from msg_config import ros as ros_contract

    with private_context(monkeypatch, 73) as ctx:
        node = rclpy.create_node("late_recorder_test", context=ctx)
        try:
            recorder = EpisodeRecorder(node, "/t", BAG_TOPICS, 60.0)
            recorder.start()
            summary = {"episode_id": "e-1", "steps": 4, "reason": "max_steps"}
            for step in range(4):
                recorder._keep("foot_contacts", ros_contract.lockstep_array([1.0], "e-1", step))
            for step in (2, 3):   # the answers of steps 0 and 1 went out before the match
                recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-1", step))
            assert recorder.joined_late(summary) == ["/t/biped/target_angles"]
            recorder.start()                          # the next attempt starts empty
            for step in (0, 1):
                recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-1", step))
            assert recorder.joined_late(summary) == []  # only the last steps still to come
            assert recorder.missing(summary) == ["4 on /t/biped/foot_contacts",
                                                 "2 on /t/biped/target_angles",
                                                 "1 on /t/biped/episode"]
            recorder.start()
            recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-1", 0))
            recorder._keep("target_angles", ros_contract.lockstep_array([0.0], "e-2", 0))
            recorder.keep_only("e-2")
            assert [ros_contract.array_step(m[3]) for m in recorder.messages] == [("e-2", 0)]
        finally:
            node.destroy_node()
