"""Hostile neighbours: other processes on the run's DDS domain (docs/threat_model.md).

The attackers here are real rclpy nodes in the workers' ROS domain (their own
context, spun in a thread of their own): they forge, copy and replay lockstep
messages, call the workers' parameter services, publish fake summaries and
flood the topics.  Workers are real spawned pairs with their secret; the
results must equal the in-process backend's, and the counters must count.
Everything waits on events (messages, futures, statuses), with the explicit
HANG_GUARD_S reached only when something is broken.
"""

from __future__ import annotations

import collections
import contextlib
import os
import signal
import stat
import subprocess
import sys
import threading

import pytest

from msg_config import auth

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import MultiArrayDimension  # noqa: E402

from evolution_manager.biped_task import InProcessEvaluator  # noqa: E402
from evolution_manager.graph_evaluator import GraphEvaluator, WorkerFailure  # noqa: E402
from evolution_manager.run_config import RunConfig, override  # noqa: E402
from evolution_manager.workers import (WorkerPair, child_environment,  # noqa: E402
                                       new_run_id, node_command, run_namespaces, stop_all)
from graph_helpers import isolate, node_children_of, standing_genomes  # noqa: E402
from msg_config import ros as ros_contract  # noqa: E402

HANG_GUARD_S = 300.0  # only reached when something is broken; nothing waits on it otherwise
CONFIG = override(RunConfig(), **{"episode.max_steps": 160, "graph.episode_timeout_s": 60.0,
                                  "episode.feet_behind.enabled": False,
                                  "episode.target_out_of_limits.enabled": False})
FORGED = [0.4] * 11
# Hundreds of messages a second on each topic: high, but below what a worker's executor
# takes in on a small busy machine.  A faster flood slows episodes down (bounded, but
# without a bound this test could wait on): docs/threat_model.md.
FLOOD_PERIOD_S = 0.003


# ------------------------------------------------------------------ pure parts

def test_macs_cover_kind_tag_and_every_bit_of_the_payload():
    secret = auth.new_secret()
    payload = auth.encode_floats([1.0, -1.0, 0.1])
    code = auth.mac(secret, auth.OBSERVATION, "lockstep:ab-1:3", payload)
    assert len(code) == 2 * auth.MAC_BYTES
    assert auth.verify(secret, code, auth.OBSERVATION, "lockstep:ab-1:3", payload)
    assert not auth.verify(secret, code, auth.TARGETS, "lockstep:ab-1:3", payload)
    assert not auth.verify(secret, code, auth.OBSERVATION, "lockstep:ab-1:4", payload)
    nudged = auth.encode_floats([1.0, -1.0, 0.1 + 2 ** -55])
    assert not auth.verify(secret, code, auth.OBSERVATION, "lockstep:ab-1:3", nudged)
    assert not auth.verify(auth.new_secret(), code, auth.OBSERVATION, "lockstep:ab-1:3", payload)


def test_a_signed_array_keeps_its_values_and_its_tag():
    secret = auth.new_secret()
    values = [0.1, 1e-300, -2.5]
    msg = ros_contract.signed_array(values, "lockstep:x-1:0", secret, auth.TARGETS)
    assert list(msg.data) == values and msg.layout.dim[0].label == "lockstep:x-1:0"
    assert ros_contract.array_tag(msg) == ("x-1", 0)
    assert ros_contract.array_mac_ok(msg, secret, auth.TARGETS)
    msg.data[2] = -2.5000000000000004
    assert not ros_contract.array_mac_ok(msg, secret, auth.TARGETS)
    assert not ros_contract.array_mac_ok(ros_contract.tagged_array(values, "lockstep:x-1:0"),
                                         secret, auth.TARGETS)


