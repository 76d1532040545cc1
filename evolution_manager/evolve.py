"""`evolve`: evolve biped walkers with NEAT, through the ROS node graph by default.

    ros2 run evolution_manager evolve                      # quick preset, W local worker pairs
    python -m evolution_manager.evolve --config paper_exp1 --workers 2
    python -m evolution_manager.evolve --resume runs/quick-seed1-...
    python -m evolution_manager.evolve --backend inprocess # same episodes, no ROS
    python -m evolution_manager.evolve --backend dask --address tcp://head:8786  # a cluster

It also runs as the ROS node `evolution_manager`: every RunConfig key is a
parameter (``--ros-args -p run.generations:=20`` or ``--params-file``); the
order of precedence is preset YAML < ROS parameters < command-line flags.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from pathlib import Path

from neat_brain.checkpoint import Checkpointer, CheckpointError, load_checkpoint
from neat_brain.genome import GenomeFormatError
from neat_brain.population import Population
from neat_brain.reporters import Reporter
from neat_brain.statistics import StatsError
from evolution_manager.run_config import (BACKENDS, DEFAULT_PRESET, RunConfig, config_digest,
                                          load_run_config, network_input_names, override,
                                          result_settings, save_run_config)
from evolution_manager.biped_task import InProcessEvaluator
from evolution_manager.run_dir import RunDirectory, checkpoint_files
from evolution_manager.workers import WorkerPair, new_run_id, run_namespaces, stop_all
from evolution_manager.worlds import evaluate_in_worlds, worlds_generation
from msg_config import interrupts
from msg_config.config import ConfigError


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="evolve", description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default=None,
                        help=f"preset name or YAML path (default: {DEFAULT_PRESET})")
    parser.add_argument("--resume", metavar="RUN_DIR",
                        help="continue a run from its last checkpoint")
    parser.add_argument("--init-from", metavar="RUN_DIR",
                        help="start a new run (a curriculum stage) from another run's last "
                             "checkpoint: its genomes, re-speciated and scored afresh")
    parser.add_argument("--generations", type=int, help="total generations of the run")
    parser.add_argument("--population", type=int, help="population size")
    parser.add_argument("--workers", type=int, help="parallel worker pairs (default: core count)")
    parser.add_argument("--seed", type=int, help="random seed")
    parser.add_argument("--max-steps", type=int, help="control steps per episode")
    parser.add_argument("--backend", choices=BACKENDS, help="where episodes run")
    parser.add_argument("--address", metavar="tcp://HOST:8786",
                        help="--backend dask: the scheduler to use (default: a local cluster)")
    parser.add_argument("--external-workers", nargs="?", const="", metavar="NS[,NS...]",
                        help="use sim/brain pairs already running on this ROS domain "
                             "(all that are found, or the listed namespaces)")
    parser.add_argument("--separate-processes", action="store_true",
                        help="start each worker's sim and brain as two processes (default: "
                             "one process per pair, the two nodes composed)")
    parser.add_argument("--output-dir", help="parent folder of run directories (default: runs)")
    parser.add_argument("--name", help="run directory name")
    parser.add_argument("--no-render", action="store_true", help="skip the champion's pictures")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser.parse_args(argv)


def cli_overrides(args: argparse.Namespace) -> dict:
    pairs = {"run.generations": args.generations, "neat.population_size": args.population,
             "run.workers": args.workers, "seed": args.seed, "episode.max_steps": args.max_steps,
             "run.backend": args.backend, "run.output_dir": args.output_dir, "run.name": args.name,
             "run.init_from": args.init_from, "run.address": args.address}
    if args.no_render:
        pairs["run.render"] = False
    return {k: v for k, v in pairs.items() if v is not None}


class UsageError(ValueError):
    """Options that cannot go together, or that a resumed run would ignore."""


# Settings a resumed run keeps from its config.yaml besides the result settings: giving
# another value with --resume would be ignored, so it is refused instead.
KEPT_ON_RESUME = ("run.output_dir", "run.name", "run.init_from")


def resolve_config(args, ros_values: dict | None = None) -> RunConfig:
    if args.resume:
        if args.config:
            raise UsageError("--config cannot be used with --resume: a resumed run keeps "
                             "the config.yaml of its run directory")
        stored = load_run_config(Path(args.resume) / "config.yaml")
        config = stored
    else:
        config = load_run_config(args.config or DEFAULT_PRESET)
    if ros_values:
        config = override(config, **ros_values)
    config = override(config, **cli_overrides(args))
    if args.resume:
        refuse_changes_on_resume(stored, config)
    return config


def refuse_changes_on_resume(stored: RunConfig, config: RunConfig) -> None:
    """Raise UsageError naming the settings an option would change that a resume keeps.

    The result settings (seed, sim, episode, inputs, brain, fitness, neat) are the
    checkpoint's: changed, the run would no longer be the one it continues.
    """
    before, after = result_settings(stored), result_settings(config)
    changed = [f"{k} ({before[k]!r} -> {after[k]!r})" for k in before if before[k] != after[k]]
    old, new = stored.to_dict()["run"], config.to_dict()["run"]
    changed += [f"{k} ({old[k.split('.')[1]]!r} -> {new[k.split('.')[1]]!r})"
                for k in KEPT_ON_RESUME if old[k.split(".")[1]] != new[k.split(".")[1]]]
    if changed:
        raise UsageError("--resume continues the run with its own settings; refused: "
                         + ", ".join(changed) + " (start a new run, or one from this run's "
                         "population with --init-from)")


# ------------------------------------------------------------------- progress

class ProgressReporter(Reporter):
    """One line per generation: best, mean, species, evaluations/s, how episodes ended, ETA."""

    def __init__(self, generations: int, first_generation: int, say=print):
        self.generations = generations
        self.first_generation = first_generation
        self.started = time.monotonic()
        self.say = say

    def end_generation(self, population, stats: dict) -> None:
        self.say(progress_line(stats, self.generations, self.started, self.first_generation))


class GenerationWorlds(Reporter):
    """Tells the backend each generation before it is scored (``worlds.draws``)."""

    def __init__(self, backend):
        self.backend = backend

    def start_generation(self, population) -> None:
        self.backend.start_generation(population.generation)


class ThresholdReporter(Reporter):
    """Says when the run's fitness threshold ended it."""

    def __init__(self, threshold: float | None, say=print):
        self.threshold = threshold
        self.say = say

    def found_solution(self, population, solution) -> None:
        self.say(f"[evolve] fitness threshold {self.threshold} reached by genome "
                 f"{solution.genome.key} in generation {solution.generation + 1} "
                 f"({solution.evaluations} evaluations)")


