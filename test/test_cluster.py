"""The Dask backend: the in-process results bit for bit, whatever the workers, a kill -9 included.

A real local Dask cluster (scheduler, nannies and worker processes on this
machine), the same one `evolve --backend dask` starts without an address.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from evolution_manager.biped_task import InProcessEvaluator  # noqa: E402
from evolution_manager.cluster import DaskEvaluator  # noqa: E402
from evolution_manager.run_config import load_run_config, override  # noqa: E402
from neat_brain.population import Population  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--population", "12", "--max-steps", "240", "--no-render", "--quiet",
        "--generations", "3"]


def evolve(out: Path, *args) -> list[dict]:
    done = subprocess.run([sys.executable, "-m", "evolution_manager.evolve", "--output-dir",
                           str(out), *TINY, *args], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    name = args[args.index("--name") + 1]
    rows = [json.loads(line) for line in (out / name / "stats.jsonl").read_text().splitlines()]
    timing = ("time", "per_s", "eta")
    return [{k: v for k, v in row.items() if not any(t in k for t in timing)} for row in rows]


def test_dask_runs_equal_in_process_runs_for_any_worker_count(tmp_path):
    reference = evolve(tmp_path, "--backend", "inprocess", "--workers", "2", "--name", "ref")
    for workers in (1, 3):
        rows = evolve(tmp_path, "--backend", "dask", "--workers", str(workers),
                      "--name", f"dask{workers}")
        assert rows == reference, f"{workers} dask workers"


def test_a_worker_killed_mid_generation_changes_no_result():
    config = load_run_config("quick")
    config = override(config, **{"episode.max_steps": 400, "run.workers": 2,
                                 "episode.fall.enabled": False,
                                 "episode.target_out_of_limits.enabled": False,
                                 "episode.both_feet_off.enabled": False,
                                 "episode.feet_behind.enabled": False,
                                 "episode.stalled.enabled": False})
    genomes = Population(config.neat.replace(population_size=6),
                         len(config.inputs.names()), 11, seed=4).genomes
    expected = InProcessEvaluator(config, workers=1).evaluate(genomes)
    dask = DaskEvaluator(config, workers=2, say=lambda _line: None)
    try:
        before = dask.worker_pids()
        outcome: dict = {}
        thread = threading.Thread(target=lambda: outcome.update(results=dask.evaluate(genomes)))
        thread.start()
        # Synchronise on the scheduler's own state: a task running on some worker.
        victim = None
        while victim is None:
            thread.join(timeout=0.05)
            assert thread.is_alive(), "the generation ended before a worker could be killed"
            busy = [address for address, tasks in dask.client.processing().items() if tasks]
            victim = busy[0] if busy else None
        os.kill(before[victim], signal.SIGKILL)
        thread.join(timeout=600)
        assert not thread.is_alive()
        assert outcome["results"] == expected
        assert before[victim] not in dask.worker_pids().values()   # the nanny started a new one
    finally:
        dask.close()
