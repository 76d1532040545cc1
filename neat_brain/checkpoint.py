"""Versioned JSON checkpoints of a Population (never pickle).

Everything the next generation depends on is saved: config, genomes (in
order), species (keys, records, representatives, members), innovation tables,
the stall record, counters, the restart record, the best genome, both RNG states
and, under novelty search, the novelty archive.  Floats go
through ``repr`` in JSON, which round-trips exactly, so a resumed run is
bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import json
import math
import random
import re
from pathlib import Path

import numpy as np

from neat_brain.innovation import InnovationTracker
from neat_brain.config import NeatConfig
from neat_brain.novelty import NoveltyArchive
from neat_brain.population import Population, new_archive
from neat_brain.reporters import Reporter
from neat_brain.reproduction import StallRecord
from neat_brain.species import Species, SpeciesSet
from neat_brain.genome import (MAX_NODES, GenomeFormatError, genome_from_dict, genome_to_dict,
                               parse_json, read_json_text, write_text_atomic)

CHECKPOINT_FORMAT = "neat-checkpoint"
CHECKPOINT_VERSION = 1
# Limits of a checkpoint (docs/DESIGN.md, "Crash safety and hostile files").
MAX_CHECKPOINT_BYTES = 1 << 30
MAX_GENERATION = 1_000_000
MAX_POPULATION = 100_000
_NAME = re.compile(r"gen-(\d+)\.json$")


class CheckpointError(ValueError):
    """A checkpoint file is unreadable, of an unknown version or inconsistent."""


class CheckpointMismatch(CheckpointError):
    """A valid checkpoint that belongs to another configuration than the one given."""


def _finite_or_none(value: float):
    return value if math.isfinite(value) else None


def _or_minus_inf(value):
    return float("-inf") if value is None else float(value)


def checkpoint_to_dict(population) -> dict:
    index = {id(g): i for i, g in enumerate(population.genomes)}
    species = []
    for s in population.species_set.species.values():
        species.append({"key": s.key, "created": s.created, "last_improved": s.last_improved,
                        "best_fitness": _finite_or_none(s.best_fitness),
                        "representative": genome_to_dict(s.representative),
                        "members": [index[id(g)] for g in s.members]})
    version, state, gauss = population.rng.getstate()
    return {
        "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
        "config": population.config.to_dict(), "seed": population.seed,
        "num_inputs": population.num_inputs, "num_outputs": population.num_outputs,
        "generation": population.generation,
        "total_evaluations": population.total_evaluations, "next_key": population.next_key,
        "stall": {"best_fitness": _finite_or_none(population.stall.best_fitness),
                  "last_improved": population.stall.last_improved},
        "innovation": population.tracker.to_dict(),
        "species_set": {"next_key": population.species_set.next_key,
                        "threshold": population.species_set.threshold, "species": species},
        "genomes": [genome_to_dict(g) for g in population.genomes],
        "best_genome": (None if population.best_genome is None
                        else genome_to_dict(population.best_genome)),
        "generation_champion": (None if population.generation_champion is None
                                else genome_to_dict(population.generation_champion)),
        "rng": {"python": [version, list(state), gauss],
                "numpy": population.np_rng.bit_generator.state},
        "novelty": None if population.novelty is None else population.novelty.to_dict(),
        "restarts": {"count": population.restarts, "attempt_start": population.attempt_start,
                     "attempt_best": _finite_or_none(population.attempt_best),
                     "attempt_improved": population.attempt_improved},
    }


def save_checkpoint(path: str | Path, population, config_hash: str | None = None) -> Path:
    """Write the checkpoint atomically and durably (msg_config.files.write_text_atomic).

    ``config_hash`` (the digest of the configuration the run belongs to) is
    stored, and :func:`load_checkpoint` refuses the file for another one.
    """
    path = Path(path)
    data = checkpoint_to_dict(population)
    if config_hash is not None:
        data["config_hash"] = str(config_hash)
    write_text_atomic(path, json.dumps(data, allow_nan=False))
    return path


def load_checkpoint(path: str | Path, config_hash: str | None = None) -> Population:
    """Read, check and rebuild a checkpoint; problems raise CheckpointError.

    With ``config_hash``, a checkpoint that stores another hash raises
    :class:`CheckpointMismatch` (a checkpoint from before hashes resumes).  A
    ``gen-NNNN.json`` file must hold generation NNNN.
    """
    path = Path(path)
    try:
        data = parse_json(read_json_text(path, MAX_CHECKPOINT_BYTES), path,
                          max_chars=MAX_CHECKPOINT_BYTES)
        _check_name(data, path)
        _check_hash(data, config_hash, path)
        return checkpoint_from_dict(data, source=str(path))
    except GenomeFormatError as exc:
        raise CheckpointError(str(exc).replace("invalid genome: ", "invalid checkpoint: ", 1)
                              if exc.source == str(path) else str(exc)) from None
    except (KeyError, TypeError, ValueError, IndexError, OverflowError) as exc:
        if isinstance(exc, CheckpointError):
            raise
        detail = f"{type(exc).__name__}: {exc}"
        raise CheckpointError(f"{path}: invalid checkpoint: {_short(detail, 300)}") from None


def _check_name(data, path: Path) -> None:
    match = _NAME.search(path.name)
    if match and isinstance(data, dict) and data.get("generation") != int(match.group(1)):
        raise CheckpointError(f"{path}: holds generation {_short(repr(data.get('generation')))}"
                              f", not the {int(match.group(1))} of its name")


def _check_hash(data, config_hash: str | None, path: Path) -> None:
    stored = data.get("config_hash") if isinstance(data, dict) else None
    if config_hash is not None and stored is not None and stored != config_hash:
        raise CheckpointMismatch(f"{path}: belongs to another configuration (its hash "
                                 f"{_short(str(stored))}, the run's config.yaml gives "
                                 f"{config_hash})")


def _short(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


def checkpoint_from_dict(data: dict, source: str = "<checkpoint>") -> Population:
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{source}: not a {CHECKPOINT_FORMAT} file")
    if data.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{source}: unknown checkpoint version "
                              f"{_short(repr(data.get('version')))}")
    check_fields(data, source)
    # Checkpoints written before threshold_control existed were made with the step
    # rule: they resume with it, not with today's default.
    config_data = {"threshold_control": "step", **data["config"]}
    config = NeatConfig.from_dict(config_data, source=f"{source} (config)")
    population = Population.__new__(Population)
    population.config = config
    population.seed = int(data["seed"])
    population.num_inputs = int(data["num_inputs"])
    population.num_outputs = int(data["num_outputs"])
    population.generation = int(data["generation"])
    population.total_evaluations = int(data["total_evaluations"])
    population.next_key = int(data["next_key"])
    population.stall = StallRecord(_or_minus_inf(data["stall"]["best_fitness"]),
                                   int(data["stall"]["last_improved"]))
    population.tracker = InnovationTracker.from_dict(data["innovation"])
    population.genomes = [genome_from_dict(g, f"{source} genomes[{i}]")
                          for i, g in enumerate(data["genomes"])]
    population.species_set = _species_set_from_dict(data["species_set"], population.genomes,
                                                    source)
    best = data["best_genome"]
    population.best_genome = None if best is None else genome_from_dict(best, f"{source} best")
    champion = data.get("generation_champion")
    population.generation_champion = (None if champion is None else
                                      genome_from_dict(champion, f"{source} champion"))
    population.solution = None
    population.evaluations_before = population.total_evaluations
    population.rng = random.Random()
    version, state, gauss = data["rng"]["python"]
    population.rng.setstate((version, tuple(state), gauss))
    population.np_rng = np.random.Generator(np.random.PCG64())
    population.np_rng.bit_generator.state = data["rng"]["numpy"]
    population.novelty = _novelty_from_dict(data.get("novelty"), config, source)
    # Checkpoints written before restarts existed: no restart yet, no attempt record.
    restarts = data.get("restarts") or {"count": 0, "attempt_start": 0}
    population.restarts = int(restarts["count"])
    population.attempt_start = int(restarts["attempt_start"])
    population.attempt_best = _or_minus_inf(restarts.get("attempt_best"))
    population.attempt_improved = int(restarts.get("attempt_improved", population.generation))
    return population


def _novelty_from_dict(data, config: NeatConfig, source: str):
    """Rebuild the archive a checkpoint holds (None or no key: a fresh one for its config)."""
    if data is None:
        return new_archive(config)
    if config.selection == "fitness":
        raise CheckpointError(f"{source}: invalid checkpoint: a novelty archive, but its "
                              "config's selection is 'fitness'")
    try:
        return NoveltyArchive.from_dict(data, source)
    except ValueError as exc:
        raise CheckpointError(str(exc)) from None


def checkpoint_path(directory: str | Path, generation: int) -> Path:
    """``directory/gen-NNNN.json``: NNNN is the next generation to run."""
    return Path(directory) / f"gen-{generation:04d}.json"


class Checkpointer(Reporter):
    """Saves a checkpoint after every ``every``-th generation and after the last one.

    A checkpoint is named after the generation it starts (gen-0005.json: generations
    0-4 are complete).  The generation that found a solution is not reproduced and
    gets no checkpoint of its own: the one it started from is on disk when
    ``every`` is 1.
    """

    def __init__(self, directory: str | Path, every: int = 1,
                 last_generation: int | None = None, config_hash: str | None = None):
        self.directory = Path(directory)
        self.every = max(1, int(every))
        self.last_generation = last_generation
        self.config_hash = config_hash

    def end_generation(self, population, stats: dict) -> None:
        if population.solution is not None:
            return
        last = self.last_generation is not None and population.generation >= self.last_generation
        if population.generation % self.every == 0 or last:
            self.save(population)

    def save(self, population) -> Path:
        return save_checkpoint(checkpoint_path(self.directory, population.generation), population,
                               self.config_hash)


def _species_set_from_dict(data: dict, genomes: list, source: str) -> SpeciesSet:
    species_set = SpeciesSet(float(data["threshold"]))
    species_set.next_key = int(data["next_key"])
    for item in data["species"]:
        rep = genome_from_dict(item["representative"], f"{source} species {item['key']}")
        species = Species(int(item["key"]), int(item["created"]), rep)
        species.last_improved = int(item["last_improved"])
        species.best_fitness = _or_minus_inf(item["best_fitness"])
        species.members = [genomes[i] for i in item["members"]]
        species_set.species[species.key] = species
    return species_set


# ------------------------------------------------------------------ range checks

def check_fields(data: dict, source: str) -> None:
    """Refuse out-of-range counters before anything is built from them (CheckpointError)."""
    field = _Fields(data, source)
    generation = field.integer("generation", 0, MAX_GENERATION)
    field.integer("seed", 0, 2**64)
    num_inputs = field.integer("num_inputs", 0, MAX_NODES)
    num_outputs = field.integer("num_outputs", 1, MAX_NODES)
    field.integer("total_evaluations", 0, MAX_GENERATION * MAX_POPULATION)
    field.integer("next_key", 0, 2**63)
    stall = field.mapping("stall")
    _Fields(stall, source, "stall.").integer("last_improved", 0, generation)
    if data.get("restarts") is not None:
        restarts = _Fields(field.mapping("restarts"), source, "restarts.")
        restarts.integer("count", 0, generation)
        restarts.integer("attempt_start", 0, generation)
        if "attempt_improved" in restarts.data:
            restarts.integer("attempt_improved", 0, generation)
        best = restarts.data.get("attempt_best")
        if best is not None and (isinstance(best, bool) or not isinstance(best, (int, float))
                                 or not math.isfinite(best)):
            restarts.fail(f"'restarts.attempt_best' must be a finite number or null, not "
                          f"{_short(repr(best))}")
    innovation = _Fields(field.mapping("innovation"), source, "innovation.")
    innovation.integer("next_innovation", 0, 2**63)
    innovation.integer("next_node_id", num_inputs + 1 + num_outputs, 2**63)
    genomes = field.sequence("genomes", 1, MAX_POPULATION)
    for index, genome in enumerate(genomes):
        shape = (genome.get("num_inputs"), genome.get("num_outputs")) \
            if isinstance(genome, dict) else None
        if shape != (num_inputs, num_outputs):
            field.fail(f"genomes[{index}] has {shape} (inputs, outputs), the checkpoint "
                       f"({num_inputs}, {num_outputs})")
    _check_species(_Fields(field.mapping("species_set"), source, "species_set."),
                   generation, len(genomes))


def _check_species(field: "_Fields", generation: int, population: int) -> None:
    threshold = field.data.get("threshold")
    if (isinstance(threshold, bool) or not isinstance(threshold, (int, float))
            or not math.isfinite(threshold) or threshold <= 0):
        field.fail(f"'species_set.threshold' must be a finite number > 0, got "
                   f"{_short(repr(threshold))}")
    next_key = field.integer("next_key", 0, 2**63)
    seen: set[int] = set()
    for index, item in enumerate(field.sequence("species", 0, MAX_POPULATION)):
        one = _Fields(item, field.source, f"species_set.species[{index}].")
        one.integer("key", 0, max(0, next_key - 1))
        one.integer("created", 0, generation)
        one.integer("last_improved", 0, generation)
        for member in one.sequence("members", 0, population):
            if isinstance(member, bool) or not isinstance(member, int) or \
                    not 0 <= member < population or member in seen:
                one.fail(f"member {_short(repr(member))} is not a genome index of its own "
                         f"(0..{population - 1}, each in one species)")
            seen.add(member)


class _Fields:
    def __init__(self, data, source: str, prefix: str = ""):
        self.source = source
        self.prefix = prefix
        if not isinstance(data, dict):
            self.fail(f"'{prefix.rstrip('.') or 'checkpoint'}' must be a JSON object")
        self.data = data

    def fail(self, problem: str) -> None:
        raise CheckpointError(f"{self.source}: invalid checkpoint: {problem}")

    def integer(self, key: str, lowest: int, highest: int) -> int:
        value = self.data.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or \
                not lowest <= value <= highest:
            self.fail(f"'{self.prefix}{key}' must be an integer in {lowest}..{highest}, got "
                      f"{_short(repr(value))}")
        return value

    def mapping(self, key: str) -> dict:
        value = self.data.get(key)
        if not isinstance(value, dict):
            self.fail(f"'{self.prefix}{key}' must be a JSON object")
        return value

    def sequence(self, key: str, shortest: int, longest: int) -> list:
        value = self.data.get(key)
        if not isinstance(value, list) or not shortest <= len(value) <= longest:
            self.fail(f"'{self.prefix}{key}' must be a list of {shortest}..{longest} items")
        return value
