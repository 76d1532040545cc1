"""The `evolve` command end to end: graph vs in-process, resume, Ctrl-C, deploy.

These run the real command as a child process (the way a user types it), on a
tiny population and short episodes, each in its own ROS domain.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from graph_helpers import as_at_a_terminal, children_of, domain_for, is_running

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--population", "12", "--max-steps", "240", "--workers", "2", "--no-render", "--quiet"]


def evolve(tmp_path, *args, domain_offset=10, timeout=240, check=True):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(domain_offset)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(tmp_path), *args]
    done = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    if check:
        assert done.returncode == 0, done.stdout + done.stderr
    return done


def fitness_rows(run_dir: Path) -> list[tuple]:
    rows = [json.loads(line) for line in (run_dir / "stats.jsonl").read_text().splitlines()]
    return [(r["generation"], r["best_fitness"], r["mean_fitness"], r["std_fitness"],
             r["num_species"], r["species_sizes"], r["termination_reasons"]) for r in rows]


@pytest.fixture(scope="module")
def graph_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    evolve(out, *TINY, "--generations", "4", "--name", "graph", domain_offset=11)
    return out / "graph"


def test_graph_run_writes_a_complete_run_directory(graph_run):
    for name in ("config.yaml", "stats.jsonl", "stats.csv", "champion.json"):
        assert (graph_run / name).is_file(), name
    # gen-0000 is written before generation 0 is evaluated: a run stopped in it resumes.
    assert sorted(p.name for p in (graph_run / "checkpoints").iterdir()) == [
        f"gen-{g:04d}.json" for g in range(0, 5)]
    assert len(list((graph_run / "champions").glob("gen-*.json"))) == 4
    champion = json.loads((graph_run / "champion.json").read_text())
    assert champion["output_map"]["lower"] and champion["metadata"]["sim_settings"]["episode"]


def test_graph_and_in_process_backends_give_bit_identical_runs(graph_run, tmp_path):
    evolve(tmp_path, *TINY, "--generations", "4", "--name", "inproc", "--backend", "inprocess")
    assert fitness_rows(tmp_path / "inproc") == fitness_rows(graph_run)
    assert (tmp_path / "inproc" / "champion.json").read_text() == \
        (graph_run / "champion.json").read_text()


def test_experiment_3_settings_run_the_same_through_the_graph(tmp_path):
    """Extra inputs, gait fitness with a speed cap, the stalled rule, contact sensing."""
    args = ["--config", "walker_long", "--population", "12", "--max-steps", "700",
            "--workers", "2", "--no-render", "--quiet", "--generations", "2"]
    sensing = ["--ros-args", "-p", "sim.contact_sensing:=control_step"]
    evolve(tmp_path, *args, "--name", "graph", *sensing, domain_offset=15)
    evolve(tmp_path, *args, "--name", "inproc", "--backend", "inprocess", *sensing)
    rows = fitness_rows(tmp_path / "graph")
    assert rows == fitness_rows(tmp_path / "inproc")
    assert "control_step" in (tmp_path / "graph" / "config.yaml").read_text()


def test_novelty_search_runs_the_same_through_the_graph(tmp_path):
    """The behaviour crosses the sim's summary exactly: novelty, archive and runs agree."""
    config = tmp_path / "novelty.yaml"
    config.write_text("neat:\n  selection: blend\n  novelty_archive_threshold: 0.2\n"
                      "  initial_population: random\n  weight_init_stdev: 0.3\n"
                      "fitness:\n  behaviour_seconds: 4\n")
    args = ["--config", str(config), *TINY, "--generations", "3"]
    evolve(tmp_path, *args, "--name", "graph", domain_offset=16)
    evolve(tmp_path, *args, "--name", "inproc", "--backend", "inprocess")
    novelty = [[(r["novelty_max"], r["novelty_mean"], r["archive_size"], r["archive_threshold"])
                for r in map(json.loads, (tmp_path / name / "stats.jsonl").read_text()
                             .splitlines())] for name in ("graph", "inproc")]
    assert novelty[0] == novelty[1] and novelty[0][-1][2] > 0
    assert fitness_rows(tmp_path / "graph") == fitness_rows(tmp_path / "inproc")


def test_resume_continues_exactly_as_if_uninterrupted(graph_run, tmp_path):
    evolve(tmp_path, *TINY, "--generations", "2", "--name", "split", "--backend", "inprocess")
    evolve(tmp_path, "--resume", str(tmp_path / "split"), "--generations", "4", "--workers", "2",
           "--no-render", "--quiet", "--backend", "inprocess")
    assert fitness_rows(tmp_path / "split") == fitness_rows(graph_run)