def test_the_label_read_from_the_bytes_is_the_decoded_one_or_none():
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray
    secret = auth.new_secret()
    messages = [ros_contract.signed_array([0.5] * 11, "lockstep:ab-1:7", secret, auth.TARGETS),
                ros_contract.tagged_array([0.3] * 11), ros_contract.tagged_array([], "x"),
                ros_contract.tagged_array([1.0], "lockstep:\u00e9t\u00e9-2:0"),
                Float64MultiArray()]
    for msg in messages:
        data = serialize_message(msg)
        decoded = ros_contract.decode(Float64MultiArray, data)
        assert decoded == msg
        label = msg.layout.dim[0].label if msg.layout.dim else ""
        assert ros_contract.serialized_array_label(data) == label
        # Cut anywhere inside the label, or in another encoding: not read, left to the decoder.
        assert ros_contract.serialized_array_label(data[:12 + len(label.encode())]) in (None, "")
        assert ros_contract.serialized_array_label(b"\x00\x00" + data[2:]) is None
    # A label with a NUL in it is the decoder's to read (it stops there).
    forged = serialize_message(ros_contract.tagged_array([1.0], "lockstep:ab-1:7"))
    forged = forged[:12] + b"lockstep:ab-1:\x007" + forged[12 + 15:]
    assert ros_contract.serialized_array_label(forged) is None
    assert ros_contract.decode(Float64MultiArray, b"\x00\x01\x00\x00\xff") is None


def test_secret_files_must_be_the_owners_alone(tmp_path):
    path = auth.write_secret_file(tmp_path / "pair.secret")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert auth.load_secret(str(path)) == path.read_text().strip().encode()
    for mode in (0o644, 0o640, 0o604):
        path.chmod(mode)
        with pytest.raises(auth.SecretError, match="chmod 600"):
            auth.read_secret_file(path)
    short = tmp_path / "short"
    short.write_text("abc")
    short.chmod(0o600)
    with pytest.raises(auth.SecretError, match="at least"):
        auth.read_secret_file(short)
    with pytest.raises(auth.SecretError):
        auth.read_secret_file(tmp_path / "missing")
    assert auth.load_secret("", env={}) is None


def test_settings_signatures_bind_the_instance_and_the_counter():
    secret = auth.new_secret()
    values = {"episode.max_steps": 10, "sim.stature": 0.0, "inputs.extra": [],
              "sim.gravity": [0.0, 0.0, -9.81]}
    params = ros_contract.signed_parameters(values, secret, "abc", 7)
    assert ros_contract.authorize_parameters(params, secret, "abc", 6) == ("", 7)
    for instance, last in (("abd", 6), ("abc", 7), ("abc", 8)):
        why, counter = ros_contract.authorize_parameters(params, secret, instance, last)
        assert why.startswith(ros_contract.AUTH_REFUSAL) and counter is None
    changed = [p if p.name != "episode.max_steps" else Parameter(p.name, value=11)
               for p in params]
    assert ros_contract.authorize_parameters(changed, secret, "abc", 0)[0]
    assert ros_contract.authorize_parameters(params[:-1], secret, "abc", 0)[0]
    assert ros_contract.authorize_parameters(params[:-1], None, "abc", 0) == ("", None)


# -------------------------------------------------------------- the real graph

class Manager:
    """A manager node with its own context and evaluator over spawned pairs."""

    def __init__(self, domain: int, namespaces: list[str], config=CONFIG, pairs=None,
                 log_dir=None, discovered: tuple[str, int] | None = None, **evaluator_args):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("test_manager", context=self.context)
        if discovered is not None:   # (topic, writers) this node must see before pairs start
            topic, writers = discovered
            executor = SingleThreadedExecutor(context=self.context)
            executor.add_node(self.node)
            spin_until(executor, lambda: self.node.count_publishers(topic) >= writers)
            executor.remove_node(self.node)
            executor.shutdown()
        self.pairs = ([WorkerPair(ns, log_dir=log_dir) for ns in namespaces] if pairs is None
                      else pairs)
        for pair in self.pairs:
            if not pair.processes:
                pair.start()
        self.said: list[str] = []          # what the evaluator logs (restarts and why)
        self.evaluator = GraphEvaluator(self.node, config, namespaces, self.pairs,
                                        log=self.said.append, **evaluator_args)

    def spin_until(self, predicate) -> None:
        spin_until(self.evaluator.executor, predicate)

    def close(self) -> None:
        stop_all(self.pairs)
        self.evaluator.close()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def spin_until(executor, predicate) -> None:
    import time
    give_up = time.monotonic() + HANG_GUARD_S
    while not predicate():
        assert time.monotonic() < give_up, "timed out waiting on the graph"
        executor.spin_once(timeout_sec=0.05)


