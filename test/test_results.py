"""The committed results reproduce.

Every champion in ``results/`` walks again, in process, exactly the distance,
steps and ending its table row (and the README) reports; a row with a validity
verdict gets the same verdict and the same report (``validate.txt``) again.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from evolution_manager.biped_task import replay_episode  # noqa: E402
from evolution_manager.results import judge  # noqa: E402
from evolution_manager.run_config import load_run_config  # noqa: E402
from neat_brain.genome import load_genome  # noqa: E402

RESULTS = ROOT / "results"
ROWS = [(table.parent.name, row) for table in sorted(RESULTS.glob("*/table.json"))
        for row in json.loads(table.read_text())]


# the experiment and seed whose champion is neat_brain/champions/walker.json
SHIPPED = ("walker_frame_phase_gait", 3)


def test_every_experiment_has_a_table():
    assert {"paper_exp1", "paper_exp2", "walker", "walker_long", "paper_exp1_v2",
            "paper_exp2_v2", "walker_frame", "walker_frame_gait",
            "walker_frame_phase_gait"} <= {name for name, _ in ROWS}


@pytest.mark.parametrize("experiment, row", ROWS,
                         ids=[f"{name}-seed{row['seed']}" for name, row in ROWS])
def test_a_committed_champion_replays_its_table_row(experiment, row):
    config = load_run_config(RESULTS / experiment / "config.yaml")
    champion = load_genome(RESULTS / experiment / f"seed{row['seed']}" / "champion.json")
    result = replay_episode(champion, config)
    assert (result["fitness"], result["steps"], result["reason"], result["gait_steps"]) == \
        (row["distance_m"], row["steps"], row["reason"], row["gait_steps"])


JUDGED = [(name, row) for name, row in ROWS if "valid" in row]


@pytest.mark.parametrize("experiment, row", JUDGED,
                         ids=[f"{name}-seed{row['seed']}" for name, row in JUDGED])
def test_a_judged_champion_keeps_its_verdict_and_report(experiment, row):
    config = load_run_config(RESULTS / experiment / "config.yaml")
    seed_dir = RESULTS / experiment / f"seed{row['seed']}"
    validity, report = judge(load_genome(seed_dir / "champion.json"), config)
    assert validity == {key: row[key] for key in validity}
    assert (seed_dir / "validate.txt").read_text() == "\n".join(report) + "\n"


def test_the_shipped_walker_is_a_committed_champion_with_its_row():
    """neat_brain/champions/walker.json is results/walker_frame_phase_gait's champion."""
    shipped = json.loads((ROOT / "neat_brain" / "champions" / "walker.json").read_text())
    committed = json.loads((RESULTS / SHIPPED[0] / f"seed{SHIPPED[1]}" / "champion.json")
                           .read_text())
    genome_keys = ("key", "num_inputs", "num_outputs", "activation", "nodes", "connections",
                   "output_map")
    assert {k: shipped[k] for k in genome_keys} == {k: committed[k] for k in genome_keys}
    assert shipped["metadata"]["sim_settings"] == committed["metadata"]["sim_settings"]
    row = next(r for name, r in ROWS if (name, r["seed"]) == SHIPPED)
    assert row["valid"] and row["steps"] == 10000 and row["physics"] == "v2"
