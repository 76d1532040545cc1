"""Curate finished runs of one experiment into a small, committable results folder.

    python -m evolution_manager.results runs/paper_exp1-seed* --out results/paper_exp1

Writes, for the runs of one experiment (one run per seed):
    config.yaml            the experiment's configuration (of the first run)
    seed<N>/stats.jsonl    per-generation statistics, stats.csv alongside
    seed<N>/champion.json  that seed's champion genome
    fitness.png            best and mean fitness per generation, band over seeds
    species.png            species sizes of the best seed (stacked)
    network.png            the best champion's network
    walk.png, walk.gif     the best champion's walking sequence
    table.md, table.json   one row per seed (the README's results table)
    seed<N>/validate.txt   that champion's physical-validity report
Each champion's episode is replayed in-process to report what it does: distance,
steps survived, termination reason, alternating steps and their mean length; the
validity report (``evolution_manager.validate``) adds its verdict, lead changes,
flight share and cost of transport, and the table names the physics it was made with.
A run started from another (``run.init_from``, a curriculum stage) counts the
generations and wall time of every stage before it ("300+100"), and their stats
are kept as ``seed<N>/stage<K>/stats.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from evolution_manager.biped_task import render_walk, replay_episode
from evolution_manager.run_config import load_run_config, physics_name
from evolution_manager.validate import format_report, validate_genome
from msg_config.files import write_text_atomic
from neat_brain.genome import load_genome
from neat_brain.statistics import read_stats


def stage_chain(run_dir: Path) -> list[Path]:
    """Return the run directories of every stage that led to ``run_dir``, first stage first."""
    chain = [Path(run_dir)]
    while True:
        source = load_run_config(chain[0] / "config.yaml").run.init_from
        if not source:
            return chain
        source = Path(source)
        earlier = source if source.is_dir() else source.parent.parent   # <run>/checkpoints/x.json
        if not (earlier / "config.yaml").is_file() or earlier in chain:
            raise FileNotFoundError(f"{chain[0]}: run.init_from {source} is not a run directory "
                                    "here (curate from the folder the runs were made in)")
        chain.insert(0, earlier)


REPLAYED_KEYS = {"distance_m": "fitness", "steps": "steps", "sim_time_s": "sim_time",
                 "reason": "reason", "gait_steps": "gait_steps",
                 "mean_step_length_m": "mean_step_length"}


def replayed_fields(result: dict) -> dict:
    """Return a table row's measured columns from an episode summary."""
    return {key: result[source] for key, source in REPLAYED_KEYS.items()}


def validity_fields(report: dict) -> dict:
    """Return a table row's columns from a validity report (``validate_genome``)."""
    m = report["measures"]
    return {"valid": report["valid"], "failed": list(report["failed"]),
            "lead_changes": m["lead_changes"], "flight_share": m["flight_share"],
            "cost_of_transport": m["cost_of_transport"]}


def judge(champion, config) -> tuple[dict, list[str]]:
    """Validate one champion: its row's validity columns and the report's printed lines."""
    report = validate_genome(champion, config)
    return validity_fields(report), format_report(report)


def write_report(seed_dir: Path, report: list[str]) -> None:
    """Write a champion's validity report beside it (``seed<N>/validate.txt``)."""
    write_text_atomic(seed_dir / "validate.txt", "\n".join(report) + "\n")


def replay(run_dir: Path, stages: list[Path] | None = None) -> tuple[dict, list[str]]:
    """One table row and the champion's validity report lines.

    ``stages`` is ``stage_chain(run_dir)`` when the caller has it.
    """
    config = load_run_config(run_dir / "config.yaml")
    champion = load_genome(run_dir / "champion.json")
    result = replay_episode(champion, config)
    validity, report = judge(champion, config)
    stage_stats = [read_stats(stage, missing_ok=True)
                   for stage in (stages or stage_chain(run_dir))]
    stats = stage_stats[-1]
    generations = "+".join(str(len(rows)) for rows in stage_stats)
    row = {"run": run_dir.name, "seed": config.seed, "physics": physics_name(config.sim),
           **replayed_fields(result), **validity,
           "generations": int(generations) if len(stage_stats) == 1 else generations,
           "wall_time_s": sum(r["wall_time"] for rows in stage_stats for r in rows),
           "hidden_nodes": champion.num_hidden(), "enabled_connections": champion.num_enabled(),
           "champion_generation": next((r["generation"] for r in stats
                                        if r["best_fitness"] >= champion.fitness), None)}
    return row, report


PHYSICS_LINES = {"v1": "Physics v1 (240 Hz, PID muscles, touch-sensing feet: physics_v1.yaml).",
                 "v2": "Physics v2, the default (960 Hz, Hill muscles, load-sensing feet).",
                 "custom": "Physics: neither v1 nor v2 (see config.yaml)."}
VALIDITY_HEAD = " valid | lead changes | flight | cost of transport |"


def table_markdown(rows: list[dict]) -> str:
    """Build the README's table; a refreshed folder also shows what evolution recorded.

    Rows that carry a validity verdict add its columns, and rows that name their
    physics put it in a line above the table.
    """
    evolved = any("evolved_distance_m" in r for r in rows)
    judged = all("valid" in r for r in rows)
    physics = sorted({r["physics"] for r in rows if "physics" in r})
    head = ("| seed | best distance (m) | steps survived | ended by | generations | wall time | "
            "hidden nodes | enabled conns | steps taken | mean step length (m) |"
            + (VALIDITY_HEAD if judged else "")
            + (" when evolved (m, steps) |" if evolved else "") + "\n"
            + "|---" * (10 + 4 * judged + evolved) + "|\n")
    lines = [_table_line(r, evolved, judged) for r in rows]
    above = "".join(PHYSICS_LINES[name] + "\n\n" for name in physics)
    return above + head + "\n".join(lines) + "\n"


