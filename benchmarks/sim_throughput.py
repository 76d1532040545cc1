"""Simulator throughput: controlled episode vs raw PyBullet stepping, in one run.

    .venv/bin/python benchmarks/sim_throughput.py [--steps 3000] [--solver-iterations N]

1. Episode: EpisodeRunner with a fixed controller (the standing targets), so the
   cost includes the muscle PID at every substep, sensors and termination checks.
2. Raw: the same model, world and states: the episode's own torques, recorded
   per substep, replayed open loop (``setJointMotorControlArray`` and
   ``stepSimulation`` only, no muscle law, no sensors, no rules), checked to end
   in the episode's final state bit for bit.
3. Ratio = episode control steps/s over raw control steps/s (issue #10's goal:
   >= 0.60 at the default physics).
4. Also: the time spent inside ``stepSimulation`` during the episode itself, and
   the old baseline, limp stepping (no torques) with the standing state restored
   every ``--raw-restore`` control steps (restore not timed): a sagging body is a
   different, cheaper problem for the solver than one held upright (its rate
   moved from 384 to 678 steps/s between two runs), so it is printed only.

5. Per muscle model (``--muscle-models pid_v1,hill``, side by side in one run): the
   episode rate and the cost of one ``Muscles.compute`` call (one physics substep,
   11 joints) on recorded standing states, in microseconds.
6. The default physics (v2) against physics_v1, interleaved: episode rate and the
   time of a 10,000-step standing episode.

``--sweep 5,10,20,50`` also runs, per solver iteration count, the standing test
(20 s, standing targets: worst torso pitch, COM sag, foot slip) and a drop test
(the standing body released 0.3 m above the ground: worst ground penetration,
still standing after 5 s?) next to the throughput figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

import pybullet as p

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from biped_sim.config import EpisodeConfig, SimConfig  # noqa: E402
from biped_sim.episode import EpisodeRunner  # noqa: E402
import biped_sim.skeleton as skeleton_module  # noqa: E402
from evolution_manager.run_config import load_run_config  # noqa: E402


def standing_episode_s(runner: EpisodeRunner, steps: int) -> float:
    """Seconds ``steps`` control steps of a standing episode take, from a reset."""
    targets = runner.standing_pose
    runner.reset()
    start = time.perf_counter()
    for _ in range(steps):
        runner.step(targets)
    return time.perf_counter() - start


def episode_rate(runner: EpisodeRunner, steps: int) -> float:
    return steps / standing_episode_s(runner, steps)


class _TimedPybullet:
    """Stands in for the pybullet module inside biped_sim.skeleton, timing stepSimulation."""

    def __init__(self):
        self.elapsed = 0.0

    def __getattr__(self, name):
        return getattr(p, name)

    def stepSimulation(self, *args, **kwargs):
        start = time.perf_counter()
        p.stepSimulation(*args, **kwargs)
        self.elapsed += time.perf_counter() - start


def physics_share(runner: EpisodeRunner, steps: int) -> tuple[float, float]:
    """(stepSimulation-only control steps/s on the episode's own states, share of time)."""
    timed = _TimedPybullet()
    skeleton_module.p = timed
    try:
        targets = runner.standing_pose
        runner.reset()
        start = time.perf_counter()
        for _ in range(steps):
            runner.step(targets)
        total = time.perf_counter() - start
    finally:
        skeleton_module.p = p
    return steps / timed.elapsed, timed.elapsed / total


class _FreeLaw:
    """Stands in for the muscles: hands out recorded torques, as if the law cost nothing."""

    def __init__(self, muscles, torques):
        self.muscles, self.torques = muscles, iter(torques)

    def __getattr__(self, name):
        return getattr(self.muscles, name)

    def compute_list(self, _target, _angle, _velocity):
        return next(self.torques)


def episode_and_replay(runner: EpisodeRunner, steps: int) -> tuple[float, float, float]:
    """(episode, raw, free-law episode) control steps/s of one standing episode, back to back.

    The episode records every substep's torques (one list append per substep,
    counted in the episode's time).  Raw: from the same reset, only
    ``setJointMotorControlArray`` (those torques) and ``stepSimulation`` run, no
    muscle law, no sensors, no rules.  Free law: the episode again with the
    muscle law replaced by the recorded torques (sensors, rules, joint reads
    all kept): the bound a muscle law of zero cost would reach.  Both must end
    in the episode's final state bit for bit (checked), so the engine solved
    the very same contacts and limits each time.  They run back to back, since
    this machine's speed drifts by a third within a minute.
    """
    torques: list = []
    runner.substep_observer = lambda _skeleton, forces: torques.append(forces)
    sk = runner.skeleton
    episode = standing_episode_s(runner, steps)
    runner.substep_observer = None
    final = sk.joint_states_now()
    runner.reset()
    cid, robot, ids, torque = sk.client, sk.robot, sk.joint_ids, p.TORQUE_CONTROL
    start = time.perf_counter()
    for forces in torques:
        p.setJointMotorControlArray(robot, ids, torque, forces=forces, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
    replay = time.perf_counter() - start
    _same_state(final, sk.joint_states_now(), "the raw replay")
    muscles, runner.muscles = runner.muscles, _FreeLaw(runner.muscles, torques)
    try:
        free = standing_episode_s(runner, steps)
    finally:
        runner.muscles = muscles
    _same_state(final, sk.joint_states_now(), "the free-law episode")
    return steps / episode, steps / replay, steps / free


def _same_state(expected, got, what: str) -> None:
    if not all((a == b).all() for a, b in zip(expected, got)):
        raise SystemExit(f"{what} diverged from the episode: the baseline would not be fair")


def raw_rate(runner: EpisodeRunner, steps: int, restore_every: int) -> float:
    """Limp stepping (no torques), the standing state restored every ``restore_every`` steps."""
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


def standing_test(runner: EpisodeRunner, steps: int = 1200) -> dict:
    obs = runner.reset()
    start_z, pitch = obs.com[2], 0.0
    for _ in range(steps):
        obs = runner.step(runner.standing_pose)
        pitch = max(pitch, abs(obs.torso_pitch))
    return {"pitch_deg": math.degrees(pitch), "sag_mm": 1000 * (start_z - obs.com[2]),
            "slip_mm": 1000 * float(abs(obs.feet_x).max())}


def drop_test(runner: EpisodeRunner, height: float = 0.3, steps: int = 300) -> dict:
    sk = runner.skeleton
    stand_z = runner.reset().com[2]
    p.resetJointState(sk.robot, sk.root_ids[1], sk.start_root[1] + height,
                      physicsClientId=sk.client)
    sk.refresh()
    depth = 0.0
    for _ in range(steps):
        obs = runner.step(runner.standing_pose)
        points = p.getContactPoints(sk.robot, sk.plane, physicsClientId=sk.client)
        depth = max([depth] + [-pt[8] for pt in points])
    # Standing = COM above 85 % of its standing height (the SCONE/Geyer fall criterion).
    standing = obs.com[2] > 0.85 * stand_z
    return {"penetration_mm": 1000 * depth, "standing_after_5s": bool(standing)}


def sweep(iterations: list[int], steps: int) -> None:
    print("iters  episode/s   raw/s  ratio  stand:pitch(deg) sag(mm) slip(mm)  "
          "drop:penetration(mm) standing")
    for n in iterations:
        runner = EpisodeRunner(sim=SimConfig(solver_iterations=n),
                               episode=EpisodeConfig(max_steps=10 ** 9).only_rules())
        ep = max(episode_rate(runner, steps) for _ in range(2))
        raw = max(raw_rate(runner, steps, 10) for _ in range(2))
        st, dr = standing_test(runner), drop_test(runner)
        print(f"{n:5d} {ep:10.0f} {raw:7.0f} {ep / raw:6.3f}  {st['pitch_deg']:16.3f} "
              f"{st['sag_mm']:7.2f} {st['slip_mm']:8.3f}  {dr['penetration_mm']:20.2f} "
              f"{dr['standing_after_5s']}")
        runner.close()


def muscle_cost_us(runner: EpisodeRunner, calls: int = 20000) -> float:
    """Microseconds per ``Muscles.compute`` call (one substep), on standing states."""
    obs = runner.reset()
    states = []
    for _ in range(50):
        obs = runner.step(runner.standing_pose)
        # Python floats, as PyBullet gives them (numpy scalars cost 10 times more per op)
        states.append((tuple(obs.joint_angles.tolist()), tuple(obs.joint_velocities.tolist())))
    muscles, targets = runner.muscles, runner.standing_pose
    start = time.perf_counter()
    for i in range(calls):
        q, qd = states[i % len(states)]
        muscles.compute(targets, q, qd)
    return 1e6 * (time.perf_counter() - start) / calls


def compare_muscle_models(sim: SimConfig, models: list[str], steps: int, repeats: int) -> None:
    """Print episode rate and per-substep muscle cost of each model, measured interleaved."""
    runners = {m: EpisodeRunner(sim=dataclasses.replace(sim, muscle_model=m),
                                episode=EpisodeConfig(max_steps=10 ** 9).only_rules())
               for m in models}
    rates = {m: 0.0 for m in models}
    costs = {m: math.inf for m in models}
    for _ in range(repeats):   # interleaved, so load changes hit every model alike
        for m, runner in runners.items():
            rates[m] = max(rates[m], episode_rate(runner, steps))
            costs[m] = min(costs[m], muscle_cost_us(runner))
    base = models[0]
    print("muscle model   episode control steps/s   muscle us/substep   vs " + base)
    for m in models:
        print(f"{m:12s} {rates[m]:16.1f} {costs[m]:24.2f}   {rates[m] / rates[base]:8.3f} x "
              f"rate, +{costs[m] - costs[base]:.2f} us/substep")
    for runner in runners.values():
        runner.close()


def compare_physics(steps: int, repeats: int) -> None:
    """Print episode rates and a 10,000-step episode's cost, default vs physics_v1."""
    runners = {"default (v2)": EpisodeRunner(episode=EpisodeConfig(max_steps=10 ** 9)
                                             .only_rules()),
               "physics_v1": EpisodeRunner(sim=load_run_config("physics_v1").sim,
                                           episode=EpisodeConfig(max_steps=10 ** 9)
                                           .only_rules())}
    rates = {name: 0.0 for name in runners}
    for _ in range(repeats):
        for name, runner in runners.items():
            rates[name] = max(rates[name], episode_rate(runner, steps))
    print("physics        episode control steps/s   10,000-step standing episode   vs v1")
    for name, rate in rates.items():
        print(f"{name:14s} {rate:16.1f} {10000 / rate:24.1f} s {rate / rates['physics_v1']:12.3f}"
              " x rate")
    for runner in runners.values():
        runner.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="control steps per measurement")
    parser.add_argument("--solver-iterations", type=int, default=None)
    parser.add_argument("--raw-restore", type=int, default=10,
                        help="raw loop: restore the standing state every N control steps")
    parser.add_argument("--repeats", type=int, default=5,
                        help="rounds per figure (best rate, median ratio)")
    parser.add_argument("--sweep", default=None,
                        help="comma-separated solver iteration counts: quality + speed table")
    parser.add_argument("--muscle-models", default="pid_v1,hill",
                        help="comma-separated SimConfig.muscle_model values to compare")
    args = parser.parse_args(argv)
    if args.sweep:
        sweep([int(v) for v in args.sweep.split(",")], args.steps)
        return 0
    sim = SimConfig() if args.solver_iterations is None else SimConfig(
        solver_iterations=args.solver_iterations)
    runner = EpisodeRunner(sim=sim, episode=EpisodeConfig(max_steps=10 ** 9).only_rules())
    episode_rate(runner, 200)   # warm-up
    rounds = [episode_and_replay(runner, args.steps) for _ in range(args.repeats)]
    ratios = sorted(ep / replay for ep, replay, _ in rounds)
    bounds = sorted(free / replay for _, replay, free in rounds)
    ep, replay = max(r[0] for r in rounds), max(r[1] for r in rounds)
    raw = max(raw_rate(runner, args.steps, args.raw_restore) for _ in range(args.repeats))
    own, share = max(physics_share(runner, args.steps) for _ in range(args.repeats))
    print(f"model: standing targets, {sim.physics_hz} Hz physics, {sim.control_hz} Hz control "
          f"({sim.substeps} substeps), solver_iterations={sim.solver_iterations}, "
          f"muscles {sim.muscle_model}")
    print(f"episode (muscles every substep + sensors + rules): {ep:8.1f} control steps/s (best)")
    print(f"raw stepping, the episode's torques replayed:     {replay:8.1f} control steps/s "
          "(best)")
    print(f"ratio episode/raw, each pair back to back:         {ratios[len(ratios) // 2]:8.3f}  "
          f"median of {len(ratios)} ({', '.join(f'{r:.3f}' for r in ratios)}; goal >= 0.60)")
    print(f"  the same with a muscle law of zero cost (its torques replayed): ratio "
          f"{bounds[len(bounds) // 2]:.3f} ({', '.join(f'{r:.3f}' for r in bounds)})")
    print(f"  stepSimulation timed inside the episode: {own:.1f} steps/s, {100 * share:.1f} % "
          f"of its time")
    print(f"  limp stepping (no torques, standing state restored every {args.raw_restore} "
          f"steps), an easier problem than a body held up: {raw:.1f} steps/s")
    runner.close()
    if args.muscle_models:
        compare_muscle_models(sim, args.muscle_models.split(","), args.steps, args.repeats)
    compare_physics(args.steps, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
