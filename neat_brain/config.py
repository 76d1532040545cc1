"""NeatConfig: every NEAT parameter, typed and validated (YAML, see msg_config.config).

Defaults are the published parameters of Stanley & Miikkulainen (2002), section
4.1, where the paper gives one; the others say where they come from.  The
commented reference copy of every key is ``neat_brain/neat_default.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from msg_config.config import ConfigError, from_mapping, load_yaml_file, setting, to_mapping
from neat_brain.novelty import SELECTIONS

DEFAULT_YAML = Path(__file__).resolve().parent / "neat_default.yaml"

_PROB = {"minimum": 0.0, "maximum": 1.0}


@dataclass(frozen=True)
class NeatConfig:
    # ---------------------------------------------------------------- population
    population_size: int = setting(150, minimum=2, doc="genomes per generation (NEAT: 150)")
    initial_population: str = setting(
        "minimal", choices=("minimal", "random"),
        doc="'minimal': inputs+bias fully connected to outputs, no hidden nodes (NEAT); "
            "'random': random topologies (the biped paper's start)")
    initial_connection_prob: float = setting(
        0.5, **_PROB, doc="'random' start: chance of each input/bias->output link "
                          "(at least one link is always made)")
    initial_hidden_max: int = setting(
        3, minimum=0, doc="'random' start: each genome gets 0..this many hidden nodes, "
                          "each made by splitting a link")
    initial_extra_connections_max: int = setting(
        3, minimum=0, doc="'random' start: each genome gets 0..this many extra random links")
    initial_output_self_loops: bool = setting(
        False, doc="every output also starts with a link to itself (a drawn weight): a "
                   "memory of its own last value from generation 0; needs allow_recurrent "
                   "(not NEAT's start: docs/neat.md, the DPNV study)")
    initial_speciation: str = setting(
        "compatibility", choices=("compatibility", "kmeans"),
        doc="how generation 0 is grouped: compatibility threshold (NEAT) or K-means "
            "on innovation-aligned gene vectors (the biped paper)")
    kmeans_species: int = setting(
        0, minimum=0, doc="K for the K-means start; 0 means target_species")
    kmeans_iterations: int = setting(50, minimum=1, doc="Lloyd iterations of the K-means start")
    # ---------------------------------------------------------------- weights
    weight_init_stdev: float = setting(1.0, exclusive_minimum=0.0,
                                       doc="new weights ~ N(0, this)")
    weight_max: float = setting(8.0, exclusive_minimum=0.0,
                                doc="weights are clamped to [-weight_max, weight_max]")
    weight_mutation_rate: float = setting(
        0.8, **_PROB, doc="chance a genome's weights are mutated (NEAT: 0.8)")
    weight_perturb_prob: float = setting(
        0.9, **_PROB, doc="per weight: perturbed with this chance, else replaced (NEAT: 0.9)")
    weight_perturb_power: float = setting(
        0.5, exclusive_minimum=0.0, doc="perturbation ~ N(0, this)")
    weight_replace_stdev: float = setting(
        1.0, exclusive_minimum=0.0, doc="replacement weight ~ N(0, this)")
    # ---------------------------------------------------------------- structure
    add_node_rate: float = setting(0.03, **_PROB, doc="add-node mutation chance (NEAT: 0.03)")
    add_connection_rate: float = setting(
        0.05, **_PROB, doc="add-connection mutation chance (NEAT: 0.05; 0.3 for large pops)")
    allow_recurrent: bool = setting(
        True, doc="add-connection may close cycles and self-loops (needed for the "
                  "recurrent biped brain; false keeps nets feed-forward)")
    recurrent_link_share: Optional[float] = setting(
        None, **_PROB,
        doc="null: add-connection tries any pair (recurrent or not, as allow_recurrent "
            "says); a share p (NEAT C++ recur_only_prob, 0.2 in its pole2 runs): with "
            "chance p it tries only recurrent links, half of its tries self-loops, else "
            "only feed-forward ones")
    add_connection_attempts: int = setting(
        20, minimum=1, doc="candidate links tried before add-connection gives up")
    toggle_enable_rate: float = setting(
        0.0, **_PROB, doc="chance to flip one connection's enabled flag (not in the paper; "
                          "0 keeps its behaviour)")
    # ---------------------------------------------------------------- mating
    crossover_rate: float = setting(
        0.75, **_PROB, doc="share of offspring from crossover (NEAT: 25% from mutation only)")
    mate_only_prob: float = setting(
        0.2, **_PROB, doc="chance a crossover child is not mutated (NEAT C++ mate_only_prob)")
    crossover_average_prob: float = setting(
        0.0, **_PROB, doc="chance a crossover averages matching weights instead of picking "
                          "one parent's (NEAT C++ mate_multipoint_avg_prob: 0.4; paper: 0)")
    disabled_gene_inheritance: float = setting(
        0.75, **_PROB, doc="chance an inherited gene disabled in a parent is disabled (NEAT)")
    interspecies_mating_rate: float = setting(
        0.001, **_PROB, doc="chance a crossover takes the mate from another species (NEAT)")
    # ---------------------------------------------------------------- speciation
    compatibility_excess_coefficient: float = setting(1.0, minimum=0.0, doc="c1 (NEAT: 1.0)")
    compatibility_disjoint_coefficient: float = setting(1.0, minimum=0.0, doc="c2 (NEAT: 1.0)")
    compatibility_weight_coefficient: float = setting(0.4, minimum=0.0, doc="c3 (NEAT: 0.4)")
    compatibility_threshold: float = setting(
        3.0, exclusive_minimum=0.0, doc="delta_t: same species below this distance (NEAT: 3.0)")
    normalize_min_genes: Optional[int] = setting(
        None, minimum=1,
        doc="N (gene count normaliser) is 1 for genomes below this size and the larger gene "
            "count from it on; null: never normalise, N = 1 (NEAT C++)")
    dynamic_threshold: bool = setting(
        True, doc="steer the threshold each generation toward target_species")
    target_species: int = setting(10, minimum=1, doc="species count the dynamic threshold aims at")
    threshold_control: str = setting(
        "proportional", choices=("step", "proportional"),
        doc="dynamic threshold rule: 'step': threshold_step toward target_species every "
            "generation; 'proportional': a relative change of threshold_gain times the "
            "relative species-count error (clipped to +-1)")
    threshold_step: float = setting(0.3, exclusive_minimum=0.0,
                                    doc="'step' control: threshold change per generation")
    threshold_gain: float = setting(
        0.3, exclusive_minimum=0.0, maximum=1.0,
        doc="'proportional' control: threshold *= 1 + gain * clip((species - target) / "
            "target, -1, 1)")
    threshold_min: float = setting(0.3, exclusive_minimum=0.0,
                                   doc="dynamic threshold never goes below this")
    threshold_max: Optional[float] = setting(
        None, exclusive_minimum=0.0, doc="dynamic threshold never goes above this (null: no cap)")
    # ---------------------------------------------------------------- reproduction
    survival_threshold: float = setting(
        0.2, exclusive_minimum=0.0, maximum=1.0,
        doc="top fraction of each species allowed to reproduce (NEAT C++: 0.2)")
    elitism_min_species_size: int = setting(
        5, minimum=0, doc="a species with MORE members than this keeps its champion unchanged")
    stagnation_generations: int = setting(
        15, minimum=1, doc="a species that has not improved in this many generations "
                           "stops reproducing (NEAT: 15)")
    population_stall_generations: int = setting(
        20, minimum=1, doc="if the best fitness has not improved in this many generations, "
                           "only the top stall_keep_species species reproduce (NEAT: 20)")
    stall_keep_species: int = setting(2, minimum=1, doc="species kept on a population stall")
    restart_generations: Optional[int] = setting(
        None, minimum=1,
        doc="a run with a goal (fitness_threshold or an is_solution test) that has not met it "
            "this many generations after its start starts again from a fresh initial "
            "population (innovations, keys, generations and evaluations count on; a "
            "restart strategy as in Auger & Hansen 2005); null: never")
    restart_stall_generations: Optional[int] = setting(
        None, minimum=1,
        doc="such a run also starts again when its attempt's best fitness has not improved "
            "in this many generations; null: never")
    activation_slope: float = setting(4.9, exclusive_minimum=0.0,
                                      doc="a in f(x) = 1/(1+exp(-a x)) (NEAT: 4.9)")
    # ---------------------------------------------------------------- evaluation
    fitness_threshold: Optional[float] = setting(
        None, doc="optional: Population.run stops once the best fitness reaches this")
    invalid_fitness: float = setting(
        0.0, minimum=0.0, doc="fitness given to a genome whose fitness is NaN, inf or negative")
    # ---------------------------------------------------------------- selection
    selection: str = setting(
        "fitness", choices=SELECTIONS,
        doc="what reproduction ranks by: 'fitness' (NEAT); 'novelty' (novelty search, Lehman "
            "& Stanley 2011); 'blend': (1 - novelty_weight) * fitness + novelty_weight * "
            "novelty, each min-max scaled over the generation (Cuccu & Gomez 2011). Novelty "
            "needs the task's behaviours (neat_brain/novelty.py)")
    novelty_neighbours: int = setting(
        15, minimum=1, doc="k: novelty = mean distance to the k nearest behaviours of the "
                           "generation and the archive (Lehman & Stanley 2011: 15)")
    novelty_weight: float = setting(
        0.5, **_PROB, doc="'blend': the novelty's share of the selection score")
    novelty_archive_threshold: float = setting(
        1.0, exclusive_minimum=0.0,
        doc="rho_min at the start: a behaviour more novel than this joins the archive (it "
            "adapts: up 20 % after a generation adding more than novelty_archive_raise_above, "
            "down 5 % after novelty_archive_patience generations adding none)")
    novelty_archive_raise_above: int = setting(
        4, minimum=0, doc="archive additions in one generation above which rho_min rises "
                          "(Lehman & Stanley 2008: 4)")
    novelty_archive_patience: int = setting(
        10, minimum=1, doc="generations without an addition after which rho_min falls "
                           "(Lehman & Stanley 2008: 2,500 evaluations, 10 generations of 250)")

    def validate(self, source: str, prefix: str) -> None:
        key = (lambda name: f"{prefix}.{name}" if prefix else name)
        if self.threshold_min > self.compatibility_threshold and self.dynamic_threshold:
            raise ConfigError(source, key("threshold_min"),
                              "a value <= compatibility_threshold", self.threshold_min)
        if self.threshold_max is not None and self.threshold_max < self.threshold_min:
            raise ConfigError(source, key("threshold_max"),
                              "a value >= threshold_min", self.threshold_max)
        if self.initial_output_self_loops and not self.allow_recurrent:
            raise ConfigError(source, key("initial_output_self_loops"),
                              "false unless allow_recurrent is true (a self-loop is a cycle)",
                              self.initial_output_self_loops)
        if self.kmeans_species > self.population_size:
            raise ConfigError(source, key("kmeans_species"),
                              f"at most population_size ({self.population_size}) clusters",
                              self.kmeans_species)

    # ---------------------------------------------------------------- helpers
    @classmethod
    def from_dict(cls, data: dict, source: str = "<neat config>",
                  prefix: str = "") -> "NeatConfig":
        return from_mapping(cls, data, source=source, prefix=prefix)

    @classmethod
    def load(cls, path: str | Path, section: str | None = None) -> "NeatConfig":
        """Load from YAML (optionally one top-level section); errors are ConfigError."""
        data = load_yaml_file(path)
        if section is not None:
            data = data.get(section, {})
        return from_mapping(cls, data, source=path, prefix=section or "")

    def to_dict(self) -> dict:
        return to_mapping(self)

    def replace(self, **changes) -> "NeatConfig":
        """Return a validated copy with some values changed."""
        data = self.to_dict()
        data.update(changes)
        return NeatConfig.from_dict(data, source="<NeatConfig.replace>")


def load_neat_config(path: str | Path | None = None) -> NeatConfig:
    """Load the NeatConfig from ``path``, or the packaged defaults."""
    return NeatConfig.load(DEFAULT_YAML if path is None else path)


__all__ = ["NeatConfig", "load_neat_config", "DEFAULT_YAML", "ConfigError"]