def _verdict(r: dict) -> str:
    return "yes" if r["valid"] else "no: " + ", ".join(r["failed"])


def _table_line(r: dict, evolved: bool, judged: bool = False) -> str:
    line = (f"| {r['seed']} | {r['distance_m']:.3f} | {r['steps']} ({r['sim_time_s']:.1f} s) | "
            f"{r['reason']} | {r['generations']} | {r['wall_time_s'] / 60:.1f} min | "
            f"{r['hidden_nodes']} | {r['enabled_connections']} | {r['gait_steps']} | "
            f"{r['mean_step_length_m']:.3f} |")
    if judged:
        cot = r["cost_of_transport"]
        line += (f" {_verdict(r)} | {r['lead_changes']} | {r['flight_share']:.1%} | "
                 f"{'-' if cot is None else f'{cot:.2f}'} |")
    if evolved:
        line += f" {r['evolved_distance_m']:.3f}, {r['evolved_steps']} |"
    return line


def curate(run_dirs: list[Path], out: Path, render_steps: int = 1200) -> list[dict]:
    from neat_brain.pictures import draw_network, plot_fitness, plot_species

    out.mkdir(parents=True, exist_ok=True)
    chains = [stage_chain(run) for run in run_dirs]
    rows, reports = zip(*[replay(run, chain) for run, chain in zip(run_dirs, chains)])
    rows = list(rows)
    shutil.copy(run_dirs[0] / "config.yaml", out / "config.yaml")
    for run, row, chain, report in zip(run_dirs, rows, chains, reports):
        seed_dir = out / f"seed{row['seed']}"
        seed_dir.mkdir(exist_ok=True)
        for name in ("stats.jsonl", "stats.csv", "champion.json"):
            shutil.copy(run / name, seed_dir / name)
        write_report(seed_dir, report)
        for number, stage in enumerate(chain[:-1], start=1):
            (seed_dir / f"stage{number}").mkdir(exist_ok=True)
            for name in ("config.yaml", "stats.jsonl", "stats.csv"):
                shutil.copy(stage / name, seed_dir / f"stage{number}" / name)
    best_index = max(range(len(rows)), key=lambda i: rows[i]["distance_m"])
    best = run_dirs[best_index]
    plot_fitness({f"seed {r['seed']}": run for r, run in zip(rows, run_dirs)}, out / "fitness.png",
                 title=f"{out.name}: fitness over {len(rows)} seeds")
    plot_species(read_stats(best), out / "species.png",
                 title=f"{out.name}, seed {rows[best_index]['seed']}: species")
    champion = load_genome(best / "champion.json")
    draw_network(champion, out / "network.png",
                 title=f"{out.name} champion (seed {rows[best_index]['seed']})")
    render_walk(champion, load_run_config(best / "config.yaml"), out, render_steps)
    write_text_atomic(out / "table.json", json.dumps(rows, indent=1) + "\n")
    write_text_atomic(out / "table.md", table_markdown(rows))
    return rows


def refresh(folder: Path, render_steps: int = 1200) -> list[dict]:
    """Replay every committed champion of ``folder`` and rewrite its table and walk.

    For a change that moves the last bits of every episode (the phenotype's
    arithmetic, say): what evolution recorded stays (generations, wall time,
    structure), what a replay measures is measured again.  The first time, the
    old replayed figures are kept as ``evolved_distance_m`` / ``evolved_steps``.
    """
    config = load_run_config(folder / "config.yaml")
    rows = json.loads((folder / "table.json").read_text())
    for row in rows:
        champion = load_genome(folder / f"seed{row['seed']}" / "champion.json")
        result = replay_episode(champion, config)
        row.setdefault("evolved_distance_m", row["distance_m"])
        row.setdefault("evolved_steps", row["steps"])
        row.update(replayed_fields(result))
        if "valid" in row:             # a judged row is judged again
            validity, report = judge(champion, config)
            row.update(validity)
            write_report(folder / f"seed{row['seed']}", report)
    best = max(rows, key=lambda r: r["distance_m"])
    render_walk(load_genome(folder / f"seed{best['seed']}" / "champion.json"), config, folder,
                render_steps)
    write_text_atomic(folder / "table.json", json.dumps(rows, indent=1) + "\n")
    write_text_atomic(folder / "table.md", table_markdown(rows))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="results", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path,
                        help="run directories (one per seed), or with --refresh the "
                             "results/<experiment> folders to replay again")
    parser.add_argument("--out", type=Path, help="results/<experiment>")
    parser.add_argument("--refresh", action="store_true",
                        help="replay the committed champions of results/<experiment> folders "
                             "and rewrite their tables and walks")
    parser.add_argument("--render-steps", type=int, default=1200)
    args = parser.parse_args(argv)
    if args.refresh:
        for folder in args.runs:
            print(f"{folder}:\n{table_markdown(refresh(folder, args.render_steps))}")
        return 0
    if args.out is None:
        parser.error("--out is required (or --refresh)")
    rows = curate(sorted(args.runs), args.out, args.render_steps)
    print(table_markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
