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

import math
import random
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np

from neat_brain.evaluators import EvalResult, Evaluator, as_result
from neat_brain.innovation import InnovationTracker
from neat_brain.mutation import (mutate_add_connection, mutate_add_node, new_weight)
from neat_brain.config import NeatConfig
from neat_brain.novelty import NoveltyArchive, behaviours_of, selection_scores
from neat_brain.reproduction import StallRecord, reproduce
from neat_brain.species import SpeciesSet, kmeans_groups
from neat_brain.reporters import Reporter, ReporterSet
from neat_brain.statistics import fitness_summary
from neat_brain.genome import ConnectionGene, Genome

CONFIG_THRESHOLD = object()   # run(): "use config.fitness_threshold"


def new_archive(config: NeatConfig) -> Optional[NoveltyArchive]:
    """Make an empty novelty archive when selection needs one, else None."""
    if config.selection == "fitness":
        return None
    return NoveltyArchive(config.novelty_archive_threshold)


@dataclass(frozen=True)
class Solution:
    """The genome that met a run's goal, its generation and the evaluations it took.

    ``evaluations`` counts every genome scored before it, in evaluation order,
    plus itself: the whole generations before and, of the solving generation,
    the genomes up to and including the solution.
    """

    genome: Genome
    generation: int
    evaluations: int