def test_ctrl_c_stops_children_and_leaves_a_resumable_checkpoint(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(12)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(tmp_path),
           *TINY, "--generations", "200", "--name", "stopped"]
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=as_at_a_terminal)
    checkpoints = tmp_path / "stopped" / "checkpoints"
    deadline = time.monotonic() + 120
    while not (checkpoints.exists() and len(list(checkpoints.iterdir())) >= 2):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()
        time.sleep(0.2)
    workers = children_of(proc.pid)
    assert len(workers) == 2, workers  # 2 pair processes (sim + brain composed)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, output
    assert "--resume" in output
    deadline = time.monotonic() + 30   # stopped before evolve exits: only the reaping may lag
    while [pid for pid in workers if os.path.exists(f"/proc/{pid}")]:
        assert time.monotonic() < deadline, "children left"
        time.sleep(0.2)
    done = sorted(p.name for p in checkpoints.iterdir())
    # Every checkpoint on disk is complete JSON, and resume picks up after the last.
    for name in done:
        json.loads((checkpoints / name).read_text())
    last = int(done[-1][4:8])
    evolve(tmp_path, "--resume", str(tmp_path / "stopped"), "--generations", str(last + 1),
           "--workers", "2", "--no-render", "--quiet", domain_offset=12)
    rows = fitness_rows(tmp_path / "stopped")
    assert [r[0] for r in rows] == list(range(last + 1))


