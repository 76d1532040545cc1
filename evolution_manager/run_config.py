"""The whole configuration of an evolution run: one YAML file, loaded once.

Sections: ``seed``, ``sim`` / ``episode`` / ``inputs`` (biped_sim), ``brain``
(how network outputs become target angles: :func:`output_map_for`), ``fitness``,
``neat`` (the NEAT engine), ``worlds`` (scoring over several worlds:
:mod:`evolution_manager.worlds`), ``run`` (generations, backend, workers, outputs) and
``graph`` (the ROS worker pairs).  A file may leave any
section or key out: defaults are the paper-faithful settings; the packaged
``config/*.yaml`` files are the presets (``quick`` for ``make evolve``,
``paper_exp1``/``paper_exp2`` for the paper's experiments).

A file may start from another with ``extends: <preset name or YAML path>``
(a relative path is relative to the file).  Its own keys are merged over the
parent's, mapping by mapping; a list or a scalar replaces the parent's value
whole.  Chains are allowed, cycles are an error.  Run directories store the
resolved configuration, never the ``extends`` chain.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import yaml

from biped_sim.config import EXTRA_INPUTS, EpisodeConfig, InputsConfig, SimConfig
from biped_sim.model import load_model
from neat_brain.checkpoint import MAX_POPULATION
from neat_brain.config import NeatConfig
from msg_config.config import (ConfigError, flatten, from_mapping, load_yaml_file, setting,
                               to_mapping, unflatten)
from msg_config.files import write_text_atomic
from msg_config.interface import EXECUTORS
from neat_brain.controller import DEFAULT_MIN_SWING_STEPS, OutputMap
from neat_brain.genome import FRAMES, MAX_MIN_SWING_STEPS, MAX_PHASE_STEPS

CONFIG_DIR = Path(__file__).resolve().parent / "config"
DEFAULT_PRESET = "quick"
BACKENDS = ("graph", "inprocess", "dask")
OUTPUT_MAP_MODES = ("widened", "limits")
DEFAULT_MARGIN = 0.05  # the paper presets use 0.02 (see the README)
MAX_WORKERS = 256
# The sections that decide a run's results: a checkpoint stores their digest
# (config_digest) and a resume with other values is refused.  ``run`` and ``graph``
# (generations, workers, outputs, timeouts) may change between a run and its resume.
RESULT_SECTIONS = ("seed", "sim", "episode", "inputs", "brain", "fitness", "neat", "worlds")
# Result settings added after checkpoints began to store the digest, with the value
# that reproduces the runs made before them: a setting at that value is left out of
# the digest, so those runs stay resumable (a new setting must be added here).
LATER_SETTINGS = {"sim.action_delay_steps": 0, "sim.late_target_share": 0.0,
                  "sim.late_target_seed": 0, "episode.start_velocity_noise": 0.0,
                  "episode.start_noise_seed": 0, "fitness.energy_weight": 0.0,
                  "worlds.names": [], "worlds.combine": "worst", "worlds.push_velocity": 0.1,
                  "worlds.late_target_share": 0.03, "worlds.draws": "fixed",
                  "fitness.behaviour_seconds": 30, "neat.selection": "fitness",
                  "neat.novelty_neighbours": 15, "neat.novelty_weight": 0.5,
                  "neat.novelty_archive_threshold": 1.0, "neat.novelty_archive_raise_above": 4,
                  "neat.novelty_archive_patience": 10, "brain.frame": "sides",
                  "brain.min_swing_steps": DEFAULT_MIN_SWING_STEPS, "fitness.flight_weight": 0.0,
                  "fitness.penetration_weight": 0.0, "neat.recurrent_link_share": None,
                  "fitness.chatter_weight": 0.0, "neat.restart_generations": None,
                  "neat.restart_stall_generations": None,
                  "neat.initial_output_self_loops": False, "brain.phase_steps": 0,
                  "fitness.flight_measure": "flags", "fitness.flight_allowance": 0.0}
# A ROS name token (rmw's namespace rules): the worker namespace /<prefix>K is tokens
# joined by single slashes.
_NAMESPACE = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")
_RUN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")


@dataclass(frozen=True)
class BrainConfig:
    """The ``brain:`` section: how network outputs become joint target angles."""

    output_map: str = setting(
        "widened", choices=OUTPUT_MAP_MODES,
        doc="map the sigmoid's (0, 1) onto a range wider than each joint's limits (the "
            "paper: targets can leave the limits, which the third termination rule "
            "punishes) or exactly onto the limits")
    output_margin: float = setting(
        DEFAULT_MARGIN, minimum=0.0, maximum=5.0,
        doc="with output_map=widened: extra range on each side, as a fraction of the "
            "joint's range of motion")
    frame: str = setting(
        "sides", choices=FRAMES,
        doc="sides (the paper): the network's inputs and outputs are the left and right "
            "legs'; stance_swing: they are the stance and the swing leg's, the roles "
            "swapping when the swing foot lands (neat_brain.controller)")
    min_swing_steps: int = setting(
        DEFAULT_MIN_SWING_STEPS, minimum=1, maximum=MAX_MIN_SWING_STEPS,
        doc="frame stance_swing: control steps the swing foot must be off the ground "
            "before its landing swaps the roles (shorter dips are heel-strike flicker)")
    phase_steps: int = setting(
        0, minimum=0, maximum=MAX_PHASE_STEPS,
        doc="frame stance_swing: N > 0 gives the network one more input, last: "
            "stance_phase = 2 min(1, n / N) - 1, n the control steps since the last landing "
            "(a clock the flags start, not a sensor: neat_brain.controller); 0 = none, the "
            "paper's two flags only")

    def validate(self, source: str, prefix: str) -> None:
        if self.phase_steps and self.frame != "stance_swing":
            raise ConfigError(source, _key(prefix, "phase_steps"),
                              "0 unless frame is stance_swing (the phase counts from the "
                              "frame's landings)", self.phase_steps)


@dataclass(frozen=True)
class RunSettings:
    generations: int = setting(450, minimum=1, doc="generations to evolve")
    backend: str = setting("graph", choices=BACKENDS,
                           doc="evaluate through the ROS node graph, in-process (process pool) "
                               "or on a Dask distributed cluster (pip install .[cluster])")
    address: str = setting("", doc="backend dask: the scheduler's address (tcp://HOST:8786); "
                                   "empty = a local cluster of `workers` processes")
    workers: int = setting(0, minimum=0, maximum=MAX_WORKERS,
                           doc="parallel evaluators (sim+brain pairs); 0 = core count")
    checkpoint_every: int = setting(1, minimum=1, doc="write a checkpoint every N generations")
    output_dir: str = setting("runs", doc="parent folder of run directories")
    name: str = setting("", doc="run directory name; empty = <preset>-seed<seed>-<timestamp>")
    render: bool = setting(True,
                           doc="render the champion (walk.png, walk.gif) and plots at the end")
    render_max_steps: int = setting(1200, minimum=1, doc="at most this many steps are rendered")
    fitness_threshold: Optional[float] = setting(
        None, doc="stop early once the best fitness reaches this")
    init_from: str = setting(
        "", doc="start generation 0 from this run directory's latest checkpoint (or this "
                "checkpoint file) instead of random genomes: a curriculum stage; empty = no")

    def validate(self, source: str, prefix: str) -> None:
        # The name is one folder under output_dir, never a path or a special name.
        if self.name and (not _RUN_NAME.fullmatch(self.name) or len(self.name) > 128):
            raise ConfigError(source, _key(prefix, "name"),
                              "a folder name of letters, digits, '_', '.', '+' and '-' "
                              "(not starting with '.', '+' or '-'; at most 128 characters)",
                              self.name)


@dataclass(frozen=True)
class GraphSettings:
    namespace_prefix: str = setting("w", doc="worker pair K lives in namespace /<prefix>K")
    telemetry_every: int = setting(
        0, minimum=0, doc="evolution workers publish joint_states/feet_x/com/clock every N steps "
                          "(0 = only at episode end): telemetry costs DDS time per step")
    executor: str = setting(
        EXECUTORS[0], choices=EXECUTORS,
        doc="the executor of the worker pairs evolve starts: rclpy's EventsExecutor (events; "
            "1.6x a pair's control steps under physics v1, measured) or its "
            "SingleThreadedExecutor")
    startup_timeout_s: float = setting(60.0, exclusive_minimum=0.0,
                                       doc="seconds to wait for a worker pair to appear")
    request_timeout_s: float = setting(10.0, exclusive_minimum=0.0,
                                       doc="a worker that does not answer a genome load, reset or "
                                           "settings request within this time is restarted")
    episode_timeout_s: float = setting(
        0.0, minimum=0.0, doc="an episode with no progress for this long (its sim reports its "
                              "step about twice a second) marks its worker dead (0 = 30 s)")
    max_attempts: int = setting(5, minimum=1,
                                doc="evaluation attempts per genome before giving up")
    secret_file: str = setting(
        "", doc="lockstep secret shared with external workers (mode 0600; `python -m "
                "msg_config.auth FILE` writes one); empty: external workers unauthenticated. "
                "Spawned workers always get a fresh secret of their own")

    def validate(self, source: str, prefix: str) -> None:
        namespace = f"/{self.namespace_prefix}0"
        if not _NAMESPACE.fullmatch(namespace) or len(namespace) > 200:
            raise ConfigError(source, _key(prefix, "namespace_prefix"),
                              "a prefix such as 'w' or 'farm/w' that makes /<prefix>K a valid "
                              "ROS namespace (tokens of [A-Za-z_][A-Za-z0-9_]* joined by '/')",
                              self.namespace_prefix)


# What fitness.flight_weight's flight share counts: evolution_manager.biped_task.flight_share.
FLIGHT_MEASURES = ("flags", "load")


@dataclass(frozen=True)
class FitnessConfig:
    mode: str = setting(
        "paper", choices=("paper", "gait"),
        doc="paper: max(max(L_x, R_x), eps); gait (the paper's future work, section 6.1): "
            "centre-of-mass distance (a foot flung forward earns nothing) weighted by how much "
            "of it was covered in alternating steps, + step_bonus per alternating step + "
            "survival_bonus * steps survived / max_steps")
    step_bonus: float = setting(0.1, minimum=0.0,
                                doc="gait mode: metres credited per alternating step")
    nominal_step_length: float = setting(
        0.5, exclusive_minimum=0.0,
        doc="gait mode: distance counts in full when there is an alternating step per this "
            "many metres (m); hopping or sliding with no steps keeps only unstepped_weight")
    unstepped_weight: float = setting(0.2, minimum=0.0, maximum=1.0,
                                      doc="gait mode: share of the distance kept with no steps")
    survival_bonus: float = setting(
        1.0, minimum=0.0, doc="gait mode: metres credited for surviving the whole episode")
    speed_cap: float = setting(
        0.0, minimum=0.0,
        doc="gait mode: distance counts at most speed_cap * time survived (m/s; 0 = no cap), so "
            "running faster than a walk earns nothing and lasting longer is the only way up")
    energy_weight: float = setting(
        0.0, minimum=0.0,
        doc="gait mode: metres taken off per metre of height the muscles' positive work "
            "could lift the body (positive_work / (m g)); a gait with cost of transport c "
            "keeps (1 - energy_weight * c) of its distance term; 0 = no energy term")
    flight_weight: float = setting(
        0.0, minimum=0.0,
        doc="gait mode: the score is multiplied by max(0, 1 - flight_weight * flight share), "
            "the flight share being what flight_measure counts (walking has none; a jog, "
            "a hop or a bounce after each impact has some); "
            "0 = no flight term")
    flight_allowance: float = setting(
        0.0, minimum=0.0, maximum=1.0,
        doc="gait mode: the flight share the flight term lets pass: the score is multiplied "
            "by max(0, 1 - flight_weight * max(0, flight share - flight_allowance)), so "
            "gaits under the allowance compete on distance and steps alone (a goal of "
            "'under 2 %' rather than 'as little as possible'); 0 = every bit of flight counts")
    flight_measure: str = setting(
        "flags", choices=FLIGHT_MEASURES,
        doc="gait mode: what flight_weight's flight share is: flags, the share of control "
            "steps with both foot flags -1 (a flag reads a foot's load averaged over the "
            "control step, so a bounce within one counts as support); load, the share of "
            "physics substeps whose ground carries at most 5 % of the body's weight "
            "(biped_sim.skeleton.FLIGHT_LOAD_SHARE), the validity report's flight share and "
            "the walk goal's measure")
    penetration_weight: float = setting(
        0.0, minimum=0.0,
        doc="gait mode: the score is multiplied by max(0, 1 - penetration_weight * deep "
            "share), the deep share being the share of the physics substeps on the ground "
            "whose deepest contact sank more than 5 mm into it (biped_sim.skeleton."
            "DEEP_CONTACT_M, the validity report's penetration limit, which fails a gait at "
            "1 %): hard landings; 0 = no penetration term")
    chatter_weight: float = setting(
        0.0, minimum=0.0,
        doc="gait mode: the score is multiplied by max(0, 1 - chatter_weight * high-frequency "
            "share), the share of the joint-power variance above 30 Hz over every physics "
            "substep (biped_sim.joint_power, the validity report's chatter measure, which "
            "fails a gait at 10 %): muscles buzzing against the solver; 0 = no chatter term")
    behaviour_seconds: int = setting(
        30, minimum=1, maximum=100_000,
        doc="novelty search (neat.selection novelty or blend): a genome's behaviour is its "
            "episode's first this many seconds, one frame a second (centre of mass x and z "
            "from the start, each foot's share of the second on the ground); an episode that "
            "ended sooner repeats its last frame (Lehman & Stanley 2011's biped)")


WORLD_COMBINES = ("worst", "mean")
# How the seeded worlds (late_targets, push) draw: evolution_manager.worlds.draw_seed.
WORLD_DRAWS = ("fixed", "per_generation")
# What each world is: evolution_manager.worlds.world_config.
WORLDS = ("default", "physics_2x", "friction_low", "friction_high", "latency", "late_targets",
          "push")


@dataclass(frozen=True)
class WorldsConfig:
    """The ``worlds:`` section: score each genome in several slightly different worlds."""

    names: list[str] = setting(
        default_factory=list,
        doc="the worlds each genome is scored in (evolution_manager.worlds: default, "
            "physics_2x, friction_low, friction_high, latency, late_targets, push); empty = "
            "only the world of the sim/episode sections (the paper)")
    combine: str = setting("worst", choices=WORLD_COMBINES,
                           doc="a genome's fitness: its worst world's, or the mean over them")
    push_velocity: float = setting(
        0.1, exclusive_minimum=0.0, maximum=5.0,
        doc="the push world: standard deviation (rad/s) of its joints' start velocities")
    late_target_share: float = setting(
        0.03, exclusive_minimum=0.0, maximum=0.5,
        doc="the late_targets world: the share of steps, drawn from the run's seed, that act "
            "on the previous step's targets (the realtime mode measured 0.6 %: docs/physics.md)")
    draws: str = setting(
        "fixed", choices=WORLD_DRAWS,
        doc="the seeded worlds' draws (late_targets, push): fixed = from the run's seed, the "
            "same in every generation (a fixed draw can be learnt); per_generation = new "
            "ones each generation, from the run's seed and the generation, the same for "
            "every genome of that generation")

    def validate(self, source: str, prefix: str) -> None:
        for index, name in enumerate(self.names):
            if name not in WORLDS or name in self.names[:index]:
                raise ConfigError(source, _key(prefix, "names"),
                                  f"distinct world names from: {', '.join(WORLDS)}", name)


@dataclass(frozen=True)
class RunConfig:
    seed: int = setting(1, minimum=0, doc="seeds NEAT; the physics is deterministic")
    sim: SimConfig = field(default_factory=SimConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    inputs: InputsConfig = field(default_factory=InputsConfig)
    brain: BrainConfig = field(default_factory=BrainConfig)
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    neat: NeatConfig = field(default_factory=NeatConfig)
    worlds: WorldsConfig = field(default_factory=WorldsConfig)
    run: RunSettings = field(default_factory=RunSettings)
    graph: GraphSettings = field(default_factory=GraphSettings)

    def validate(self, source: str, prefix: str) -> None:
        if self.neat.population_size > MAX_POPULATION:
            raise ConfigError(source, _key(prefix, "neat.population_size"),
                              f"a value <= {MAX_POPULATION}", self.neat.population_size)
        sided = [name for name in self.inputs.extra if EXTRA_INPUTS[name] > 1]
        if self.brain.frame == "stance_swing" and sided:
            # The frame swaps the two flags only; per-joint inputs would need their own swap.
            raise ConfigError(source, _key(prefix, "inputs.extra"),
                              "no per-joint inputs with brain.frame stance_swing", sided)

    def to_dict(self) -> dict:
        return to_mapping(self)

    def replace(self, **sections) -> "RunConfig":
        return dataclasses.replace(self, **sections)


def _key(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def result_settings(config: RunConfig) -> dict:
    """Return the settings that decide a run's results (``RESULT_SECTIONS``), dotted keys."""
    return flatten({name: to_mapping(getattr(config, name)) for name in RESULT_SECTIONS})


