"""Per-generation statistics rows -> stats.jsonl (every key) and stats.csv (scalars).

The row keys are the contract in docs/DESIGN.md (``STATS_KEYS``).  This is also
the one reader of those files (:func:`read_stats`): the run plots, the results
tables and a resumed run's writer all see the same rows.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics as pystats
import warnings
from pathlib import Path
from typing import Iterable

from msg_config.files import append_text_durable, write_text_atomic

STATS_KEYS = ("generation", "best_fitness", "mean_fitness", "std_fitness", "median_fitness",
              "num_species", "species_sizes", "species_best", "evaluations",
              "total_evaluations", "wall_time", "eval_time", "evolve_time", "best_key",
              "best_hidden_nodes", "best_enabled_connections", "mean_hidden_nodes",
              "mean_enabled_connections", "compatibility_threshold", "termination_reasons",
              "counters")
MAPPING_KEYS = ("species_sizes", "species_best", "termination_reasons", "counters")
SCALAR_KEYS = tuple(k for k in STATS_KEYS if k not in MAPPING_KEYS)
TIME_KEYS = ("wall_time", "eval_time", "evolve_time")


def fitness_summary(values: list[float]) -> dict:
    return {"best_fitness": max(values), "mean_fitness": pystats.fmean(values),
            "std_fitness": pystats.pstdev(values) if len(values) > 1 else 0.0,
            "median_fitness": pystats.median(values)}


def stats_paths(path: str | Path) -> tuple[Path, Path]:
    """(jsonl, csv) for a directory or a ``.jsonl`` file path (a directory named x.jsonl too)."""
    path = Path(path)
    if path.suffix == ".jsonl" and not path.is_dir():
        return path, path.with_suffix(".csv")
    return path / "stats.jsonl", path / "stats.csv"


class StatsError(ValueError):
    """Statistics are missing, unreadable or lack required keys; the message says where."""


class StatsWarning(UserWarning):
    """A statistics file ended in half a row (a crash or a full disk); the row was dropped."""


def read_stats(path: str | Path, missing_ok: bool = False) -> list[dict]:
    """Rows of ``stats.jsonl`` (a run directory or the file itself), sorted by generation.

    Blank lines are skipped.  When a generation appears more than once (a run
    resumed from a checkpoint appends again), the last row wins.  A missing file,
    invalid JSON (with its line number), a row that is not an object or has no
    integer ``generation``, and a file without rows raise :class:`StatsError`;
    with ``missing_ok`` a missing or empty file reads as ``[]`` (a run that has
    not finished a generation yet).
    """
    jsonl = Path(path) if Path(path).is_file() else stats_paths(path)[0]
    if not jsonl.is_file():
        if missing_ok:
            return []
        raise StatsError(f"statistics file not found: {jsonl}")
    rows, _complete = _read_rows(jsonl)
    if not rows and not missing_ok:
        raise StatsError(f"{jsonl}: no statistics rows")
    return rows


def _read_rows(jsonl: Path) -> tuple[list[dict], bool]:
    """Rows by generation (last wins) and whether the file ended in a whole line.

    A last line without its newline that is not valid JSON is what a writer
    stopped mid-row leaves: it is dropped with a :class:`StatsWarning`.
    """
    try:
        text = jsonl.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise StatsError(f"{jsonl}: not UTF-8 text (byte offset {exc.start})") from None
    lines = text.split("\n")
    tail = lines.pop()      # "" when the file ends in a newline
    complete = not tail
    if tail.strip():
        try:
            json.loads(tail)
            lines.append(tail)   # a whole row, only its newline missing
        except json.JSONDecodeError:
            warnings.warn(f"{jsonl}:{len(lines) + 1}: dropped a partial last row (the writer "
                          f"was stopped mid-row)", StatsWarning, stacklevel=3)
    by_generation: dict[int, dict] = {}
    for lineno, line in enumerate(lines, 1):
        if line.strip():
            row = _parse_row(line, f"{jsonl}:{lineno}")
            by_generation[row["generation"]] = row
    return [by_generation[g] for g in sorted(by_generation)], complete


def _parse_row(line: str, where: str) -> dict:
    try:
        row = json.loads(line)
    except json.JSONDecodeError as exc:
        raise StatsError(f"{where}: invalid JSON ({exc.msg})") from None
    if not isinstance(row, dict):
        raise StatsError(f"{where}: expected a JSON object, got {type(row).__name__}")
    generation = row.get("generation")
    if isinstance(generation, bool) or not isinstance(generation, int):
        raise StatsError(f"{where}: missing or non-integer 'generation' ({generation!r})")
    return row


class StatisticsWriter:
    """Appends rows to stats.jsonl and stats.csv, each append fsynced.

    ``keep_before`` (the generation a resumed run starts at) drops rows of
    generations that will be run again, so a resume after a crash does not
    leave duplicates.  Any rewrite (those rows, a partial last row, a missing or
    partial CSV mirror) replaces both files atomically: a crash during it
    leaves the old files whole.
    """

    def __init__(self, path: str | Path, keep_before: int | None = None):
        self.jsonl, self.csv = stats_paths(path)
        self.jsonl.parent.mkdir(parents=True, exist_ok=True)
        rows, complete = _read_rows(self.jsonl) if self.jsonl.is_file() else ([], True)
        stale = keep_before is not None and any(r["generation"] >= keep_before for r in rows)
        if stale:
            rows = [r for r in rows if r["generation"] < keep_before]
        if stale or not complete or (rows and not _ends_whole(self.csv)):
            self._rewrite(rows)

    def _rewrite(self, rows: Iterable[dict]) -> None:
        rows = list(rows)
        table = io.StringIO(newline="")
        writer = csv.writer(table)
        writer.writerow(SCALAR_KEYS)
        writer.writerows(_csv_row(r) for r in rows)
        # The CSV first: the JSONL is the record the CSV is rebuilt from.
        write_text_atomic(self.csv, table.getvalue())
        write_text_atomic(self.jsonl, "".join(json.dumps(r, allow_nan=False) + "\n"
                                              for r in rows))

    def write(self, row: dict) -> None:
        append_text_durable(self.jsonl, json.dumps(row, allow_nan=False) + "\n")
        table = io.StringIO(newline="")
        writer = csv.writer(table)
        if not self.csv.exists():
            writer.writerow(SCALAR_KEYS)
        writer.writerow(_csv_row(row))
        append_text_durable(self.csv, table.getvalue())


def _ends_whole(path: Path) -> bool:
    """Return True for an existing file that ends in a newline (no partial last line)."""
    try:
        with path.open("rb") as handle:
            handle.seek(0, 2)
            if handle.tell() == 0:
                return False
            handle.seek(-1, 2)
            return handle.read(1) == b"\n"
    except OSError:
        return False


def _csv_row(row: dict) -> list:
    values = []
    for key in SCALAR_KEYS:
        value = row.get(key)
        missing = value is None or (isinstance(value, float) and not math.isfinite(value))
        values.append("" if missing else value)
    return values