def test_kill_9_of_evolve_takes_its_pairs_with_it(tmp_path):
    """Pairs die with their manager (PR_SET_PDEATHSIG, set between fork and exec)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(12)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(tmp_path),
           *TINY, "--generations", "200", "--name", "killed"]
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    checkpoints = tmp_path / "killed" / "checkpoints"
    deadline = time.monotonic() + 120
    while not (checkpoints.exists() and (checkpoints / "gen-0001.json").exists()):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()
        time.sleep(0.2)
    pairs = children_of(proc.pid)
    assert len(pairs) == 2, pairs
    proc.kill()
    proc.communicate(timeout=60)
    deadline = time.monotonic() + 30   # the kernel's signal, then their exit
    while [pid for pid in pairs if is_running(pid)]:
        assert time.monotonic() < deadline, "a pair outlived its manager"
        time.sleep(0.2)


def test_ctrl_c_is_the_commands_own_not_rclpys():
    """Keep Python's Ctrl-C: rclpy's handler shuts the context down before it lands.

    The manager's clean-up then failed on the dead context, and Ctrl-C read as
    "evaluation failed" (a full run under load): evolve and deploy keep Python's
    handler.
    """
    probe = "\n".join([
        "import os, signal, rclpy",
        "from rclpy.executors import SingleThreadedExecutor",
        "from rclpy.signals import SignalHandlerOptions, get_current_signal_handlers_options",
        "from msg_config import ros",
        "ros.init_for_command()",
        "print(get_current_signal_handlers_options() == SignalHandlerOptions.NO)",
        "node = rclpy.create_node('probe')",
        "executor = SingleThreadedExecutor()",
        "executor.add_node(node)",
        "try:",
        "    os.kill(os.getpid(), signal.SIGINT)",
        "    executor.spin_once(timeout_sec=5)",
        "except KeyboardInterrupt:",
        "    executor.spin_once(timeout_sec=0.01)  # clean-up still has its context",
        "    print(rclpy.ok())",
        "rclpy.shutdown()"])
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(domain_for(12)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    done = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                          text=True, timeout=120, preexec_fn=as_at_a_terminal)
    assert done.stdout.split() == ["True", "True"], done.stdout + done.stderr


def test_bad_config_is_refused_with_file_and_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("neat:\n  population_size: -3\n")
    done = evolve(tmp_path, "--config", str(bad), check=False)
    assert done.returncode == 2
    assert "bad.yaml" in done.stderr and "neat.population_size" in done.stderr
    bad.write_text("episode:\n  max_stepz: 10\n")
    done = evolve(tmp_path, "--config", str(bad), check=False)
    assert done.returncode == 2 and "episode.max_stepz" in done.stderr


def test_deploy_walks_the_champion_through_the_graph_with_its_recorded_distance(graph_run,
                                                                                tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(13)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    # deploy's own --timeout comes first: a hung episode then ends in deploy's diagnosis
    # (each node's last lines) and the nodes' logs kept in tmp_path/logs, shown below.
    done = subprocess.run([sys.executable, "-m", "evolution_manager.deploy", "--genome",
                           str(graph_run / "champion.json"), "--out", str(tmp_path),
                           "--render-steps", "30", "--timeout", "180"],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=400)
    kept = "".join(f"\n--- {log}\n{log.read_text()}" for log in (tmp_path / "logs").glob("*"))
    assert done.returncode == 0, done.stdout + done.stderr + kept
    assert "(identical)" in done.stdout, done.stdout
    assert (tmp_path / "walk.gif").stat().st_size > 1000


def test_external_workers_started_elsewhere_on_the_domain(graph_run, tmp_path, monkeypatch):
    """Pairs started by someone else (here: this test) on the same ROS domain."""
    from evolution_manager.workers import WorkerPair, stop_all
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_for(11)))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    pairs = [WorkerPair("/ext0", authenticated=False), WorkerPair("/ext1", authenticated=False)]
    try:
        for pair in pairs:
            pair.start()
        evolve(tmp_path, *TINY, "--generations", "4", "--name", "external",
               "--external-workers", "/ext0,/ext1", domain_offset=11)
        assert all(pair.alive() for pair in pairs), "evolve must not stop workers it did not start"
    finally:
        stop_all(pairs)
    assert fitness_rows(tmp_path / "external") == fitness_rows(graph_run)


def test_fitness_modes_score_the_same_summary_as_documented():
    from evolution_manager.biped_task import score_summary
    from evolution_manager.run_config import RunConfig, override
    summary = {"left_x": 0.9, "right_x": 1.2, "distance": 0.8, "steps": 5000, "gait_steps": 6}
    paper = RunConfig()
    assert score_summary(summary, paper) == 1.2
    assert score_summary({**summary, "left_x": -1.0, "right_x": -2.0}, paper) == 1e-6
    gait = override(paper, **{"fitness.mode": "gait"})
    # 6 steps cover 0.8 m fully (one per 0.5 m would be enough): 0.8 + 6 x 0.1 + half alive
    assert score_summary(summary, gait) == pytest.approx(0.8 + 0.1 * 6 + 1.0 * 0.5)
    hopper = {**summary, "distance": 10.0, "gait_steps": 4}   # 4 steps for 10 m: 20 % stepped
    assert score_summary(hopper, gait) == pytest.approx(10.0 * (0.2 + 0.8 * 0.2) + 0.4 + 0.5)
    assert score_summary({**summary, "distance": -3.0, "gait_steps": 0, "steps": 0}, gait) == 1e-6
    # A 1 m/s cap: 5000 steps at 60 Hz is 83.3 s, so 100 m counts as 83.3 m (fully stepped).
    capped = override(gait, **{"fitness.speed_cap": 1.0})
    runner = {**summary, "distance": 100.0, "gait_steps": 400}
    assert score_summary(runner, capped) == pytest.approx(5000 / 60 + 40.0 + 0.5)
    assert score_summary(summary, capped) == score_summary(summary, gait)   # under the cap


def test_make_deploy_replays_the_shipped_champion_identically(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(14)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    # deploy's own --timeout ends first, so a stall says where each node was.  The whole
    # 10,000-step episode at 960 Hz through the graph: about a minute of a quiet core.
    done = subprocess.run([sys.executable, "-m", "evolution_manager.deploy", "--no-render",
                           "--no-validate", "--timeout", "900"],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "(identical)" in done.stdout, done.stdout


def test_deploy_realtime_walks_the_champion_in_the_sims_realtime_mode():
    """`deploy --realtime`: the sim's wall-clock mode (walk.launch.py mode:=realtime)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(17)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))
    steps = 120   # 2 s of sim time, in 2 s of wall time
    done = subprocess.run([sys.executable, "-m", "evolution_manager.deploy", "--realtime",
                           "--max-steps", str(steps), "--no-render", "--no-validate"],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "through the graph in realtime mode" in done.stdout, done.stdout
    late = re.search(r"realtime: (\d+) of (\d+) steps took late targets", done.stdout)
    assert late and 0 < int(late[2]) <= steps and int(late[1]) <= int(late[2]), done.stdout
    assert "(identical)" not in done.stdout   # a realtime walk is no replay
    refused = subprocess.run([sys.executable, "-m", "evolution_manager.deploy", "--realtime",
                              "--bag", "somewhere"], env=env, cwd=ROOT, capture_output=True,
                             text=True, timeout=120)
    assert refused.returncode == 2 and "--bag records a lockstep episode" in refused.stderr


def test_ctrl_c_stops_the_in_process_backend_at_once(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(tmp_path),
           "--backend", "inprocess", "--population", "12", "--workers", "2", "--no-render",
           "--quiet", "--generations", "500", "--max-steps", "10000", "--name", "slow"]
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=as_at_a_terminal)
    checkpoints = tmp_path / "slow" / "checkpoints"
    deadline = time.monotonic() + 120
    # gen-0000 is on disk before the pool starts: wait for the pool's processes too.
    while not (checkpoints.exists() and any(checkpoints.iterdir()) and children_of(proc.pid)):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()
        time.sleep(0.2)
    pool = children_of(proc.pid)
    stopped = time.monotonic()
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, output
    assert time.monotonic() - stopped < 10, "Ctrl-C waited for the episodes in flight"
    deadline = time.monotonic() + 10  # the forkserver and resource tracker follow their parent
    while [pid for pid in pool if os.path.exists(f"/proc/{pid}")]:
        assert time.monotonic() < deadline, "pool processes left"
        time.sleep(0.2)


