"""The in-process pool under failure: a worker killed, an evaluation that raises, Ctrl-C.

The functions the workers run live at module level, so that forkserver workers
can import them.  Each test's behaviour is steered through the initializer's
arguments (a marker file, a genome key), never through shared memory.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from neat_brain.config import NeatConfig  # noqa: E402
from neat_brain.evaluators import (EvalResult, ProcessPoolEvaluator,  # noqa: E402
                                   SerialEvaluator, WorkerError)
from neat_brain.genome import genome_to_dict  # noqa: E402
from neat_brain.population import Population  # noqa: E402

_SETTINGS: dict = {}


def remember(settings: dict) -> None:
    """Pool initializer: keep this test's settings in the worker."""
    _SETTINGS.update(settings)


def failing_initializer() -> None:
    raise ValueError("no simulator here")


def weight_sum(genome) -> EvalResult:
    """Score the genome by its weights alone, so any worker gives the same result."""
    total = sum(abs(c.weight) for c in genome.connections.values())
    if genome.key == _SETTINGS.get("kill_key"):
        marker = Path(_SETTINGS["marker"])
        if not marker.exists():    # the first attempt dies, as kill -9 would do it
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    if genome.key == _SETTINGS.get("raise_key"):
        raise ArithmeticError(f"genome {genome.key} is cursed")
    if _SETTINGS.get("sleep_s"):
        time.sleep(_SETTINGS["sleep_s"])
    return EvalResult(total, {"connections": len(genome.connections)})


def genomes(count=16, seed=3):
    return Population(NeatConfig(population_size=count), 2, 3, seed=seed).genomes


def test_a_killed_worker_is_replaced_and_its_genome_scored_again(tmp_path):
    batch = genomes()
    marker = tmp_path / "killed"
    with ProcessPoolEvaluator(weight_sum, workers=2, initializer=remember,
                              initargs=({"kill_key": batch[5].key, "marker": str(marker)},)
                              ) as pool:
        results = pool.evaluate(batch)
        assert marker.exists() and pool.restarts == 1
        assert pool.evaluate(batch) == results      # the replacement works like the others
    assert results == SerialEvaluator(weight_sum).evaluate(batch)


def test_an_evaluation_that_raises_names_the_genome_and_stops_the_pool():
    batch = genomes()
    pool = ProcessPoolEvaluator(weight_sum, workers=2, initializer=remember,
                                initargs=({"raise_key": batch[3].key},))
    cursed = r"genome #3(.|\n)*ArithmeticError: genome \d+ is cursed"
    with pytest.raises(WorkerError, match=cursed):
        pool.evaluate(batch)
    assert pool._pool == []            # terminated: nothing left running


def test_a_failing_initializer_is_reported_with_its_traceback():
    pool = ProcessPoolEvaluator(weight_sum, workers=2, initializer=failing_initializer)
    with pytest.raises(WorkerError, match=r"initializer(.|\n)*ValueError: no simulator here"):
        pool.evaluate(genomes(4))


def test_terminate_returns_at_once_with_idle_and_busy_workers():
    """multiprocessing.Pool.terminate() could block on a queue lock an idle worker held."""
    pool = ProcessPoolEvaluator(weight_sum, workers=2)
    pool.evaluate(genomes(4))                   # both workers now idle, waiting for work
    processes = [w.process for w in pool._pool]
    pool.terminate()
    assert all(p.exitcode is not None for p in processes)
    busy = ProcessPoolEvaluator(weight_sum, workers=2, initializer=remember,
                                initargs=({"sleep_s": 600},))
    for job, (worker, genome) in enumerate(zip(busy._ensure_pool(), genomes(2))):
        assert busy._hand_out(worker, job, json.dumps(genome_to_dict(genome)), [0, 0])
    processes = [w.process for w in busy._pool]
    busy.terminate()                            # both are 600 s into a sleep: killed, not waited
    assert all(p.exitcode == -signal.SIGKILL for p in processes)
