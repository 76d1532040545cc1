"""The ROS user's path: `ros2 run biped_sim sim`, `ros2 run neat_brain brain`, `ros2 param`.

Real sim and brain processes (as `ros2 run` starts them) in an isolated ROS
domain, talked to through their services and topics the way the ros2 CLI
does; plus in-process nodes for what needs exact control over the messages
(dropped-message counts, realtime labels, the brain's one-time error).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.msg import ParameterType  # noqa: E402
from rcl_interfaces.srv import GetParameters, ListParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from biped_sim.config import SimConfig  # noqa: E402
from biped_sim.node import SimNode  # noqa: E402
from evolution_manager.biped_task import genome_payload  # noqa: E402
from evolution_manager.run_config import RunConfig  # noqa: E402
from evolution_manager.workers import (WorkerPair, sim_params_text,  # noqa: E402
                                       write_sim_params)
from graph_helpers import V1_WALKER, private_context, small_weight_genomes  # noqa: E402
from msg_config import ros as ros_contract  # noqa: E402
from neat_brain.controller import BrainController  # noqa: E402
from neat_brain.genome import load_genome  # noqa: E402
from neat_brain.node import BrainNode  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CHAMPION = ROOT / "neat_brain" / "champions" / "walker.json"
CHAMPION_PARAMS = ROOT / "neat_brain" / "champions" / "walker.params.yaml"
HANG_GUARD_S = 120.0  # only reached when something is broken; nothing waits on it otherwise


class Graph:
    """A test node in a private domain that starts node processes and waits on events."""

    def __init__(self, context, log_dir: Path):
        self.node = rclpy.create_node("ros_user_test", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.log_dir = log_dir
        self.pairs: list[WorkerPair] = []

    def start(self, module: str, namespace: str, role: str, *ros_args: str) -> WorkerPair:
        """Start `python -m module --ros-args -r __ns:=namespace ...` (info logs kept)."""
        pair = WorkerPair(namespace, log_dir=self.log_dir)
        cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={namespace}", *ros_args]
        pair.processes = [pair._spawn(cmd, role)]
        self.pairs.append(pair)
        return pair

    def log(self, namespace: str, role: str) -> str:
        path = self.log_dir / f"{namespace.strip('/')}-{role}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def spin_until(self, predicate) -> None:
        deadline = time.monotonic() + HANG_GUARD_S
        while not predicate():
            assert all(p.alive() for p in self.pairs), "a node process exited"
            assert time.monotonic() < deadline, "timed out waiting on the graph"
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, client, request):
        self.spin_until(client.service_is_ready)
        future = client.call_async(request)
        self.spin_until(future.done)
        return future.result()

    def collect(self, namespace: str, key: str) -> list:
        msg_type, name, qos = ros_contract.topic(key)
        got: list = []
        self.node.create_subscription(msg_type, f"{namespace}/{name}", got.append, qos)
        return got

    def stop(self) -> None:
        for pair in self.pairs:
            pair.stop()


@pytest.fixture
def graph(monkeypatch, tmp_path):
    with private_context(monkeypatch, 40) as context:
        graph = Graph(context, tmp_path)
        try:
            yield graph
        finally:
            graph.stop()
            graph.executor.shutdown()
            graph.node.destroy_node()


@pytest.fixture
def context(monkeypatch):
    """Give each test an rclpy context of its own in a private ROS domain."""
    with private_context(monkeypatch, 41) as ctx:
        yield ctx


class Recorder:
    """A stand-in logger: keeps what a node says, by severity."""

    def __init__(self):
        self.said: dict[str, list[str]] = {"info": [], "warning": [], "error": []}

    def __getattr__(self, level):
        return lambda text, **_kw: self.said.setdefault(level, []).append(text)


# ------------------------------------------------------------- ros2 param dump /sim

def test_every_sim_parameter_has_a_typed_value_as_ros2_param_dump_reads_them(graph):
    """`ros2 param dump /sim`: list_parameters, then get_parameters; none may be NOT_SET."""
    graph.start("biped_sim.node", "/dump", "sim", "-p", "autostart:=false")
    lister = graph.node.create_client(ListParameters, "/dump/sim/list_parameters")
    getter = graph.node.create_client(GetParameters, "/dump/sim/get_parameters")
    names = list(graph.call(lister, ListParameters.Request()).result.names)
    values = graph.call(getter, GetParameters.Request(names=names)).values
    assert len(values) == len(names) and "inputs.extra" in names
    unset = [n for n, v in zip(names, values) if v.type == ParameterType.PARAMETER_NOT_SET]
    assert not unset, f"parameters without a value (ros2 param dump prints {{}}): {unset}"
    by_name = dict(zip(names, values))
    extra = by_name["inputs.extra"]
    assert extra.type == ParameterType.PARAMETER_STRING_ARRAY
    assert list(extra.string_array_value) == []
    for name in ("sim.stature", "sim.body_mass"):
        assert by_name[name].type == ParameterType.PARAMETER_DOUBLE, name
        assert by_name[name].double_value == 0.0, name


def test_stature_and_body_mass_are_doubles_with_zero_for_the_models_own(context):
    sim = SimNode(context=context, parameter_overrides=[Parameter("autostart", value=False)])
    try:
        for name in ("sim.stature", "sim.body_mass"):
            parameter = sim.get_parameter(name)
            assert parameter.type_ == Parameter.Type.DOUBLE and parameter.value == 0.0, name
            assert "0.0 = unset" in sim.describe_parameter(name).description, name
        assert (sim.sections["sim"].stature, sim.sections["sim"].body_mass) == (None, None)
        results = sim.set_parameters([Parameter("sim.stature", value=1.8),
                                      Parameter("sim.body_mass", value=60.0)])
        assert all(r.successful for r in results)
        sim.start_episode()
        assert (sim.sections["sim"].stature, sim.sections["sim"].body_mass) == (1.8, 60.0)
        for wrong in ("1.8", -1.0):
            assert not sim.set_parameters([Parameter("sim.stature", value=wrong)])[0].successful
        assert sim.set_parameters([Parameter("sim.stature", value=0.0)])[0].successful
        sim.start_episode()
        assert sim.sections["sim"].stature is None
    finally:
        sim.destroy_node()
    # The way the manager pushes settings: None goes out as 0.0 and comes back as None.
    for config in (SimConfig(), SimConfig(stature=1.8, body_mass=60.0)):
        params = ros_contract.section_to_parameters(config, "sim")
        assert ros_contract.section_from_parameters(SimConfig, "sim", params) == config
    assert ros_contract.section_to_parameters(SimConfig(), "sim")["sim.stature"] == 0.0


# ----------------------------------------------------------- the shipped champion

def test_the_shipped_params_file_is_the_champions_sim_settings():
    """Regenerate with `python -m evolution_manager.deploy --write-params`."""
    assert CHAMPION_PARAMS.read_text() == sim_params_text(CHAMPION)


def test_the_champion_walks_on_a_sim_started_with_its_params_file(graph):
    """What the README's commands do: an episode at start-up, run by the brain, logged."""
    ns = "/champ"
    inputs = graph.collect(ns, "foot_contacts")
    targets = graph.collect(ns, "target_angles")
    summaries = graph.collect(ns, "episode")
    graph.start("biped_sim.node", ns, "sim", "--params-file", str(CHAMPION_PARAMS),
                "-p", "episode.max_steps:=30")
    # No reset call: the sim starts an episode at start-up and re-sends step 0
    # until a brain answers; once this node hears it, it hears every step.
    graph.spin_until(lambda: inputs)
    graph.start("neat_brain.node", ns, "brain", "-p", f"genome_file:={CHAMPION}")
    graph.spin_until(lambda: summaries)
    summary = ros_contract.parse_episode_status(summaries[0])
    episode = summary["episode_id"]
    assert (summary["reason"], summary["steps"]) == ("max_steps", 30)
    graph.spin_until(lambda: any(m.layout.dim[0].label.endswith(":29") for m in inputs))
    labels = {m.layout.dim[0].label for m in inputs}
    # (a slow reader may miss steps in between: keep-last history, like any subscriber)
    steps = {f"lockstep:{episode}:{k}" for k in range(30)}
    # what the sim sends: the genome's inputs less those its frame computes (a phase clock)
    sensed = BrainController.from_genome(load_genome(CHAMPION)).sensor_inputs
    assert all(len(m.data) == sensed for m in inputs)
    assert {f"lockstep:{episode}:0", f"lockstep:{episode}:29"} <= labels <= steps
    assert {m.layout.dim[0].label for m in targets} <= steps
    ended = f"episode {episode} ended by max_steps after 30 steps"
    graph.spin_until(lambda: ended in graph.log(ns, "sim"))
    graph.stop()
    sim_log, brain_log = graph.log(ns, "sim"), graph.log(ns, "brain")
    assert f"episode {episode} started at start-up" in sim_log, sim_log
    assert "call biped/reset for another" in sim_log
    assert " inputs (" not in brain_log and "malformed" not in brain_log, brain_log


