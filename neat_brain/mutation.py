"""Mutation operators (section 3.1 of Stanley & Miikkulainen 2002).

All randomness comes from the ``rng`` (a ``random.Random``) the caller owns.
:func:`mutate` follows the NEAT reference implementation's structure: a
structural mutation (add node, else add connection) *replaces* the weight
mutation for that offspring, so a new structure is first tried with the
weights it inherited.
"""

from __future__ import annotations

import random

from neat_brain.innovation import InnovationTracker
from neat_brain.config import NeatConfig
from neat_brain.genome import ConnectionGene, Genome
from neat_brain.graph import creates_cycle


def mutate(genome: Genome, config: NeatConfig, rng: random.Random,
           tracker: InnovationTracker) -> str:
    """Apply one round of mutation; returns what was done (for tests and logs)."""
    if rng.random() < config.add_node_rate and mutate_add_node(genome, rng, tracker):
        return "add_node"
    if rng.random() < config.add_connection_rate and mutate_add_connection(
            genome, config, rng, tracker):
        return "add_connection"
    done = "none"
    if rng.random() < config.weight_mutation_rate:
        mutate_weights(genome, config, rng)
        done = "weights"
    if config.toggle_enable_rate > 0 and rng.random() < config.toggle_enable_rate:
        mutate_toggle_enable(genome, rng)
        done = "toggle" if done == "none" else done + "+toggle"
    return done


def new_weight(config: NeatConfig, rng: random.Random) -> float:
    return _clamp(rng.gauss(0.0, config.weight_init_stdev), config.weight_max)


def mutate_weights(genome: Genome, config: NeatConfig, rng: random.Random) -> None:
    """Each weight: perturbed by N(0, power) with weight_perturb_prob, else replaced."""
    for gene in genome.connections.values():
        if rng.random() < config.weight_perturb_prob:
            weight = gene.weight + rng.gauss(0.0, config.weight_perturb_power)
        else:
            weight = rng.gauss(0.0, config.weight_replace_stdev)
        gene.weight = _clamp(weight, config.weight_max)


def mutate_add_connection(genome: Genome, config: NeatConfig, rng: random.Random,
                          tracker: InnovationTracker) -> bool:
    """Link two unlinked nodes; without allow_recurrent only links keeping the net acyclic.

    The cycle test covers disabled genes too: a disabled gene can be re-enabled
    later (inheritance, toggle), and that must not close a cycle either.
    """
    sources = sorted(genome.nodes)
    targets = [n for n in sources if genome.nodes[n].type in ("hidden", "output")]
    links = [(g.in_node, g.out_node) for g in genome.connections.values()]
    existing = set(links)
    recurrent_only = _recurrent_only(config, rng)
    for _ in range(config.add_connection_attempts):
        if recurrent_only and rng.random() < 0.5:
            in_node = out_node = rng.choice(targets)      # a self-loop
        else:
            in_node, out_node = rng.choice(sources), rng.choice(targets)
        if (in_node, out_node) in existing:
            continue
        if recurrent_only is not None and \
                creates_cycle(links, in_node, out_node) != recurrent_only:
            continue
        innovation = tracker.link_innovation(in_node, out_node)
        genome.add_connection(ConnectionGene(innovation, in_node, out_node,
                                             new_weight(config, rng)))
        return True
    return False


def _recurrent_only(config: NeatConfig, rng: random.Random) -> bool | None:
    """Which links this add-connection may make: None any, True recurrent, False forward.

    Without allow_recurrent only forward ones.  With ``recurrent_link_share`` the
    kind is drawn once per mutation, as NEAT C++ (``recur_only_prob``) does, so the
    share of recurrent additions is set, not left to how many node pairs close a
    cycle; without it nothing is drawn (the old rule and its random draws).
    """
    if not config.allow_recurrent:
        return False
    if config.recurrent_link_share is None:
        return None
    return rng.random() < config.recurrent_link_share


def mutate_add_node(genome: Genome, rng: random.Random, tracker: InnovationTracker) -> bool:
    """Split an enabled connection: old one disabled, in-link weight 1, out-link old weight.

    That keeps the network's behaviour almost unchanged, so the new node is not
    immediately punished (paper, section 3.1).
    """
    enabled = [g for g in genome.connections.values() if g.enabled]
    if not enabled:
        return False
    gene = rng.choice(enabled)
    node_id, in_innovation, out_innovation = tracker.split(gene.innovation, gene.in_node,
                                                           gene.out_node)
    if node_id in genome.nodes:     # this genome already made that split (cannot recur)
        return False
    gene.enabled = False
    genome.add_hidden_node(node_id)
    genome.add_connection(ConnectionGene(in_innovation, gene.in_node, node_id, 1.0))
    genome.add_connection(ConnectionGene(out_innovation, node_id, gene.out_node, gene.weight))
    return True


def mutate_toggle_enable(genome: Genome, rng: random.Random) -> bool:
    """Flip the enabled flag of one random connection gene."""
    if not genome.connections:
        return False
    gene = rng.choice(list(genome.connections.values()))
    gene.enabled = not gene.enabled
    return True


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