class Population:
    def __init__(self, config: NeatConfig, num_inputs: int, num_outputs: int, seed: int = 0):
        if num_inputs < 0 or num_outputs < 1:
            raise ValueError("need num_inputs >= 0 and num_outputs >= 1")
        self._start_fresh(config, num_inputs, num_outputs, seed)
        self.next_key = 0
        self.tracker = InnovationTracker(next_innovation=0,
                                         next_node_id=num_inputs + 1 + num_outputs)
        self.species_set = SpeciesSet(config.compatibility_threshold)
        self._seed_population()

    def _seed_population(self) -> None:
        """Make this attempt's generation 0: fresh initial genomes, grouped into species."""
        self.genomes: list[Genome] = [self._initial_genome() for _ in
                                      range(self.config.population_size)]
        self._initial_speciation()

    def _start_fresh(self, config: NeatConfig, num_inputs: int, num_outputs: int,
                     seed: int) -> None:
        """Set up generation 0's bookkeeping: config, seeded generators, no history yet."""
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
        self.solution: Optional[Solution] = None
        self.evaluations_before = 0
        self.stall = StallRecord()
        self.novelty = new_archive(config)
        self.restarts = 0          # fresh starts so far (config.restart_generations)
        self.attempt_start = 0     # the generation the current attempt began in
        self.attempt_best = float("-inf")   # the current attempt's best fitness ...
        self.attempt_improved = 0           # ... and the generation it was reached

    # ---------------------------------------------------------------- generation 0
    def _new_key(self) -> int:
        key = self.next_key
        self.next_key += 1
        return key

    def _initial_genome(self) -> Genome:
        """Minimal: every input and the bias linked to every output (NEAT's start).

        With ``initial_output_self_loops`` every output also links to itself.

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
        if config.initial_output_self_loops:
            chosen += [(o, o) for o in genome.output_ids]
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
    def run(self, evaluator: Evaluator, generations: int, reporters: Iterable[Reporter] = (),
            fitness_threshold: float | None | object = CONFIG_THRESHOLD,
            is_solution: Callable[[Genome], bool] | None = None) -> Genome:
        """Run up to ``generations`` more generations; returns the best genome ever.

        The run's goal: a genome whose fitness reaches ``fitness_threshold``
        (default ``config.fitness_threshold``; None: no threshold) and, when
        ``is_solution`` is given, for which ``is_solution(genome)`` is True
        (a generalisation test, say).  Candidates are tried in evaluation
        order, so the first genome scored that meets the goal is the solution.  The
        generation that holds a solution is not reproduced: the loop stops in
        it, ``self.generation`` is the solving generation and ``self.solution``
        says which genome it was and after how many evaluations.  A reporter's
        ``end_generation`` returning True also ends the run.  With a goal and
        ``config.restart_generations`` = R, an attempt that has not met it in R
        generations is replaced by a fresh initial population (:meth:`_restart`), and
        with ``config.restart_stall_generations`` = S, so is one whose best fitness
        has not improved in S generations.
        """
        threshold = (self.config.fitness_threshold if fitness_threshold is CONFIG_THRESHOLD
                     else fitness_threshold)
        hooks = ReporterSet(reporters)
        has_goal = threshold is not None or is_solution is not None
        for _ in range(generations):
            hooks.start_generation(self)
            started = time.perf_counter()
            stats = self.evaluate_generation(evaluator)
            hooks.post_evaluate(self, stats)
            self.solution = self._find_solution(threshold, is_solution)
            if self.solution is None:
                restart = has_goal and self._restart_due()
                self.reproduce_generation(stats, started, restart=restart)
            else:
                stats["wall_time"] = time.perf_counter() - started
            stop = hooks.end_generation(self, stats)
            if self.solution is not None:
                hooks.found_solution(self, self.solution)
                break
            if stop:
                break
        hooks.end_run(self)
        return self.best_genome

    def run_generation(self, evaluator: Evaluator) -> dict:
        """One whole generation: evaluate, record statistics, reproduce; the stats row."""
        started = time.perf_counter()
        stats = self.evaluate_generation(evaluator)
        self.reproduce_generation(stats, started)
        return stats

    def evaluate_generation(self, evaluator: Evaluator) -> dict:
        """Score every genome of this generation; returns its stats row."""
        start = time.perf_counter()
        self.evaluations_before = self.total_evaluations
        results = evaluator.evaluate(self.genomes)
        if len(results) != len(self.genomes):
            raise ValueError(f"evaluator returned {len(results)} results for "
                             f"{len(self.genomes)} genomes")
        results = [as_result(r, self.config.invalid_fitness) for r in results]
        for genome, result in zip(self.genomes, results):
            genome.fitness = result.fitness
            genome.selection = None
            # What an evaluator wants kept with the genome (a champion file shows it).
            genome.metadata.update(result.info.get("genome_metadata") or {})
        novelty_stats = self._score_novelty(results)
        eval_time = time.perf_counter() - start
        self.total_evaluations += len(self.genomes)
        self._update_best()
        return {**self._statistics(results, eval_time), **novelty_stats}

    def _score_novelty(self, results: list[EvalResult]) -> dict:
        """Under novelty selection: each genome's selection score, the archive updated."""
        if self.novelty is None:
            return {}
        behaviours = behaviours_of(results)
        novelty = self.novelty.novelty(behaviours, self.config.novelty_neighbours)
        scores = selection_scores(self.config, [g.fitness for g in self.genomes], novelty)
        for genome, score in zip(self.genomes, scores):
            genome.selection = score
        added = self.novelty.update(behaviours, novelty, self.config)
        return {"novelty_max": max(novelty), "novelty_mean": math.fsum(novelty) / len(novelty),
                "archive_size": len(self.novelty.behaviours), "archive_added": added,
                "archive_threshold": self.novelty.threshold}

    def reproduce_generation(self, stats: dict, started: float, restart: bool = False) -> None:
        """Reproduce into the next generation and speciate it; completes ``stats``.

        With ``restart`` the next generation is a new attempt instead (:meth:`_restart`;
        the row says ``restarted: true``).
        """
        evolve_start = time.perf_counter()
        if restart:
            self._restart()
            stats["restarted"] = True
        else:
            self._evolve()
        end = time.perf_counter()
        stats["evolve_time"] = end - evolve_start
        stats["wall_time"] = end - started

    def _restart_due(self) -> bool:
        """Tell whether this attempt is too old or its best fitness stalled too long."""
        limit, stall = self.config.restart_generations, self.config.restart_stall_generations
        too_old = limit is not None and self.generation + 1 - self.attempt_start >= limit
        stalled = stall is not None and self.generation - self.attempt_improved >= stall
        return too_old or stalled

    def _restart(self) -> None:
        """Begin a new attempt: the next generation is a fresh initial population.

        Why: a run's fate is mostly decided by its first generations' draws (a
        population converged on a dead end rarely leaves it; docs/neat.md, DPNV),
        so a stuck run is better spent on a fresh start than on more generations.
        The generation counter, evaluations, genome keys, innovation numbers,
        species keys and the random generators run on, so a restarted run is still
        one seeded, resumable run; what measured the old attempt's progress goes
        (species, the stall record, the novelty archive).  ``best_genome`` stays the
        best of the whole run.
        """
        self.generation += 1
        self.attempt_start = self.attempt_improved = self.generation
        self.attempt_best = float("-inf")
        self.restarts += 1
        self.stall = StallRecord(last_improved=self.generation)
        self.novelty = new_archive(self.config)
        species_key = self.species_set.next_key
        self.species_set = SpeciesSet(self.config.compatibility_threshold)
        self.species_set.next_key = species_key
        self._seed_population()

    def _find_solution(self, threshold: float | None,
                       is_solution: Callable[[Genome], bool] | None) -> Optional[Solution]:
        if threshold is None and is_solution is None:
            return None
        for index, genome in enumerate(self.genomes):
            if threshold is not None and genome.fitness < threshold:
                continue
            if is_solution is None or is_solution(genome):
                found = genome.copy()
                found.metadata = {**genome.metadata, "generation": self.generation}
                return Solution(found, self.generation, self.evaluations_before + index + 1)
        return None

    def _update_best(self) -> None:
        best = max(self.genomes, key=lambda g: g.fitness)   # first of equals: stable
        self.generation_champion = best.copy()
        self.generation_champion.metadata = {**best.metadata, "generation": self.generation}
        if best.fitness > self.attempt_best:
            self.attempt_best, self.attempt_improved = best.fitness, self.generation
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
        counters: dict[str, int] = {}   # an evaluator's per-result counts, summed
        for result in results:
            reason = result.info.get("reason")
            if reason is not None:
                reasons[str(reason)] = reasons.get(str(reason), 0) + 1
            for name, value in (result.info.get("counters") or {}).items():
                counters[str(name)] = counters.get(str(name), 0) + int(value)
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
                "termination_reasons": reasons, "counters": counters}

    # ---------------------------------------------------------------- stages
    @classmethod
    def start_stage(cls, source: "Population", config: NeatConfig, seed: int) -> "Population":
        """Start generation 0 of a new stage (a curriculum step) from another run's population.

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
