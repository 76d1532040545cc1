"""Speciation (section 3.3 of Stanley & Miikkulainen 2002).

Compatibility distance  delta = c1 E / N + c2 D / N + c3 W  over connection
genes aligned by innovation number: E excess genes (beyond the other genome's
highest innovation), D disjoint genes, W mean absolute weight difference of
matching genes, N the larger genome's gene count (1 for genomes smaller than
``normalize_min_genes``; always 1 when that is None, as in NEAT's C++ code, which
never normalises).  Each generation a genome joins the first species
whose representative (a random member of that species in the previous
generation) is within the threshold, else it founds a new species.

Generation 0 can instead be grouped by K-means (the biped paper's start), see
:func:`kmeans_groups`.
"""

from __future__ import annotations

import random

import numpy as np

from neat_brain.config import NeatConfig
from neat_brain.genome import Genome


def compatibility_distance(genome1: Genome, genome2: Genome, config: NeatConfig) -> float:
    """Compute delta = c1 E / N + c2 D / N + c3 W between two genomes (module doc)."""
    genes1, genes2 = genome1.connections, genome2.connections
    return _distance(genes1, _max_innovation(genes1), genes2, _max_innovation(genes2), config)


def _max_innovation(genes: dict) -> int:
    return max(genes) if genes else -1


def normaliser(size: int, config: NeatConfig) -> int:
    """N for a pair whose larger genome has ``size`` genes."""
    threshold = config.normalize_min_genes
    return size if threshold is not None and size >= threshold else 1


def _distance(genes1: dict, max1: int, genes2: dict, max2: int, config: NeatConfig) -> float:
    """Compatibility distance with the highest innovations precomputed (speciation hot path)."""
    if not genes1 or not genes2:
        n = max(len(genes1), len(genes2))       # everything is excess
        return config.compatibility_excess_coefficient * n / max(1, normaliser(n, config))
    matching = 0
    weight_difference = 0.0
    # iterate in dict order (not over sets) so float sums are reproducible
    get = genes2.get
    for innovation, gene in genes1.items():
        mate = get(innovation)
        if mate is not None:
            matching += 1
            weight_difference += abs(gene.weight - mate.weight)
    excess = 0
    if matching != len(genes1) or matching != len(genes2):
        if max1 > max2:
            excess = sum(1 for i in genes1 if i > max2)
        elif max2 > max1:
            excess = sum(1 for i in genes2 if i > max1)
    disjoint = len(genes1) + len(genes2) - 2 * matching - excess
    n = normaliser(max(len(genes1), len(genes2)), config)
    mean_weight = weight_difference / matching if matching else 0.0
    return (config.compatibility_excess_coefficient * excess / n
            + config.compatibility_disjoint_coefficient * disjoint / n
            + config.compatibility_weight_coefficient * mean_weight)


class Species:
    """A niche: its members this generation and its improvement record."""

    def __init__(self, key: int, created: int, representative: Genome):
        self.key = key
        self.created = created
        self.representative = representative
        self.members: list[Genome] = []
        self.best_fitness = float("-inf")   # best member fitness ever (for stagnation)
        self.last_improved = created

    def update_record(self, generation: int) -> float:
        """After evaluation: note an improvement; returns this generation's best."""
        best = max(g.selection_score() for g in self.members)
        if best > self.best_fitness:
            self.best_fitness = best
            self.last_improved = generation
        return best

    def __repr__(self) -> str:
        return f"Species({self.key}, size={len(self.members)}, best={self.best_fitness})"