def config_digest(config: RunConfig) -> str:
    """SHA-256 of the result settings: what a checkpoint stores to name its configuration."""
    settings = {key: value for key, value in result_settings(config).items()
                if key not in LATER_SETTINGS or value != LATER_SETTINGS[key]}
    text = json.dumps(settings, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def output_map_for(config: RunConfig) -> OutputMap:
    """Compute the run's genome-to-target-angle map: ``brain`` section over model limits.

    The one place the map is computed.  ``widened`` extends each joint's range by
    ``output_margin`` times its width on each side (the paper's third termination
    rule needs targets that can leave the limits); ``limits`` maps onto the limits.
    The manager attaches the result to every genome it hands out
    (:func:`evolution_manager.biped_task.genome_payload`); brains only read it.
    """
    lower, upper = _joint_limits(config.sim.model_file, config.sim.stature,
                                 config.sim.body_mass)
    frame = (config.brain.frame, config.brain.min_swing_steps, config.brain.phase_steps)
    if config.brain.output_map == "limits":
        return OutputMap(lower, upper, *frame)
    margin = config.brain.output_margin
    width = upper - lower
    return OutputMap(lower - margin * width, upper + margin * width, *frame)


def network_input_names(config: RunConfig) -> list[str]:
    """Name the network's inputs: the sensors' (``inputs``), then those the frame adds."""
    return [*config.inputs.names(), *output_map_for(config).added_input_names()]


@functools.lru_cache(maxsize=8)
def _joint_limits(model_file, stature, body_mass):
    # The limits a runner of this config has (Skeleton loads the same model), read once.
    model = load_model(model_file, stature=stature, body_mass=body_mass)
    lower, upper = model.joint_lower.copy(), model.joint_upper.copy()
    lower.setflags(write=False)
    upper.setflags(write=False)
    return lower, upper


def preset_path(name_or_path: str | os.PathLike) -> Path:
    """Resolve a preset name ('quick', 'paper_exp1') or a path to a YAML file to its path."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    candidate = CONFIG_DIR / f"{name_or_path}.yaml"
    if not candidate.exists():
        names = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
        raise ConfigError(str(name_or_path), "<file>",
                          f"a YAML path or a preset name ({', '.join(names)})", "neither")
    return candidate


PHYSICS_V1 = "physics_v1"


def physics_name(sim: SimConfig) -> str:
    """Name the physics ``sim`` runs: 'v1' (physics_v1.yaml), 'v2' (the defaults) or 'custom'.

    A physics is the settings physics_v1.yaml states; the rest of ``sim`` (when a
    touch is read, the body) belongs to the run.  Results say which physics made
    them, so that a number is never read under the wrong one.
    """
    stated = resolve_extends(CONFIG_DIR / f"{PHYSICS_V1}.yaml")["sim"]
    references = {"v1": load_run_config(PHYSICS_V1).sim, "v2": SimConfig()}
    for name, reference in references.items():
        if all(getattr(sim, key) == getattr(reference, key) for key in stated):
            return name
    return "custom"


def load_run_config(name_or_path: str | os.PathLike = DEFAULT_PRESET) -> RunConfig:
    path = preset_path(name_or_path)
    return from_mapping(RunConfig, resolve_extends(path), source=path)


def resolve_extends(path: Path, _chain: tuple[Path, ...] = ()) -> dict:
    """Load the file's mapping with its ``extends`` parent (recursively) merged underneath."""
    path = Path(path)
    data = load_yaml_file(path)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent.strip():
        raise ConfigError(path, "extends", "a preset name or a YAML path", parent)
    # A relative path names a file next to this one; a bare name is a preset.
    relative = path.parent / parent
    if relative.suffix in (".yaml", ".yml"):
        parent_path = relative
    else:
        try:
            parent_path = preset_path(parent)
        except ConfigError as exc:
            raise ConfigError(path, "extends", exc.expected, parent) from None
    chain = _chain + (path.resolve(),)
    if parent_path.resolve() in chain:
        cycle = " -> ".join(p.name for p in chain + (parent_path.resolve(),))
        raise ConfigError(path, "extends", "a chain of files without a cycle", cycle)
    if not parent_path.exists():
        raise ConfigError(path, "extends", "an existing preset or YAML file", str(parent_path))
    return merge_mappings(resolve_extends(parent_path, chain), data)


def merge_mappings(base: dict, changes: dict) -> dict:
    """Lay ``changes`` over ``base``: nested mappings merged, anything else replaced."""
    merged = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge_mappings(merged[key], value)
        else:
            merged[key] = value
    return merged


def run_config_from_dict(data: dict, source: str = "<dict>") -> RunConfig:
    return from_mapping(RunConfig, data, source=source)


def save_run_config(config: RunConfig, path: str | os.PathLike) -> None:
    """Write the resolved configuration atomically and durably (never half a file)."""
    write_text_atomic(Path(path), yaml.safe_dump(config.to_dict(), sort_keys=False))


def override(config: RunConfig, **changes) -> RunConfig:
    """Apply dotted overrides, e.g. ``**{"run.generations": 5}``; the result is re-validated.

    Each key names one setting (a leaf of :func:`msg_config.config.flatten`).
    """
    flat = flatten(config.to_dict())
    for dotted, value in changes.items():
        if dotted not in flat:
            raise ConfigError("overrides", dotted, "a known RunConfig key", "an unknown key")
        # ROS parameters have no null: "" for an unset optional setting leaves it unset
        flat[dotted] = None if value == "" and flat[dotted] is None else value
    return run_config_from_dict(unflatten(flat), source="command-line overrides")