@pytest.fixture
def four_input_champion(tmp_path) -> tuple[Path, Path]:
    """(genome file, its params file): a champion that a plain sim cannot feed."""
    genome_file = tmp_path / "walker4.json"
    genome_file.write_text(V1_WALKER.read_text())
    params = write_sim_params(genome_file)
    return genome_file, params


def test_a_plain_sim_gets_one_clear_error_from_the_champions_brain(graph, four_input_champion):
    champion, champion_params = four_input_champion
    ns = "/plain"
    graph.start("biped_sim.node", ns, "sim", "-p", "episode.max_steps:=30")
    graph.start("neat_brain.node", ns, "brain", "-p", f"genome_file:={champion}")
    graph.spin_until(lambda: "needs 4 inputs" in graph.log(ns, "brain"))
    brain_log = graph.log(ns, "brain")
    assert "torso_pitch, torso_pitch_velocity" in brain_log
    assert f"ros2 run biped_sim sim --ros-args --params-file {champion_params}" in brain_log
    assert "malformed" not in brain_log


def test_the_brain_says_a_wrong_input_count_once_per_genome(context, monkeypatch,
                                                            four_input_champion):
    champion, champion_params = four_input_champion
    brain = BrainNode(context=context,
                      parameter_overrides=[Parameter("genome_file", value=str(champion))])
    try:
        logger, answers = Recorder(), []
        monkeypatch.setattr(brain, "get_logger", lambda: logger)
        monkeypatch.setattr(brain.pub_targets, "publish", answers.append)
        for step in (0, 0, 0, 1, 2):   # the sim re-sends, then a stray sim steps on
            brain._on_inputs(ros_contract.lockstep_array([1.0, -1.0], "e-1", step))
        assert len(logger.said["error"]) == 1 and not logger.said["warning"]
        assert str(champion_params) in logger.said["error"][0]
        assert not answers
        brain.set_parameters([Parameter("genome_file", value=str(champion))])  # a new genome
        brain._on_inputs(ros_contract.lockstep_array([1.0, -1.0], "e-2", 0))
        assert len(logger.said["error"]) == 2
    finally:
        brain.destroy_node()


