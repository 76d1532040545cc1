"""Simulator throughput: controlled episode vs raw PyBullet stepping, in one run.

    .venv/bin/python benchmarks/sim_throughput.py [--steps 3000] [--solver-iterations N]

1. Episode: EpisodeRunner with a fixed controller (the standing targets), so the
   cost includes the muscle PID at every substep, sensors and termination checks.
2. Raw: the same model and world, the same substeps per control step, only
   ``stepSimulation`` calls (no PID, no sensors).  Without muscles the body sags,
   and a heap costs more to solve than a standing body, so the raw loop restores
   the standing state every ``--raw-restore`` control steps (restore not timed) to
   keep its contacts like the standing episode's.
3. Ratio = episode control steps/s over raw control steps/s (goal >= 0.90).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import pybullet as p

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from biped_sim.config import EpisodeConfig, SimConfig  # noqa: E402
from biped_sim.episode import EpisodeRunner  # noqa: E402


def episode_rate(runner: EpisodeRunner, steps: int) -> float:
    targets = runner.standing_pose
    runner.reset()
    start = time.perf_counter()
    for _ in range(steps):
        runner.step(targets)
    return steps / (time.perf_counter() - start)


def raw_rate(runner: EpisodeRunner, steps: int, restore_every: int) -> float:
    sk = runner.skeleton
    cid, substeps = sk.client, sk.substeps
    elapsed, done = 0.0, 0
    while done < steps:
        sk.restore()
        chunk = min(restore_every, steps - done)
        start = time.perf_counter()
        for _ in range(chunk * substeps):
            p.stepSimulation(physicsClientId=cid)
        elapsed += time.perf_counter() - start
        done += chunk
    return steps / elapsed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="control steps per measurement")
    parser.add_argument("--solver-iterations", type=int, default=None)
    parser.add_argument("--raw-restore", type=int, default=10,
                        help="raw loop: restore the standing state every N control steps")
    parser.add_argument("--repeats", type=int, default=3, help="best of N (less noise)")
    args = parser.parse_args(argv)
    sim = SimConfig() if args.solver_iterations is None else SimConfig(
        solver_iterations=args.solver_iterations)
    runner = EpisodeRunner(sim=sim, episode=EpisodeConfig(max_steps=10 ** 9))
    episode_rate(runner, 200)   # warm-up
    ep = max(episode_rate(runner, args.steps) for _ in range(args.repeats))
    raw = max(raw_rate(runner, args.steps, args.raw_restore) for _ in range(args.repeats))
    print(f"model: standing targets, {sim.physics_hz} Hz physics, {sim.control_hz} Hz control "
          f"({sim.substeps} substeps), solver_iterations={sim.solver_iterations}")
    print(f"episode (PID every substep + sensors): {ep:10.1f} control steps/s")
    print(f"raw stepSimulation, same substeps:     {raw:10.1f} control steps/s")
    print(f"ratio episode/raw:                     {ep / raw:10.3f}  (goal >= 0.90)")
    runner.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
