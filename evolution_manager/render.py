"""`render` with genomes: pictures of a NEAT genome's walk, driven by the map it carries.

    python -m evolution_manager.render --genome runs/<run>/champion.json --out DIR [--steps N]
    python -m evolution_manager.render --controller sine --out DIR   # as biped_sim.render

Installed as ``ros2 run evolution_manager render``.  The options, the sim
settings and the pictures are :mod:`biped_sim.render`'s (``ros2 run biped_sim
render``: built-in controllers only), which knows no brains.
A genome must carry its ``output_map``: every genome the manager writes does (a
run's champion.json and champions/gen-*.json, the payloads sent to brains).  One
without is refused rather than given a map guessed here, because a guess (the
library's default margin) is how pictures came to show another motion than the
one scored.  The episode is the one the genome was scored in: the physics, the early-termination
rules and the sensors of its ``metadata.sim_settings`` (``--steps`` caps it,
``--no-termination`` switches the rules off); a genome that records no settings is
run with the library's, its sensors following ``metadata.input_names``.
"""

from __future__ import annotations

import sys

from biped_sim.config import InputsConfig
from biped_sim.render import build_parser, run_cli
from evolution_manager.biped_task import carries_settings, recorded_settings
from evolution_manager.run_config import RunConfig
from neat_brain.controller import BrainController
from neat_brain.genome import load_genome


def genome_controller(path) -> tuple[BrainController, InputsConfig, RunConfig | None]:
    """Load a genome file once: its brain (with the map it stores), its sensors, its settings.

    The settings are the RunConfig the genome records (None if it records none); the
    sensors are theirs, else the ones its ``metadata.input_names`` name.
    """
    genome = load_genome(path)
    controller = BrainController.from_genome(genome, source=str(path))
    if carries_settings(genome):
        recorded = recorded_settings(genome)
        return controller, recorded.inputs, recorded
    names = genome.metadata.get("input_names")
    return controller, (InputsConfig.from_input_names(names) if names else InputsConfig()), None


def main(argv=None) -> int:
    """Render a genome's (or a built-in controller's) episode: strip PNG, GIF, summary."""
    parser = build_parser(prog="render")
    args = parser.parse_args(argv)
    if not args.genome:
        return run_cli(args)
    try:
        controller, inputs, recorded = genome_controller(args.genome)
    except ValueError as exc:  # GenomeFormatError, MissingOutputMap, ConfigError
        parser.exit(2, f"render: {exc}\n")
    return run_cli(args, lambda _runner: controller, inputs,
                   sim=recorded.sim if recorded else None,
                   episode=recorded.episode if recorded else None)


if __name__ == "__main__":
    sys.exit(main())