# ---------------------------------------------------------------- episode summaries

def test_dropped_messages_are_counted_per_episode(context, monkeypatch):
    sim = SimNode(context=context, parameter_overrides=[
        Parameter("autostart", value=False), Parameter("episode.max_steps", value=3)])
    try:
        summaries = []
        monkeypatch.setattr(sim.pub_episode, "publish", lambda m: summaries.append(
            ros_contract.parse_episode_status(m)))
        stand = list(sim.runner.standing_pose)
        for strays in (3, 1):
            episode = sim.start_episode()
            for _ in range(strays):   # untagged: dropped
                sim._on_targets(ros_contract.tagged_array(stand))
            while sim.active:
                sim._on_targets(ros_contract.lockstep_array(stand, episode, sim.pending_obs.step))
        assert [s["reason"] for s in summaries] == ["max_steps", "max_steps"]
        assert [s["dropped_messages"] for s in summaries] == [3, 1]
    finally:
        sim.destroy_node()


def test_lockstep_resends_only_a_stalled_observation_and_says_so_once(context, monkeypatch):
    from biped_sim.node import RESENDS_BEFORE_WARNING
    sim = SimNode(context=context, parameter_overrides=[Parameter("autostart", value=False)])
    try:
        sent, said = [], Recorder()
        monkeypatch.setattr(sim.pub_inputs, "publish", sent.append)
        monkeypatch.setattr(sim, "get_logger", lambda: said)
        episode = sim.start_episode()
        assert len(sent) == 1
        sim._resend_pending()          # the step was taken since the last tick: no re-send
        assert len(sent) == 1
        sim._resend_pending()          # a whole period unanswered: re-sent, the same tag
        assert len(sent) == 2 and ros_contract.array_tag(sent[-1]) == (episode, 0)
        stand = list(sim.runner.standing_pose)
        sim._on_targets(ros_contract.lockstep_array(stand, episode, 0))   # answered
        assert len(sent) == 3
        sim._resend_pending()          # progress since the last tick: nothing re-sent
        assert len(sent) == 3
        for _ in range(RESENDS_BEFORE_WARNING + 5):
            sim._resend_pending()
        waits = [t for t in said.said["warning"] if "has waited at step 1" in t]
        assert len(waits) == 1 and "biped/target_angles" in waits[0]
        assert len(sent) == 3 + RESENDS_BEFORE_WARNING + 5
    finally:
        sim.destroy_node()


