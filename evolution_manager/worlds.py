"""Worlds: the run's world and slightly different ones, to score each genome in several.

A gait that works only in the exact world it was evolved in has learnt the
simulator, not walking (docs/physics.md, "Physical validity").  With
``worlds.names`` set, every genome is scored in each listed world and its fitness
is the worst of those scores (``worlds.combine: worst``) or their mean (``mean``).

Each world is the run's configuration with one change:

- ``default``: none.
- ``physics_2x``: twice the physics rate (the time-step convergence check).
- ``friction_low`` / ``friction_high``: ground friction 10 % lower / higher.
- ``latency``: every target acts one control step later (``sim.action_delay_steps``
  + 1): a constant step of latency, harsher than the realtime mode.
- ``late_targets``: a share ``worlds.late_target_share`` of the steps, drawn at
  random, act on the previous step's targets (``sim.late_target_share``): the
  realtime mode's late answers, which ``deploy --realtime`` counts.
- ``push``: every episode starts with random joint velocities of standard
  deviation ``worlds.push_velocity`` rad/s, drawn at random.

The two seeded worlds draw from :func:`draw_seed`: with ``worlds.draws: fixed``
the run's seed, the same draw for every genome and generation; with
``per_generation`` a new draw each generation, from the run's seed and the
generation.  A fixed draw can be learnt rather than survived (a stage-5 walker
improved on its one draw of late steps and lasted the episode in none of four
others: docs/results_v2.md), and a new draw each generation makes an elite pass
fresh ones to stay on top.  Every genome of a generation meets the same draw, so
the comparison within a generation stays fair.

Everything is seeded, so a genome's score is a pure function of the genome, the
configuration and (``per_generation`` only) the generation.  Both backends score a
genome's worlds with these configurations and combine them with
:func:`combine_world_results`, which keeps them bit-identical; each backend's
``start_generation(generation)`` (called by evolve before a generation is scored)
tells it the generation.  The validity report replays its variants from here too,
so "twice the physics rate" has one definition.
"""

from __future__ import annotations

import math

from evolution_manager.run_config import WORLDS, RunConfig, override
from neat_brain.evaluators import EvalResult

__all__ = ["WORLDS", "world_config", "world_configs", "combine_world_results",
           "evaluate_in_worlds", "draw_seed", "draws_vary", "worlds_generation"]
FRICTION_CHANGE = 0.10
SEEDED_WORLDS = ("late_targets", "push")
# per_generation: seed * PRIME + generation, modulo the largest 31-bit prime (a seed a
# ROS integer parameter and numpy's default_rng both take, the same on every platform).
DRAW_SEED_PRIME = 1_000_003
DRAW_SEED_MODULUS = 2**31 - 1


def draw_seed(config: RunConfig, generation: int = 0) -> int:
    """Seed of the seeded worlds' draws in ``generation`` (``worlds.draws``)."""
    if config.worlds.draws == "fixed":
        return config.seed
    return (config.seed * DRAW_SEED_PRIME + generation) % DRAW_SEED_MODULUS


def draws_vary(config: RunConfig) -> bool:
    """Tell whether a genome's worlds change from one generation to the next."""
    return (config.worlds.draws == "per_generation"
            and any(name in SEEDED_WORLDS for name in config.worlds.names))


def worlds_generation(config: RunConfig, generation: int) -> int:
    """Return the generation the worlds depend on: ``generation`` if draws vary, else 0.

    A backend rebuilds or re-configures its worlds when this changes, and only then.
    """
    return generation if draws_vary(config) else 0


def world_config(config: RunConfig, name: str, generation: int = 0) -> RunConfig:
    """Return the run's configuration changed into world ``name`` (one of WORLDS).

    ``generation`` matters only to the seeded worlds under ``worlds.draws:
    per_generation`` (:func:`draw_seed`).
    """
    sim = config.sim
    seed = draw_seed(config, generation)
    changes = {
        "default": {},
        "physics_2x": {"sim.physics_hz": 2 * sim.physics_hz},
        "friction_low": {"sim.ground_friction": (1.0 - FRICTION_CHANGE) * sim.ground_friction},
        "friction_high": {"sim.ground_friction": (1.0 + FRICTION_CHANGE) * sim.ground_friction},
        "latency": {"sim.action_delay_steps": sim.action_delay_steps + 1},
        "late_targets": {"sim.late_target_share": config.worlds.late_target_share,
                         "sim.late_target_seed": seed},
        "push": {"episode.start_velocity_noise": config.worlds.push_velocity,
                 "episode.start_noise_seed": seed},
    }
    if name not in changes:
        raise ValueError(f"unknown world {name!r}: one of {', '.join(WORLDS)}")
    return override(config, **changes[name])


def world_configs(config: RunConfig, generation: int = 0) -> list[tuple[str, RunConfig]]:
    """(name, configuration) of each world a genome is scored in: the run's one by default."""
    if not config.worlds.names:
        return [("default", config)]
    return [(name, world_config(config, name, generation)) for name in config.worlds.names]


def combine_world_results(config: RunConfig, results: list[EvalResult],
                          generation: int = 0) -> EvalResult:
    """One genome's result from its results in ``world_configs(config, generation)``, in order.

    The fitness is the worst world's (or the mean); the info is the first world's,
    with every world's fitness under ``worlds`` (also kept in the genome's metadata
    as ``world_fitness``) and the per-episode counters summed.  When the draws vary
    (:func:`draws_vary`), the metadata also keeps the generation's ``world_draw_seed``,
    so a replay can meet the draw the score came from.  A run without
    ``worlds.names`` gets its one result unchanged.
    """
    if not config.worlds.names:
        return results[0]
    scores = [r.fitness for r in results]
    if config.worlds.combine == "worst":
        fitness = min(scores)
    else:
        fitness = math.fsum(scores) / len(scores)
    by_world = dict(zip(config.worlds.names, scores))
    info = dict(results[0].info)
    counters: dict[str, int] = {}
    for result in results:
        for key, value in (result.info.get("counters") or {}).items():
            counters[key] = counters.get(key, 0) + int(value)
    if counters:
        info["counters"] = counters
    info["worlds"] = by_world
    info["genome_metadata"] = {"world_fitness": by_world}
    if draws_vary(config):
        info["genome_metadata"]["world_draw_seed"] = draw_seed(config, generation)
    return EvalResult(fitness=fitness, info=info)


def evaluate_in_worlds(config: RunConfig, genomes: list, evaluate_in,
                       generation: int = 0) -> list[EvalResult]:
    """Score ``genomes`` in every world: ``evaluate_in(world_config, genomes)`` per world."""
    worlds = world_configs(config, generation)
    per_world = [evaluate_in(world, genomes) for _name, world in worlds]
    return [combine_world_results(config, list(results), generation)
            for results in zip(*per_world)]
