"""NEAT operators on hand-made genomes.

Crossover alignment, compatibility distance, innovation reuse, add-node /
add-connection semantics, speciation, K-means, allotment.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from neat_brain.crossover import crossover, fitter_parent  # noqa: E402
from neat_brain.innovation import InnovationTracker  # noqa: E402
from neat_brain.mutation import (mutate_add_connection, mutate_add_node,  # noqa: E402
                                 mutate_weights)
from neat_brain.config import NeatConfig  # noqa: E402
from neat_brain.reproduction import allot_offspring  # noqa: E402
from neat_brain.species import (Species, SpeciesSet, compatibility_distance,  # noqa: E402
                                kmeans_groups)
from neat_brain.genome import ConnectionGene, Genome  # noqa: E402
from neat_brain.graph import creates_cycle  # noqa: E402

CONFIG = NeatConfig()


def make(key, genes, hidden=(), fitness=None, num_inputs=3, num_outputs=1) -> Genome:
    """genes: (innovation, in, out, weight[, enabled])."""
    g = Genome(key, num_inputs, num_outputs)
    for h in hidden:
        g.add_hidden_node(h)
    for gene in genes:
        g.add_connection(ConnectionGene(*gene))
    g.fitness = fitness
    return g


def paper_figure4():
    """Build the two parents of figure 4 of Stanley & Miikkulainen (2002), in our ids.

    Paper nodes 1,2,3 inputs, 4 output, 5,6 hidden -> ours 0,1,2 inputs, bias 3,
    output 4, hidden 5, 6.  Parent 1: genes 1-5, 8; parent 2: genes 1-7, 9, 10.
    """
    p1 = make(1, [(1, 0, 4, 1.0), (2, 1, 4, 1.0, False), (3, 2, 4, 1.0), (4, 1, 5, 1.0),
                  (5, 5, 4, 1.0), (8, 0, 5, 1.0)], hidden=[5])
    p2 = make(2, [(1, 0, 4, 2.0), (2, 1, 4, 2.0, False), (3, 2, 4, 2.0), (4, 1, 5, 2.0),
                  (5, 5, 4, 2.0, False), (6, 5, 6, 2.0), (7, 6, 4, 2.0), (9, 2, 5, 2.0),
                  (10, 0, 6, 2.0)], hidden=[5, 6])
    return p1, p2


def test_crossover_aligns_by_innovation_and_takes_structure_from_fitter():
    p1, p2 = paper_figure4()
    p1.fitness, p2.fitness = 1.0, 2.0                 # parent 2 fitter
    config = CONFIG.replace(disabled_gene_inheritance=1.0)
    for seed in range(20):
        child = crossover(p1, p2, 99, config, random.Random(seed))
        assert list(child.connections) == [1, 2, 3, 4, 5, 6, 7, 9, 10]
        assert set(child.nodes) == set(p2.nodes)
        for innovation in (6, 7, 9, 10):                  # disjoint/excess: parent 2's
            assert child.connections[innovation].weight == 2.0
        for innovation in (1, 3, 4):                      # matching: either parent
            assert child.connections[innovation].weight in (1.0, 2.0)
        assert not child.connections[2].enabled and not child.connections[5].enabled
    weights = {crossover(p1, p2, 0, config, random.Random(s)).connections[1].weight
               for s in range(20)}
    assert weights == {1.0, 2.0}                          # matching genes really are mixed
    p1.fitness = 3.0                                      # now parent 1 fitter
    child = crossover(p1, p2, 99, config, random.Random(0))
    assert list(child.connections) == [1, 2, 3, 4, 5, 8]


def test_equal_fitness_keeps_smaller_structure():
    p1, p2 = paper_figure4()
    p1.fitness = p2.fitness = 1.0
    assert fitter_parent(p1, p2)[0] is p1 and fitter_parent(p2, p1)[0] is p1


def test_disabled_gene_inheritance_rate():
    p1, p2 = paper_figure4()
    p1.fitness, p2.fitness = 1.0, 2.0
    rng = random.Random(1)
    trials = 4000
    disabled = sum(not crossover(p1, p2, 0, CONFIG, rng).connections[5].enabled
                   for _ in range(trials))
    assert abs(disabled / trials - 0.75) < 0.03
    config = CONFIG.replace(crossover_average_prob=1.0)
    child = crossover(p1, p2, 0, config, random.Random(0))
    assert child.connections[1].weight == 1.5


def test_compatibility_distance_known_pairs():
    p1, p2 = paper_figure4()
    # excess: 9, 10 (beyond p1's max 8); disjoint: 6, 7 (p2) and 8 (p1); matching 1-5, dW = 1
    expected = 1.0 * 2 + 1.0 * 3 + 0.4 * 1.0
    assert compatibility_distance(p1, p2, CONFIG) == pytest.approx(expected)
    assert compatibility_distance(p2, p1, CONFIG) == pytest.approx(expected)
    assert compatibility_distance(p1, p1, CONFIG) == 0.0
    config = CONFIG.replace(compatibility_excess_coefficient=2.0,
                            compatibility_disjoint_coefficient=0.5,
                            compatibility_weight_coefficient=1.0, normalize_min_genes=5)
    # N = 9 (the larger genome) once genomes reach normalize_min_genes
    assert compatibility_distance(p1, p2, config) == pytest.approx(2.0 * 2 / 9 + 0.5 * 3 / 9 + 1.0)


def test_innovation_reuse_within_a_generation():
    tracker = InnovationTracker(next_innovation=10, next_node_id=5)
    a = make(1, [(0, 0, 4, 0.5)])
    b = make(2, [(0, 0, 4, -0.5)])
    rng = random.Random(0)
    assert mutate_add_node(a, rng, tracker) and mutate_add_node(b, rng, tracker)
    assert set(a.nodes) == set(b.nodes) == {0, 1, 2, 3, 4, 5}
    assert list(a.connections) == list(b.connections) == [0, 10, 11]
    assert a.connections[10].weight == 1.0 and a.connections[11].weight == 0.5
    assert b.connections[11].weight == -0.5 and not b.connections[0].enabled
    assert tracker.link_innovation(0, 5) == 10              # the split's in-link, reused
    assert tracker.link_innovation(1, 4) == 12 == tracker.link_innovation(1, 4)
    tracker.new_generation()                                # next generation: new numbers
    c = make(3, [(0, 0, 4, 0.5)])
    mutate_add_node(c, rng, tracker)
    assert 6 in c.nodes and list(c.connections) == [0, 13, 14]
    assert InnovationTracker.from_dict(tracker.to_dict()).to_dict() == tracker.to_dict()


def test_add_connection_respects_allow_recurrent():
    feedforward = CONFIG.replace(allow_recurrent=False, add_connection_attempts=50)
    for seed in range(30):
        rng = random.Random(seed)
        tracker = InnovationTracker(20, 10)
        g = make(1, [(0, 0, 4, 1.0)], hidden=[5, 6])
        for _ in range(12):
            mutate_add_connection(g, feedforward, rng, tracker)
        links = [(c.in_node, c.out_node) for c in g.connections.values()]
        assert len(set(links)) == len(links)
        for i, (a, b) in enumerate(links):
            assert not creates_cycle(links[:i] + links[i + 1:], a, b)
    recurrent = CONFIG.replace(add_connection_attempts=50)
    rng, tracker = random.Random(0), InnovationTracker(20, 10)
    g = make(1, [(0, 0, 4, 1.0)], hidden=[5])
    for _ in range(30):
        mutate_add_connection(g, recurrent, rng, tracker)
    links = {(c.in_node, c.out_node) for c in g.connections.values()}
    assert any(a == b for a, b in links)                    # self-loops happen
    assert all(b not in (0, 1, 2, 3) for _, b in links)      # nothing feeds inputs/bias


def added_link_kinds(config: NeatConfig, seeds=range(200)) -> list[bool | None]:
    """Per seed, whether one add-connection on a small net made a recurrent link (None: none)."""
    kinds = []
    for seed in seeds:
        g = make(1, [(0, 0, 4, 1.0), (1, 0, 5, 1.0), (2, 5, 4, 1.0)], hidden=[5])
        before = set(g.connections)
        mutate_add_connection(g, config, random.Random(seed), InnovationTracker(20, 10))
        new = [g.connections[i] for i in set(g.connections) - before]
        links = [(c.in_node, c.out_node) for c in g.connections.values()
                 if c.innovation in before]
        kinds.append(creates_cycle(links, new[0].in_node, new[0].out_node) if new else None)
    return kinds


def test_recurrent_link_share_sets_the_share_of_recurrent_additions():
    # NEAT C++'s recur_only_prob: decided once per mutation, then only links of that kind
    assert set(added_link_kinds(CONFIG.replace(recurrent_link_share=0.0))) == {False}
    assert set(added_link_kinds(CONFIG.replace(recurrent_link_share=1.0))) == {True}
    kinds = added_link_kinds(CONFIG.replace(recurrent_link_share=0.2))
    assert 0.1 < kinds.count(True) / len(kinds) < 0.3 and None not in kinds
    loops = CONFIG.replace(recurrent_link_share=1.0)
    g = make(1, [(0, 0, 4, 1.0)], hidden=[5])
    mutate_add_connection(g, loops, random.Random(3), InnovationTracker(20, 10))
    assert len(g.connections) == 2
    free = added_link_kinds(CONFIG)                # null: any pair, this engine's rule
    assert True in free and False in free
    forward = CONFIG.replace(allow_recurrent=False, recurrent_link_share=1.0)
    assert set(added_link_kinds(forward)) == {False}   # allow_recurrent: false still rules


def test_weight_mutation_perturbs_or_replaces_and_clamps():
    g = make(1, [(i, 0, 4, 100.0 if i == 0 else 0.0) for i in range(1)])
    mutate_weights(g, CONFIG, random.Random(0))
    assert abs(g.connections[0].weight) <= CONFIG.weight_max
    config = CONFIG.replace(weight_perturb_prob=0.0, weight_replace_stdev=1e-9)
    g = make(1, [(0, 0, 4, 5.0)])
    mutate_weights(g, config, random.Random(0))
    assert abs(g.connections[0].weight) < 1e-6               # replaced, not perturbed


def test_speciation_representatives_and_threshold():
    p1, p2 = paper_figure4()
    near = p1.copy(key=3)
    species_set = SpeciesSet(3.0)
    species_set.speciate([p1, p2, near], 0, CONFIG, random.Random(0))
    assert ([sorted(g.key for g in s.members) for s in species_set.species.values()]
            == [[1, 3], [2]])
    config = CONFIG.replace(dynamic_threshold=True, target_species=5, threshold_step=0.5,
                            threshold_control="step")
    species_set.adjust_threshold(config)
    assert species_set.threshold == 2.5                       # 2 species < 5: lower
    proportional = config.replace(threshold_control="proportional", threshold_gain=0.3)
    species_set.adjust_threshold(proportional)                # 2.5 * (1 + 0.3 * -0.6)
    assert species_set.threshold == pytest.approx(2.05)
    species_set.adjust_threshold(proportional.replace(target_species=1, threshold_max=2.2))
    assert species_set.threshold == 2.2                       # 2 > 1: up, capped


def test_distance_has_no_jump_at_the_normaliser_boundary():
    # 19 vs 20 genes, every gene disjoint or excess: N = 1 by default (NEAT C++), so the
    # distance grows by one gene's worth; the old rule (normalize_min_genes: 20) drops
    # it from 38 to 2 at the boundary
    def genes(start, count):
        return [(start + i, i % 3, 4, 0.0) for i in range(count)]
    pairs = [(make(1, genes(0, n)), make(2, genes(100, n))) for n in (19, 20)]
    default = [compatibility_distance(a, b, CONFIG) for a, b in pairs]
    assert default == pytest.approx([38.0, 40.0])
    old = CONFIG.replace(normalize_min_genes=20)
    assert [compatibility_distance(a, b, old) for a, b in pairs] == pytest.approx([38.0, 2.0])


def test_kmeans_groups_structures_apart():
    small = [make(i, [(0, 0, 4, 0.1 * i)]) for i in range(6)]
    big = [make(10 + i, [(0, 0, 4, 0.1 * i), (1, 1, 4, 1.0), (2, 2, 4, 1.0), (3, 3, 4, 1.0)])
           for i in range(6)]
    groups, reps = kmeans_groups(small + big, 2, 50, CONFIG,
                                 np.random.Generator(np.random.PCG64(0)))
    keys = sorted(sorted(g.key for g in group) for group in groups)
    assert keys == [[0, 1, 2, 3, 4, 5], [10, 11, 12, 13, 14, 15]]
    assert all(rep in group for rep, group in zip(reps, groups))


def test_offspring_allotment_is_proportional_to_mean_fitness():
    def species(key, fitnesses):
        s = Species(key, 0, make(0, []))
        s.members = [make(i, [], fitness=f) for i, f in enumerate(fitnesses)]
        return s
    # summed adjusted fitness = mean: 1.0, 3.0 -> 1:3 of 100; a big species gets no bonus
    counts = allot_offspring([species(1, [1.0] * 50), species(2, [3.0, 3.0])], 100)
    assert counts == [25, 75]
    assert sum(allot_offspring([species(1, [1.0]), species(2, [1.0]), species(3, [1.0])],
                               10)) == 10
    assert allot_offspring([species(1, [0.0]), species(2, [0.0])], 10) == [5, 5]