def test_ros_parameters_and_params_files_configure_the_manager(tmp_path):
    """Check preset < ROS parameters (-p, --params-file) < command-line flags; typos refused."""
    params = tmp_path / "params.yaml"
    params.write_text("evolution_manager:\n  ros__parameters:\n    run:\n      generations: 3\n"
                      "    neat:\n      population_size: 8\n")
    common = ["--backend", "inprocess", "--workers", "1", "--no-render", "--max-steps", "60"]
    done = evolve(tmp_path, *common, "--name", "a", "--ros-args", "--params-file", str(params))
    assert "population 8, 3 generations" in done.stdout
    done = evolve(tmp_path, *common, "--name", "b", "--generations", "2", "--ros-args",
                  "--params-file", str(params), "-p", "seed:=7")
    assert "population 8, 2 generations" in done.stdout and "seed 7" in done.stdout
    done = evolve(tmp_path, *common, "--name", "c", "--ros-args", "-p", "run.generatons:=2",
                  check=False)
    assert done.returncode == 2 and "run.generatons" in done.stderr


def test_init_from_starts_a_new_stage_from_another_runs_population(graph_run, tmp_path):
    inproc = [*TINY, "--backend", "inprocess"]
    evolve(tmp_path, *inproc, "--generations", "2", "--init-from", str(graph_run),
           "--seed", "7", "--name", "stage")
    stage = tmp_path / "stage"
    source = json.loads((graph_run / "checkpoints" / "gen-0004.json").read_text())
    start = json.loads((stage / "checkpoints" / "gen-0000.json").read_text())
    assert start["genomes"] == source["genomes"] and start["generation"] == 0
    assert start["seed"] == 7 and start["best_genome"] is None
    assert [r[0] for r in fitness_rows(stage)] == [0, 1]
    # A stage is an ordinary run: cut to its start and resumed, it ends the same.
    for name in ("gen-0001.json", "gen-0002.json"):
        (stage / "checkpoints" / name).unlink()
    full = fitness_rows(stage)
    evolve(tmp_path, "--resume", str(stage), "--workers", "2", "--quiet", "--no-render")
    assert fitness_rows(stage) == full
    # Curated, the stage counts the generations and time of the stage before it.
    from evolution_manager.results import curate
    row, = curate([stage], tmp_path / "results", render_steps=60)
    assert row["generations"] == "4+2" and row["seed"] == 7
    # The paper's fitness is the distance, and the replay is exact.
    assert row["distance_m"] == json.loads((stage / "champion.json").read_text())["fitness"]
    assert (tmp_path / "results" / "seed7" / "stage1" / "stats.jsonl").read_text() == \
        (graph_run / "stats.jsonl").read_text()
    assert "| 4+2 |" in (tmp_path / "results" / "table.md").read_text()
    # It is judged (the validity report beside it) and names its physics.
    assert row["physics"] == "v2" and isinstance(row["valid"], bool)
    report = (tmp_path / "results" / "seed7" / "validate.txt").read_text()
    assert report.splitlines()[-1] == "physically valid: " + (
        "yes" if row["valid"] else f"no ({', '.join(row['failed'])})")
    assert (tmp_path / "results" / "table.md").read_text().startswith("Physics v2")
    # A population bred for other inputs is refused before anything is written.
    done = evolve(tmp_path, *inproc, "--init-from", str(graph_run), "--name", "wrong",
                  "--config", "walker", check=False)
    assert done.returncode == 2 and "run.init_from" in done.stderr and "4 inputs" in done.stderr
    assert not (tmp_path / "wrong").exists()
