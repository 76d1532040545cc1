"""A run directory: config, stats, checkpoints, champions and pictures of one run.

Layout (docs/DESIGN.md):
    config.yaml  stats.jsonl  stats.csv  checkpoints/gen-NNNN.json
    champions/gen-NNNN.json  champion.json  fitness.png  species.png
    network.png  walk.png  walk.gif  logs/
Each generation writes its stats row and champion before its checkpoint, and a
resume drops stats rows past the checkpoint, so an interruption at any point
loses at most the generation in progress.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

from evolution_manager.biped_task import genome_payload
from evolution_manager.run_config import RunConfig, save_run_config
from evolution_manager.statistics import StatisticsWriter
from msg_config.config import to_mapping
from neat_brain.genome import genome_from_dict, save_genome

_CHECKPOINT = re.compile(r"gen-(\d+)\.json$")


class RunDirectory:
    def __init__(self, path: Path, keep_before: int | None = None):
        self.path = Path(path)
        self.checkpoints = self.path / "checkpoints"
        self.champions = self.path / "champions"
        for folder in (self.checkpoints, self.champions):
            folder.mkdir(parents=True, exist_ok=True)
        self.stats = StatisticsWriter(self.path, keep_before=keep_before)

    # ------------------------------------------------------------- creation

    @classmethod
    def create(cls, config: RunConfig, preset: str) -> "RunDirectory":
        name = config.run.name or (f"{Path(str(preset)).stem}-seed{config.seed}-"
                                   f"{time.strftime('%Y%m%d-%H%M%S')}")
        path = Path(config.run.output_dir) / name
        if (path / "checkpoints").exists() and any((path / "checkpoints").iterdir()):
            raise FileExistsError(f"{path} already holds a run; use --resume {path} or another --name")
        path.mkdir(parents=True, exist_ok=True)
        save_run_config(config, path / "config.yaml")
        return cls(path)

    @classmethod
    def open(cls, path: str | Path) -> "RunDirectory":
        path = Path(path)
        if not (path / "config.yaml").exists():
            raise FileNotFoundError(f"{path} is not a run directory (no config.yaml)")
        return cls(path)

    def latest_checkpoint(self) -> Path:
        found = sorted((int(m.group(1)), p) for p in self.checkpoints.glob("gen-*.json")
                       if (m := _CHECKPOINT.search(p.name)))
        if not found:
            raise FileNotFoundError(f"{self.checkpoints} holds no checkpoint to resume from")
        return found[-1][1]

    def truncate_stats(self, next_generation: int) -> None:
        self.stats = StatisticsWriter(self.path, keep_before=next_generation)

    # ----------------------------------------------------------- generations

    def record_generation(self, population, stats: dict, config: RunConfig) -> None:
        self.stats.write(stats)
        champion = getattr(population, "generation_champion", None) or population.best_genome
        champion.fitness = champion.fitness if champion.fitness is not None else stats["best_fitness"]
        save_genome(self.champions / f"gen-{stats['generation']:04d}.json",
                    self._deployable(champion, config, stats["generation"]))

    def save_checkpoint(self, population) -> Path:
        # Named after population.generation, the next generation to evaluate
        # (gen-0005.json: generations 0-4 are complete), as Population.run does.
        path = self.checkpoints / f"gen-{population.generation:04d}.json"
        population.save_checkpoint(path)
        return path

    @staticmethod
    def _deployable(genome, config: RunConfig, generation: int):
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
        champion = self._deployable(best, config, best.metadata.get("generation", population.generation - 1))
        path = save_genome(self.path / "champion.json", champion)
        say(f"[evolve] champion: {path} (fitness {champion.fitness})")
        if config.run.render:
            for line in render_run(self.path, champion, config):
                say(line)
        return path


def render_run(run_path: Path, champion, config: RunConfig) -> list[str]:
    """Plots, the network drawing and the champion's walk; a failure costs a picture, not the run."""
    lines = []
    try:
        from evolution_manager.plots import plot_run
        written = plot_run(run_path)
        for p in (written.values() if isinstance(written, dict) else written):
            lines.append(f"[evolve] wrote {p}")
    except Exception as exc:  # noqa: BLE001 - pictures must never lose a finished run
        lines.append(f"[evolve] plots skipped: {exc}")
    try:
        from neat_brain.draw import draw_network
        lines.append(f"[evolve] wrote {draw_network(champion, run_path / 'network.png')}")
    except Exception as exc:  # noqa: BLE001
        lines.append(f"[evolve] network drawing skipped: {exc}")
    try:
        from evolution_manager.biped_task import render_walk
        paths = render_walk(champion, config, run_path, config.run.render_max_steps)
        for p in paths.values():
            lines.append(f"[evolve] wrote {p}")
    except Exception as exc:  # noqa: BLE001
        lines.append(f"[evolve] walk rendering skipped: {exc}")
    return lines
