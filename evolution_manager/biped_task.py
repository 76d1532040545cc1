"""The biped as a NEAT task: genome -> controller -> episode -> fitness (no ROS).

Both backends go through here: the in-process one runs the episode itself;
the graph one sends :func:`genome_payload` to a brain node and scores the
sim's episode summary with :func:`score_summary`.  Sharing these functions is
what makes the two backends bit-identical.
"""

from __future__ import annotations

import os

from biped_sim.episode import BEHAVIOUR_FRAME, EpisodeRunner
from biped_sim.render import render_episode
from evolution_manager.run_config import output_map_for, override, run_config_from_dict
from evolution_manager.worlds import evaluate_in_worlds, world_configs, worlds_generation
from msg_config.interface import JOINT_NAMES
from neat_brain.controller import BrainController
from neat_brain.evaluators import EvalResult, ProcessPoolEvaluator, SerialEvaluator
from neat_brain.genome import Genome, genome_from_dict, genome_to_dict


def recorded_settings(genome):
    """Return the RunConfig the genome was evolved under (its sim, episode, inputs, fitness).

    A manager-written genome records it in ``metadata.sim_settings``; one that records
    none gets the library's defaults (:func:`carries_settings` tells which).
    """
    return run_config_from_dict(dict((genome.metadata or {}).get("sim_settings") or {}),
                                source="the genome's metadata.sim_settings")


def carries_settings(genome) -> bool:
    """Whether the genome records the settings it was evolved under."""
    return bool((genome.metadata or {}).get("sim_settings"))


def make_runner(config) -> EpisodeRunner:
    return EpisodeRunner(sim=config.sim, episode=config.episode, inputs=config.inputs)


def genome_payload(genome: Genome, config) -> dict:
    """Give the genome as it leaves the manager: JSON data with the run's output map attached.

    Carrying the map (:func:`output_map_for`) inside the genome makes a champion
    file self-contained (deployment needs no run config) and guarantees that the
    brain node and the in-process controller use exactly the same floats.  A map
    the genome already carries (a champion's) is kept as it is.
    """
    data = genome_to_dict(genome)
    if genome.output_map is None:
        data["output_map"] = output_map_for(config).to_dict()
    metadata = dict(data.get("metadata") or {})
    metadata.setdefault("input_names", list(config.inputs.names()))
    metadata.setdefault("output_names", list(JOINT_NAMES))
    data["metadata"] = metadata
    return data


def controller_for(genome: Genome, config) -> BrainController:
    """Build the in-process brain: the genome exactly as a brain node would receive it."""
    deployed = genome_from_dict(genome_payload(genome, config), source="payload")
    return BrainController.from_genome(deployed, source="payload")


def paper_fitness(left_x: float, right_x: float, eps: float) -> float:
    """Return f = max(max(L_x, R_x), eps) (the paper's Figure 3)."""
    return max(max(float(left_x), float(right_x)), float(eps))


def gait_fitness(summary: dict, config) -> float:
    """Score stepped COM distance + a bonus per alternating step + one for surviving (6.1).

    The distance is weighted by stepping = min(1, steps * nominal / distance): a
    walker with an alternating step per nominal_step_length keeps all of it, a
    hopper or slider only unstepped_weight of it.  With a speed cap, distance
    beyond speed_cap * time survived is not counted.  With an energy weight w,
    w * positive_work / (m g) is taken off (a gait of cost of transport c over
    distance d loses w c d).  With a flight weight v the score is multiplied by
    max(0, 1 - v * flight share) (:func:`flight_share`; less ``flight_allowance``, the
    share let pass): a walk keeps it all, a gait with flight phases loses in
    proportion to them.  With a penetration weight u it is also
    multiplied by max(0, 1 - u * deep_contact_substeps / touching_substeps): the
    share of the substeps on the ground that sank deeper than the validity report's
    limit (hard landings the report fails at 1 %).  With a chatter weight c it is
    multiplied by max(0, 1 - c * high_frequency_share): the share of the joint-power
    variance above 30 Hz, the report's chatter measure (it fails a gait at 10 %).
    """
    fit = config.fitness
    distance = max(float(summary["distance"]), 0.0)
    if fit.speed_cap > 0.0:
        survived_s = int(summary["steps"]) / config.sim.control_hz
        distance = min(distance, fit.speed_cap * survived_s)
    steps = int(summary["gait_steps"])
    stepping = min(1.0, steps * fit.nominal_step_length / max(distance, fit.nominal_step_length))
    weight = fit.unstepped_weight + (1.0 - fit.unstepped_weight) * stepping
    alive = int(summary["steps"]) / config.episode.max_steps
    score = distance * weight + fit.step_bonus * steps + fit.survival_bonus * alive
    if fit.energy_weight > 0.0:
        score -= fit.energy_weight * energy_height(summary)
    if fit.flight_weight > 0.0:
        share = flight_share(summary, fit.flight_measure) - fit.flight_allowance
        score *= max(0.0, 1.0 - fit.flight_weight * max(share, 0.0))
    if fit.penetration_weight > 0.0:
        share = int(summary["deep_contact_substeps"]) / max(int(summary["touching_substeps"]), 1)
        score *= max(0.0, 1.0 - fit.penetration_weight * share)
    if fit.chatter_weight > 0.0:
        score *= max(0.0, 1.0 - fit.chatter_weight * float(summary["high_frequency_share"]))
    return max(score, config.episode.fitness_eps)


