"""Population: the NEAT generation loop.

One generation = evaluate every genome, record statistics, reproduce
(fitness sharing, stagnation, elitism, crossover, mutation), speciate the
offspring.  All randomness comes from two generators the population owns and
checkpoints -- ``self.rng`` (``random.Random``: every evolutionary choice) and
``self.np_rng`` (numpy ``Generator``: K-means seeding) -- never from the
global ``random`` module, so the same seed and config give bit-identical runs
and a resumed run continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import random
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from evolution_manager.evaluators import EvalResult, Evaluator, as_result
from evolution_manager.innovation import InnovationTracker
from evolution_manager.mutation import (mutate_add_connection, mutate_add_node, new_weight)
from evolution_manager.neat_config import NeatConfig
from evolution_manager.reproduction import StallRecord, reproduce
from evolution_manager.species import SpeciesSet, kmeans_groups
from evolution_manager.statistics import StatisticsWriter, fitness_summary
from neat_brain.genome import ConnectionGene, Genome


class Population:
    def __init__(self, config: NeatConfig, num_inputs: int, num_outputs: int, seed: int = 0):
        if num_inputs < 0 or num_outputs < 1:
            raise ValueError("need num_inputs >= 0 and num_outputs >= 1")
        self._start_fresh(config, num_inputs, num_outputs, seed)
        self.next_key = 0
        self.tracker = InnovationTracker(next_innovation=0,
                                         next_node_id=num_inputs + 1 + num_outputs)
        self.species_set = SpeciesSet(config.compatibility_threshold)
        self.genomes: list[Genome] = [self._initial_genome() for _ in
                                      range(config.population_size)]
        self._initial_speciation()

    def _start_fresh(self, config: NeatConfig, num_inputs: int, num_outputs: int,
                     seed: int) -> None:
        """Generation 0's bookkeeping: config, seeded generators, no history yet."""
        self.config = config
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        self.seed = int(seed)
        self.rng = random.Random(self.seed)
        self.np_rng = np.random.Generator(np.random.PCG64(self.seed))
        self.generation = 0
        self.total_evaluations = 0
        self.best_genome: Optional[Genome] = None
        self.generation_champion: Optional[Genome] = None   # best of the last evaluated gen
        self.stall = StallRecord()

    # ---------------------------------------------------------------- generation 0
    def _new_key(self) -> int:
        key = self.next_key
        self.next_key += 1
        return key

    def _initial_genome(self) -> Genome:
        """Minimal: every input and the bias linked to every output (NEAT's start).

        Random: a random subset of those links, then hidden nodes made by
        splitting links and extra random links, all through the innovation
        tracker, so equal structures share innovation numbers from the start.
        """
        config = self.config
        genome = Genome(self._new_key(), self.num_inputs, self.num_outputs,
                        slope=config.activation_slope)
        sources = [*genome.input_ids, genome.bias_id]
        random_start = config.initial_population == "random"
        pairs = [(s, o) for o in genome.output_ids for s in sources]
        chosen = [p for p in pairs
                  if not random_start or self.rng.random() < config.initial_connection_prob]
        if not chosen:
            chosen = [self.rng.choice(pairs)]
        for in_node, out_node in chosen:
            innovation = self.tracker.link_innovation(in_node, out_node)
            genome.add_connection(ConnectionGene(innovation, in_node, out_node,
                                                 new_weight(config, self.rng)))
        if random_start:
            for _ in range(self.rng.randint(0, config.initial_hidden_max)):
                mutate_add_node(genome, self.rng, self.tracker)
            for _ in range(self.rng.randint(0, config.initial_extra_connections_max)):
                mutate_add_connection(genome, config, self.rng, self.tracker)
        return genome

    def _initial_speciation(self) -> None:
        if self.config.initial_speciation == "kmeans":
            k = self.config.kmeans_species or self.config.target_species
            groups, reps = kmeans_groups(self.genomes, k, self.config.kmeans_iterations,
                                         self.config, self.np_rng)
            self.species_set.group(groups, self.generation, reps)
        else:
            self.species_set.speciate(self.genomes, self.generation, self.config, self.rng)

    # ---------------------------------------------------------------- the loop
    def run_generation(self, evaluator: Evaluator) -> dict:
        """Evaluate, record statistics, reproduce and speciate; returns the stats row."""
        start = time.perf_counter()
        results = evaluator.evaluate(self.genomes)
        if len(results) != len(self.genomes):
            raise ValueError(f"evaluator returned {len(results)} results for "
                             f"{len(self.genomes)} genomes")
        results = [as_result(r, self.config.invalid_fitness) for r in results]
        for genome, result in zip(self.genomes, results):
            genome.fitness = result.fitness
        eval_time = time.perf_counter() - start
        self.total_evaluations += len(self.genomes)
        self._update_best()
        stats = self._statistics(results, eval_time)
        evolve_start = time.perf_counter()
        self._evolve()
        end = time.perf_counter()
        stats["evolve_time"] = end - evolve_start
        stats["wall_time"] = end - start
        return stats

    def _update_best(self) -> None:
        best = max(self.genomes, key=lambda g: g.fitness)   # first of equals: stable
        self.generation_champion = best.copy()
        self.generation_champion.metadata = {**best.metadata, "generation": self.generation}
        if self.best_genome is None or best.fitness > self.best_genome.fitness:
            self.best_genome = best.copy()
            self.best_genome.metadata = {**best.metadata, "generation": self.generation}

    def _evolve(self) -> None:
        """Reproduce into the next generation and speciate it."""
        self.genomes = reproduce(self.species_set, self.config, self.generation, self.rng,
                                 self.tracker, self.stall, self._new_key)
        self.generation += 1
        self.species_set.adjust_threshold(self.config)
        self.species_set.speciate(self.genomes, self.generation, self.config, self.rng)

    def _statistics(self, results: list[EvalResult], eval_time: float) -> dict:
        fitness = [g.fitness for g in self.genomes]
        best = max(self.genomes, key=lambda g: g.fitness)
        species = self.species_set.species.values()
        reasons: dict[str, int] = {}
        for result in results:
            reason = result.info.get("reason")
            if reason is not None:
                reasons[str(reason)] = reasons.get(str(reason), 0) + 1
        count = len(self.genomes)
        return {"generation": self.generation, **fitness_summary(fitness),
                "num_species": len(self.species_set.species),
                "species_sizes": {str(s.key): len(s.members) for s in species},
                "species_best": {str(s.key): max(g.fitness for g in s.members)
                                 for s in species},
                "evaluations": count, "total_evaluations": self.total_evaluations,
                "wall_time": 0.0, "eval_time": eval_time, "evolve_time": 0.0,
                "best_key": best.key, "best_hidden_nodes": best.num_hidden(),
                "best_enabled_connections": best.num_enabled(),
                "mean_hidden_nodes": sum(g.num_hidden() for g in self.genomes) / count,
                "mean_enabled_connections": sum(g.num_enabled() for g in self.genomes) / count,
                "compatibility_threshold": self.species_set.threshold,
                "termination_reasons": reasons}

    def run(self, evaluator: Evaluator, generations: int,
            on_generation: Callable[["Population", dict], Optional[bool]] | None = None,
            checkpoint_dir: str | Path | None = None, checkpoint_every: int = 1,
            stats_path: str | Path | None = None) -> Genome:
        """Run up to ``generations`` more generations; returns the best genome ever.

        Stops early when ``config.fitness_threshold`` is reached or
        ``on_generation(population, stats)`` returns True.  Checkpoints are
        ``checkpoint_dir/gen-NNNN.json`` with NNNN the next generation to run.
        """
        writer = StatisticsWriter(stats_path, keep_before=self.generation) if stats_path else None
        for _ in range(generations):
            stats = self.run_generation(evaluator)
            if writer is not None:
                writer.write(stats)
            if checkpoint_dir is not None and (self.generation % max(1, checkpoint_every) == 0):
                self.save_checkpoint(Path(checkpoint_dir) / f"gen-{self.generation:04d}.json")
            stop = on_generation(self, stats) if on_generation is not None else False
            threshold = self.config.fitness_threshold
            if stop or (threshold is not None and stats["best_fitness"] >= threshold):
                break
        return self.best_genome

    # ---------------------------------------------------------------- persistence
    def save_checkpoint(self, path: str | Path) -> Path:
        from evolution_manager.checkpoint import save_checkpoint
        return save_checkpoint(path, self)

    @classmethod
    def load_checkpoint(cls, path: str | Path) -> "Population":
        from evolution_manager.checkpoint import load_checkpoint
        return load_checkpoint(path)

    @classmethod
    def start_stage(cls, source: "Population", config: NeatConfig, seed: int) -> "Population":
        """Generation 0 of a new stage (a curriculum step) made of another run's population.

        Genomes (fitness cleared), innovation numbers and genome keys carry over;
        the species are formed afresh by compatibility, starting from the source's
        threshold.  Everything measured under the old task is dropped (fitness
        histories, stagnation, the best genome), because the new stage may score
        differently, and the random generators restart from ``seed``.  The new
        ``config`` applies from here on (a different population size takes effect
        at the first reproduction).
        """
        stage = cls.__new__(cls)
        stage._start_fresh(config, source.num_inputs, source.num_outputs, seed)
        stage.next_key = source.next_key
        stage.tracker = source.tracker
        stage.genomes = [g.copy() for g in source.genomes]
        for genome in stage.genomes:
            genome.fitness = None
        stage.species_set = SpeciesSet(source.species_set.threshold)
        stage.species_set.speciate(stage.genomes, 0, config, stage.rng)
        return stage

    @property
    def species(self) -> dict:
        return self.species_set.species
