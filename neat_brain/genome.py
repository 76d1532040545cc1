"""NEAT genomes: node and connection genes, and their versioned JSON form.

A genome is the genotype of Stanley & Miikkulainen (2002): a list of node genes
and a list of connection genes, each connection carrying the historical marking
(innovation number) that crossover aligns on.  Node ids follow the project
convention (docs/DESIGN.md): inputs ``0..I-1``, bias ``I`` (constant 1.0),
outputs ``I+1..I+O``, hidden nodes after that.

Genomes are stored as JSON (schema version 1, never pickle).  Loading validates
everything a network builder relies on, and refuses a bad file with a
:class:`GenomeFormatError` that names the file and the problem.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

from msg_config.files import FileTooLarge, read_text_capped, write_text_atomic

GENOME_FORMAT = "neat-genome"
GENOME_VERSION = 1
NODE_TYPES = ("input", "bias", "output", "hidden")
ACTIVATION_FUNCTIONS = ("steepened_sigmoid",)
DEFAULT_SLOPE = 4.9
# Caps on what a genome may declare (docs/DESIGN.md, "Crash safety and hostile files").
# Evolved walkers have tens of nodes; the caps are far above any run and far below what
# exhausts memory (every id list, and the brain's compiled network, grows with them).
MAX_NODES = 10_000              # node genes, inputs + bias + outputs included
MAX_CONNECTIONS = 100_000       # connection genes
MAX_ID = 2**31 - 1              # node ids and innovation numbers
MAX_GENOME_BYTES = 16 << 20     # a genome file (a 10,000-connection genome is ~1 MB)
MAX_JSON_DEPTH = 64             # brackets deep (a genome needs 4, metadata a few more)


class GenomeFormatError(ValueError):
    """A genome file or mapping is not a valid schema-1 genome."""

    def __init__(self, source: str, problem: str):
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: invalid genome: {problem}")


class NodeGene:
    """A neuron: its id and its role (input, bias, output or hidden)."""

    __slots__ = ("id", "type")

    def __init__(self, node_id: int, node_type: str):
        self.id = node_id
        self.type = node_type

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NodeGene) and (self.id, self.type) == (other.id, other.type)

    def __repr__(self) -> str:
        return f"NodeGene({self.id}, {self.type!r})"


class ConnectionGene:
    """A weighted link ``in_node -> out_node`` with its innovation number."""

    __slots__ = ("innovation", "in_node", "out_node", "weight", "enabled")

    def __init__(self, innovation: int, in_node: int, out_node: int, weight: float,
                 enabled: bool = True):
        self.innovation = innovation
        self.in_node = in_node
        self.out_node = out_node
        self.weight = weight
        self.enabled = enabled

    def copy(self) -> "ConnectionGene":
        return ConnectionGene(self.innovation, self.in_node, self.out_node, self.weight,
                              self.enabled)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ConnectionGene) and self._tuple() == other._tuple()

    def _tuple(self) -> tuple:
        return (self.innovation, self.in_node, self.out_node, self.weight, self.enabled)

    def __repr__(self) -> str:
        state = "" if self.enabled else ", disabled"
        return (f"ConnectionGene(#{self.innovation} {self.in_node}->{self.out_node}, "
                f"w={self.weight:.4g}{state})")


class Genome:
    """Node genes keyed by id and connection genes keyed by innovation number.

    Both dicts keep insertion order, and that order is part of the saved form:
    it is what makes a run resumed from a checkpoint bit-identical.
    """

    def __init__(self, key: int, num_inputs: int, num_outputs: int, *,
                 slope: float = DEFAULT_SLOPE, with_io_nodes: bool = True):
        self.key = key
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        self.activation = {"function": "steepened_sigmoid", "slope": float(slope)}
        self.nodes: dict[int, NodeGene] = {}
        self.connections: dict[int, ConnectionGene] = {}
        self.fitness: float | None = None
        # What reproduction ranks by when it is not the fitness (novelty search).
        self.selection: float | None = None
        self.output_map: dict | None = None
        self.metadata: dict = {}
        if with_io_nodes:
            for node_id in self.input_ids:
                self.nodes[node_id] = NodeGene(node_id, "input")
            self.nodes[self.bias_id] = NodeGene(self.bias_id, "bias")
            for node_id in self.output_ids:
                self.nodes[node_id] = NodeGene(node_id, "output")

    # ------------------------------------------------------------ node roles
    @property
    def input_ids(self) -> range:
        return range(self.num_inputs)

    @property
    def bias_id(self) -> int:
        return self.num_inputs

    @property
    def output_ids(self) -> range:
        return range(self.num_inputs + 1, self.num_inputs + 1 + self.num_outputs)

    @property
    def first_hidden_id(self) -> int:
        return self.num_inputs + 1 + self.num_outputs

    @property
    def hidden_ids(self) -> list[int]:
        return [n for n, gene in self.nodes.items() if gene.type == "hidden"]

    @property
    def slope(self) -> float:
        return float(self.activation["slope"])

    def selection_score(self) -> float:
        """Give what reproduction ranks this genome by: ``selection`` if set, else fitness."""
        return self.fitness if self.selection is None else self.selection

    def num_hidden(self) -> int:
        return sum(1 for gene in self.nodes.values() if gene.type == "hidden")

    def num_enabled(self) -> int:
        return sum(1 for gene in self.connections.values() if gene.enabled)

    def add_hidden_node(self, node_id: int) -> None:
        self.nodes[node_id] = NodeGene(node_id, "hidden")

    def add_connection(self, gene: ConnectionGene) -> None:
        self.connections[gene.innovation] = gene

    def has_link(self, in_node: int, out_node: int) -> bool:
        """Return True if any gene (enabled or not) already links ``in_node -> out_node``."""
        return any(g.in_node == in_node and g.out_node == out_node
                   for g in self.connections.values())

    def copy(self, key: int | None = None) -> "Genome":
        """Return a deep copy, genes included (they are mutable); ``key`` renames the copy."""
        clone = Genome(self.key if key is None else key, self.num_inputs, self.num_outputs,
                       with_io_nodes=False)
        clone.activation = dict(self.activation)
        clone.nodes = {n: NodeGene(g.id, g.type) for n, g in self.nodes.items()}
        clone.connections = {i: g.copy() for i, g in self.connections.items()}
        clone.fitness = self.fitness
        clone.selection = self.selection
        clone.output_map = None if self.output_map is None else json.loads(
            json.dumps(self.output_map))
        clone.metadata = json.loads(json.dumps(self.metadata))
        return clone

    def same_genes(self, other: "Genome") -> bool:
        """Equal structure and weights (ignores key, fitness and metadata)."""
        return (self.nodes == other.nodes and self.connections == other.connections
                and list(self.connections) == list(other.connections)
                and self.activation == other.activation)

    def __repr__(self) -> str:
        return (f"Genome(key={self.key}, hidden={self.num_hidden()}, "
                f"connections={self.num_enabled()}/{len(self.connections)}, "
                f"fitness={self.fitness})")


# ------------------------------------------------------------------ JSON (v1)

def fully_connected(key: int, num_inputs: int, num_outputs: int, weight) -> Genome:
    """Every input and the bias linked to every output, innovations 1, 2, ... in that order.

    ``weight(source, target)`` gives each link's weight; handy for hand-made genomes
    in tests and benchmarks (evolution starts through the InnovationTracker).
    """
    genome = Genome(key, num_inputs, num_outputs)
    innovation = 0
    for source in [*genome.input_ids, genome.bias_id]:
        for target in genome.output_ids:
            innovation += 1
            genome.add_connection(ConnectionGene(innovation, source, target,
                                                 float(weight(source, target)), True))
    return genome


def genome_to_dict(genome: Genome) -> dict:
    """Plain JSON-able data in schema version 1 (see docs/DESIGN.md)."""
    data: dict[str, Any] = {
        "format": GENOME_FORMAT, "version": GENOME_VERSION, "key": genome.key,
        "fitness": genome.fitness, "num_inputs": genome.num_inputs,
        "num_outputs": genome.num_outputs, "activation": dict(genome.activation),
        "nodes": [{"id": g.id, "type": g.type} for g in genome.nodes.values()],
        "connections": [{"innovation": g.innovation, "in": g.in_node, "out": g.out_node,
                         "weight": g.weight, "enabled": g.enabled}
                        for g in genome.connections.values()],
    }
    if genome.output_map is not None:
        data["output_map"] = genome.output_map
    if genome.metadata:
        data["metadata"] = genome.metadata
    return data


def genome_from_dict(data: Any, source: str = "<genome>") -> Genome:
    """Validate schema-1 data and build the genome; problems raise GenomeFormatError."""
    check = _Checker(source)
    check.mapping(data, "the genome")
    check.known_keys(data, ("format", "version", "key", "fitness", "num_inputs", "num_outputs",
                            "activation", "nodes", "connections", "output_map", "metadata"),
                     "genome")
    if data.get("format") != GENOME_FORMAT:
        check.fail(f"'format' must be {GENOME_FORMAT!r}, got {_short(data.get('format'))}")
    version = data.get("version")
    if version != GENOME_VERSION or isinstance(version, bool):
        check.fail(f"unknown schema version {_short(version)} (this code reads version "
                   f"{GENOME_VERSION})")
    num_inputs = check.integer(data, "num_inputs", minimum=0, maximum=MAX_NODES)
    num_outputs = check.integer(data, "num_outputs", minimum=1, maximum=MAX_NODES)
    if num_inputs + 1 + num_outputs > MAX_NODES:
        check.fail(f"{num_inputs} inputs, a bias and {num_outputs} outputs exceed the cap of "
                   f"{MAX_NODES} nodes")
    genome = Genome(check.integer(data, "key", minimum=None), num_inputs, num_outputs,
                    with_io_nodes=False)
    genome.fitness = check.number(data, "fitness", optional=True)
    genome.activation = _read_activation(check, data.get("activation"))
    genome.nodes = _read_nodes(check, data.get("nodes"), genome)
    genome.connections = _read_connections(check, data.get("connections"), genome)
    if data.get("output_map") is not None:
        genome.output_map = _read_output_map(check, data["output_map"], num_outputs)
    metadata = data.get("metadata", {})
    check.mapping(metadata, "'metadata'")
    genome.metadata = metadata
    return genome


def save_genome(path: str | Path, genome: Genome) -> Path:
    """Write the genome as JSON atomically (a crash never leaves half a file)."""
    path = Path(path)
    text = json.dumps(genome_to_dict(genome), indent=1, allow_nan=False)
    write_text_atomic(path, text + "\n")
    return path


def load_genome(path: str | Path) -> Genome:
    """Read and validate a genome file; any problem raises GenomeFormatError.

    A file over ``MAX_GENOME_BYTES`` is refused before it is read.
    """
    path = Path(path)
    return genome_from_dict(parse_json(read_json_text(path, MAX_GENOME_BYTES), path),
                            source=str(path))


def read_json_text(path: Path, max_bytes: int) -> str:
    """Read a JSON file of at most ``max_bytes`` as text; problems raise GenomeFormatError."""
    try:
        return read_text_capped(path, max_bytes)
    except FileTooLarge:
        raise GenomeFormatError(path, f"the file is larger than the {max_bytes}-byte limit "
                                      f"({path.stat().st_size} bytes)") from None
    except UnicodeDecodeError as exc:
        raise GenomeFormatError(path, f"not UTF-8 text (byte offset {exc.start})") from None
    except OSError as exc:
        raise GenomeFormatError(path, f"cannot read the file "
                                      f"({exc.strerror or exc})") from None


def parse_json(text: str, source: Any, max_depth: int | None = None,
               max_chars: int | None = None) -> Any:
    """json.loads that refuses NaN/Infinity, deep nesting and huge texts; reports truncation.

    The defaults are a genome's limits (a genome JSON given as text, such as the
    brain's ``genome_json`` parameter, is capped like a genome file).
    """
    def refuse_constant(name: str) -> Any:
        raise GenomeFormatError(source, f"non-finite number {name} in the file")
    max_depth = MAX_JSON_DEPTH if max_depth is None else max_depth
    max_chars = MAX_GENOME_BYTES if max_chars is None else max_chars
    if len(text) > max_chars:
        raise GenomeFormatError(source, f"{len(text)} characters of JSON, more than the "
                                        f"{max_chars} allowed")
    try:
        data = json.loads(text, parse_constant=refuse_constant)
    except RecursionError:      # the C parser recurses per level: thousands of brackets
        raise GenomeFormatError(source, f"JSON nested deeper than {max_depth} levels") from None
    except json.JSONDecodeError as exc:
        hint = " (the file looks truncated)" if exc.pos >= len(text.rstrip()) else ""
        raise GenomeFormatError(source, f"not valid JSON{hint}: {exc.msg} at line "
                                        f"{exc.lineno} column {exc.colno}") from None
    if _nesting_exceeds(data, max_depth):
        raise GenomeFormatError(source, f"JSON nested deeper than {max_depth} levels")
    return data


def _nesting_exceeds(data: Any, max_depth: int) -> bool:
    # Iterative: what the file holds is walked later by recursive code (copies, json.dumps).
    stack = [(data, 1)] if isinstance(data, (dict, list)) else []
    while stack:
        item, depth = stack.pop()
        if depth > max_depth:
            return True
        children = item.values() if isinstance(item, dict) else item
        stack.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))
    return False


# ------------------------------------------------------------------ validation helpers

def _short(value: Any) -> str:
    """``repr(value)`` cut to 80 characters: a hostile file must not make a huge message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:80] + "..."


