r"""Fitness, novelty search and their blend on one evaluation budget, several seeds each.

Each run is a real ``evolve`` (in process, bit-identical to the graph) of a preset
with ``neat.selection`` set to the mode; every champion then gets the validity
report (``validate --json``).  One table, as Lehman & Stanley (2011) compared
theirs: best fitness (the task's: a distance in m), whether the champion survived its
whole episode, whether it passes the validity report (and why not), lead changes,
evaluations until the first genome lasted a whole episode, wall time.

    .venv/bin/python benchmarks/novelty_compare.py --config quick --seeds 1 2 3
    .venv/bin/python benchmarks/novelty_compare.py --generations 3 --population 20 \
        --max-steps 200 --seeds 1                                  # a smoke test

Runs already in ``--out`` are resumed (``evolve --resume``) or, when finished, only
read: an interrupted comparison continues where it stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from evolution_manager.run_config import load_run_config, override  # noqa: E402
from neat_brain.statistics import read_stats  # noqa: E402

MODES = ("fitness", "novelty", "blend")


def run_config_file(args, mode: str, seed: int, folder: Path) -> Path:
    """Write the run's whole configuration: the preset with the mode, seed and budget."""
    changes = {"neat.selection": mode, "seed": seed}
    for key, value in (("run.generations", args.generations),
                       ("neat.population_size", args.population),
                       ("episode.max_steps", args.max_steps)):
        if value is not None:
            changes[key] = value
    config = override(load_run_config(args.config), **changes)
    path = folder / f"{mode}-s{seed}.yaml"
    path.write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    return path


def evolve(args, mode: str, seed: int, out: Path) -> tuple[Path, float]:
    """Run (or resume, or just read) one mode and seed; (run directory, wall seconds)."""
    name = f"{mode}-s{seed}"
    run_dir = out / name
    command = [sys.executable, "-m", "evolution_manager.evolve", "--backend", "inprocess",
               "--workers", str(args.workers), "--no-render"]
    if (run_dir / "checkpoints").is_dir():
        if (run_dir / "champion.json").is_file() and _finished(run_dir):
            return run_dir, _wall(run_dir)
        command += ["--resume", str(run_dir)]
    else:
        command += ["--config", str(run_config_file(args, mode, seed, out)),
                    "--output-dir", str(out), "--name", name]
    print(f"[compare] {name}: {' '.join(command[1:])}", flush=True)
    subprocess.run(command, cwd=ROOT, check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return run_dir, _wall(run_dir)


def _finished(run_dir: Path) -> bool:
    generations = yaml.safe_load((run_dir / "config.yaml").read_text())["run"]["generations"]
    rows = read_stats(run_dir, missing_ok=True)
    return bool(rows) and rows[-1]["generation"] + 1 >= generations


def _wall(run_dir: Path) -> float:
    return sum(row["wall_time"] for row in read_stats(run_dir))


def first_full_episode(rows: list[dict]) -> int | None:
    """Count the evaluations to the end of the first generation where an episode lasted."""
    for row in rows:
        if (row.get("termination_reasons") or {}).get("max_steps", 0) > 0:
            return row["total_evaluations"]
    return None


def validate(run_dir: Path) -> dict:
    """Give the champion's validity report (``validate`` exits 1 for an invalid gait)."""
    done = subprocess.run([sys.executable, "-m", "evolution_manager.validate",
                           str(run_dir / "champion.json"), "--json"], cwd=ROOT,
                          capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    if done.returncode not in (0, 1):
        raise RuntimeError(f"validate failed on {run_dir}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def row_for(mode: str, seed: int, run_dir: Path, wall: float) -> dict:
    rows = read_stats(run_dir)
    report = validate(run_dir)
    default = report["runs"]["default"]
    return {"mode": mode, "seed": seed, "best_fitness": max(r["best_fitness"] for r in rows),
            "champion_steps": default["steps"], "champion_end": default["reason"],
            "full_episode": default["reason"] == "max_steps", "valid": report["valid"],
            "failed": report["failed"], "lead_changes": report["measures"]["lead_changes"],
            "gait_steps": report["measures"]["gait_steps"],
            "flight_share": report["measures"]["flight_share"],
            "evaluations_to_full_episode": first_full_episode(rows),
            "evaluations": rows[-1]["total_evaluations"],
            "archive_size": rows[-1].get("archive_size"), "wall_s": wall}


def table(rows: list[dict]) -> str:
    lines = ["| mode | seed | best fitness | champion lasts | valid | lead changes | "
             "flight | evals to first full episode | evals | archive | wall |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lasts = "whole episode" if r["full_episode"] else \
            f"{r['champion_steps']} steps ({r['champion_end']})"
        valid = "yes" if r["valid"] else "no: " + ", ".join(r["failed"])
        first = "-" if r["evaluations_to_full_episode"] is None else \
            f"{r['evaluations_to_full_episode']:,}"
        lines.append(f"| {r['mode']} | {r['seed']} | {r['best_fitness']:.3f} | {lasts} | "
                     f"{valid} | {r['lead_changes']} | {r['flight_share']:.1%} | {first} | "
                     f"{r['evaluations']:,} | {r['archive_size'] or '-'} | "
                     f"{r['wall_s'] / 60:.1f} min |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="quick", help="preset or YAML (default: quick)")
    parser.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--generations", type=int, help="the budget (default: the preset's)")
    parser.add_argument("--population", type=int)
    parser.add_argument("--max-steps", type=int)
    parser.add_argument("--workers", type=int, default=1, help="processes per run")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "novelty_compare")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    rows = []
    for seed in args.seeds:
        for mode in args.modes:
            run_dir, wall = evolve(args, mode, seed, args.out)
            rows.append(row_for(mode, seed, run_dir, wall))
            print(f"[compare] {mode}-s{seed}: best {rows[-1]['best_fitness']:.3f}, "
                  f"{time.monotonic() - started:.0f} s so far", flush=True)
    text = table(rows)
    (args.out / "table.md").write_text(text + "\n")
    (args.out / "rows.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