class Intruder:
    """Another process's node on the same domain, spinning in a thread of its own."""

    def __init__(self, domain: int):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("intruder", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()  # the test thread publishes too
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def _spin(self) -> None:
        while not self.stop.is_set():
            with self.lock:
                self.executor.spin_once(timeout_sec=0.01)

    def publisher(self, namespace: str, key: str):
        msg_type, name, qos = ros_contract.topic(key)
        return self.node.create_publisher(msg_type, f"{namespace}/{name}", qos)

    def subscribe(self, namespace: str, key: str, callback):
        msg_type, name, qos = ros_contract.topic(key)
        return self.node.create_subscription(msg_type, f"{namespace}/{name}", callback, qos)

    def close(self) -> None:
        self.stop.set()
        if self.thread.is_alive():
            self.thread.join()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope="module")
def reference():
    genomes = standing_genomes(CONFIG, 3)
    results = InProcessEvaluator(CONFIG, workers=1).evaluate(genomes)
    assert any(r.info["steps"] > 20 for r in results), "genomes should survive a while"
    return genomes, results


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One authenticated pair (composed, as `evolve` starts it) in a run's own namespace."""
    with pytest.MonkeyPatch.context() as mp:
        domain = isolate(mp, 70)
        manager = Manager(domain, run_namespaces("w", 1, new_run_id()),
                          log_dir=tmp_path_factory.mktemp("logs"))
        try:
            yield manager, domain
        finally:
            manager.close()
    assert not node_children_of(os.getpid()), "a node process was left behind"


@contextlib.contextmanager
def intruder_in(domain: int):
    intruder = Intruder(domain)
    try:
        yield intruder
    finally:
        intruder.close()


def same(a, b):
    return (a.fitness == b.fitness and a.info["steps"] == b.info["steps"]
            and a.info["reason"] == b.info["reason"] and a.info["left_x"] == b.info["left_x"])


def _copy_with(msg, values, tag=None):
    """Forge a message: another one's labels (MAC included), other values."""
    forged = ros_contract.tagged_array(values, tag if tag is not None
                                       else msg.layout.dim[0].label)
    forged.layout.dim += [MultiArrayDimension(label=d.label, size=1, stride=1)
                          for d in msg.layout.dim[1:]]
    return forged


class Hijacker:
    """Answer every observation before the brain, forge the next ones, replay old ones."""

    def __init__(self, intruder: Intruder, namespace: str):
        self.targets = intruder.publisher(namespace, "target_angles")
        self.inputs = intruder.publisher(namespace, "foot_contacts")
        self.summaries = intruder.publisher(namespace, "episode")
        self.recorded = {"foot_contacts": [], "target_angles": []}
        self.seen: set = set()
        self.attacks = 0
        self.listening = [intruder.subscribe(namespace, "foot_contacts", self.on_observation),
                          intruder.subscribe(namespace, "target_angles", self.on_answer)]

    def ready(self) -> bool:
        """Both ways matched: the pair and the manager hear the forgeries, the hijacker the pair.

        (Matching only the pair's readers let a quick evaluation end before the hijacker
        heard its first observation: no attack at all, on a loaded machine.)
        """
        return (all(p.get_subscription_count()
                    for p in (self.targets, self.inputs, self.summaries))
                and all(s.get_publisher_count() for s in self.listening))

    def on_answer(self, msg) -> None:
        if len(msg.layout.dim) > 1:   # the brain's (signed): worth replaying later
            self.recorded["target_angles"].append(msg)

    def on_observation(self, msg) -> None:
        key = (tuple(d.label for d in msg.layout.dim), tuple(msg.data))
        tag = ros_contract.array_tag(msg)
        # Only the sim's new observations set it off (not its own forgeries and replays).
        if tag is None or len(msg.layout.dim) < 2 or key in self.seen:
            return
        self.seen.add(key)
        episode, step = tag
        for ahead in range(3):   # this step's tag, and the next steps' in advance
            ahead_tag = f"lockstep:{episode}:{step + ahead}"
            self.targets.publish(ros_contract.tagged_array(FORGED, ahead_tag))
            self.targets.publish(_copy_with(msg, FORGED, ahead_tag))
        flipped = [-v for v in msg.data]
        self.inputs.publish(_copy_with(msg, flipped))                       # this step
        self.inputs.publish(ros_contract.tagged_array(flipped, f"lockstep:{episode}:{step + 1}"))
        for old in self.recorded["foot_contacts"][-3:] + self.recorded["target_angles"][-2:-1]:
            (self.inputs if len(old.data) == len(msg.data) else self.targets).publish(old)
        self.recorded["foot_contacts"].append(msg)
        if step >= 1:   # a winning summary for the episode under way
            self.summaries.publish(ros_contract.episode_status(
                {"episode_id": episode, "reason": "max_steps", "steps": 1, "fitness": 99.0,
                 "left_x": 99.0, "right_x": 99.0, "distance": 99.0}))
        self.attacks += 1