# ------------------------------------------------------------------------- realtime

def test_realtime_observations_carry_realtime_labels_and_the_brain_answers_each(context,
                                                                                monkeypatch):
    sim = SimNode(context=context, parameter_overrides=[
        Parameter("autostart", value=False), Parameter("mode", value="realtime")])
    genome = small_weight_genomes(1, hidden=True)[0]
    brain = BrainNode(context=context, parameter_overrides=[
        Parameter("genome_json", value=json.dumps(genome_payload(genome, RunConfig())))])
    try:
        observations, answers, resets = [], [], []
        monkeypatch.setattr(sim.pub_inputs, "publish", observations.append)
        monkeypatch.setattr(brain.pub_targets, "publish", answers.append)
        reset = brain.controller.reset
        monkeypatch.setattr(brain.controller, "reset", lambda: (resets.append(1), reset()))
        first = sim.start_episode()
        for _ in range(3):
            sim._realtime_tick()
        second = sim.start_episode()
        sim._realtime_tick()
        labels = [m.layout.dim[0].label for m in observations]
        assert labels == ([f"realtime:{first}:{k}" for k in range(4)]
                          + [f"realtime:{second}:{k}" for k in range(2)])
        assert all(ros_contract.array_tag(m) is None for m in observations), "lockstep tags"
        for msg in observations:
            brain._on_inputs(msg)
        assert [m.layout.dim[0].label for m in answers] == labels
        assert all(len(m.data) == 11 for m in answers)
        assert len(resets) == 2, "the brain resets its network at each new episode"
    finally:
        brain.destroy_node()
        sim.destroy_node()


# ------------------------------------------------------------------------- --help

@pytest.mark.parametrize("package, node", [("biped_sim", "sim"), ("neat_brain", "brain")])
def test_a_nodes_help_names_it_as_ros2_run_does_and_starts_nothing(package, node, tmp_path):
    """`ros2 run biped_sim sim --help` used to start the node (rclpy ignores --help).

    The other executables are argparse commands: test_install.py runs their --help
    installed.  The file run here is the one installed as lib/<package>/<node>.
    """
    import os
    import subprocess

    from graph_helpers import domain_for
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(domain_for(42)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="OFF",
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    for flag in ("--help", "-h"):
        done = subprocess.run([str(ROOT / "scripts" / package / node), flag], env=env,
                              cwd=tmp_path, capture_output=True, text=True, timeout=HANG_GUARD_S)
        assert done.returncode == 0, done.stdout + done.stderr
        assert done.stdout.startswith(f"usage: {node} [-h] [--ros-args "), done.stdout[:200]
        assert f"ros2 run {package} {node} --ros-args" in done.stdout
        assert "pybullet build time" not in done.stdout + done.stderr
        assert not done.stderr, "no node started: nothing logged"