class _Checker:
    def __init__(self, source: str):
        self.source = source

    def fail(self, problem: str) -> None:
        raise GenomeFormatError(self.source, problem)

    def mapping(self, value: Any, what: str) -> None:
        if not isinstance(value, dict):
            self.fail(f"{what} must be a JSON object, got {type(value).__name__}")

    def known_keys(self, data: dict, known: Iterable[str], what: str) -> None:
        unknown = sorted(set(data) - set(known))
        if unknown:
            self.fail(f"unknown key(s) {unknown} in {what}")

    def integer(self, data: dict, key: str, minimum: int | None = 0, where: str = "",
                maximum: int | None = None) -> int:
        value = data.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"{where}'{key}' must be an integer, got {_short(value)}")
        if minimum is not None and value < minimum:
            self.fail(f"{where}'{key}' must be >= {minimum}, got {_short(value)}")
        if maximum is not None and value > maximum:
            self.fail(f"{where}'{key}' must be <= {maximum}, got {_short(value)}")
        return value

    def at_most(self, items: list, cap: int, what: str) -> None:
        if len(items) > cap:
            self.fail(f"{len(items)} {what}, more than the cap of {cap}")

    def number(self, data: dict, key: str, optional: bool = False, where: str = "") -> Any:
        value = data.get(key)
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"{where}'{key}' must be a number, got {_short(value)}")
        if not math.isfinite(value):
            self.fail(f"{where}'{key}' must be finite, got {value!r}")
        return float(value)


