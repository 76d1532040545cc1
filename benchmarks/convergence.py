"""The convergence study that chose the default physics (docs/physics.md, "Convergence study").

    python benchmarks/convergence.py [--stand-steps 1200] [--motion-steps 300]
                                     [--figure docs/figures/convergence.png]

Each row is one physics setting, run as it is and at twice its physics rate:

* **stand**: the standing pose held for 20 s (every termination rule off): the largest
  torso pitch, the mean vertical ground force in body weights and the 99th percentile of
  the contact penetration;
* **sine** and **random**: two fixed open-loop target sequences for 5 s (biped_sim's
  built-in ``sine`` gait, which falls, and uniform random targets held 15 steps, seed
  3): the largest distance between the centre-of-mass paths (x, z) at the rate and at
  twice the rate, and for random the share of joint power above 30 Hz (chatter);
* **rate**: control steps per second of the standing episode (one core; only a
  comparison within the run, the machine's load moves all rows).

The motion agrees when the two paths stay within a few centimetres; the default is the
cheapest row whose every figure passes.  With ``--figure`` the centre-of-mass paths of
the sine motion and the standing pitch traces are drawn.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from biped_sim.config import EpisodeConfig, SimConfig  # noqa: E402
from biped_sim.episode import EpisodeRunner  # noqa: E402
from biped_sim.model import DEFAULT_MODEL_FILE  # noqa: E402
from biped_sim.render import make_controller  # noqa: E402
from biped_sim.skeleton import GRAVITY  # noqa: E402
from evolution_manager.run_config import load_run_config  # noqa: E402
from evolution_manager.validate import SubstepRecorder  # noqa: E402


def model_without_servo_override() -> str:
    """Write a model file whose hill servo uses the PID's own gains (ankle kd 4)."""
    data = yaml.safe_load(Path(DEFAULT_MODEL_FILE).read_text())
    data["hill"].pop("servo", None)
    handle = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
    with handle:
        yaml.safe_dump(data, handle)
    return handle.name


def settings() -> dict[str, SimConfig]:
    """Return the rows of the study: name -> SimConfig."""
    v1, v2 = load_run_config("physics_v1").sim, SimConfig()
    engine = v2.engine
    compliant = dataclasses.replace(engine, contact_stiffness=2e5, contact_damping=1500.0)
    return {
        "physics_v1 (240 Hz, pid_v1)": v1,
        "v1 at 960 Hz": dataclasses.replace(v1, physics_hz=960),
        "v2 at 480 Hz": dataclasses.replace(v2, physics_hz=480),
        "v2 (960 Hz, hill) default": v2,
        "v2, 10 solver iterations": dataclasses.replace(v2, solver_iterations=10),
        "v2, compliant contacts": dataclasses.replace(v2, engine=compliant),
        "v2, ankle servo kd 4": dataclasses.replace(
            v2, model_file=model_without_servo_override()),
    }


def run(sim: SimConfig, controller: str, steps: int) -> dict:
    """Run one open-loop episode with every rule off: its COM path and substep measures."""
    episode = EpisodeConfig(max_steps=steps).only_rules()
    with EpisodeRunner(sim=sim, episode=episode) as runner:
        recorder = SubstepRecorder(runner.skeleton)
        runner.substep_observer = recorder
        control = make_controller(controller, runner, seed=3)
        obs = runner.reset()
        if callable(getattr(control, "reset", None)):
            control.reset()
        path, pitch = [obs.com[[0, 2]].copy()], [0.0]
        start = time.perf_counter()
        while not runner.done:
            obs = runner.step(control(obs))
            path.append(obs.com[[0, 2]].copy())
            pitch.append(math.degrees(obs.torso_pitch))
        seconds = time.perf_counter() - start
        weight = runner.skeleton.total_mass * GRAVITY
        touching = np.asarray(recorder.touching, dtype=bool)
        depth = np.asarray(recorder.penetration)[touching] * 1000.0 if touching.any() else [0.0]
        share = runner.result().high_frequency_share   # the skeleton's joint-power log
        return {"path": np.asarray(path), "pitch": np.asarray(pitch),
                "force_bw": float(np.mean(recorder.force) / weight),
                "penetration_p99_mm": float(np.percentile(depth, 99)),
                "high_frequency_share": share, "rate": steps / seconds}