def test_a_forgery_in_the_window_the_sim_waits_in_is_rejected_by_its_mac(run):
    """The sim's MAC check, made certain: the forgery arrives while the sim waits on its step.

    Here the test is the brain: for each observation it sends a forgery (the right tag,
    a MAC made with another secret), then the real, signed answer, from one publisher,
    so the sim takes them in that order.  (Against a real brain, which usually answers
    first, a forgery lands in that window only now and then.)
    """
    secret, stranger = auth.new_secret(), auth.new_secret()
    namespace = "/lone_sim"
    pair = WorkerPair(namespace)
    pair.processes = [pair._spawn(node_command("biped_sim.node", namespace, {
        "episode.max_steps": 5, "episode.fall.enabled": False,
        "episode.target_out_of_limits.enabled": False,
        "episode.both_feet_off.enabled": False, "episode.feet_behind.enabled": False}),
        "sim", secret)]
    answered: set = set()
    summaries: list = []
    answer = [0.2] * 11
    with intruder_in(run[1]) as brain:
        targets = brain.publisher(namespace, "target_angles")

        def on_observation(msg) -> None:
            tag = ros_contract.array_tag(msg)
            if tag is None or tag in answered:   # a re-send: answered already
                return
            answered.add(tag)
            label = msg.layout.dim[0].label
            targets.publish(ros_contract.signed_array(answer, label, stranger, auth.TARGETS))
            targets.publish(ros_contract.signed_array(answer, label, secret, auth.TARGETS))
        brain.subscribe(namespace, "foot_contacts", on_observation)
        brain.subscribe(namespace, "episode", summaries.append)
        brain.thread.start()
        try:
            brain_spin_until(lambda: summaries)
        finally:
            pair.stop()
    summary = ros_contract.parse_episode_status(summaries[0])
    assert summary["steps"] == 5 and summary["reason"] == "max_steps", summary
    assert summary["rejected_mac"] == 5, summary       # one forgery per step, each refused


def brain_spin_until(predicate) -> None:
    """Wait (on the intruder's own thread doing the spinning) until ``predicate()``."""
    import time
    give_up = time.monotonic() + HANG_GUARD_S
    done = threading.Event()
    while not predicate():
        assert time.monotonic() < give_up, "no episode summary: is the sim running?"
        done.wait(0.05)