def _read_activation(check: _Checker, data: Any) -> dict:
    check.mapping(data, "'activation'")
    check.known_keys(data, ("function", "slope"), "'activation'")
    if data.get("function") not in ACTIVATION_FUNCTIONS:
        check.fail(f"activation function must be one of {list(ACTIVATION_FUNCTIONS)}, "
                   f"got {_short(data.get('function'))}")
    slope = check.number(data, "slope", where="activation ")
    if slope <= 0:
        check.fail(f"activation slope must be > 0, got {slope}")
    return {"function": data["function"], "slope": slope}


def _expected_type(genome: Genome, node_id: int) -> str:
    if node_id < genome.num_inputs:
        return "input"
    if node_id == genome.bias_id:
        return "bias"
    if node_id < genome.first_hidden_id:
        return "output"
    return "hidden"


def _read_nodes(check: _Checker, data: Any, genome: Genome) -> dict[int, NodeGene]:
    if not isinstance(data, list):
        check.fail(f"'nodes' must be a list, got {type(data).__name__}")
    check.at_most(data, MAX_NODES, "node genes")
    nodes: dict[int, NodeGene] = {}
    for index, item in enumerate(data):
        where = f"nodes[{index}] "
        check.mapping(item, f"nodes[{index}]")
        check.known_keys(item, ("id", "type"), f"nodes[{index}]")
        node_id = check.integer(item, "id", where=where, maximum=MAX_ID)
        node_type = item.get("type")
        if node_type not in NODE_TYPES:
            check.fail(f"{where}'type' must be one of {list(NODE_TYPES)}, got {_short(node_type)}")
        if node_id in nodes:
            check.fail(f"duplicate node id {node_id}")
        expected = _expected_type(genome, node_id)
        if node_type != expected:
            check.fail(f"node {node_id} has type {_short(node_type)} but the id convention "
                       f"(inputs 0..I-1, bias I, outputs I+1..I+O, hidden after) says "
                       f"{expected!r}")
        nodes[node_id] = NodeGene(node_id, node_type)
    required = [*genome.input_ids, genome.bias_id, *genome.output_ids]
    missing = [n for n in required if n not in nodes]
    if missing:
        check.fail(f"input/bias/output node(s) {missing} are missing")
    return nodes


