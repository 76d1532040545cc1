"""Evaluators: genomes in, fitness out, in the same order.

Any object with ``evaluate(genomes) -> list[EvalResult]`` is an evaluator, so
the engine serves XOR, pole balancing or the biped alike.  A fitness that is
NaN, infinite or negative is never passed on: it is replaced by
``invalid_fitness`` (0.0) and flagged in ``info["invalid_fitness"]`` (NEAT's
fitness sharing needs finite, non-negative values).
"""

from __future__ import annotations

import json
import math
import multiprocessing
from collections import deque
from multiprocessing import connection
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

from neat_brain.genome import Genome, genome_from_dict, genome_to_dict


@dataclass
class EvalResult:
    fitness: float
    info: dict = field(default_factory=dict)


class Evaluator(Protocol):
    def evaluate(self, genomes: list[Genome]) -> list[EvalResult]: ...


def as_result(value: Any, invalid_fitness: float = 0.0) -> EvalResult:
    """Turn a float or EvalResult into a clean EvalResult (bad fitness clamped and flagged)."""
    if isinstance(value, EvalResult):
        fitness, info = value.fitness, dict(value.info)
    else:
        fitness, info = value, {}
    try:
        number = float(fitness)
    except (TypeError, ValueError):
        number = float("nan")
    if not math.isfinite(number) or number < 0:
        info["invalid_fitness"] = repr(fitness)
        number = float(invalid_fitness)
    return EvalResult(number, info)


class SerialEvaluator:
    """Calls ``fn(genome) -> float | EvalResult`` for each genome in this process."""

    def __init__(self, fn: Callable[[Genome], Any], invalid_fitness: float = 0.0):
        self.fn = fn
        self.invalid_fitness = invalid_fitness

    def evaluate(self, genomes: Sequence[Genome]) -> list[EvalResult]:
        return [as_result(self.fn(g), self.invalid_fitness) for g in genomes]


# ---------------------------------------------------------------- process pool

class WorkerError(RuntimeError):
    """A pool worker's evaluation (or initializer) raised; the message holds its traceback."""


def _pool_worker_main(conn, fn, initializer, initargs) -> None:
    """One pool process: build its state once, then score each genome it is sent.

    Messages are JSON both ways (never pickle): ``[index, genome dict]`` in,
    ``[index, fitness, info, error]`` out.  The end of the pipe (the parent
    closing it, or dying) ends the process.
    """
    import signal
    import traceback
    # Ctrl-C reaches the whole process group: the parent decides what it stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        if initializer is not None:
            initializer(*initargs)
    except Exception:  # noqa: BLE001 - reported to the parent, which raises it
        conn.send_bytes(json.dumps([-1, None, None, traceback.format_exc()]).encode())
        return
    while True:
        try:
            index, data = json.loads(conn.recv_bytes())
        except (EOFError, OSError):
            return
        try:
            result = as_result(fn(genome_from_dict(data, source="<worker>")))
            reply = [index, result.fitness, result.info, None]
        except Exception:  # noqa: BLE001 - reported to the parent, which raises it
            reply = [index, None, None, traceback.format_exc()]
        conn.send_bytes(json.dumps(reply).encode())


class _PoolProcess:
    """A worker process and the parent's end of its own pipe."""

    def __init__(self, ctx, fn, initializer, initargs):
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_pool_worker_main, daemon=True,
                                   args=(child, fn, initializer, initargs))
        self.process.start()
        child.close()
        self.job: int | None = None

    def stop(self, kill: bool) -> None:
        self.conn.close()          # an idle worker reads the end of the pipe and returns
        if kill:
            self.process.kill()
        self.process.join()


