"""Ray against Dask distributed as evolve's cluster engine, measured on this machine.

    .venv/bin/python benchmarks/cluster_engines.py [--workers 2] [--engines dask,ray]

Both engines get a local cluster of W worker processes (one CPU each) and the
same task, :func:`evolution_manager.cluster.episode_task` (a JSON genome in, a
JSON result out; each worker builds its world once).  Per engine:

1. start-up: from the first call until every worker has answered a no-op;
2. round trip: 200 no-op tasks one after another (submit, wait), ms each; and
   200 submitted at once, tasks/s;
3. a 1,200-step episode (quick preset, every termination rule off, so exactly
   1,200 steps) as a task, median of 5, and the same call in this process.  The
   engine's cost per task is the no-op round trip: measured against the local
   call, an episode ran faster in a worker (this process shares its GIL and
   cores with the engine's own threads), so that difference says nothing;
4. memory: the summed resident memory of the engine's processes (every
   descendant of this one: scheduler, nannies, workers; or GCS, raylet, workers).

Engines run one after the other in one run (Ray last: its processes are not
all children that exit with it).  Install both first:
``pip install 'dask[distributed]' ray``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from evolution_manager.cluster import episode_task  # noqa: E402
from evolution_manager.run_config import load_run_config, override  # noqa: E402
from neat_brain.genome import genome_to_dict  # noqa: E402
from neat_brain.population import Population  # noqa: E402

EPISODE_STEPS = 1200


def noop(text: str) -> str:
    return text


def episode_inputs() -> tuple[str, str]:
    """(config JSON, genome JSON): a random genome that must run all 1,200 steps."""
    config = load_run_config("quick")
    rules = {f"episode.{rule}.enabled": False for rule in
             ("both_feet_off", "feet_behind", "target_out_of_limits", "fall", "stalled")}
    config = override(config, **{"episode.max_steps": EPISODE_STEPS, **rules})
    genome = Population(config.neat, len(config.inputs.names()), 11, seed=1).genomes[0]
    return json.dumps(config.to_dict(), sort_keys=True), json.dumps(genome_to_dict(genome))


def descendants_rss_mb() -> float:
    """Resident memory (MB) of every process descended from this one."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(entry.name))
    total, todo = 0, list(children.get(os.getpid(), []))
    while todo:
        pid = todo.pop()
        todo += children.get(pid, [])
        try:
            for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total / 1024


class DaskEngine:
    name = "dask"

    def start(self, workers: int) -> None:
        from distributed import Client, LocalCluster
        self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    dashboard_address=None, host="127.0.0.1")
        self.client = Client(self.cluster)
        self.workers = workers

    def warm(self) -> None:
        """One no-op on each worker (start-up ends when all have answered)."""
        addresses = list(self.client.scheduler_info()["workers"])
        futures = [self.client.submit(noop, "x", workers=[a], pure=False) for a in addresses]
        self.client.gather(futures)

    def one(self, fn, *args):
        return self.client.submit(fn, *args, pure=False).result()

    def many(self, fn, argument_lists):
        return self.client.gather(self.client.map(fn, *argument_lists, pure=False))

    def stop(self) -> None:
        self.client.close()
        self.cluster.close()


class RayEngine:
    name = "ray"

    def start(self, workers: int) -> None:
        import ray
        self.ray = ray
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        self.workers = workers
        self.remote = {}

    def _task(self, fn):
        if fn not in self.remote:
            self.remote[fn] = self.ray.remote(num_cpus=1)(fn)
        return self.remote[fn]

    def warm(self) -> None:
        self.ray.get([self._task(noop).remote("x") for _ in range(self.workers)])

    def one(self, fn, *args):
        return self.ray.get(self._task(fn).remote(*args))

    def many(self, fn, argument_lists):
        return self.ray.get([self._task(fn).remote(*args) for args in zip(*argument_lists)])

    def stop(self) -> None:
        self.ray.shutdown()


def measure(engine, workers: int, config_json: str, genome_json: str) -> dict:
    start = time.perf_counter()
    engine.start(workers)
    engine.warm()
    startup = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(200):
        engine.one(noop, "x")
    round_trip_ms = (time.perf_counter() - start) / 200 * 1000
    start = time.perf_counter()
    engine.many(noop, [["x"] * 200])
    burst = 200 / (time.perf_counter() - start)
    engine.many(episode_task, [[config_json] * workers, [genome_json] * workers])  # build worlds
    times = []
    for _ in range(5):
        start = time.perf_counter()
        answer = engine.one(episode_task, config_json, genome_json)
        times.append(time.perf_counter() - start)
    memory = descendants_rss_mb()
    engine.stop()
    return {"startup_s": startup, "round_trip_ms": round_trip_ms, "burst_per_s": burst,
            "episode_s": statistics.median(times),
            "memory_mb": memory, "fitness": json.loads(answer)[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--engines", default="dask,ray")
    args = parser.parse_args(argv)
    config_json, genome_json = episode_inputs()
    episode_task(config_json, genome_json)    # this process's world, built once
    local = []
    for _ in range(5):
        start = time.perf_counter()
        expected = json.loads(episode_task(config_json, genome_json))[0]
        local.append(time.perf_counter() - start)
    local_s = statistics.median(local)
    engines = {"dask": DaskEngine, "ray": RayEngine}
    print(f"{args.workers} worker processes; a {EPISODE_STEPS}-step episode in this process: "
          f"{local_s:.3f} s (median of 5)")
    print("engine   start-up   no-op round trip   200 no-ops at once   episode task   "
          "memory   same fitness")
    for name in args.engines.split(","):
        row = measure(engines[name](), args.workers, config_json, genome_json)
        print(f"{name:6s} {row['startup_s']:8.2f} s {row['round_trip_ms']:12.2f} ms "
              f"{row['burst_per_s']:14.0f} /s {row['episode_s']:12.3f} s "
              f"{row['memory_mb']:6.0f} MB   "
              f"{row['fitness'] == expected}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