def _read_connections(check: _Checker, data: Any, genome: Genome) -> dict[int, ConnectionGene]:
    if not isinstance(data, list):
        check.fail(f"'connections' must be a list, got {type(data).__name__}")
    check.at_most(data, MAX_CONNECTIONS, "connection genes")
    connections: dict[int, ConnectionGene] = {}
    links: set[tuple[int, int]] = set()
    for index, item in enumerate(data):
        where = f"connections[{index}] "
        check.mapping(item, f"connections[{index}]")
        check.known_keys(item, ("innovation", "in", "out", "weight", "enabled"),
                         f"connections[{index}]")
        innovation = check.integer(item, "innovation", where=where, maximum=MAX_ID)
        in_node = check.integer(item, "in", where=where)
        out_node = check.integer(item, "out", where=where)
        weight = check.number(item, "weight", where=where)
        enabled = item.get("enabled")
        if not isinstance(enabled, bool):
            check.fail(f"{where}'enabled' must be true or false, got {_short(enabled)}")
        for end in (in_node, out_node):
            if end not in genome.nodes:
                check.fail(f"{where}(innovation {innovation}) references node {end}, "
                           f"which is not in 'nodes'")
        if genome.nodes[out_node].type in ("input", "bias"):
            check.fail(f"{where}(innovation {innovation}) ends in {genome.nodes[out_node].type} "
                       f"node {out_node}; inputs and bias take no connections")
        if innovation in connections:
            check.fail(f"duplicate innovation number {innovation}")
        if (in_node, out_node) in links:
            check.fail(f"two connection genes link {in_node}->{out_node}")
        links.add((in_node, out_node))
        connections[innovation] = ConnectionGene(innovation, in_node, out_node, weight, enabled)
    return connections


