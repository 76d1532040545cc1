"""Crashes at the wrong moment, full disks and power losses never cost a run (issue #13).

The kills are real: a child ``evolve`` is stopped by the writer's test hook
(msg_config.files, ``BIPED_PAUSE_BEFORE_RENAME``) right before it renames a
temporary file over the one it replaces, says so on stderr, and is killed with
SIGKILL at that moment; nothing waits on a sleep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from evolution_manager import evolve as evolve_module
from evolution_manager.run_config import load_run_config
from msg_config import files
from neat_brain.statistics import StatisticsWriter, StatsWarning, read_stats

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--backend", "inprocess", "--population", "8", "--max-steps", "60", "--workers", "1",
        "--no-render", "--quiet"]


def evolve(out: Path, *args, env=None, check=True):
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(out), *args]
    done = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=str(ROOT), **(env or {})),
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    if check:
        assert done.returncode == 0, done.stdout + done.stderr
    return done


def kill_before_rename(out: Path, name: str, *args) -> str:
    """Run evolve until it is about to rename a temporary over ``name``; SIGKILL it there."""
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(out), *args]
    env = dict(os.environ, PYTHONPATH=str(ROOT), **{files.PAUSE_BEFORE_RENAME_ENV: name})
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    seen = []
    try:
        for line in proc.stderr:          # blocks until the child writes: the event
            seen.append(line)
            if line.startswith(files.PAUSED_LINE):
                proc.send_signal(signal.SIGKILL)
                break
        else:
            pytest.fail(f"evolve never paused before renaming {name}: {''.join(seen)}")
    finally:
        proc.kill()
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    return line


def stats_rows(run: Path) -> list[tuple]:
    return [(r["generation"], r["best_fitness"], r["mean_fitness"], r["species_sizes"])
            for r in read_stats(run)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Run 3 generations uninterrupted: what every interrupted run must end equal to."""
    out = tmp_path_factory.mktemp("ref")
    evolve(out, *TINY, "--generations", "3", "--name", "ref")
    return out / "ref"


def two_generations(tmp_path: Path, name: str = "run") -> Path:
    evolve(tmp_path, *TINY, "--generations", "2", "--name", name)
    return tmp_path / name


# ------------------------------------------------------------- item 3: config.yaml

def test_kill_during_the_resume_rewrite_of_config_yaml_leaves_the_old_one(tmp_path, reference):
    run = two_generations(tmp_path)
    before = (run / "config.yaml").read_text()
    line = kill_before_rename(tmp_path, "config.yaml", "--resume", str(run),
                              "--generations", "3", "--workers", "1", "--quiet", "--no-render")
    assert line.strip().endswith("config.yaml")
    assert (run / "config.yaml").read_text() == before
    assert list(run.glob(".config.yaml.*.tmp")), "the killed writer's temporary file"
    # The next resume removes the leftover and continues as if nothing happened.
    evolve(tmp_path, "--resume", str(run), "--generations", "3", "--workers", "1", "--quiet",
           "--no-render")
    assert not list(run.glob(".*.tmp"))
    assert stats_rows(run) == stats_rows(reference)


def test_empty_config_yaml_is_refused_not_read_as_the_defaults(tmp_path):
    run = two_generations(tmp_path)
    (run / "config.yaml").write_text("")
    done = evolve(tmp_path, "--resume", str(run), "--generations", "3", check=False)
    assert done.returncode == 2 and "config.yaml" in done.stderr and "empty" in done.stderr
    assert (run / "config.yaml").read_text() == ""       # not overwritten with the defaults
    assert "Traceback" not in done.stderr


def test_a_checkpoint_refuses_another_config_and_pre_hash_ones_resume(tmp_path, reference):
    run = two_generations(tmp_path)
    original = (run / "config.yaml").read_text()
    assert "config_hash" in json.loads((run / "checkpoints" / "gen-0002.json").read_text())
    (run / "config.yaml").write_text(original.replace("max_steps: 60", "max_steps: 70"))
    done = evolve(tmp_path, "--resume", str(run), "--generations", "3", check=False)
    assert done.returncode == 2 and "another configuration" in done.stderr, done.stderr
    # A checkpoint from before the hash resumes (with the right config.yaml).
    (run / "config.yaml").write_text(original)
    for path in (run / "checkpoints").glob("gen-*.json"):
        data = json.loads(path.read_text())
        del data["config_hash"]
        path.write_text(json.dumps(data))
    evolve(tmp_path, "--resume", str(run), "--generations", "3", "--workers", "1", "--quiet")
    assert stats_rows(run) == stats_rows(reference)


# ------------------------------------------------------------------ item 4: stats