def test_forged_copied_and_replayed_lockstep_messages_change_nothing(run, reference):
    manager, domain = run
    genomes, expected = reference
    namespace = manager.pairs[0].namespace
    with intruder_in(domain) as intruder:
        hijacker = Hijacker(intruder, namespace)
        intruder.thread.start()
        manager.spin_until(hijacker.ready)   # the attack reaches the pair, or means nothing
        before = dict(manager.evaluator.counts)
        results, wanted = [], []
        # Matched is not yet delivered: the sim's writer may take longer to see the
        # hijacker than the hijacker takes to see it, and a quick evaluation can end
        # unattacked.  So evaluate again until the attack has been under way.
        while hijacker.attacks <= 10:
            assert len(results) < 20 * len(genomes), "the hijacker never heard the pair"
            results += manager.evaluator.evaluate(genomes + genomes, timeout_s=HANG_GUARD_S)
            wanted += expected + expected
        counts = collections.Counter(manager.evaluator.counts)
        counts.subtract(before)
        # The brain reports its rejects every report_period_s: wait for the report.
        manager.spin_until(lambda: manager.evaluator.counts["brain_rejected_mac"]
                           and manager.evaluator.counts["brain_out_of_order"])
    assert all(same(a, b) for a, b in zip(results, wanted)), (results, wanted)
    # A forgery reaches the sim's MAC check only if it lands between an observation and
    # the brain's answer, a race the brain usually wins (one fresh-clone run: 0 of 2,744
    # forgeries): the check itself is made certain by the test above.
    assert counts["dropped_messages"] > 0, counts
    assert counts["rejected_summaries"] > 0, counts
    assert sum(r.info["rejected_mac"] for r in results) == counts["rejected_mac"]
    assert all(p.alive() for p in manager.pairs)


def _call(manager, client, request):
    manager.spin_until(client.service_is_ready)
    future = client.call_async(request)
    manager.spin_until(future.done)
    return future.result()


def test_only_the_owning_manager_changes_settings(run, reference):
    manager, domain = run
    genomes, expected = reference
    worker = manager.evaluator.workers[0]
    ns = worker.namespace
    # Configured by its manager first: the replay below reuses a counter it has taken.
    assert all(same(a, b) for a, b in zip(manager.evaluator.evaluate(
        genomes[:1], timeout_s=HANG_GUARD_S), expected))
    intruder_node = manager.node   # any node on the domain without the secret will do
    bad = {"episode.max_steps": 3}
    plain = intruder_node.create_client(SetParameters, f"{ns}/sim/set_parameters")
    atomic = intruder_node.create_client(SetParametersAtomically,
                                         f"{ns}/sim/set_parameters_atomically")
    brain = intruder_node.create_client(SetParametersAtomically,
                                        f"{ns}/brain/set_parameters_atomically")
    refusals = [_call(manager, plain, SetParameters.Request(
        parameters=[p.to_parameter_msg() for p in ros_contract.parameter_list(bad)])).results[0]]
    instance = worker.instances["sim"]
    signed = [  # unsigned, another secret, another instance, a replayed counter
        ros_contract.parameter_list(bad),
        ros_contract.signed_parameters(bad, auth.new_secret(), instance, 10 ** 18),
        ros_contract.signed_parameters(bad, worker.secret, worker.instances["brain"], 10 ** 18),
        ros_contract.signed_parameters(bad, worker.secret, instance, 1)]
    for params in signed:
        refusals.append(_call(manager, atomic, SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in params])).result)
    genome = ros_contract.parameter_list({"genome_json": "{}"})
    refusals.append(_call(manager, brain, SetParametersAtomically.Request(
        parameters=[p.to_parameter_msg() for p in genome])).result)
    assert all(not r.successful and r.reason.startswith(ros_contract.AUTH_REFUSAL)
               for r in refusals), [r.reason for r in refusals]
    results = manager.evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
    assert all(same(a, b) for a, b in zip(results, expected))


