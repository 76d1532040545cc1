"""A run directory: config, stats, checkpoints, champions and pictures of one run.

Layout (docs/DESIGN.md):
    config.yaml  stats.jsonl  stats.csv  checkpoints/gen-NNNN.json
    champions/gen-NNNN.json  champion.json  fitness.png  species.png
    network.png  walk.png  walk.gif  logs/
Each generation writes its stats row and champion before its checkpoint, and a
resume drops stats rows past the checkpoint, so an interruption at any point
loses at most the generation in progress.  Every file is written atomically
(msg_config.files); temporary files a killed writer left are removed when the
directory is opened, and a resume skips (with a warning) a newest checkpoint
that is empty or corrupt for the newest valid one.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

from evolution_manager.biped_task import genome_payload, render_walk
from evolution_manager.run_config import RunConfig, save_run_config
from neat_brain.checkpoint import CheckpointError, CheckpointMismatch, load_checkpoint
from neat_brain.reporters import Reporter
from neat_brain.statistics import StatisticsWriter
from msg_config.config import to_mapping
from msg_config.files import remove_stale_temporaries
from neat_brain.pictures import draw_network, plot_run
from neat_brain.genome import genome_from_dict, save_genome

_CHECKPOINT = re.compile(r"gen-(\d+)\.json")


class RunDirectory:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.checkpoints = self.path / "checkpoints"
        self.champions = self.path / "champions"
        for folder in (self.checkpoints, self.champions):
            folder.mkdir(parents=True, exist_ok=True)

    def remove_temporaries(self) -> None:
        """Delete the temporary files a writer killed mid-write left.

        Only in a run this process owns: in a run another process is writing,
        they are its files in progress.
        """
        for folder in (self.path, self.checkpoints, self.champions):
            remove_stale_temporaries(folder)

    # ------------------------------------------------------------- creation

    @classmethod
    def create(cls, config: RunConfig, preset: str) -> "RunDirectory":
        name = config.run.name or (f"{Path(str(preset)).stem}-seed{config.seed}-"
                                   f"{time.strftime('%Y%m%d-%H%M%S')}")
        path = Path(config.run.output_dir) / name
        if any(checkpoint_files(path / "checkpoints")):   # a leftover .tmp is no run
            raise FileExistsError(f"{path} already holds a run; "
                                  f"use --resume {path} or another --name")
        path.mkdir(parents=True, exist_ok=True)
        run = cls(path)
        run.remove_temporaries()
        save_run_config(config, path / "config.yaml")
        return run

    @classmethod
    def open(cls, path: str | Path) -> "RunDirectory":
        path = Path(path)
        if not (path / "config.yaml").exists():
            raise FileNotFoundError(f"{path} is not a run directory (no config.yaml)")
        return cls(path)

    def latest_checkpoint(self) -> Path:
        found = checkpoint_files(self.checkpoints)
        if not found:
            raise FileNotFoundError(f"{self.checkpoints} holds no checkpoint to resume from")
        return found[-1]

    def load_latest_checkpoint(self, config_hash: str | None = None, warn=print):
        """Load the newest checkpoint that loads (population, path); older stand in for broken.

        A newest checkpoint that is empty or corrupt (a power loss before its data
        reached the disk) is skipped with a warning.  One that belongs to another
        configuration (CheckpointMismatch) is refused outright: falling back would
        hide the wrong config.yaml.
        """
        found = checkpoint_files(self.checkpoints)
        if not found:
            raise FileNotFoundError(f"{self.checkpoints} holds no checkpoint to resume from")
        problems = []
        for path in reversed(found):
            try:
                return load_checkpoint(path, config_hash), path
            except CheckpointMismatch:
                raise
            except CheckpointError as exc:
                warn(f"[evolve] warning: skipping {path.name}: {exc}")
                problems.append(path.name)
        raise CheckpointError(f"{self.checkpoints}: no valid checkpoint to resume from "
                              f"({', '.join(problems)} unreadable or corrupt)")

    # ----------------------------------------------------------- generations

    def recorder(self, population, config: RunConfig) -> "RunRecorder":
        """Return the reporter that writes each generation's stats row and champion here."""
        return RunRecorder(self, population, config)

    @staticmethod
    def deployable(genome, config: RunConfig, generation: int):
        deployed = genome_from_dict(genome_payload(genome, config), source="champion")
        deployed.metadata["generation"] = generation
        deployed.metadata["seed"] = config.seed
        # What the sim must be set to for this genome's recorded distance to replay.
        deployed.metadata["sim_settings"] = {"sim": to_mapping(config.sim),
                                             "episode": to_mapping(config.episode),
                                             "inputs": to_mapping(config.inputs),
                                             "fitness": to_mapping(config.fitness)}
        return deployed

    # ----------------------------------------------------------------- end

    def finish(self, population, config: RunConfig, say=print) -> Path:
        best = population.best_genome
        champion = self.deployable(best, config,
                                   best.metadata.get("generation", population.generation - 1))
        path = save_genome(self.path / "champion.json", champion)
        say(f"[evolve] champion: {path} (fitness {champion.fitness})")
        if config.run.render:
            for line in render_run(self.path, champion, config):
                say(line)
        return path


class RunRecorder(Reporter):
    """Writes a generation's stats row and its champion (deployable) into the run directory.

    Each generation's row and champion are written before its checkpoint, and
    rows past the population's generation are dropped when the recorder is made,
    so an interruption at any point loses at most the generation in progress.
    """

    def __init__(self, run: RunDirectory, population, config: RunConfig):
        self.run = run
        self.config = config
        self.stats = StatisticsWriter(run.path, keep_before=population.generation)

    def end_generation(self, population, stats: dict) -> None:
        self.stats.write(stats)
        champion = population.generation_champion
        save_genome(self.run.champions / f"gen-{stats['generation']:04d}.json",
                    self.run.deployable(champion, self.config, stats["generation"]))


def checkpoint_files(folder: Path) -> list[Path]:
    """``gen-NNNN.json`` files in ``folder``, oldest first (none for a missing folder)."""
    if not folder.is_dir():
        return []
    found = sorted((int(m.group(1)), p) for p in folder.glob("gen-*.json")
                   if (m := _CHECKPOINT.fullmatch(p.name)))
    return [p for _, p in found]


def render_run(run_path: Path, champion, config: RunConfig) -> list[str]:
    """Draw the plots, the network and the champion's walk; a failure costs a picture only."""
    lines = []
    try:
        written = plot_run(run_path)
        for p in (written.values() if isinstance(written, dict) else written):
            lines.append(f"[evolve] wrote {p}")
    except Exception as exc:  # noqa: BLE001 - pictures must never lose a finished run
        lines.append(f"[evolve] plots skipped: {exc}")
    try:
        lines.append(f"[evolve] wrote {draw_network(champion, run_path / 'network.png')}")
    except Exception as exc:  # noqa: BLE001
        lines.append(f"[evolve] network drawing skipped: {exc}")
    try:
        paths = render_walk(champion, config, run_path, config.run.render_max_steps)
        for p in paths.values():
            lines.append(f"[evolve] wrote {p}")
    except Exception as exc:  # noqa: BLE001
        lines.append(f"[evolve] walk rendering skipped: {exc}")
    return lines
