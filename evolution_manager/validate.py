"""Physical validity of a gait: does it still walk when the simulator cannot be cheated.

    python -m evolution_manager.validate GENOME.json [--config RUN_CONFIG] [--physics FRAGMENT]
                                         [--max-steps N] [--json]

Installed as ``ros2 run evolution_manager validate``.  The genome runs under its own
``metadata.sim_settings`` (or ``--config``), optionally with a physics fragment such as
``physics_v1`` laid over them (``--physics``).  One episode is measured substep by
substep through :attr:`biped_sim.episode.EpisodeRunner.substep_observer`; four more
replay it at twice the physics rate, at 10 % less and more ground friction and with the
targets applied one control step late: the worlds of the same names in
:mod:`evolution_manager.worlds`.  :func:`validate_controller` returns the whole
report as a dict (tests use it); :func:`format_report` gives the printed lines, the last
one ``physically valid: yes`` or ``physically valid: no (<failed criteria>)``.
What each number means and why each threshold is what it is: docs/physics.md,
"Physical validity".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_sim.joint_power import CHATTER_CUTOFF_HZ, high_frequency_share
from biped_sim.skeleton import (DEEP_CONTACT_M, FLIGHT_LOAD_SHARE, GRAVITY, deepest_penetration,
                                vertical_ground_force)
from evolution_manager.biped_task import (carries_settings, controller_for, make_runner,
                                          recorded_settings)
from evolution_manager.run_config import (RunConfig, merge_mappings, override, preset_path,
                                          resolve_extends, run_config_from_dict)
from evolution_manager.worlds import world_config
from neat_brain.controller import OutputMap
from neat_brain.genome import load_genome


@dataclass(frozen=True)
class Thresholds:
    """Pass marks of the verdict (docs/physics.md says why each is what it is)."""

    # a foot is loaded above this share of body weight, and the body in flight at most at
    # it (fitness.flight_measure load counts the same substeps: one limit)
    load_share: float = FLIGHT_LOAD_SHARE
    variant_tolerance: float = 0.10     # distance and steps within 10 % of the default run
    min_distance_scale: float = 1.0     # m: shorter distances count as 1 m (and have no COT)
    support_tolerance: float = 0.02     # |vertical impulse not from the ground| / (m g T)
    # 99th percentile of the deepest contact per substep on the ground (fitness too: one limit)
    penetration_p99_mm: float = DEEP_CONTACT_M * 1000.0
    clamp_share: float = 0.0            # substeps with a joint at Bullet's velocity clamp
    high_frequency_hz: float = CHATTER_CUTOFF_HZ  # joint power above this is chatter
    high_frequency_share: float = 0.10  # share of joint-power variance above it
    high_frequency_floor_w: float = 1.0  # RMS power (W) below which the share is not judged


class SubstepRecorder:
    """What the validator measures after every physics substep (the runner's observer)."""

    def __init__(self, skeleton):
        self.dt = skeleton.dt
        self.feet = (skeleton.link_of["left_foot"], skeleton.link_of["right_foot"])
        self.clamp = skeleton.sim.engine.max_joint_velocity
        self.strength = np.asarray(skeleton.model.strength, dtype=float)
        self.force, self.penetration, self.foot_load = [], [], []
        self.touching, self.clamped, self.saturated = [], [], []

    def __call__(self, skeleton, torque) -> None:
        """Record ground forces, penetration and engine limits of one substep.

        Joint power is the skeleton's own log (``Skeleton.power_log``), the one the
        episode summary's ``high_frequency_share`` is computed from.
        """
        points = skeleton.ground_contact_points()
        total = vertical_ground_force(points)
        load = [vertical_ground_force([pt for pt in points if pt[3] == foot])
                for foot in self.feet]
        deepest = deepest_penetration(points)
        touching = deepest is not None
        deepest = deepest or 0.0
        _, qd = skeleton.joint_states_now()
        tau = np.asarray(torque, dtype=float)
        self.force.append(total)
        self.penetration.append(deepest)
        self.touching.append(touching)
        self.foot_load.append(load)
        self.clamped.append(np.abs(qd) >= self.clamp * (1.0 - 1e-6))
        self.saturated.append(np.abs(tau) >= self.strength * (1.0 - 1e-9))


# ------------------------------------------------------------------ running

def _capped(config: RunConfig, max_steps: int | None) -> RunConfig:
    if max_steps is None or max_steps >= config.episode.max_steps:
        return config
    return override(config, **{"episode.max_steps": int(max_steps)})


VARIANTS = ("physics_2x", "friction_low", "friction_high", "latency")   # worlds replayed


def _summary(result) -> dict:
    return {"distance_m": result.distance, "steps": result.steps, "reason": result.reason,
            "gait_steps": result.gait_steps, "positive_work_j": result.positive_work}


def _measured_run(config: RunConfig, make_controller,
                  th: Thresholds) -> tuple[dict, SubstepRecorder, dict]:
    """Run the default episode with the recorder on; also the per-step gait quantities."""
    with make_runner(config) as runner:
        recorder = SubstepRecorder(runner.skeleton)
        runner.substep_observer = recorder
        controller = make_controller(runner)
        obs = runner.reset()
        if callable(getattr(controller, "reset", None)):
            controller.reset()
        leads, unloaded_flags, start = [], 0, 0
        while not runner.done:
            obs = runner.step(controller(obs))
            loads = np.max(recorder.foot_load[start:] or [[0.0, 0.0]], axis=0)
            start = len(recorder.foot_load)
            floor = th.load_share * runner.skeleton.total_mass * GRAVITY
            unloaded_flags += int(((obs.flags > 0) & (loads < floor)).any())
            leads.append(float(obs.feet_x[0] - obs.feet_x[1]))
        _, velocities = runner.skeleton.link_states(velocity=True)
        masses = runner.skeleton.masses
        end_vz = float(masses @ velocities[:, 2] / masses.sum())
        # (share, RMS) from the skeleton's joint-power log, read while the runner is open
        chatter = high_frequency_share(runner.skeleton.power_log.powers(), runner.skeleton.dt,
                                       th.high_frequency_hz)
        extra = {"leads": leads, "unloaded_flag_steps": unloaded_flags, "end_vz": end_vz,
                 "mass": runner.skeleton.total_mass, "chatter": chatter}
        return _summary(runner.result()), recorder, extra


def _plain_run(config: RunConfig, make_controller) -> dict:
    with make_runner(config) as runner:
        return _summary(runner.run(make_controller(runner)))


# ------------------------------------------------------------------ measures

def lead_changes(leads, dead_band: float = 0.02) -> int:
    """How often the feet pass each other in x: sign changes of L_x - R_x.

    A lead counts once it exceeds ``dead_band`` (m), so feet side by side (a stand)
    jittering around zero pass nothing.
    """
    signs = [1 if v > 0 else -1 for v in leads if abs(v) > dead_band]
    return int(sum(a != b for a, b in zip(signs, signs[1:])))


def _measures(recorder: SubstepRecorder, extra: dict, summary: dict, th: Thresholds) -> dict:
    weight = extra["mass"] * GRAVITY
    n = len(recorder.force)
    force = np.asarray(recorder.force) / weight
    loads = np.asarray(recorder.foot_load).reshape(-1, 2) / weight
    touching = np.asarray(recorder.touching, dtype=bool)
    depth = np.asarray(recorder.penetration)[touching] * 1000.0 if touching.any() else [0.0]
    duration = n * recorder.dt
    mean_force = float(force.mean()) if n else 0.0
    # m dv = ground impulse - m g T + other impulse: what the ground did not give, per m g T.
    unexplained = (extra["end_vz"] / (GRAVITY * duration) + 1.0 - mean_force) if n else 0.0
    share, rms = extra["chatter"]
    positive_work = summary["positive_work_j"]   # the runner's sum: the fitness's too
    distance = summary["distance_m"]
    loaded = loads > th.load_share
    clamped = np.asarray(recorder.clamped).reshape(n, -1).any(axis=1)
    saturated = np.asarray(recorder.saturated).reshape(n, -1)
    return {
        "substeps": n, "mean_vertical_force_bw": mean_force,
        "unexplained_support_bw": float(unexplained),
        "penetration_p99_mm": float(np.percentile(depth, 99)),
        "penetration_max_mm": float(np.max(depth)),
        "peak_force_bw": float(force.max()) if n else 0.0,
        "clamp_substeps": int(clamped.sum()), "clamp_share": float(clamped.mean()) if n else 0.0,
        "saturation_substeps": int(saturated.any(axis=1).sum()),
        "saturation_share": float(saturated.any(axis=1).mean()) if n else 0.0,
        "saturation_by_joint": [int(v) for v in saturated.sum(axis=0)],
        "high_frequency_share": share, "high_frequency_rms_w": rms,
        "positive_work_j": positive_work,
        "cost_of_transport": (positive_work / (weight * distance)
                              if distance >= th.min_distance_scale else None),
        "duty_factor": [float(v) for v in loaded.mean(axis=0)] if n else [0.0, 0.0],
        "flight_share": float((force <= th.load_share).mean()) if n else 0.0,
        "lead_changes": lead_changes(extra["leads"]), "gait_steps": summary["gait_steps"],
        "unloaded_flag_share": extra["unloaded_flag_steps"] / max(summary["steps"], 1),
    }


def _agrees(base: dict, other: dict, th: Thresholds) -> bool:
    scale = max(abs(base["distance_m"]), th.min_distance_scale)
    close = abs(other["distance_m"] - base["distance_m"]) <= th.variant_tolerance * scale
    return close and abs(other["steps"] - base["steps"]) <= th.variant_tolerance * base["steps"]


def _criteria(runs: dict, m: dict, th: Thresholds) -> dict:
    base = runs["default"]
    judged_hf = m["high_frequency_rms_w"] >= th.high_frequency_floor_w
    return {
        "time_step": _agrees(base, runs["physics_2x"], th),
        "friction": _agrees(base, runs["friction_low"], th)
        and _agrees(base, runs["friction_high"], th),
        "free_support": abs(m["unexplained_support_bw"]) <= th.support_tolerance,
        "penetration": m["penetration_p99_mm"] < th.penetration_p99_mm,
        "velocity_clamp": m["clamp_share"] <= th.clamp_share,
        "chatter": not judged_hf or m["high_frequency_share"] < th.high_frequency_share,
    }


def validate_controller(config: RunConfig, make_controller, max_steps: int | None = None,
                        thresholds: Thresholds | None = None) -> dict:
    """Return the physical-validity report of ``make_controller(runner)``'s episode.

    ``make_controller`` is called once per world (five episodes); the controller is any
    ``obs -> targets`` callable with an optional ``reset()``.  ``max_steps`` caps every
    episode.  The report holds ``runs`` (distance, steps, reason of each variant),
    ``measures`` (ground forces, penetration, engine limits, power, gait), ``criteria``
    (name -> passed), ``failed`` and ``valid``.
    """
    th = thresholds or Thresholds()
    config = _capped(config, max_steps)
    summary, recorder, extra = _measured_run(config, make_controller, th)
    runs = {"default": summary}
    for name in VARIANTS:
        runs[name] = _plain_run(world_config(config, name), make_controller)
    measures = _measures(recorder, extra, summary, th)
    criteria = _criteria(runs, measures, th)
    failed = [name for name, passed in criteria.items() if not passed]
    return {"settings": {"physics_hz": config.sim.physics_hz, "control_hz": config.sim.control_hz,
                         "ground_friction": config.sim.ground_friction,
                         "max_steps": config.episode.max_steps},
            "thresholds": dataclasses.asdict(th), "runs": runs, "measures": measures,
            "criteria": criteria, "failed": failed, "valid": not failed}


def validate_genome(genome, config: RunConfig, max_steps: int | None = None,
                    thresholds: Thresholds | None = None) -> dict:
    """Return :func:`validate_controller`'s report for a genome (it must carry its map)."""
    OutputMap.of_genome(genome, source="the genome")   # MissingOutputMap before any physics
    return validate_controller(config, lambda _runner: controller_for(genome, config),
                               max_steps, thresholds)


# ------------------------------------------------------------------ configuration

def genome_settings(genome) -> RunConfig:
    """Return the RunConfig stored in the genome's ``metadata.sim_settings``."""
    if not carries_settings(genome):
        raise ValueError("the genome carries no metadata.sim_settings: give --config")
    return recorded_settings(genome)


def with_physics(config: RunConfig, fragment) -> RunConfig:
    """Lay a physics fragment's ``sim`` section (a preset name or YAML path) over ``config``."""
    path = preset_path(fragment)
    sim = resolve_extends(path).get("sim", {})
    data = merge_mappings(config.to_dict(), {"sim": sim})
    return run_config_from_dict(data, source=str(path))


# ------------------------------------------------------------------ report

def _run_line(label: str, run: dict) -> str:
    return f"{label:<34} {run['distance_m']:8.2f} m {run['steps']:6d} steps ({run['reason']})"


def format_report(report: dict) -> list[str]:
    """Return the report's printed lines, the verdict last."""
    s, runs, m = report["settings"], report["runs"], report["measures"]
    cot = m["cost_of_transport"]
    lines = [
        _run_line(f"default ({s['physics_hz']} Hz, friction {s['ground_friction']:g})",
                  runs["default"]),
        _run_line(f"physics at {2 * s['physics_hz']} Hz", runs["physics_2x"]),
        _run_line("friction -10 %", runs["friction_low"]),
        _run_line("friction +10 %", runs["friction_high"]),
        _run_line("targets one control step late", runs["latency"]),
        f"mean vertical ground force: {m['mean_vertical_force_bw']:.3f} BW "
        f"(support not from the ground {m['unexplained_support_bw']:+.3f} BW)",
        f"ground penetration: p99 {m['penetration_p99_mm']:.1f} mm, "
        f"max {m['penetration_max_mm']:.1f} mm",
        f"peak ground force: {m['peak_force_bw']:.2f} BW",
        f"velocity clamp: {m['clamp_share']:.2%} of substeps ({m['clamp_substeps']} of "
        f"{m['substeps']})",
        f"torque saturation: {m['saturation_share']:.2%} of substeps "
        f"({m['saturation_substeps']})",
        f"joint power above 30 Hz: {m['high_frequency_share']:.1%} "
        f"(RMS {m['high_frequency_rms_w']:.1f} W)",
        "mechanical cost of transport: " + ("n/a (under 1 m forward)" if cot is None
                                            else f"{cot:.3f}"),
        f"duty factor: left {m['duty_factor'][0]:.2f}, right {m['duty_factor'][1]:.2f}; "
        f"flight {m['flight_share']:.2%}; foot flags +1 without load "
        f"{m['unloaded_flag_share']:.1%} of steps",
        f"lead changes: {m['lead_changes']}; gait steps: {m['gait_steps']}",
    ]
    verdict = "yes" if report["valid"] else f"no ({', '.join(report['failed'])})"
    lines.append(f"physically valid: {verdict}")
    return lines


def build_parser() -> argparse.ArgumentParser:
    """Build the ``validate`` command line."""
    parser = argparse.ArgumentParser(
        prog="validate", description="Physical-validity report of a genome's gait "
                                     "(docs/physics.md, 'Physical validity').")
    parser.add_argument("genome", help="genome JSON (with its output_map)")
    parser.add_argument("--config", help="run config (preset or YAML); default: the genome's "
                                         "metadata.sim_settings")
    parser.add_argument("--physics", help="physics fragment laid over it, e.g. physics_v1")
    parser.add_argument("--max-steps", type=int, help="cap every episode at N control steps")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    return parser


def main(argv=None) -> int:
    """Print the report of one genome; exit 0 if physically valid, 1 if not, 2 on bad input."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.max_steps is not None and args.max_steps < 1:
        parser.exit(2, "validate: --max-steps must be at least 1\n")
    try:
        genome = load_genome(Path(args.genome))
        config = (run_config_from_dict(resolve_extends(preset_path(args.config)),
                                       source=args.config)
                  if args.config else genome_settings(genome))
        if args.physics:
            config = with_physics(config, args.physics)
        report = validate_genome(genome, config, args.max_steps)
    except (ValueError, OSError) as exc:   # GenomeFormatError, MissingOutputMap, ConfigError
        parser.exit(2, f"validate: {exc}\n")
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print("\n".join(format_report(report)))
    return 0 if report["valid"] else 1


if __name__ == "__main__":
    sys.exit(main())