class ProcessPoolEvaluator:
    """Evaluates across processes; results equal :class:`SerialEvaluator`'s.

    Workers come from a ``forkserver`` context (``spawn`` where that is not
    available): never ``fork``, which would copy the parent's threads and open
    handles (physics engines, DDS) into every worker.  ``fn`` must be a
    module-level function taking a Genome; ``initializer(*initargs)`` runs once
    per worker (e.g. to build a simulator).  Use as a context manager or call
    close().

    Each worker has a pipe of its own and is handed one genome at a time, as
    JSON.  There is no queue shared between processes, and so no lock a worker
    can hold while it waits: multiprocessing.Pool's terminate() blocks on such
    a lock when Ctrl-C comes while a worker is idle (it hung for over a minute
    in our tests).  Here terminate() is a kill and a join.  A worker that dies
    (kill -9, a crash in the engine) is replaced and its genome scored again,
    which gives the same result, since an evaluation depends on the genome
    alone; a genome that kills ``max_attempts`` workers fails the call.
    """

    def __init__(self, fn: Callable[[Genome], Any], workers: int | None = None,
                 initializer: Callable | None = None, initargs: tuple = (),
                 context: str | None = None, invalid_fitness: float = 0.0,
                 max_attempts: int = 3):
        self.fn = fn
        self.workers = workers or multiprocessing.cpu_count()
        self.initializer = initializer
        self.initargs = tuple(initargs)
        methods = multiprocessing.get_all_start_methods()
        self.context = context or ("forkserver" if "forkserver" in methods else "spawn")
        self.invalid_fitness = invalid_fitness
        self.max_attempts = max_attempts
        self.restarts = 0
        self._pool: list[_PoolProcess] = []

    def _new_process(self) -> _PoolProcess:
        ctx = multiprocessing.get_context(self.context)
        return _PoolProcess(ctx, self.fn, self.initializer, self.initargs)

    def _ensure_pool(self) -> list[_PoolProcess]:
        if not self._pool:
            self._pool = [self._new_process() for _ in range(self.workers)]
        return self._pool

    def evaluate(self, genomes: Sequence[Genome]) -> list[EvalResult]:
        if not genomes:
            return []
        try:
            return self._evaluate(genomes)
        except BaseException:
            self.terminate()   # workers mid-episode hold nothing worth waiting for
            raise

    def _evaluate(self, genomes: Sequence[Genome]) -> list[EvalResult]:
        payloads = [json.dumps(genome_to_dict(g)) for g in genomes]
        queue = deque(range(len(genomes)))
        attempts = [0] * len(genomes)
        results: list[EvalResult | None] = [None] * len(genomes)
        left = len(genomes)
        pool = self._ensure_pool()
        while left:
            for slot, worker in enumerate(pool):
                if worker.job is None and queue:
                    job = queue.popleft()
                    if not self._hand_out(worker, job, payloads[job], attempts):
                        queue.appendleft(job)
                        pool[slot] = self._replace(worker)
            busy = [w for w in pool if w.job is not None]
            ready = set(connection.wait([w.conn for w in busy]
                                        + [w.process.sentinel for w in busy]))
            for slot, worker in enumerate(pool):
                if worker.job is None or not ready & {worker.conn, worker.process.sentinel}:
                    continue
                job = worker.job
                if worker.conn in ready and self._take_reply(worker, results):
                    left -= 1
                if worker.process.sentinel in ready:   # died, with or without its answer
                    if worker.job is not None:
                        queue.appendleft(job)
                    pool[slot] = self._replace(worker)
        return results  # type: ignore[return-value]

    def _hand_out(self, worker: _PoolProcess, job: int, payload: str, attempts) -> bool:
        """Send a genome to an idle worker; False if the worker turned out to be dead."""
        attempts[job] += 1
        if attempts[job] > self.max_attempts:
            raise WorkerError(f"genome #{job}: a worker process died on each of "
                              f"{self.max_attempts} attempts")
        try:
            worker.conn.send_bytes(f"[{job}, {payload}]".encode())
        except OSError:         # broken pipe: it died while idle
            return False
        worker.job = job
        return True

    def _take_reply(self, worker: _PoolProcess, results) -> bool:
        """Store a worker's answer; False if its pipe ended (the worker died)."""
        try:
            index, fitness, info, error = json.loads(worker.conn.recv_bytes())
        except (EOFError, OSError):
            worker.process.join()      # so that its sentinel is ready for the caller
            return False
        if error is not None:
            what = "its initializer" if index < 0 else f"genome #{index}"
            raise WorkerError(f"a worker process failed on {what}:\n{error.rstrip()}")
        worker.job = None
        results[index] = as_result(EvalResult(fitness, info), self.invalid_fitness)
        return True

    def _replace(self, worker: _PoolProcess) -> _PoolProcess:
        worker.stop(kill=True)
        self.restarts += 1
        return self._new_process()

    def close(self) -> None:
        """Let the workers finish and exit (the end of their pipes)."""
        self._stop(kill=False)

    def terminate(self) -> None:
        """Stop at once, dropping evaluations in flight (on Ctrl-C)."""
        self._stop(kill=True)

    def _stop(self, kill: bool) -> None:
        pool, self._pool = self._pool, []
        for worker in pool:
            worker.stop(kill)

    def __enter__(self) -> "ProcessPoolEvaluator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
