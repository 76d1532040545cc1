"""Episodes on a Dask distributed cluster: ``evolve --backend dask [--address tcp://HOST:8786]``.

For users who outgrow one machine.  The scheduling, retries after a lost worker
and the comms are Dask's; what is ours is one task function and its cache:

* :func:`episode_task` takes the run's configuration and one genome as JSON
  strings and returns ``[fitness, info]`` as a JSON string.  Nothing of ours
  crosses the wire as a pickle: the task is a module-level function (Dask sends
  a reference to it) and its arguments and result are plain strings (and the
  generation, an int).
* Each worker process builds its worlds once per configuration and generation
  (the same :func:`biped_task.init_worker` the process pool runs) and keeps them:
  the next genome only resets them.
* An evaluation depends on the genome and the configuration alone, and runs
  the very functions of the in-process backend, so the results are those of
  ``--backend inprocess`` bit for bit, on any number of workers.  A worker that
  dies (kill -9, a lost machine) costs its tasks a re-run elsewhere, which
  gives the same result; Dask gives a task up after
  ``distributed.scheduler.allowed-failures`` (3) workers died running it.

Without an address, a local cluster of ``run.workers`` processes (one thread
each: pybullet and the network step hold the GIL) starts on this machine.  Dask
itself pickles its own messages between scheduler and workers, as every Dask
deployment does: run a cluster on a network you trust, or with Dask's TLS
(``distributed.comm.require-encryption``).  Install with ``pip install .[cluster]``.
"""

from __future__ import annotations

import hashlib
import json
import os

from evolution_manager import biped_task
from evolution_manager.worlds import worlds_generation
from neat_brain.evaluators import EvalResult, as_result
from neat_brain.genome import genome_from_dict, genome_to_dict

_WORLDS_FOR = {"digest": None}   # the configuration the worker's worlds were built for


def episode_task(config_json: str, genome_json: str, generation: int = 0) -> str:
    """Score one genome in this worker: ``[fitness, info]`` as JSON (the worker side)."""
    digest = hashlib.sha256(f"{generation} {config_json}".encode("utf-8")).hexdigest()
    if _WORLDS_FOR["digest"] != digest:
        biped_task.init_worker(json.loads(config_json), generation)
        _WORLDS_FOR["digest"] = digest
    genome = genome_from_dict(json.loads(genome_json), source="<dask task>")
    result = as_result(biped_task.evaluate_in_worker(genome))
    return json.dumps([result.fitness, result.info])


def engine_missing() -> str:
    """Say what to install for the dask backend ('' when Dask distributed is importable)."""
    import importlib.util
    if importlib.util.find_spec("distributed") is not None:
        return ""
    return ("--backend dask needs Dask distributed: pip install '.[cluster]' "
            "(or pip install 'dask[distributed]')")


class DaskEvaluator:
    """Scores genomes as Dask tasks; ``evaluate`` keeps the genomes' order."""

    def __init__(self, config, address: str = "", workers: int = 0, say=print):
        if engine_missing():
            raise RuntimeError(engine_missing())
        from distributed import Client, LocalCluster
        self.cluster = None
        if address:
            self.client = Client(address, timeout=config.graph.startup_timeout_s)
            where = address
        else:
            count = workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                        dashboard_address=None, host="127.0.0.1")
            self.client = Client(self.cluster)
            where = f"a local cluster of {count} worker process(es)"
        self.config_json = json.dumps(config.to_dict(), sort_keys=True)
        self.config, self.generation = config, 0
        self._batch = 0
        say(f"[evolve] dask backend: {where}, "
            f"{len(self.client.scheduler_info()['workers'])} worker(s) connected")

    def start_generation(self, generation: int) -> None:
        """Score the next genomes in ``generation``'s worlds (the workers rebuild them)."""
        self.generation = worlds_generation(self.config, generation)

    def evaluate(self, genomes) -> list[EvalResult]:
        if not genomes:
            return []
        self._batch += 1
        payloads = [json.dumps(genome_to_dict(g)) for g in genomes]
        # Keys of their own per call: Dask would otherwise reuse a finished task's
        # result for equal arguments, which is right but hides a lost worker's re-run.
        keys = [f"episode-{self._batch}-{i}" for i in range(len(genomes))]
        futures = self.client.map(episode_task, [self.config_json] * len(genomes), payloads,
                                  [self.generation] * len(genomes), key=keys, pure=False)
        try:
            answers = self.client.gather(futures)
        finally:
            self.client.cancel(futures)
        return [as_result(EvalResult(*json.loads(a))) for a in answers]

    def worker_pids(self) -> dict:
        """Worker address -> process id (for tests and for an operator's kill)."""
        return self.client.run(os.getpid)

    def close(self, abort: bool = False) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
