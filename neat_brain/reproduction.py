"""Reproduction (section 3.3 of Stanley & Miikkulainen 2002).

Everything here ranks by :meth:`Genome.selection_score`: the fitness, or under novelty
search the score ``neat_brain.novelty`` gave.  Explicit fitness sharing: a genome's
adjusted fitness is its fitness divided
by its species' size, so a species' summed adjusted fitness is its mean
fitness, and offspring are allotted in proportion to it.  Species that have
not improved for ``stagnation_generations`` stop reproducing (the species
holding the population's best genome is spared, as in the NEAT reference
implementation); if the whole population has not improved for
``population_stall_generations``, only the best ``stall_keep_species``
species reproduce.  Within a species, the champion of a species with more
than ``elitism_min_species_size`` members is copied unchanged, and parents
are drawn from the top ``survival_threshold`` fraction.
"""

from __future__ import annotations

import math
import random
from typing import Callable

from neat_brain.crossover import crossover
from neat_brain.innovation import InnovationTracker
from neat_brain.mutation import mutate
from neat_brain.config import NeatConfig
from neat_brain.species import Species, SpeciesSet
from neat_brain.genome import Genome


class StallRecord:
    """Whole-population improvement record (for the 20-generation stall rule)."""

    def __init__(self, best_fitness: float = float("-inf"), last_improved: int = 0):
        self.best_fitness = best_fitness
        self.last_improved = last_improved

    def update(self, best: float, generation: int) -> None:
        if best > self.best_fitness:
            self.best_fitness = best
            self.last_improved = generation


def select_breeding_species(species_set: SpeciesSet, config: NeatConfig, generation: int,
                            stall: StallRecord) -> list[Species]:
    """Species allowed to reproduce this generation (stagnation and stall rules)."""
    bests = {key: s.update_record(generation) for key, s in species_set.species.items()}
    champion_key = max(bests, key=lambda k: bests[k])
    alive = [s for key, s in species_set.species.items()
             if key == champion_key
             or generation - s.last_improved < config.stagnation_generations]
    stall.update(bests[champion_key], generation)
    if generation - stall.last_improved >= config.population_stall_generations:
        alive.sort(key=lambda s: bests[s.key], reverse=True)
        alive = alive[:config.stall_keep_species]
        stall.last_improved = generation    # give the survivors a fresh 20 generations
    return alive


def allot_offspring(breeding: list[Species], population_size: int) -> list[int]:
    """Offspring per species, proportional to summed adjusted fitness (= mean fitness).

    Largest-remainder rounding makes the counts add up to the population size
    exactly and deterministically.
    """
    shares = [sum(g.selection_score() for g in s.members) / len(s.members) for s in breeding]
    total = sum(shares)
    if total <= 0:
        shares = [1.0] * len(breeding)
        total = float(len(breeding))
    quotas = [population_size * share / total for share in shares]
    counts = [int(math.floor(q)) for q in quotas]
    order = sorted(range(len(breeding)), key=lambda i: (-(quotas[i] - counts[i]), i))
    for i in order[:population_size - sum(counts)]:
        counts[i] += 1
    return counts


def reproduce(species_set: SpeciesSet, config: NeatConfig, generation: int,
              rng: random.Random, tracker: InnovationTracker, stall: StallRecord,
              new_key: Callable[[], int]) -> list[Genome]:
    """Breed the next generation's genomes (unevaluated), species by species."""
    tracker.new_generation()
    breeding = select_breeding_species(species_set, config, generation, stall)
    counts = allot_offspring(breeding, config.population_size)
    offspring: list[Genome] = []
    for species, count in zip(breeding, counts):
        if count > 0:
            offspring.extend(_species_offspring(species, count, breeding, config, rng,
                                                tracker, new_key))
    # species that got no offspring die out; the rest stay as representatives
    breeding_keys = {s.key for s, c in zip(breeding, counts) if c > 0}
    species_set.species = {k: s for k, s in species_set.species.items() if k in breeding_keys}
    return offspring


def _ranked(species: Species) -> list[Genome]:
    # stable sort: equal fitness keeps member order, so runs are reproducible
    return sorted(species.members, key=lambda g: g.selection_score(), reverse=True)


def _species_offspring(species: Species, count: int, breeding: list[Species],
                       config: NeatConfig, rng: random.Random, tracker: InnovationTracker,
                       new_key: Callable[[], int]) -> list[Genome]:
    ranked = _ranked(species)
    children: list[Genome] = []
    if len(ranked) > config.elitism_min_species_size:
        elite = ranked[0].copy()
        elite.fitness = elite.selection = None
        children.append(elite)
    parents = ranked[:max(1, int(math.ceil(config.survival_threshold * len(ranked))))]
    others = [s for s in breeding if s is not species]
    while len(children) < count:
        children.append(_make_child(parents, others, config, rng, tracker, new_key()))
    return children


def _make_child(parents: list[Genome], other_species: list[Species], config: NeatConfig,
                rng: random.Random, tracker: InnovationTracker, key: int) -> Genome:
    mother = rng.choice(parents)
    if rng.random() < config.crossover_rate:
        if other_species and rng.random() < config.interspecies_mating_rate:
            father = _ranked(rng.choice(other_species))[0]   # another species' champion
        else:
            father = rng.choice(parents)
        child = crossover(mother, father, key, config, rng)
        # the reference implementation always mutates a child of identical parents
        if father is mother or rng.random() >= config.mate_only_prob:
            mutate(child, config, rng, tracker)
    else:
        child = mother.copy(key)
        mutate(child, config, rng, tracker)
    child.fitness = child.selection = None
    child.metadata = {}
    return child