def test_kill_during_the_resume_rewrite_of_the_stats_keeps_them_whole(tmp_path, reference):
    run = two_generations(tmp_path)
    (run / "checkpoints" / "gen-0002.json").unlink()   # the resume drops generation 1's row
    before = (run / "stats.jsonl").read_text()
    kill_before_rename(tmp_path, "stats.jsonl", "--resume", str(run), "--generations", "3",
                       "--workers", "1", "--quiet", "--no-render")
    assert (run / "stats.jsonl").read_text() == before
    evolve(tmp_path, "--resume", str(run), "--generations", "3", "--workers", "1", "--quiet")
    assert stats_rows(run) == stats_rows(reference)


def test_a_half_written_last_row_is_dropped_with_a_warning(tmp_path, reference):
    run = two_generations(tmp_path)
    with (run / "stats.jsonl").open("a") as handle:     # the disk filled mid-row
        handle.write('{"generation": 2, "best_fit')
    with pytest.warns(StatsWarning, match="partial last row"):
        assert [r["generation"] for r in read_stats(run)] == [0, 1]
    evolve(tmp_path, "--resume", str(run), "--generations", "3", "--workers", "1", "--quiet")
    assert stats_rows(run) == stats_rows(reference)
    assert (run / "stats.jsonl").read_text().endswith("}\n")


def test_the_writer_repairs_a_partial_row_before_appending(tmp_path):
    jsonl = tmp_path / "stats.jsonl"
    jsonl.write_text('{"generation": 0}\n{"generation": 1, "be')
    with pytest.warns(StatsWarning):
        writer = StatisticsWriter(tmp_path, keep_before=1)
    writer.write({"generation": 1})
    assert jsonl.read_text() == '{"generation": 0}\n{"generation": 1}\n'
    assert (tmp_path / "stats.csv").read_text().count("\n") == 3   # header + 2 rows


def test_a_run_named_like_a_stats_file_works(tmp_path):
    evolve(tmp_path, *TINY, "--generations", "1", "--name", "x.jsonl")
    assert [r["generation"] for r in read_stats(tmp_path / "x.jsonl")] == [0]
    assert (tmp_path / "x.jsonl" / "stats.csv").is_file()


# ------------------------------------------------------ item 5: resume's own checks

def test_population_seed_or_config_given_with_resume_are_refused(tmp_path):
    run = two_generations(tmp_path)
    before = (run / "config.yaml").read_text()
    for extra in (["--population", "20"], ["--seed", "9"], ["--config", "quick"],
                  ["--max-steps", "90"], ["--name", "other"]):
        done = evolve(tmp_path, "--resume", str(run), *extra, check=False)
        assert done.returncode == 2 and "resume" in done.stderr, (extra, done.stderr)
        assert (run / "config.yaml").read_text() == before, extra


def test_resume_with_other_inputs_is_refused_at_once(tmp_path):
    run = two_generations(tmp_path)
    for path in (run / "checkpoints").glob("gen-*.json"):   # a pre-hash checkpoint
        data = json.loads(path.read_text())
        del data["config_hash"]
        path.write_text(json.dumps(data))
    config = run / "config.yaml"
    config.write_text(config.read_text().replace("extra: []", "extra: [torso_pitch]"))
    assert load_run_config(config).inputs.names()[-1] == "torso_pitch"
    done = evolve(tmp_path, "--resume", str(run), "--generations", "3", check=False)
    assert done.returncode == 2 and "2 inputs" in done.stderr and "3 inputs" in done.stderr
    assert "Traceback" not in done.stderr


# --------------------------------------------- item 7: power loss, fsync, fallback

def test_resume_falls_back_to_the_newest_valid_checkpoint(tmp_path, reference):
    run = two_generations(tmp_path)
    (run / "checkpoints" / "gen-0002.json").write_text("")          # power loss: empty
    (run / "checkpoints" / "gen-0001.json").write_text('{"format": "neat-ch')   # corrupt
    done = evolve(tmp_path, "--resume", str(run), "--generations", "3", "--workers", "1",
                  "--quiet")
    assert "warning: skipping gen-0002.json" in done.stdout
    assert "warning: skipping gen-0001.json" in done.stdout
    assert "resuming" in done.stdout and "generation 1" in done.stdout
    assert stats_rows(run) == stats_rows(reference)


def test_every_run_file_is_fsynced_file_and_directory(tmp_path, monkeypatch):
    import stat
    from evolution_manager.run_config import save_run_config
    from neat_brain.checkpoint import save_checkpoint
    from neat_brain.config import NeatConfig
    from neat_brain.genome import fully_connected, save_genome
    from neat_brain.population import Population
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(os.fstat(fd).st_mode),
                                                 real_fsync(fd)))
    writers = {
        "genome": lambda: save_genome(tmp_path / "g.json",
                                      fully_connected(1, 2, 11, lambda a, b: 0.5)),
        "checkpoint": lambda: save_checkpoint(tmp_path / "gen-0000.json",
                                              Population(NeatConfig(population_size=4), 2, 11)),
        "config.yaml": lambda: save_run_config(load_run_config("quick"),
                                               tmp_path / "config.yaml"),
        "stats row": lambda: StatisticsWriter(tmp_path).write({"generation": 0}),
    }
    for what, write in writers.items():
        synced.clear()
        write()
        kinds = {"file" if stat.S_ISREG(m) else "dir" for m in synced}
        assert kinds == {"file", "dir"}, what      # the data, then the rename / new entry


