"""The real node graph: sim and brain processes talking over Fast DDS.

Every test here starts real `biped_sim.node` / `neat_brain.node` processes in an
isolated ROS domain (ROS_DOMAIN_ID of its own, discovery on localhost only) and
checks what a user of `ros2 topic echo` and of the evolution would see.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.srv import SetParametersAtomically  # noqa: E402

from evolution_manager.biped_task import InProcessEvaluator, genome_payload  # noqa: E402
from evolution_manager.graph_evaluator import GraphEvaluator  # noqa: E402
from evolution_manager.run_config import RunConfig, override  # noqa: E402
from evolution_manager.workers import WorkerPair, stop_all  # noqa: E402
from msg_config import ros as ros_contract  # noqa: E402
from msg_config.interface import JOINT_NAMES, TOPICS  # noqa: E402
from neat_brain.genome import fully_connected  # noqa: E402
from graph_helpers import isolate, node_children_of, standing_genomes  # noqa: E402

# Rules 2 and 3 would end these hand-made genomes' episodes in their first steps;
# with them off, episodes end by a fall or the step budget, at varied steps.
HANG_GUARD_S = 300.0  # only reached when something is broken; nothing waits on it otherwise
CONFIG = override(RunConfig(), **{"episode.max_steps": 240, "graph.episode_timeout_s": 20.0,
                                  "graph.telemetry_every": 1,
                                  "episode.feet_behind.enabled": False,
                                  "episode.target_out_of_limits.enabled": False})


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """Two worker pairs and a manager node in a private ROS domain."""
    with pytest.MonkeyPatch.context() as mp:
        domain = isolate(mp, 1)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node("test_manager", context=context)
        # One pair composed in one process (evolve's default), one as two processes.
        logs = tmp_path_factory.mktemp("logs")   # the workers' output, for a failure's cause
        pairs = [WorkerPair("/t0", log_dir=logs), WorkerPair("/t1", log_dir=logs, composed=False)]
        for pair in pairs:
            pair.start()
        evaluator = GraphEvaluator(node, CONFIG, [p.namespace for p in pairs], pairs,
                                   log=lambda *_: None)
        try:
            yield {"node": node, "pairs": pairs, "evaluator": evaluator, "context": context}
        finally:
            stop_all(pairs)
            node.destroy_node()
            rclpy.shutdown(context=context)
    assert not node_children_of(os.getpid()), "a node process was left behind"


@pytest.fixture(scope="module")
def reference():
    genomes = standing_genomes(CONFIG, 4)
    results = InProcessEvaluator(CONFIG, workers=1).evaluate(genomes)
    return genomes, results


def spin_until(graph, predicate, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out waiting on the graph"
        graph["evaluator"].executor.spin_once(timeout_sec=0.05)


def same(a, b):
    return (a.fitness == b.fitness and a.info["steps"] == b.info["steps"]
            and a.info["reason"] == b.info["reason"] and a.info["left_x"] == b.info["left_x"])


def test_lockstep_through_the_graph_reproduces_in_process_fitness(graph, reference):
    genomes, expected = reference
    assert any(r.info["steps"] > 30 for r in expected), "genomes should survive a while"
    results = graph["evaluator"].evaluate(genomes)
    assert all(same(a, b) for a, b in zip(results, expected)), (results, expected)
    again = graph["evaluator"].evaluate(list(reversed(genomes)))  # other workers, other order
    assert all(same(a, b) for a, b in zip(again, reversed(expected)))


def test_topics_types_and_messages_are_as_documented(graph, reference):
    node = graph["node"]
    received = {"joint_states": [], "foot_contacts": [], "feet_x": [], "clock": []}
    for key in received:
        msg_type, name, qos = ros_contract.topic(key)
        for ns in ("/t0", "/t1"):  # whichever pair gets the genomes
            node.create_subscription(msg_type, f"{ns}/{name}",
                                     lambda m, k=key: received[k].append(m), qos)
    # Discovery takes a moment: wait until every subscription sees its publishers,
    # then run episodes until each topic has delivered something.
    spin_until(graph, lambda: all(node.count_publishers(f"{ns}/{ros_contract.topic(k)[1]}")
                                  for k in received for ns in ("/t0", "/t1")))
    for _ in range(10):
        graph["evaluator"].evaluate(reference[0])
        if all(received.values()):
            break
    spin_until(graph, lambda: all(received.values()))
    names_and_types = dict(node.get_topic_names_and_types())
    for key, endpoint in TOPICS.items():
        full = f"/t0/{endpoint.name}"
        assert names_and_types.get(full) == [endpoint.type], (full, names_and_types.get(full))
    assert all(list(m.name) == list(JOINT_NAMES) for m in received["joint_states"])
    assert all(len(m.position) == 11 and len(m.velocity) == 11 for m in received["joint_states"])
    for msg in received["foot_contacts"]:
        assert len(msg.data) == 2 and all(v in (1.0, -1.0) for v in msg.data)
        assert ros_contract.array_tag(msg) is not None
    assert all(len(m.data) == 2 for m in received["feet_x"])


def test_stray_and_malformed_targets_change_nothing(graph, reference):
    genomes, expected = reference
    msg_type, name, qos = ros_contract.topic("target_angles")
    stray = graph["node"].create_publisher(msg_type, f"/t0/{name}", qos)
    stray1 = graph["node"].create_publisher(msg_type, f"/t1/{name}", qos)
    bad = [ros_contract.tagged_array([0.3] * 11),                       # untagged, plausible
           ros_contract.tagged_array([0.0] * 5),                        # wrong length
           ros_contract.tagged_array([math.nan] * 11),                  # NaN
           ros_contract.tagged_array([math.inf] + [0.0] * 10),          # inf
           ros_contract.lockstep_array([1.0] * 11, "someone-else", 3),  # wrong episode
           ros_contract.lockstep_array([1.0] * 11, "x-1", 10 ** 6)]     # wrong step
    stop = threading.Event()

    def spam():  # hundreds a second: a flood, but one the sims keep up with on a busy machine
        while not stop.is_set():
            for msg in bad:
                stray.publish(msg)
                stray1.publish(msg)
                stop.wait(0.002)

    # Only once the stray publishers reach both sims does the test mean anything.
    spin_until(graph, lambda: stray.get_subscription_count() and stray1.get_subscription_count())
    thread = threading.Thread(target=spam, daemon=True)
    thread.start()
    evaluator = graph["evaluator"]
    # The default deadlines stay on: the episode deadline counts from the last step the
    # sim reported (twice a second, flood or not), and a pair restarted for a message
    # lost below rclpy scores its genome again with the same result.  A crash is a
    # node process that exited, which the evaluator says in its restart line.
    lines, log = [], evaluator.log
    evaluator.log = lambda text: (lines.append(text), log(text))
    try:
        results = evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
    finally:
        evaluator.log = log
        stop.set()
        thread.join()
    assert all(same(a, b) for a, b in zip(results, expected))
    assert not [line for line in lines if "process exited" in line], lines
    assert all(p.alive() for p in graph["pairs"]), "a node crashed on malformed input"


def test_malformed_genome_is_refused_and_the_previous_one_kept(graph, reference, tmp_path):
    genomes, expected = reference
    node = graph["node"]
    # The brain takes genomes only from the manager holding its pair's secret: this test
    # signs them as that manager does (an unsigned set is refused: see test_lockstep_auth).
    client = node.create_client(SetParametersAtomically, "/t0/brain/set_parameters_atomically")
    evaluator, worker = graph["evaluator"], graph["evaluator"].workers[0]
    good = json.dumps(genome_payload(genomes[0], CONFIG))
    broken = json.loads(good)
    broken["connections"][0]["out"] = 999  # a node that does not exist
    truncated = good[: len(good) // 2]
    (tmp_path / "nan.json").write_text(good.replace('"weight": ', '"weight": NaN, "w": ', 1))

    spin_until(graph, client.service_is_ready)

    def set_param(name, value):
        params = ros_contract.signed_parameters({name: value}, worker.secret,
                                                worker.instances["brain"],
                                                evaluator._next_counter())
        future = client.call_async(SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in params]))
        spin_until(graph, future.done)
        return future.result().result

    assert set_param("genome_json", good).successful
    for name, value in (("genome_json", json.dumps(broken)), ("genome_json", truncated),
                        ("genome_file", str(tmp_path / "nan.json")),
                        ("genome_file", str(tmp_path / "missing.json"))):
        result = set_param(name, value)
        assert not result.successful and result.reason, (name, result.reason)
    # The brain still runs genome 0: an episode driven only by reset gives its fitness.
    reset_type, reset_name = ros_contract.service("reset")
    reset = node.create_client(reset_type, f"/t0/{reset_name}")
    summaries = {}
    msg_type, topic_name, qos = ros_contract.topic("episode")
    node.create_subscription(msg_type, f"/t0/{topic_name}", lambda m: summaries.update(
        {ros_contract.parse_episode_status(m)["episode_id"]:
         ros_contract.parse_episode_status(m)}), qos)
    spin_until(graph, reset.service_is_ready)
    future = reset.call_async(reset_type.Request())
    spin_until(graph, future.done)
    episode = future.result().message
    spin_until(graph, lambda: episode in summaries)
    assert summaries[episode]["fitness"] == expected[0].fitness
    assert summaries[episode]["steps"] == expected[0].info["steps"]


def test_a_killed_sim_is_restarted_and_its_genome_rescored(graph, reference):
    genomes, expected = reference
    evaluator = graph["evaluator"]
    long_config = override(CONFIG, **{"episode.max_steps": 600, "episode.fall.enabled": False,
                                      "episode.both_feet_off.enabled": False,
                                      "episode.feet_behind.enabled": False,
                                      "episode.target_out_of_limits.enabled": False})
    undisturbed = InProcessEvaluator(long_config, workers=1).evaluate(genomes)
    original = evaluator.config, evaluator.sim_params
    try:
        evaluator.config = long_config
        evaluator.sim_params = __import__("evolution_manager.graph_evaluator",
                                          fromlist=["sim_parameters"]).sim_parameters(long_config)
        for worker in evaluator.workers:          # push the new settings to both pairs
            evaluator._begin_start(worker, launch=False)
        # The composed pair's process, and the sim process of the two-process pair.
        victims = [graph["pairs"][0].processes[0].pid, graph["pairs"][1].processes[0].pid]
        restarts = evaluator.restarts
        killer = threading.Timer(0.8, lambda: [os.kill(v, signal.SIGKILL) for v in victims])
        killer.start()
        results = evaluator.evaluate(genomes)
        killer.join()
        assert evaluator.restarts >= restarts + 2, "a kill was not noticed"
        assert all(same(a, b) for a, b in zip(results, undisturbed))
    finally:
        evaluator.config, evaluator.sim_params = original
        for worker in evaluator.workers:
            evaluator._begin_start(worker, launch=False)
    assert all(same(a, b) for a, b in zip(evaluator.evaluate(genomes), expected))


def test_realtime_mode_runs_a_brain_at_the_control_rate(graph, reference, tmp_path):
    """`ros2 run biped_sim sim --ros-args -p mode:=realtime` + a brain, as a user watches it."""
    from evolution_manager.workers import WorkerPair, node_command
    genome_file = tmp_path / "genome.json"
    genome_file.write_text(json.dumps(genome_payload(reference[0][0], CONFIG)))
    pair = WorkerPair("/rt")
    pair.processes = [
        pair._spawn(node_command("biped_sim.node", "/rt", {
            "mode": "realtime", "autostart": False, "episode.max_steps": 90,
            "episode.feet_behind.enabled": False,
            "episode.target_out_of_limits.enabled": False}), "sim"),
        pair._spawn(node_command("neat_brain.node", "/rt", {"genome_file": str(genome_file)}),
                    "brain")]
    node = graph["node"]
    seen = {"inputs": [], "targets": [], "clock": [], "episode": []}
    for key, topic_key in (("inputs", "foot_contacts"), ("targets", "target_angles"),
                           ("clock", "clock"), ("episode", "episode")):
        msg_type, name, qos = ros_contract.topic(topic_key)
        full = name if name.startswith("/") else f"/rt/{name}"
        node.create_subscription(msg_type, full, lambda m, k=key: seen[k].append(
            (time.monotonic(), m)), qos)
    reset_type, reset_name = ros_contract.service("reset")
    reset = node.create_client(reset_type, f"/rt/{reset_name}")
    try:
        spin_until(graph, lambda: reset.service_is_ready() and all(
            node.count_publishers(f"/rt/{ros_contract.topic(k)[1]}") for k in
            ("foot_contacts", "target_angles", "clock")), timeout=30)
        reset.call_async(reset_type.Request())
        spin_until(graph, lambda: seen["episode"], timeout=30)
        clock = list(seen["clock"])   # of the first episode (sim time starts again at a reset)
        # Without a brain every step acts on old targets (here the standing pose): late.
        pair.processes[1].kill()
        pair.processes[1].wait()
        reset.call_async(reset_type.Request())
        spin_until(graph, lambda: len(seen["episode"]) > 1, timeout=30)
    finally:
        pair.stop()
    summary, alone = (ros_contract.parse_episode_status(m) for _, m in seen["episode"][:2])
    from biped_sim.episode import TERMINATION_REASONS
    assert summary["reason"] in TERMINATION_REASONS and 0 < summary["steps"] <= 90
    assert 0 <= summary["late_targets"] < summary["steps"], summary
    assert alone["late_targets"] == alone["steps"] > 0, alone
    assert seen["targets"], "the brain never answered"
    # realtime labels, not lockstep tags: the brain answers each step with its label
    inputs = {m.layout.dim[0].label for _, m in seen["inputs"]}
    assert all(label.startswith("realtime:") for label in inputs), sorted(inputs)[:3]
    # (the test's own reader keeps only the last 10 messages while it is busy, so it may
    # miss some observations: compare episodes, not every step)
    episodes = {label.rsplit(":", 1)[0] for label in inputs}
    assert {m.layout.dim[0].label.rsplit(":", 1)[0] for _, m in seen["targets"]} <= episodes
    stamps = [t for t, _ in seen["inputs"]]
    if len(stamps) > 30:  # free-running at about 60 Hz, not as fast as possible
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert 30 < rate < 90, rate
    sim_times = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in clock]
    assert sim_times == sorted(sim_times) and sim_times[-1] > 0


def test_an_episode_longer_than_the_timeout_lives_on_its_progress(graph, reference):
    """The deadline counts from the sim's last progress report, not from the reset.

    A 4,000-step episode takes several seconds (physics v2: over 1 ms a step on an idle
    machine), the timeout is 3 s: only the sim's progress keeps it alive.
    """
    evaluator = graph["evaluator"]
    long = override(CONFIG, **{"episode.max_steps": 4000, "graph.episode_timeout_s": 3.0,
                               "episode.fall.enabled": False,
                               "episode.both_feet_off.enabled": False})
    genome = reference[0][:1]
    [expected] = InProcessEvaluator(long, workers=1).evaluate(genome)
    assert expected.info["steps"] == 4000
    restarts = evaluator.restarts
    evaluator.use_world(long)
    try:
        started = time.monotonic()
        [result] = evaluator.evaluate(genome, timeout_s=HANG_GUARD_S)
        took = time.monotonic() - started
    finally:
        evaluator.use_world(CONFIG)
    assert evaluator.restarts == restarts, "a progressing episode was timed out"
    assert same(result, expected) and took > 3.0, took


def test_a_hung_worker_is_timed_out_restarted_and_its_genome_rescored(graph, reference):
    genomes, expected = reference
    evaluator = graph["evaluator"]
    original = evaluator.config
    evaluator.config = override(CONFIG, **{"graph.episode_timeout_s": 2.0,
                                           "graph.request_timeout_s": 2.0})
    victim = graph["pairs"][0].processes[0].pid
    frozen = []

    def freeze_mid_episode(msg):  # SIGSTOP: alive but silent, a hang rather than a death
        # Runs in the evaluator's own spin, on an event: /t0 is inside an episode (it
        # published a step after step 0), so a genome is in flight there for certain.
        tag = ros_contract.array_tag(msg)
        if not frozen and tag is not None and tag[1] >= 1:
            os.kill(victim, signal.SIGSTOP)
            frozen.append(tag)

    msg_type, name, qos = ros_contract.topic("foot_contacts")
    watch = graph["node"].create_subscription(msg_type, f"/t0/{name}", freeze_mid_episode, qos)
    try:
        restarts = evaluator.restarts
        # The first episodes on /t0 start once the subscription matched (both workers
        # take genomes at once, and 12 genomes keep /t0 busy for several episodes).
        spin_until(graph, lambda: watch.get_publisher_count() > 0)
        results = evaluator.evaluate(genomes * 3, timeout_s=HANG_GUARD_S)
        assert frozen, "no episode ran on /t0"
        assert evaluator.restarts > restarts, "the hang was not noticed"
        assert all(same(a, b) for a, b in zip(results, expected * 3))
    finally:
        evaluator.config = original
        graph["node"].destroy_subscription(watch)


def test_the_stance_swing_frame_travels_to_the_brain_and_gives_the_same_bits(graph):
    """The frame lives in the genome's output map: the brain node applies it as in process."""
    config = override(CONFIG, **{"brain.frame": "stance_swing", "brain.min_swing_steps": 2})
    genomes = []
    for seed in (4, 29):       # genomes whose feet lift and land: 3 role swaps each
        rng = random.Random(seed)
        genomes.append(fully_connected(seed, 2, 11, lambda *_: rng.gauss(0, 1.5)))
    expected = InProcessEvaluator(config, workers=1).evaluate(genomes)
    sides = InProcessEvaluator(CONFIG, workers=1).evaluate(genomes)
    assert not any(same(a, b) for a, b in zip(expected, sides)), "the frame must matter here"
    # the flight term scores what the sim counts: the count crosses the graph too
    airborne = override(config, **{"fitness.mode": "gait", "fitness.flight_weight": 5.0})
    expected_airborne = InProcessEvaluator(airborne, workers=1).evaluate(genomes)
    grounded = InProcessEvaluator(override(airborne, **{"fitness.flight_weight": 0.0}),
                                  workers=1).evaluate(genomes)
    assert all(r.info["flight_steps"] > 0 for r in expected_airborne)
    assert not any(same(a, b) for a, b in zip(expected_airborne, grounded))
    evaluator = graph["evaluator"]
    try:
        evaluator.config = config      # only the genomes' payload changes: no sim setting
        results = evaluator.evaluate(genomes)
        evaluator.config = airborne    # nor does the fitness: the manager scores
        results_airborne = evaluator.evaluate(genomes)
    finally:
        evaluator.config = CONFIG
    assert all(same(a, b) for a, b in zip(results, expected)), (results, expected)
    assert all(same(a, b) for a, b in zip(results_airborne, expected_airborne))
    assert all(a.info["unloaded_substeps"] == b.info["unloaded_substeps"] > 0
               for a, b in zip(results_airborne, expected_airborne))   # flight_measure load


def test_a_phase_clock_genome_takes_two_flags_over_the_graph_and_gives_the_same_bits(graph):
    """brain.phase_steps: the sim sends the two flags, the brain adds the clock as in process."""
    config = override(CONFIG, **{"brain.frame": "stance_swing", "brain.min_swing_steps": 2,
                                 "brain.phase_steps": 5})
    rng = random.Random(4)
    genomes = [fully_connected(4, 3, 11, lambda *_: rng.gauss(0, 1.5))]
    expected = InProcessEvaluator(config, workers=1).evaluate(genomes)
    unclocked = [genomes[0].copy()]
    for connection in unclocked[0].connections.values():
        if connection.in_node == 2:   # the clock's links off: the same genome without a clock
            connection.weight = 0.0
    assert not same(expected[0], InProcessEvaluator(config, workers=1).evaluate(unclocked)[0])
    evaluator = graph["evaluator"]
    try:
        evaluator.config = config      # only the genomes' payload changes: no sim setting
        results = evaluator.evaluate(genomes)
    finally:
        evaluator.config = CONFIG
    assert same(results[0], expected[0]), (results, expected)