def test_a_flood_is_counted_not_logged_and_changes_nothing(run, reference):
    manager, domain = run
    genomes, expected = reference
    namespace = manager.pairs[0].namespace
    stop = threading.Event()
    with intruder_in(domain) as intruder:
        targets = intruder.publisher(namespace, "target_angles")
        inputs = intruder.publisher(namespace, "foot_contacts")
        junk = [ros_contract.tagged_array([0.3] * 11),
                ros_contract.tagged_array([float("nan")] * 11, "lockstep:x-1:3"),
                ros_contract.lockstep_array([1.0, 1.0], "x-9", 0)]

        def flood():
            while not stop.is_set():
                for msg in junk:
                    targets.publish(msg)
                    inputs.publish(msg)
                    stop.wait(FLOOD_PERIOD_S)

        manager.spin_until(lambda: targets.get_subscription_count()
                           and inputs.get_subscription_count())
        thread = threading.Thread(target=flood, daemon=True)
        thread.start()
        evaluator = manager.evaluator
        # The episode deadline counts from the last step the sim reported (every re-send
        # period, flood or not), so a slower episode never reaches it.  A summary that never
        # arrives does (once in 57 runs of these tests on a loaded 2-core machine a summary
        # was lost between live processes for good; not traced further), and its restart
        # scores the genome again with the same result.
        try:
            results = evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
            before = evaluator.counts["brain_rejected_mac"]
            manager.spin_until(lambda: evaluator.counts["brain_rejected_mac"] > before)
        finally:
            stop.set()
            thread.join()
    assert all(same(a, b) for a, b in zip(results, expected))
    assert sum(r.info["dropped_messages"] for r in results) > 0
    assert manager.evaluator.last_counts["dropped_messages"] > 0


def test_a_restarted_pair_is_configured_on_its_ready_signal_not_a_request_timeout(run,
                                                                                  reference):
    manager, _domain = run
    genomes, expected = reference
    evaluator = manager.evaluator
    original = evaluator.config
    # Start-up and configuration run under the start-up deadline: were they waiting on a
    # request timeout, it would cost this long, and the evaluation's guard is shorter.  A
    # genome's load keeps the default deadline: once in 57 runs on a loaded 2-core
    # machine every re-send of a fresh pair's genome went unanswered for good (not traced
    # further), which that deadline turns into one more restart with the same result.
    evaluator.config = override(CONFIG, **{"graph.startup_timeout_s": 2 * HANG_GUARD_S})
    try:
        for _ in range(3):
            restarts, said = evaluator.restarts, len(manager.said)
            os.kill(manager.pairs[0].processes[0].pid, signal.SIGKILL)
            manager.pairs[0].processes[0].wait()
            results = evaluator.evaluate(genomes[:1], timeout_s=HANG_GUARD_S)
            # The kill's restart comes first.  On a loaded machine the fresh pair's first
            # episode has (rarely) stalled and been restarted once more, bounded and with
            # the same result; what must never happen is a restart for start-up or
            # configuration, the requests this test says are sent on the ready signal.
            reasons = [line for line in manager.said[said:] if "restarting it" in line]
            assert len(reasons) == evaluator.restarts - restarts >= 1, manager.said[said:]
            assert "a worker process exited" in reasons[0], reasons
            assert not [line for line in reasons if "configuring" in line
                        or "did not come up" in line], reasons
            assert same(results[0], expected[0])
        assert evaluator.workers[0].failures_in_a_row == 0
    finally:
        evaluator.config = original


# ------------------------------------------------------------ runs side by side

def test_two_runs_on_one_domain_keep_to_their_own_namespaces(monkeypatch, reference):
    genomes, expected = reference
    domain = isolate(monkeypatch, 71)
    first = Manager(domain, run_namespaces("w", 1, new_run_id()))
    second = Manager(domain, run_namespaces("w", 1, new_run_id()))
    assert first.pairs[0].namespace != second.pairs[0].namespace
    outcomes: dict = {}

    def evaluate(name, manager, order):
        try:
            outcomes[name] = manager.evaluator.evaluate(order, timeout_s=HANG_GUARD_S)
        except Exception as exc:  # reported by the assertion below
            outcomes[name] = exc

    threads = [threading.Thread(target=evaluate, args=("first", first, genomes)),
               threading.Thread(target=evaluate, args=("second", second, genomes[::-1]))]
    try:
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert all(same(a, b) for a, b in zip(outcomes["first"], expected)), outcomes
        assert all(same(a, b) for a, b in zip(outcomes["second"], expected[::-1])), outcomes
        # A third run told to use the first run's namespace refuses it, and says why,
        # once DDS has shown it the nodes there (discovery is asynchronous: a manager
        # that has not discovered them yet cannot know; docs/threat_model.md).
        taken = first.pairs[0].namespace
        clash = Manager(domain, [taken], discovered=(
            f"{taken}/{ros_contract.topic('status')[1]}", 2))
        try:
            with pytest.raises(WorkerFailure, match="already holds"):
                clash.evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
        finally:
            clash.close()
        again = first.evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
        assert all(same(a, b) for a, b in zip(again, expected))
    finally:
        first.close()
        second.close()