def progress_line(stats: dict, generations: int, started: float, first_generation: int) -> str:
    gen = stats["generation"]
    done = gen - first_generation + 1
    elapsed = time.monotonic() - started
    eta = elapsed / done * (generations - gen - 1) if done else 0.0
    rate = stats["evaluations"] / stats["eval_time"] if stats.get("eval_time") else 0.0
    novelty = (f"novelty {stats['novelty_max']:.2f} archive {stats['archive_size']}  "
               if "archive_size" in stats else "")
    return (f"gen {gen + 1:>4}/{generations}  best {stats['best_fitness']:8.3f} m  "
            f"mean {stats['mean_fitness']:7.3f}  species {stats['num_species']:>3}  {novelty}"
            f"{rate:6.1f} evals/s  {_reason_summary(stats)}  ETA {_clock(eta)}")


def _reason_summary(stats: dict) -> str:
    reasons = stats.get("termination_reasons") or {}
    if not reasons:
        return ""
    top = sorted(reasons.items(), key=lambda kv: -kv[1])[:2]
    return "ends: " + ", ".join(f"{k} {v}" for k, v in top)


def _clock(seconds: float) -> str:
    seconds = int(max(0, seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


# ------------------------------------------------------------------ evaluators

class GraphBackend:
    """rclpy, the manager node, W spawned (or external) worker pairs, the evaluator."""

    def __init__(self, config: RunConfig, external: str | None, log_dir: Path, say,
                 composed: bool = True):
        self.config = config
        self.generation = 0
        self.pairs: list = []
        self.rclpy = self.node = self.evaluator = None
        try:
            with interrupts.deferred():   # rclpy calls and forks: see msg_config.interrupts
                self._connect(external, log_dir, say, composed)
        except BaseException:
            self.close()
            raise

    def _connect(self, external: str | None, log_dir: Path, say, composed: bool) -> None:
        """Start rclpy and the manager node; start the pairs, or find the external ones."""
        import rclpy   # an interrupted import of its C extension reads as an ImportError
        from evolution_manager.graph_evaluator import GraphEvaluator, discover_worker_namespaces
        from msg_config import ros as ros_contract
        self.rclpy = rclpy
        config = self.config
        ros_contract.init_for_command()
        # The manager node shows the run's effective settings as read-only parameters.
        self.node = rclpy.create_node("evolution_manager", use_global_arguments=False)
        declare_run_parameters(self.node, config)
        if external is not None:
            wanted = [ns if ns.startswith("/") else f"/{ns}" for ns in external.split(",") if ns]
            namespaces = discover_worker_namespaces(self.node, config.graph.startup_timeout_s,
                                                    wanted)
            if not namespaces:
                raise RuntimeError("no external sim/brain pairs found on this ROS domain "
                                   f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')})")
            say(f"[evolve] using {len(namespaces)} external worker pair(s): "
                f"{', '.join(namespaces)}")
        else:
            count = config.run.workers or os.cpu_count() or 1
            # A run id of its own: two runs on one ROS domain never share a namespace.
            run_id = new_run_id()
            namespaces = run_namespaces(config.graph.namespace_prefix, count, run_id)
            self.pairs = [WorkerPair(ns, log_dir=log_dir, composed=composed,
                                     executor=config.graph.executor) for ns in namespaces]
            for pair in self.pairs:
                pair.start()
            how = "composed in one process each" if composed else "two processes each"
            say(f"[evolve] run id {run_id}: started {count} worker pair(s) (sim + brain, {how}, "
                f"authenticated) in {', '.join(namespaces)}")
        self.evaluator = GraphEvaluator(self.node, config, namespaces, self.pairs, log=say)

    def start_generation(self, generation: int) -> None:
        """Score the next genomes in ``generation``'s worlds (evolution_manager.worlds)."""
        self.generation = worlds_generation(self.config, generation)

    def evaluate(self, genomes):
        def evaluate_in(world, batch):
            self.evaluator.use_world(world)
            return self.evaluator.evaluate(batch)
        with interrupts.deferred():   # a Ctrl-C is raised at the evaluator's next poll
            return evaluate_in_worlds(self.config, genomes, evaluate_in, self.generation)

    def close(self, abort: bool = False) -> None:
        with interrupts.deferred():   # a second Ctrl-C waits for the pairs to be stopped
            stop_all(self.pairs)
            if self.evaluator is not None:
                self.evaluator.close()
            if self.node is not None:
                self.node.destroy_node()
            if self.rclpy is not None and self.rclpy.ok():
                self.rclpy.shutdown()


def declare_run_parameters(node, config: RunConfig) -> None:
    from rcl_interfaces.msg import ParameterDescriptor
    from msg_config import ros as ros_contract
    from msg_config.config import flatten, to_mapping
    effective = ros_contract.section_to_parameters(config, "")
    raw = flatten(to_mapping(config))
    for name, _default, descriptor in ros_contract.section_parameters(RunConfig, ""):
        value = effective.get(name)
        if raw.get(name) is None or value == []:
            continue  # unset optional / empty list: nothing to show
        descriptor = ParameterDescriptor(name=name, description=descriptor.description,
                                         read_only=True, dynamic_typing=True)
        node.declare_parameter(name, value, descriptor)


def make_backend(config: RunConfig, args, run: RunDirectory, say):
    if config.run.backend == "inprocess":
        say(f"[evolve] in-process backend, {config.run.workers or os.cpu_count()} process(es)")
        return InProcessEvaluator(config, config.run.workers)
    if config.run.backend == "dask":
        from evolution_manager.cluster import DaskEvaluator
        return DaskEvaluator(config, config.run.address, config.run.workers, say)
    return GraphBackend(config, args.external_workers, run.path / "logs", say,
                        composed=not args.separate_processes)


# ------------------------------------------------------------------------ main

def initial_population(config: RunConfig, say=print):
    """Random genomes, or another run's last population (``run.init_from``)."""
    names = network_input_names(config)
    num_inputs = len(names)
    if not config.run.init_from:
        return Population(config.neat, num_inputs, 11, config.seed)
    source = Path(config.run.init_from)
    if source.is_dir():
        previous, checkpoint = RunDirectory.open(source).load_latest_checkpoint(warn=say)
    else:
        checkpoint, previous = source, load_checkpoint(source)
    if previous.num_inputs != num_inputs or previous.num_outputs != 11:
        raise ConfigError(checkpoint, "run.init_from",
                          f"a population with {num_inputs} inputs and 11 outputs "
                          f"(inputs: {', '.join(names)})",
                          f"{previous.num_inputs} inputs, {previous.num_outputs} outputs")
    say(f"[evolve] generation 0 = {checkpoint} ({len(previous.genomes)} genomes of its "
        f"generation {previous.generation})")
    return Population.start_stage(previous, config.neat, config.seed)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during a run; ``checkpoint`` is the newest one on disk, if any."""

    def __init__(self, run_path: Path | None, checkpoint: Path | None):
        super().__init__()
        self.run_path = run_path
        self.checkpoint = checkpoint


def evolve(config: RunConfig, args, say=print) -> RunDirectory:
    if config.run.backend == "dask":   # before anything is written
        from evolution_manager.cluster import engine_missing
        if engine_missing():
            raise UsageError(engine_missing())
    run = None
    try:
        run, population = open_run(config, args, say)
        run_generations(run, population, config, args, say)
    except KeyboardInterrupt:
        path = run.path if run is not None else (Path(args.resume) if args.resume else None)
        found = [] if path is None else checkpoint_files(path / "checkpoints")
        raise Interrupted(path, found[-1] if found else None) from None
    run.finish(population, config, say)
    return run


def open_run(config: RunConfig, args, say) -> tuple[RunDirectory, Population]:
    """Open the run directory and its population: resumed, or new with its gen-0 checkpoint.

    A new run's generation-0 checkpoint is written before anything is evaluated, so a
    run stopped in its first generation resumes like any other.
    """
    digest = config_digest(config)
    if args.resume:
        run = RunDirectory.open(args.resume)
        run.remove_temporaries()
        population, path = run.load_latest_checkpoint(digest, warn=say)
        check_resumable(population, config, path)
        save_run_config(config, run.path / "config.yaml")
        say(f"[evolve] resuming {run.path} at generation {population.generation + 1}")
        return run, population
    population = initial_population(config, say)
    run = RunDirectory.create(config, args.config or DEFAULT_PRESET)
    say(f"[evolve] run directory {run.path}")
    Checkpointer(run.checkpoints, config_hash=digest).save(population)
    return run, population


def check_resumable(population, config: RunConfig, path: Path) -> None:
    """Refuse a checkpoint whose network shape or generation the config cannot continue."""
    names = network_input_names(config)
    if population.num_inputs != len(names) or population.num_outputs != 11:
        raise ConfigError(path, "inputs",
                          f"a population with {len(names)} inputs and 11 outputs, as config.yaml "
                          f"gives (inputs: {', '.join(names)})",
                          f"{population.num_inputs} inputs, {population.num_outputs} outputs")
    if population.generation > config.run.generations:
        raise ConfigError(path, "run.generations",
                          f"at least the checkpoint's generation ({population.generation}; "
                          f"give --generations)", config.run.generations)


def run_generations(run: RunDirectory, population, config: RunConfig, args, say) -> None:
    checkpoints = Checkpointer(run.checkpoints, config.run.checkpoint_every,
                               last_generation=config.run.generations,
                               config_hash=config_digest(config))
    say(f"[evolve] population {config.neat.population_size}, "
        f"{config.run.generations} generations, "
        f"episodes of up to {config.episode.max_steps} steps, seed {config.seed}")
    reporters = [run.recorder(population, config), checkpoints]
    if not args.quiet:
        reporters.append(ProgressReporter(config.run.generations, population.generation, say))
    reporters.append(ThresholdReporter(config.run.fitness_threshold, say))
    backend = make_backend(config, args, run, say)
    reporters.insert(0, GenerationWorlds(backend))
    try:
        population.run(backend, config.run.generations - population.generation, reporters,
                       fitness_threshold=config.run.fitness_threshold)
    except KeyboardInterrupt:
        try:
            backend.close(abort=True)
        except Exception as exc:  # noqa: BLE001 - the user must see the interrupt, not this
            say(f"[evolve] while stopping the workers after Ctrl-C: {exc}")
        raise
    except BaseException:
        backend.close()
        raise
    backend.close()


# Parameters every rclpy node has; everything else must be a RunConfig key.
ROS_BUILTIN_PARAMETERS = ("use_sim_time", "start_type_description_service")


def ros_parameter_values(argv: list[str]) -> dict:
    """Read the RunConfig keys given as ROS parameters (-p / --params-file) of the manager."""
    if "--ros-args" not in argv:
        return {}
    with interrupts.deferred():   # rclpy calls: see msg_config.interrupts
        import rclpy
        from msg_config import ros as ros_contract
        ros_contract.init_for_command(argv)
        node = rclpy.create_node("evolution_manager",
                                 automatically_declare_parameters_from_overrides=True)
        try:
            return {name: (list(p.value) if isinstance(p.value, (list, tuple)) else p.value)
                    for name, p in node.get_parameters_by_prefix("").items()
                    if name not in ROS_BUILTIN_PARAMETERS
                    and not name.startswith("qos_overrides.")}
        finally:
            node.destroy_node()


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cli_argv = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    args = parse_args(cli_argv)
    interrupts.install()   # Ctrl-C and SIGTERM: a KeyboardInterrupt, raised where safe
    try:
        config = resolve_config(args, ros_parameter_values(["evolve", *argv]))
        evolve(config, args, say=functools.partial(print, flush=True))  # `evolve | tee log`
    except KeyboardInterrupt as exc:
        print(f"\n{interrupted_message(exc)}", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - ordinary failures: one line, never a traceback
        message, code = error_message(exc)
        if message is None:
            raise
        print(message, file=sys.stderr)
        return code
    return 0


def interrupted_message(exc: KeyboardInterrupt) -> str:
    """Say what Ctrl-C left: the checkpoint to resume from, or that there is none."""
    if not isinstance(exc, Interrupted):     # while reading the configuration
        return "[evolve] interrupted before the run started: nothing was written"
    checkpoint = exc.checkpoint
    if checkpoint is None:
        return ("[evolve] interrupted before the run's first checkpoint was written: "
                "nothing to resume")
    run_path = exc.run_path
    return (f"[evolve] interrupted: workers stopped; {checkpoint.relative_to(run_path)} is on "
            f"disk (continue with --resume {run_path})")


def error_message(exc: Exception) -> tuple[str | None, int]:
    """One line for an ordinary failure and the exit status; (None, 1) for a real bug."""
    if isinstance(exc, ConfigError):
        return f"evolve: configuration error: {exc}", 2
    if isinstance(exc, (CheckpointError, FileNotFoundError, FileExistsError, UsageError,
                        StatsError, GenomeFormatError)):
        return f"evolve: {exc}", 2
    if isinstance(exc, OSError):      # disk full, read-only or unwritable directory
        where = f" {exc.filename}" if exc.filename else ""
        return f"evolve: cannot write or read{where}: {exc.strerror or exc}", 1
    if isinstance(exc, RuntimeError):  # a worker pair or pool process that failed for good
        return f"evolve: evaluation failed: {exc}", 1
    return None, 1


if __name__ == "__main__":
    sys.exit(main())