# ------------------------------------------------------------ item 12: generation 0

def test_ctrl_c_in_generation_0_leaves_a_resumable_checkpoint(tmp_path, reference,
                                                              monkeypatch, capsys):
    real = evolve_module.InProcessEvaluator

    class InterruptedAtOnce(real):
        def evaluate(self, genomes):
            raise KeyboardInterrupt

    monkeypatch.setattr(evolve_module, "InProcessEvaluator", InterruptedAtOnce)
    args = ["--output-dir", str(tmp_path), *TINY, "--generations", "3", "--name", "g0"]
    assert evolve_module.main(args) == 130
    message = capsys.readouterr().err
    run = tmp_path / "g0"
    assert "checkpoints/gen-0000.json is on disk" in message
    assert (run / "checkpoints" / "gen-0000.json").is_file()
    monkeypatch.setattr(evolve_module, "InProcessEvaluator", real)
    assert evolve_module.main(["--resume", str(run), "--workers", "1", "--quiet"]) == 0
    assert stats_rows(run) == stats_rows(reference)


def test_ctrl_c_before_any_checkpoint_says_there_is_nothing_to_resume(tmp_path, monkeypatch,
                                                                      capsys):
    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(evolve_module, "initial_population", interrupted)
    assert evolve_module.main(["--output-dir", str(tmp_path), *TINY, "--name", "x"]) == 130
    assert "nothing to resume" in capsys.readouterr().err


def test_a_leftover_temporary_file_does_not_block_a_new_run(tmp_path):
    checkpoints = tmp_path / "again" / "checkpoints"
    checkpoints.mkdir(parents=True)
    (checkpoints / ".gen-0000.json.k1ll3d.tmp").write_text('{"format"')
    evolve(tmp_path, *TINY, "--generations", "1", "--name", "again")
    assert sorted(p.name for p in checkpoints.iterdir()) == ["gen-0000.json", "gen-0001.json"]


# ------------------------------------------------ item 13: ordinary errors, one line

def _one_line_error(capsys, code, argv):
    assert evolve_module.main(argv) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


def test_disk_full_is_one_line_not_a_traceback(tmp_path, monkeypatch, capsys):
    def full(*_args, **_kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "r" / "stats.jsonl"))

    monkeypatch.setattr(StatisticsWriter, "write", full)
    err = _one_line_error(capsys, 1, ["--output-dir", str(tmp_path), *TINY, "--name", "r"])
    assert "No space left on device" in err and "stats.jsonl" in err


def test_unwritable_output_directory_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    err = _one_line_error(capsys, 1, ["--output-dir", str(blocker), *TINY, "--name", "r"])
    assert "a-file" in err


def test_a_failed_worker_is_one_line(tmp_path, monkeypatch, capsys):
    from concurrent.futures.process import BrokenProcessPool

    class Broken(evolve_module.InProcessEvaluator):
        def evaluate(self, genomes):
            raise BrokenProcessPool("a worker process died")

    monkeypatch.setattr(evolve_module, "InProcessEvaluator", Broken)
    err = _one_line_error(capsys, 1, ["--output-dir", str(tmp_path), *TINY, "--name", "r"])
    assert "evaluation failed" in err and "worker process died" in err


def test_draw_errors_are_one_line(tmp_path, capsys):
    from neat_brain import draw
    from neat_brain.genome import fully_connected, save_genome
    genome = save_genome(tmp_path / "g.json", fully_connected(1, 2, 11, lambda a, b: 0.5))
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert draw.main([str(genome), "--out", str(blocker / "x.png")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "a-file" in err and len(err.strip().splitlines()) == 1
    hostile = tmp_path / "h.json"
    hostile.write_text(genome.read_text().replace('"num_inputs": 2', '"num_inputs": 1000000'))
    assert draw.main([str(hostile), "--out", str(tmp_path / "h.png")]) == 2
    assert "num_inputs" in capsys.readouterr().err


def test_the_dask_backend_without_dask_says_what_to_install_and_writes_nothing(
        tmp_path, monkeypatch, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *rest: None if name == "distributed" else real(name, *rest))
    err = _one_line_error(capsys, 2, ["--output-dir", str(tmp_path), *TINY, "--backend", "dask",
                                      "--name", "r"])
    assert "pip install '.[cluster]'" in err and not (tmp_path / "r").exists()