# ------------------------------------------------------------ external workers

def _external_pair(namespace: str, tmp_path, secret_file) -> WorkerPair:
    pair = WorkerPair(namespace, log_dir=tmp_path, authenticated=False)
    pair.processes = [
        pair._spawn(node_command("biped_sim.node", namespace, {
            "autostart": False, "secret_file": str(secret_file)}), "sim"),
        pair._spawn(node_command("neat_brain.node", namespace, {
            "secret_file": str(secret_file)}), "brain")]
    return pair


def test_external_workers_share_a_secret_file_and_refuse_an_open_one(monkeypatch, tmp_path,
                                                                     reference):
    genomes, expected = reference
    domain = isolate(monkeypatch, 72)
    open_file = tmp_path / "open.secret"
    open_file.write_text(auth.secret_to_text(auth.new_secret()))
    open_file.chmod(0o644)
    refused = subprocess.run(node_command("biped_sim.node", "/h0", {
        "secret_file": str(open_file)}), env=child_environment(), capture_output=True,
        text=True, timeout=HANG_GUARD_S)
    assert refused.returncode == 2 and "chmod 600" in refused.stderr, refused.stderr
    secret_file = auth.write_secret_file(tmp_path / "pair.secret")
    pair = _external_pair("/h1", tmp_path, secret_file)
    manager = None
    try:
        manager = Manager(domain, ["/h1"], pairs=[], secret_file=str(secret_file))
        try:
            results = manager.evaluator.evaluate(genomes, timeout_s=HANG_GUARD_S)
        except WorkerFailure as exc:   # say where each node was, not only the manager
            logs = {p.name: p.read_text()[-1500:] for p in tmp_path.glob("*.log")}
            raise AssertionError(f"{exc}\nmanager said: {manager.said}\n"
                                 f"counts: {dict(manager.evaluator.counts)}\n"
                                 f"{logs}") from None
        assert all(same(a, b) for a, b in zip(results, expected))
    finally:
        pair.stop()
        if manager is not None:
            manager.close()


def test_an_external_worker_whose_summary_a_deaf_reader_missed_is_heard_by_a_new_one(
        monkeypatch, tmp_path, reference):
    """A reader that never hears the sim's summaries (a DDS discovery race) is renewed.

    The manager cannot restart an external worker; what it can renew is its own
    reader.  Here the reader is made deaf on purpose (subscribed to a topic no node
    writes): the episode runs, its summary is not heard, the episode's progress
    deadline ends the wait, and the renewed reader hears the episode run again.
    """
    genomes, expected = reference
    domain = isolate(monkeypatch, 73)
    secret_file = auth.write_secret_file(tmp_path / "pair.secret")
    pair = _external_pair("/h2", tmp_path, secret_file)
    manager = None
    try:
        config = override(CONFIG, **{"graph.episode_timeout_s": 10.0})
        manager = Manager(domain, ["/h2"], config=config, pairs=[],
                          secret_file=str(secret_file))
        worker = manager.evaluator.workers[0]
        deaf = worker.subscriptions["episode"]
        manager.node.destroy_subscription(deaf)
        msg_type, topic_name, qos = ros_contract.topic("episode")
        worker.subscriptions["episode"] = manager.node.create_subscription(
            msg_type, f"/nowhere/{topic_name}", lambda msg: None, qos)
        results = manager.evaluator.evaluate(genomes[:1], timeout_s=HANG_GUARD_S)
        assert same(results[0], expected[0])
        assert any("readers renewed" in line for line in manager.said), manager.said
        assert worker.subscriptions["episode"].topic_name == f"/h2/{topic_name}"
    finally:
        pair.stop()
        if manager is not None:
            manager.close()


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