def flight_share(summary: dict, measure: str) -> float:
    """Share of the episode in flight: ``fitness.flight_measure`` says which count.

    flags: control steps with both foot flags -1.  load: physics substeps whose ground
    carried at most ``FLIGHT_LOAD_SHARE`` of the body's weight, the validity report's
    flight share (a flag averages a foot's load over the control step, so a bounce
    within a step reads as support, and the flags' share runs below the report's).
    """
    if measure == "load":
        return int(summary["unloaded_substeps"]) / max(int(summary["substeps"]), 1)
    return int(summary["flight_steps"]) / max(int(summary["steps"]), 1)


def energy_height(summary: dict) -> float:
    """Return positive_work / (m g): how high (m) the muscles' work could lift the body."""
    weight = float(summary.get("body_weight", 0.0))
    return float(summary.get("positive_work", 0.0)) / weight if weight > 0.0 else 0.0


def score_summary(summary: dict, config) -> float:
    """Fitness of an episode from what the sim reports (both backends score with this)."""
    if config.fitness.mode == "gait":
        return gait_fitness(summary, config)
    return paper_fitness(summary["left_x"], summary["right_x"], config.episode.fitness_eps)


def gait_behaviour(summary: dict, config) -> list[float]:
    """Give the genome's behaviour for novelty search: ``fitness.behaviour_seconds`` frames.

    The episode records a frame a second (``biped_sim.episode.BEHAVIOUR_FRAME``): where
    the centre of mass went and how the feet shared the ground, so standing, falling,
    shuffling, hopping and stepping each look different.  An episode that ended
    sooner keeps its last frame to the end (a fallen body stays where it fell).
    """
    width = len(BEHAVIOUR_FRAME)
    frames = [float(v) for v in summary.get("behaviour") or ()]
    wanted = config.fitness.behaviour_seconds * width
    if not frames or len(frames) % width:
        raise ValueError(f"episode summary: 'behaviour' must hold frames of {width} values, "
                         f"got {len(frames)} values")
    frames = frames[:wanted]
    return frames + frames[-width:] * ((wanted - len(frames)) // width)


def result_from_summary(summary: dict, config, info: dict | None = None) -> EvalResult:
    """Build an episode's EvalResult as both backends do: fitness, the summary, behaviour."""
    info = dict(summary if info is None else info)
    if config.neat.selection != "fitness":
        info["behaviour"] = gait_behaviour(summary, config)
    return EvalResult(fitness=score_summary(summary, config), info=info)


def run_episode(runner: EpisodeRunner, genome: Genome, config) -> EvalResult:
    controller = controller_for(genome, config)
    return result_from_summary(runner.run(controller).to_dict(), config)


def replay_episode(genome: Genome, config) -> dict:
    """Run the genome's whole episode in a world of its own (built, closed here): its summary."""
    with make_runner(config) as runner:
        return run_episode(runner, genome, config).info


def render_walk(genome: Genome, config, out_dir, max_steps: int) -> dict:
    """walk.png / walk.gif / walk.json of the genome's episode, capped at max_steps."""
    short = override(config, **{"episode.max_steps": min(config.episode.max_steps, max_steps)})
    runner = make_runner(short)
    try:
        return render_episode(runner, controller_for(genome, short), out_dir)
    finally:
        runner.close()


# ----------------------------------------------------- process-pool plumbing

_WORKER: dict = {}


def init_worker(config_data: dict, generation: int = 0) -> None:
    """Pool initializer: build each world of ``generation`` once per process (reset is cheap).

    Worlds built before (another configuration or generation) are closed first.
    """
    for runner in _WORKER.get("runners", []):
        runner.close()
    config = run_config_from_dict(config_data, source="worker config")
    _WORKER.update(config=config, generation=generation, runners=[
        make_runner(world) for _name, world in world_configs(config, generation)])


def evaluate_in_worker(genome: Genome) -> EvalResult:
    runners = iter(_WORKER["runners"])   # in world_configs order, as evaluate_in_worlds asks
    return evaluate_in_worlds(_WORKER["config"], [genome], lambda world, genomes: [
        run_episode(next(runners), genomes[0], world)], _WORKER["generation"])[0]


class InProcessEvaluator:
    """The same episodes as the graph backend, without ROS: a process pool."""

    def __init__(self, config, workers: int = 0):
        self.workers = workers or os.cpu_count() or 1
        self.config, self.generation = config, 0
        self._inner = self._build()

    def _build(self):
        data = self.config.to_dict()
        if self.workers == 1:
            init_worker(data, self.generation)
            return SerialEvaluator(evaluate_in_worker)
        return ProcessPoolEvaluator(evaluate_in_worker, self.workers, initializer=init_worker,
                                    initargs=(data, self.generation))

    def start_generation(self, generation: int) -> None:
        """Score the next genomes in ``generation``'s worlds (new draws: new worlds)."""
        generation = worlds_generation(self.config, generation)
        if generation != self.generation:
            self.close()
            self.generation = generation
            self._inner = self._build()

    def evaluate(self, genomes):
        return self._inner.evaluate(genomes)

    def close(self, abort: bool = False) -> None:
        """Release the pool; abort=True (Ctrl-C) drops the episodes in flight."""
        close = getattr(self._inner, "terminate" if abort else "close", None)
        if close:
            close()