def _read_output_map(check: _Checker, data: Any, num_outputs: int) -> dict:
    check.mapping(data, "'output_map'")
    check.known_keys(data, ("lower", "upper", "frame"), "'output_map'")
    result = {}
    for key in ("lower", "upper"):
        values = data.get(key)
        if not isinstance(values, list) or len(values) != num_outputs:
            check.fail(f"output_map '{key}' must be a list of {num_outputs} numbers")
        result[key] = [check.number({key: v}, key, where="output_map ") for v in values]
    if data.get("frame") is not None:
        result["frame"] = _read_frame(check, data["frame"])
    return result


# The network's frames (neat_brain.controller says what each means).
FRAMES = ("sides", "stance_swing")
MAX_MIN_SWING_STEPS = 600
MAX_PHASE_STEPS = 600            # the stance_swing frame's phase clock: 10 s at 60 Hz


def _read_frame(check: _Checker, data: Any) -> dict:
    check.mapping(data, "'output_map.frame'")
    check.known_keys(data, ("kind", "min_swing_steps", "phase_steps"), "'output_map.frame'")
    if data.get("kind") not in FRAMES:
        check.fail(f"output_map.frame 'kind' must be one of {', '.join(FRAMES)}, "
                   f"got {_short(data.get('kind'))}")
    steps = check.integer(data, "min_swing_steps", minimum=1, where="output_map.frame ",
                          maximum=MAX_MIN_SWING_STEPS)
    frame = {"kind": data["kind"], "min_swing_steps": steps}
    if "phase_steps" in data:
        if data["kind"] != "stance_swing":
            check.fail("output_map.frame 'phase_steps' needs the kind 'stance_swing'")
        frame["phase_steps"] = check.integer(data, "phase_steps", minimum=1,
                                             where="output_map.frame ", maximum=MAX_PHASE_STEPS)
    return frame