def doubled(sim: SimConfig) -> SimConfig:
    """Return the same physics at twice the rate."""
    return dataclasses.replace(sim, physics_hz=2 * sim.physics_hz)


def deviation_cm(a: dict, b: dict) -> float:
    """Return the largest distance between two centre-of-mass paths, cm."""
    return float(np.linalg.norm(a["path"] - b["path"], axis=1).max() * 100.0)


def study_row(sim: SimConfig, stand_steps: int, motion_steps: int) -> tuple[dict, dict]:
    """Measure one setting; the second dict keeps the traces for the figure."""
    stand = run(sim, "stand", stand_steps)
    sine, sine_2x = run(sim, "sine", motion_steps), run(doubled(sim), "sine", motion_steps)
    rand, rand_2x = run(sim, "random", motion_steps), run(doubled(sim), "random", motion_steps)
    row = {"max_pitch_deg": float(np.abs(stand["pitch"]).max()),
           "force_bw": stand["force_bw"], "penetration_p99_mm": stand["penetration_p99_mm"],
           "sine_dev_cm": deviation_cm(sine, sine_2x),
           "random_dev_cm": deviation_cm(rand, rand_2x),
           "random_hf_share": rand["high_frequency_share"], "rate": stand["rate"]}
    return row, {"stand_pitch": stand["pitch"], "sine": sine["path"], "sine_2x": sine_2x["path"]}


def print_row(name: str, row: dict) -> None:
    """Print one line of the table."""
    print(f"| {name} | {row['max_pitch_deg']:.2f} | {row['force_bw']:.3f} | "
          f"{row['penetration_p99_mm']:.2f} | {row['sine_dev_cm']:.2f} | "
          f"{row['random_dev_cm']:.2f} | {row['random_hf_share']:.3f} | {row['rate']:.0f} |",
          flush=True)


def draw(traces: dict, path: Path, control_dt: float) -> None:
    """Draw the standing pitch of every row and the sine motion's COM paths of the default."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for name, trace in traces.items():
        t = np.arange(len(trace["stand_pitch"])) * control_dt
        left.plot(t, np.clip(trace["stand_pitch"], -10, 10), label=name, lw=1)
    left.set(xlabel="s", ylabel="torso pitch, deg (clipped at 10)", title="standing, 20 s")
    left.legend(fontsize=7)
    default = next(v for k, v in traces.items() if "default" in k)
    for key, style in (("sine", "-"), ("sine_2x", "--")):
        right.plot(default[key][:, 0], default[key][:, 1], style, label=key.replace(
            "sine_2x", "1920 Hz").replace("sine", "960 Hz"))
    right.set(xlabel="COM x, m", ylabel="COM z, m", title="open-loop sine motion, 5 s (v2)")
    right.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main(argv=None) -> int:
    """Run the study and print its table (and the figure)."""
    parser = argparse.ArgumentParser(prog="convergence", description=__doc__.split("\n")[0])
    parser.add_argument("--stand-steps", type=int, default=1200)
    parser.add_argument("--motion-steps", type=int, default=300)
    parser.add_argument("--figure", type=Path, default=None)
    parser.add_argument("--only", default=None, help="run only rows whose name contains this")
    args = parser.parse_args(argv)
    print("| physics | stand: max pitch deg | stand: ground force BW | stand: penetration "
          "p99 mm | sine: COM dev vs 2x cm | random: COM dev vs 2x cm | random: power > 30 Hz"
          " | control steps/s |")
    print("|---|---|---|---|---|---|---|---|")
    traces = {}
    for name, sim in settings().items():
        if args.only and args.only not in name:
            continue
        row, traces[name] = study_row(sim, args.stand_steps, args.motion_steps)
        print_row(name, row)
    if args.figure and traces:
        draw(traces, args.figure, 1.0 / SimConfig().control_hz)
    return 0


if __name__ == "__main__":
    sys.exit(main())