class SpeciesSet:
    def __init__(self, threshold: float):
        self.species: dict[int, Species] = {}
        self.next_key = 1
        self.threshold = threshold

    def new_species(self, generation: int, representative: Genome) -> Species:
        species = Species(self.next_key, generation, representative)
        self.species[species.key] = species
        self.next_key += 1
        return species

    def speciate(self, genomes: list[Genome], generation: int, config: NeatConfig,
                 rng: random.Random) -> None:
        """Assign ``genomes`` to species; representatives are drawn from the old members."""
        for species in self.species.values():
            if species.members:
                species.representative = rng.choice(species.members)
            species.members = []
        # (species, representative genes, their highest innovation), in species order
        reps = [(s, s.representative.connections, _max_innovation(s.representative.connections))
                for s in self.species.values()]
        threshold = self.threshold
        for genome in genomes:
            genes = genome.connections
            top = _max_innovation(genes)
            for species, rep_genes, rep_top in reps:
                if _distance(genes, top, rep_genes, rep_top, config) < threshold:
                    species.members.append(genome)
                    break
            else:
                species = self.new_species(generation, genome)
                species.members.append(genome)
                reps.append((species, genes, top))
        self.species = {k: s for k, s in self.species.items() if s.members}

    def adjust_threshold(self, config: NeatConfig) -> None:
        """Dynamic threshold: move it toward ``target_species`` species.

        'step' (the classic rule): one ``threshold_step`` up or down per
        generation.  'proportional': a relative change ``threshold_gain`` times the
        relative error ``(count - target) / target`` clipped to [-1, 1], so the
        step shrinks as the count nears the target and scales with the threshold
        (the distance's own scale), instead of overshooting by a fixed amount.
        Both keep the threshold within ``[threshold_min, threshold_max]``.
        """
        if not config.dynamic_threshold:
            return
        count, target = len(self.species), config.target_species
        if config.threshold_control == "proportional":
            error = min(1.0, max(-1.0, (count - target) / target))
            threshold = self.threshold * (1.0 + config.threshold_gain * error)
        elif count < target:
            threshold = self.threshold - config.threshold_step
        elif count > target:
            threshold = self.threshold + config.threshold_step
        else:
            threshold = self.threshold
        threshold = max(config.threshold_min, threshold)
        if config.threshold_max is not None:
            threshold = min(config.threshold_max, threshold)
        self.threshold = threshold

    def group(self, groups: list[list[Genome]], generation: int,
              representatives: list[Genome]) -> None:
        """Install precomputed groups (K-means) as new species."""
        for members, representative in zip(groups, representatives):
            species = self.new_species(generation, representative)
            species.members = list(members)

    def species_of(self) -> dict[int, int]:
        """Map genome key -> species key for the current members."""
        return {g.key: s.key for s in self.species.values() for g in s.members}


# ---------------------------------------------------------------- K-means start

def gene_feature_matrix(genomes: list[Genome], config: NeatConfig) -> np.ndarray:
    """Rows embedding genomes so that Euclidean distance mirrors compatibility.

    One presence column and one weight column per innovation number in the
    population.  For two genomes the squared distance is
    ``s^2 * (E + D) + c3^2 * (sum over matching (w1 - w2)^2 + sum over
    non-matching w^2)`` with ``s^2 = (c1 + c2) / 2``: the same ingredients as the
    compatibility distance (non-matching genes and weight differences of
    matching genes, aligned by historical marking), in a vector space where
    centroids exist, which K-means needs and delta does not provide.
    """
    innovations = sorted({i for g in genomes for i in g.connections})
    column = {innovation: j for j, innovation in enumerate(innovations)}
    m = len(innovations)
    presence_scale = np.sqrt((config.compatibility_excess_coefficient
                              + config.compatibility_disjoint_coefficient) / 2.0)
    features = np.zeros((len(genomes), 2 * m), dtype=np.float64)
    for row, genome in enumerate(genomes):
        for innovation, gene in genome.connections.items():
            j = column[innovation]
            features[row, j] = presence_scale
            features[row, m + j] = config.compatibility_weight_coefficient * gene.weight
    return features


def kmeans_groups(genomes: list[Genome], k: int, iterations: int, config: NeatConfig,
                  rng: np.random.Generator) -> tuple[list[list[Genome]], list[Genome]]:
    """K-means (k-means++ seeding, Lloyd iterations); returns (groups, representatives).

    Empty clusters are dropped; each group's representative is the member
    nearest to its centroid.
    """
    x = gene_feature_matrix(genomes, config)
    k = max(1, min(k, len(genomes)))
    centroids = _kmeans_plus_plus(x, k, rng)
    labels = np.zeros(len(genomes), dtype=np.intp)
    for _ in range(iterations):
        d2 = ((x[:, None, :] - centroids[None, :, :]) ** 2).sum(axis=2)
        new_labels = np.argmin(d2, axis=1)
        if _ > 0 and np.array_equal(new_labels, labels):
            break
        labels = new_labels
        for c in range(k):
            if np.any(labels == c):
                centroids[c] = x[labels == c].mean(axis=0)
    groups, representatives = [], []
    for c in range(k):
        rows = np.flatnonzero(labels == c)
        if rows.size == 0:
            continue
        nearest = rows[np.argmin(((x[rows] - centroids[c]) ** 2).sum(axis=1))]
        groups.append([genomes[i] for i in rows])
        representatives.append(genomes[int(nearest)])
    return groups, representatives


def _kmeans_plus_plus(x: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    centroids = [x[int(rng.integers(len(x)))]]
    for _ in range(1, k):
        d2 = np.min([((x - c) ** 2).sum(axis=1) for c in centroids], axis=0)
        total = d2.sum()
        if total <= 0:          # all points coincide with centroids: pick any
            index = int(rng.integers(len(x)))
        else:
            index = int(rng.choice(len(x), p=d2 / total))
        centroids.append(x[index])
    return np.array(centroids, dtype=np.float64)
