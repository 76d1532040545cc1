"""Fitness curves and species stack plots from ``stats.jsonl`` (see docs/DESIGN.md).

Works from plain data only: a run directory (holding ``stats.jsonl``), a path
to a JSONL file, or a list of per-generation dict rows.  Uses matplotlib's
object API with the Agg canvas (no pyplot, no global backend change).

    load_stats(run_dir_or_jsonl) -> list[dict]
    plot_fitness(run_dirs_or_stats, path, title=None) -> Path
    plot_species(stats, path, title=None) -> Path
    plot_run(run_dir) -> (fitness.png, species.png)

CLI: ``python -m evolution_manager.plots RUN_DIR [RUN_DIR ...] --out DIR``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import zlib
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

__all__ = ["StatsError", "load_stats", "plot_fitness", "plot_species", "plot_run", "main",
           "FITNESS_KEYS", "SPECIES_KEYS"]

STATS_FILE = "stats.jsonl"
FITNESS_KEYS = ("generation", "best_fitness", "mean_fitness")
SPECIES_KEYS = ("generation", "species_sizes")

COLOR_BEST = "#1f5fbf"
COLOR_MEAN = "#e07b00"


class StatsError(ValueError):
    """Statistics are missing, unreadable or lack required keys; the message says where."""


# --------------------------------------------------------------------------- loading

def _stats_path(run_dir_or_jsonl: str | os.PathLike) -> Path:
    p = Path(run_dir_or_jsonl)
    if p.is_dir():
        p = p / STATS_FILE
    if not p.is_file():
        raise StatsError(f"statistics file not found: {p}")
    return p


def load_stats(run_dir_or_jsonl: str | os.PathLike) -> list[dict]:
    """Rows of a run's ``stats.jsonl`` (a run directory or the file itself).

    Blank lines are skipped.  Rows are sorted by ``generation``; when a
    generation appears more than once (a run resumed from a checkpoint appends
    again), the last row wins.  Raises :class:`StatsError` for a missing file,
    invalid JSON (with line number), a row that is not an object, a row without
    an integer ``generation``, or an empty file.
    """
    p = _stats_path(run_dir_or_jsonl)
    by_gen: dict[int, dict] = {}
    with p.open(encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError as exc:
                raise StatsError(f"{p}:{lineno}: invalid JSON ({exc.msg})") from exc
            if not isinstance(row, dict):
                raise StatsError(f"{p}:{lineno}: expected a JSON object, got {type(row).__name__}")
            gen = row.get("generation")
            if isinstance(gen, bool) or not isinstance(gen, int):
                raise StatsError(f"{p}:{lineno}: missing or non-integer 'generation' ({gen!r})")
            by_gen[gen] = row
    if not by_gen:
        raise StatsError(f"{p}: no statistics rows")
    return [by_gen[g] for g in sorted(by_gen)]


def _rows(stats: Any, what: str) -> tuple[list[dict], str]:
    """(rows, label) from a path/run dir or a list of dict rows."""
    if isinstance(stats, (str, os.PathLike)):
        p = Path(stats)
        label = p.name if p.is_dir() else (p.parent.name or p.stem)
        return load_stats(p), label
    if isinstance(stats, Mapping):
        raise StatsError(f"{what}: expected a run directory, a stats.jsonl path or a list of "
                         f"rows, got a single dict (wrap one row in a list)")
    if isinstance(stats, Sequence) and not isinstance(stats, (bytes, bytearray)):
        rows = list(stats)
        if not rows:
            raise StatsError(f"{what}: no statistics rows")
        for i, r in enumerate(rows):
            if not isinstance(r, Mapping):
                raise StatsError(f"{what}: row {i} is {type(r).__name__}, expected a dict")
        return [dict(r) for r in rows], "run"
    raise StatsError(f"{what}: expected a run directory, a stats.jsonl path or a list of rows, "
                     f"got {type(stats).__name__}")


def _check(rows: Sequence[Mapping], keys: Sequence[str], what: str) -> None:
    for i, r in enumerate(rows):
        missing = [k for k in keys if k not in r]
        if missing:
            raise StatsError(f"{what}: row {i} (generation {r.get('generation')!r}) is missing "
                             f"key(s) {', '.join(repr(k) for k in missing)}; "
                             f"required: {', '.join(keys)}")
        g = r["generation"]
        if isinstance(g, bool) or not isinstance(g, int):
            raise StatsError(f"{what}: row {i}: 'generation' must be an integer, got {g!r}")
        for k in keys:
            if k in ("generation", "species_sizes"):
                continue
            v = r[k]
            if v is None:
                continue  # e.g. nothing evaluated; drawn as a gap
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise StatsError(f"{what}: row {i} (generation {g}): {k!r} must be a number, "
                                 f"got {v!r}")


def _series(rows: Sequence[Mapping], key: str) -> dict[int, float]:
    out = {}
    for r in rows:
        v = r.get(key)
        if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        v = float(v)
        if math.isfinite(v):
            out[int(r["generation"])] = v
    return out


def _new_figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(w, h), dpi=120)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png", facecolor="white")
    return out


# --------------------------------------------------------------------------- fitness

def _runs(run_dirs_or_stats: Any) -> list[tuple[str, list[dict]]]:
    """Normalise to [(label, rows)]: one run (path or list of rows), several runs
    (a list of paths / row lists) or a mapping label -> run."""
    what = "plot_fitness"
    if isinstance(run_dirs_or_stats, Mapping):
        if not run_dirs_or_stats:
            raise StatsError(f"{what}: no runs given")
        return [(str(k), _rows(v, f"{what}[{k!r}]")[0]) for k, v in run_dirs_or_stats.items()]
    if isinstance(run_dirs_or_stats, (str, os.PathLike)):
        rows, label = _rows(run_dirs_or_stats, what)
        return [(label, rows)]
    if isinstance(run_dirs_or_stats, Sequence) and not isinstance(run_dirs_or_stats,
                                                                   (bytes, bytearray)):
        items = list(run_dirs_or_stats)
        if not items:
            raise StatsError(f"{what}: no runs given")
        if all(isinstance(x, Mapping) for x in items):
            return [("run", _rows(items, what)[0])]
        runs = []
        for i, x in enumerate(items):
            rows, label = _rows(x, f"{what}: run {i}")
            runs.append((label if label != "run" else f"run {i}", rows))
        return runs
    raise StatsError(f"{what}: expected run directories, stats.jsonl paths or lists of rows, "
                     f"got {type(run_dirs_or_stats).__name__}")


def _quantiles(values: Sequence[float]) -> tuple[float, float, float, float, float]:
    import numpy as np
    a = np.asarray(values, dtype=float)
    q = np.percentile(a, [0, 25, 50, 75, 100])
    return tuple(float(x) for x in q)  # type: ignore[return-value]


def plot_fitness(run_dirs_or_stats: Any, path: str | os.PathLike, title: str | None = None) -> Path:
    """Best and mean fitness per generation; returns the PNG path.

    ``run_dirs_or_stats``: a run directory / stats.jsonl path / list of rows (one
    run), a list of those (several runs, e.g. seeds) or a mapping label -> run.
    One run: best and mean lines (mean +- std band when ``std_fitness`` is
    present).  Several runs: per generation, the median over runs as a line,
    the interquartile range as a dark band and min-max as a light band, for
    both best and mean fitness.  Raises :class:`StatsError` for bad input.
    """
    runs = _runs(run_dirs_or_stats)
    for label, rows in runs:
        _check(rows, FITNESS_KEYS, f"plot_fitness ({label})")
    fig = _new_figure(9.0, 5.2)
    ax = fig.add_subplot(1, 1, 1)

    if len(runs) == 1:
        label, rows = runs[0]
        best, mean = _series(rows, "best_fitness"), _series(rows, "mean_fitness")
        std = _series(rows, "std_fitness")
        gb = sorted(best)
        gm = sorted(mean)
        ax.plot(gb, [best[g] for g in gb], color=COLOR_BEST, lw=2, label="best fitness",
                marker="o" if len(gb) < 30 else None, ms=3)
        ax.plot(gm, [mean[g] for g in gm], color=COLOR_MEAN, lw=2, label="mean fitness")
        gs = [g for g in gm if g in std]
        if gs:
            ax.fill_between(gs, [mean[g] - std[g] for g in gs], [mean[g] + std[g] for g in gs],
                            color=COLOR_MEAN, alpha=0.18, lw=0, label="mean \u00b1 std")
        if gb:
            g_star = max(gb, key=lambda g: (best[g], -g))
            ax.annotate(f"{best[g_star]:.3g}", (g_star, best[g_star]), textcoords="offset points",
                        xytext=(0, 7), ha="center", fontsize=8, color=COLOR_BEST)
        default_title = f"Fitness per generation ({label})" if label != "run" else \
            "Fitness per generation"
    else:
        for key, color, name in (("best_fitness", COLOR_BEST, "best"),
                                 ("mean_fitness", COLOR_MEAN, "mean")):
            per_run = [_series(rows, key) for _, rows in runs]
            gens = sorted(set().union(*per_run))
            stats = {g: _quantiles([s[g] for s in per_run if g in s]) for g in gens}
            lo = [stats[g][0] for g in gens]
            q1 = [stats[g][1] for g in gens]
            med = [stats[g][2] for g in gens]
            q3 = [stats[g][3] for g in gens]
            hi = [stats[g][4] for g in gens]
            ax.fill_between(gens, lo, hi, color=color, alpha=0.13, lw=0,
                            label=f"{name}: min\u2013max")
            ax.fill_between(gens, q1, q3, color=color, alpha=0.30, lw=0,
                            label=f"{name}: interquartile range")
            ax.plot(gens, med, color=color, lw=2.2, label=f"{name}: median of {len(runs)} runs")
        lengths = sorted({len(rows) for _, rows in runs})
        default_title = f"Fitness per generation, {len(runs)} runs"
        if len(lengths) > 1:
            default_title += f" ({lengths[0]}\u2013{lengths[-1]} generations)"

    ax.set_title(title if title is not None else default_title, fontsize=12, weight="bold")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.grid(True, alpha=0.3)
    ax.margins(x=0.02, y=0.08)
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.legend(loc="upper left", fontsize=8.5, framealpha=0.9)
    fig.tight_layout()
    return _save(fig, path)


# --------------------------------------------------------------------------- species

def _species_id_num(sid: str) -> int:
    try:
        return int(sid)
    except ValueError:
        return zlib.crc32(sid.encode("utf-8"))


def species_color(sid: str | int):
    """Stable colour for a species id (same id -> same colour in every plot)."""
    from matplotlib import colormaps
    n = _species_id_num(str(sid))
    # step 7 through tab20 so consecutive ids get different hues
    return colormaps["tab20"]((n * 7) % 20)


def plot_species(stats: Any, path: str | os.PathLike, title: str | None = None) -> Path:
    """Stacked area of species sizes per generation, plus the species count.

    ``stats``: run directory, stats.jsonl path or list of rows with
    ``generation`` and ``species_sizes`` ({species id: members}).  Species are
    stacked in order of first appearance (oldest at the bottom); each id keeps
    one colour.  Returns the PNG path.  Raises :class:`StatsError` for bad input.
    """
    import numpy as np

    rows, label = _rows(stats, "plot_species")
    _check(rows, SPECIES_KEYS, "plot_species")
    rows = sorted(rows, key=lambda r: r["generation"])
    first: dict[str, int] = {}
    total: dict[str, float] = {}
    for i, r in enumerate(rows):
        sizes = r["species_sizes"]
        if not isinstance(sizes, Mapping):
            raise StatsError(f"plot_species: row {i} (generation {r['generation']}): "
                             f"'species_sizes' must be an object {{id: size}}, got {sizes!r}")
        for sid, n in sizes.items():
            if isinstance(n, bool) or not isinstance(n, (int, float)) or not n >= 0:
                raise StatsError(f"plot_species: row {i} (generation {r['generation']}): size of "
                                 f"species {sid!r} must be a non-negative number, got {n!r}")
            sid = str(sid)
            first.setdefault(sid, r["generation"])
            total[sid] = total.get(sid, 0) + n
    order = sorted(first, key=lambda s: (first[s], _species_id_num(s), s))
    gens = [r["generation"] for r in rows]
    Y = np.zeros((len(order), len(rows)))
    idx = {s: k for k, s in enumerate(order)}
    for j, r in enumerate(rows):
        for sid, n in r["species_sizes"].items():
            Y[idx[str(sid)], j] = n

    from matplotlib.gridspec import GridSpec
    from matplotlib.ticker import MaxNLocator
    many = len(order) > 24
    fig = _new_figure(10.5 if not many else 10.0, 6.4)
    gs = GridSpec(2, 1, figure=fig, height_ratios=[3.2, 1], hspace=0.08)
    ax = fig.add_subplot(gs[0])
    ax2 = fig.add_subplot(gs[1], sharex=ax)
    colors = [species_color(s) for s in order]
    xs, Ys = (gens, Y) if len(gens) > 1 else ([gens[0] - 0.5, gens[0] + 0.5], np.repeat(Y, 2, 1))
    if order:
        ax.stackplot(xs, Ys, colors=colors, labels=[f"species {s}" for s in order],
                     edgecolor="white", linewidth=0.4)
    ax.set_xlim(xs[0], xs[-1])
    top = float(Y.sum(axis=0).max()) if order else 1.0
    ax.set_ylim(0, top * 1.04 if top > 0 else 1)
    ax.set_ylabel("genomes per species")
    ax.grid(True, axis="y", alpha=0.3)
    ax.tick_params(labelbottom=False)
    if title is None:
        title = "Species sizes per generation" + (f" ({label})" if label != "run" else "")
    ax.set_title(title, fontsize=12, weight="bold")

    if not many:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
                  title="species (oldest first)", title_fontsize=8,
                  ncol=1 if len(order) <= 14 else 2)
    else:
        # too many for a legend: name the biggest bands where they are thickest
        cum = np.cumsum(Y, axis=0)
        for s in sorted(order, key=lambda s: -total[s])[:15]:
            k = idx[s]
            j = int(np.argmax(Y[k]))
            if Y[k, j] < 0.03 * top:
                continue
            yc = cum[k, j] - Y[k, j] / 2
            ax.text(gens[j], yc, s, ha="center", va="center", fontsize=7, color="black",
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.6))
        ax.text(1.01, 1.0, f"{len(order)} species\n(labels: the\n15 largest)",
                transform=ax.transAxes, va="top", fontsize=8)

    counts = [len([v for v in r["species_sizes"].values() if v > 0]) for r in rows]
    ax2.plot(gens, counts, color="#333333", lw=1.8, drawstyle="steps-mid", label="species",
             marker="o" if len(gens) == 1 else None)
    ax2.set_ylabel("species")
    ax2.set_xlabel("generation")
    ax2.set_ylim(0, max(counts + [1]) * 1.2)
    ax2.yaxis.set_major_locator(MaxNLocator(integer=True, nbins=4))
    if len(gens) == 1:
        ax2.set_xticks(gens)
    else:
        ax2.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax2.grid(True, alpha=0.3)
    thr = _series(rows, "compatibility_threshold")
    if thr:
        ax3 = ax2.twinx()
        g3 = sorted(thr)
        ax3.plot(g3, [thr[g] for g in g3], color="#8c3fbf", lw=1.2, ls="--",
                 label="compatibility threshold")
        ax3.set_ylabel("threshold", color="#8c3fbf")
        ax3.tick_params(axis="y", colors="#8c3fbf")
        h1, l1 = ax2.get_legend_handles_labels()
        h2, l2 = ax3.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=7.5, framealpha=0.9)
    fig.subplots_adjust(left=0.08, right=0.80 if not many else 0.86, top=0.93, bottom=0.09)
    return _save(fig, path)


# --------------------------------------------------------------------------- run / CLI

def plot_run(run_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None
             ) -> tuple[Path, Path]:
    """Write ``fitness.png`` and ``species.png`` for one run; returns their paths.

    Files go into ``out_dir`` (default: the run directory itself).
    """
    run = Path(run_dir)
    rows = load_stats(run)
    out = Path(out_dir) if out_dir is not None else (run if run.is_dir() else run.parent)
    label = run.name if run.is_dir() else run.parent.name
    f = plot_fitness(rows, out / "fitness.png", title=f"Fitness per generation ({label})")
    s = plot_species(rows, out / "species.png", title=f"Species sizes per generation ({label})")
    return f, s


def main(argv: Iterable[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m evolution_manager.plots",
        description="Fitness and species plots from run directories (stats.jsonl). One run: "
                    "fitness.png and species.png. Several runs (seeds): fitness.png with median "
                    "and bands over the runs, and species-<run>.png per run.")
    ap.add_argument("runs", nargs="+", help="run directories (or stats.jsonl files)")
    ap.add_argument("--out", "-o", help="output directory (default: the run directory for one "
                                        "run; required for several)")
    ap.add_argument("--title", help="title of the fitness plot")
    args = ap.parse_args(None if argv is None else list(argv))
    try:
        if len(args.runs) == 1:
            run = Path(args.runs[0])
            out = Path(args.out) if args.out else (run if run.is_dir() else run.parent)
            rows = load_stats(run)
            label = run.name if run.is_dir() else run.parent.name
            paths = [plot_fitness(rows, out / "fitness.png",
                                  title=args.title or f"Fitness per generation ({label})"),
                     plot_species(rows, out / "species.png",
                                  title=f"Species sizes per generation ({label})")]
        else:
            if not args.out:
                ap.error("--out DIR is required with several runs")
            out = Path(args.out)
            labels = _unique_labels([Path(r) for r in args.runs])
            runs = {lab: load_stats(r) for lab, r in zip(labels, args.runs)}
            paths = [plot_fitness(runs, out / "fitness.png", title=args.title)]
            for lab, rows in runs.items():
                paths.append(plot_species(rows, out / f"species-{lab}.png",
                                          title=f"Species sizes per generation ({lab})"))
    except StatsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


def _unique_labels(paths: Sequence[Path]) -> list[str]:
    labels = []
    for p in paths:
        lab = p.name if p.is_dir() else (p.parent.name or p.stem)
        lab = "".join(c if c.isalnum() or c in "-_." else "_" for c in lab) or "run"
        base, k = lab, 2
        while lab in labels:
            lab, k = f"{base}-{k}", k + 1
        labels.append(lab)
    return labels


if __name__ == "__main__":
    sys.exit(main())
