"""Phenotypes: networks decoded from a genome, with bit-reproducible arithmetic.

Two decoders, as in SharpNEAT's split between genome and phenotype:

* :class:`RecurrentNetwork` -- any topology (cycles, self-loops).  One call to
  :meth:`RecurrentNetwork.step` is one time step of section 3.1 of the paper:
  every neuron is updated once from the previous step's activations.
* :class:`FeedForwardNetwork` -- acyclic networks evaluated in topological order
  (the classic NEAT XOR set-up), with optional batching of input patterns.

Both use the steepened sigmoid f(x) = 1 / (1 + exp(-a x)); the slope ``a``
comes from the genome's ``activation`` (4.9 by default, as in NEAT).
Only enabled connection genes take part.

Arithmetic (docs/neat.md, "Phenotype arithmetic"): every value is a CPython
float (IEEE-754 binary64, round to nearest even), and every operation is one
basic operation (+, -, *, /) done by the interpreter, never by numpy, BLAS or
libm.  A neuron's net input is summed left to right over its enabled incoming
connections in ascending innovation number, ``((w1 a1 + w2 a2) + w3 a3) + ...``
(the bias term is ``w * 1.0 == w``).  The exponential is :func:`fixed_exp`
(msg_config.fixed_math), built from table lookups and basic operations, so the
same genome and inputs give the same bits on every CPU, whatever its vector features.

:class:`RecurrentNetwork` compiles one straight-line Python function per
network (source text made only of validated ints and floats, see
:func:`_step_source`) once it has run ``COMPILE_AFTER`` steps; before that,
and for whatever the compiled step refuses (NaN inputs, wrong lengths), an
interpreted reference path with the very same operations runs.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from msg_config.fixed_math import clip_lines, exp_lines, generated_namespace
from neat_brain.genome import Genome
from neat_brain.graph import required_nodes, topological_order

COMPILE_AFTER = 64                # steps interpreted before a network is compiled


@lru_cache(maxsize=None)
def _sigmoid_lines(z: str, out: str) -> tuple[str, ...]:
    """Source lines for ``out = 1 / (1 + exp(z))`` where ``z = -a * net``."""
    return (*clip_lines(z), *exp_lines(z, "e"), f"{out} = 1.0 / (1.0 + e)")


def _namespace() -> dict:
    """Globals of generated code: the exp tables, math.floor (exact) and numpy's ndarray."""
    return {**generated_namespace(), "_ndarray": np.ndarray}


def _compile_function(source: str, name: str):
    """Compile generated source (built from ints and floats only) and return ``name``."""
    namespace = _namespace()
    exec(compile(source, f"<neat_brain.network:{name}>", "exec"), namespace)  # noqa: S102
    return namespace[name]


def _scalar_source() -> str:
    """Source of the interpreted sigmoid kernel ``_sigmoid_z(z)``."""
    sig_body = ["if z != z:", "    return z", *_sigmoid_lines("z", "y"), "return y"]
    return "\n".join(["def _sigmoid_z(z):", *("    " + line for line in sig_body)]) + "\n"


_SCALAR = _namespace()
exec(compile(_scalar_source(), "<neat_brain.network:kernels>", "exec"), _SCALAR)  # noqa: S102
_sigmoid_z = _SCALAR["_sigmoid_z"]


def steepened_sigmoid(x, slope: float):
    """f(x) = 1 / (1 + exp(-slope * x)) with :func:`fixed_exp`, overflow-safe.

    A number gives a float; an array (or list) gives a float64 array of its
    shape, computed element by element with the networks' own arithmetic.
    """
    neg_slope = -float(slope)
    if np.ndim(x) == 0:
        return _sigmoid_z(float(x) * neg_slope)
    arr = np.asarray(x, dtype=np.float64)
    values = [_sigmoid_z(v * neg_slope) for v in arr.reshape(-1).tolist()]
    return np.array(values, dtype=np.float64).reshape(arr.shape)


# ------------------------------------------------------------------ decoding

def _node_order(genome: Genome) -> list[int]:
    """List inputs, bias and outputs at their convention ids, then hidden ids sorted."""
    fixed = [*genome.input_ids, genome.bias_id, *genome.output_ids]
    return fixed + sorted(genome.hidden_ids)


def _incoming(genome: Genome) -> dict[int, list[tuple[int, float]]]:
    """Collect the enabled links into each node as (source id, weight), by innovation."""
    incoming: dict[int, list[tuple[int, float]]] = {}
    for innovation in sorted(genome.connections):
        gene = genome.connections[innovation]
        if gene.enabled:
            weight = float(gene.weight)
            if not math.isfinite(weight):
                raise ValueError(f"genome {genome.key}: connection {innovation} has weight "
                                 f"{weight!r}")
            incoming.setdefault(gene.out_node, []).append((gene.in_node, weight))
    return incoming


def _check_slope(slope: float) -> float:
    slope = float(slope)
    if not math.isfinite(slope):
        raise ValueError(f"sigmoid slope must be finite, got {slope!r}")
    return slope


def _net_input(links: tuple[tuple[int, float], ...], values: list[float]) -> float:
    """Sum of ``values[slot] * w`` over ``links``, left to right (the documented order)."""
    (slot, weight), *rest = links
    net = values[slot] * weight
    for slot, weight in rest:
        net = net + values[slot] * weight
    return net


def _as_floats(inputs, expected: int) -> list[float]:
    """Convert inputs to a list of Python floats, refusing a wrong count."""
    values = np.asarray(inputs, dtype=np.float64).reshape(-1).tolist()
    if len(values) != expected:
        raise ValueError(f"expected {expected} inputs, got {len(values)}")
    return values


# ------------------------------------------------------------------ code generation

def _term(slot: int, weight: float, num_inputs: int) -> str:
    """One product of a net input in source form (``i3 * (0.5)`` or the bias weight)."""
    if slot == num_inputs:
        return f"({weight!r})"                       # bias: w * 1.0 == w exactly
    name = f"i{slot}" if slot < num_inputs else f"p{slot - num_inputs - 1}"
    return f"{name} * ({weight!r})"


def _node_lines(index: int, links, num_inputs: int, neg_slope: float) -> list[str]:
    """Source lines setting ``n<index>`` (a non-input node) from its links."""
    if not links:
        return [f"n{index} = 0.5"]                  # f(0): no incoming links
    net = " + ".join(_term(slot, weight, num_inputs) for slot, weight in links)
    return [f"z = ({net}) * ({neg_slope!r})", *_sigmoid_lines("z", f"n{index}")]


def _step_source(num_inputs: int, num_outputs: int, links_by_node, neg_slope: float) -> str:
    """Source of ``_step(self, inputs)``: one synchronous update, straight-line code.

    Built only from ints (slot numbers) and finite floats (weights, slope,
    constants) formatted with ``repr`` (which round-trips exactly).  Anything
    the straight line cannot handle (NaN, wrong length, odd types) raises
    inside the ``try`` and goes to ``self._reference_step``.
    """
    count = len(links_by_node)
    used = {slot for links in links_by_node for slot, _ in links}
    prev = [f"p{j}" if j + num_inputs + 1 in used else "_" for j in range(count)]
    names = ", ".join(f"i{j}" for j in range(num_inputs))
    body = ["if inputs.__class__ is _ndarray:", "    inputs = inputs.reshape(-1).tolist()",
            f"{names}{',' if num_inputs == 1 else ''} = map(_float, inputs)" if num_inputs
            else "() = inputs"]
    body.append(f"{', '.join(prev)}{',' if count == 1 else ''} = self._state" if count
                else "pass")
    for index, links in enumerate(links_by_node):
        body += _node_lines(index, links, num_inputs, neg_slope)
    new = ", ".join(f"n{j}" for j in range(count))
    outs = ", ".join(f"n{j}" for j in range(num_outputs))
    lines = ["def _step(self, inputs, _float=float):", "    try:",
             *("        " + line for line in body),
             "    except (ValueError, TypeError, OverflowError):",
             "        return self._reference_step(inputs)",
             f"    self._state = ({new}{',' if count == 1 else ''})",
             f"    self._inputs = ({names}{',' if num_inputs == 1 else ''})",
             f"    return [{outs}]"]
    return "\n".join(lines) + "\n"


@lru_cache(maxsize=512)
def _compiled_step(source: str):
    """Compiled step functions, shared by networks of identical structure and weights."""
    return _compile_function(source, "_step")


# ------------------------------------------------------------------ recurrent

class RecurrentNetwork:
    """Synchronously updated recurrent network (cycles and self-loops allowed).

    Timing (one call of :meth:`step` = one time step t):

    1. the input nodes are set to ``inputs`` (the values of step t) and the bias
       node to 1.0;
    2. every non-input neuron j (hidden and output) is updated *once*, all at the
       same time, from the activation vector left by step t-1 with the inputs of
       step t in it:  ``a_j(t) = f(sum_i w_ij * a_i(t-1))`` where ``a_i(t-1)`` is
       the current input for input/bias nodes;
    3. the output activations ``a_out(t)`` are returned.

    So a direct input->output connection answers in the same call, and every
    hidden neuron on a path adds one step of delay: a change of an input given
    in call t reaches the output through a path of L connections in the value
    returned by call ``t + L - 1`` (input -> h1 -> h2 -> output: L = 3, the
    third call).  After :meth:`reset` every hidden/output activation is 0.0.
    A neuron without incoming enabled connections sits at f(0) = 0.5.

    :meth:`step` takes any sequence of ``num_inputs`` numbers (list, tuple,
    1-D numpy array) and returns a new ``list`` of ``num_outputs`` plain Python
    floats.  Each net input is summed in ascending innovation number of its
    connections and f uses :func:`fixed_exp` (module docstring), so the
    results are bit-identical on every IEEE-754 platform.
    """

    def __init__(self, num_inputs: int, num_outputs: int, links_by_node, slope: float,
                 node_ids: list[int]):
        """Build from ``links_by_node``: per non-input node (node order), its links.

        Each link is ``(slot, weight)`` with ``slot`` the source's position in
        ``node_ids`` (inputs, bias, outputs, hidden), in summation order.
        """
        self.num_inputs = int(num_inputs)
        self.num_outputs = int(num_outputs)
        self.slope = _check_slope(slope)
        self.node_ids = list(node_ids)
        self.links = _validated_links(links_by_node, len(self.node_ids), self.num_inputs)
        self._calls = 0
        self._step = _interpreting_step
        self._state: tuple[float, ...] = ()
        self._inputs: list[float] = []
        self.reset()

    @classmethod
    def from_genome(cls, genome: Genome) -> "RecurrentNetwork":
        """Decode every enabled connection of ``genome`` (cycles allowed)."""
        order = _node_order(genome)
        index = {node_id: i for i, node_id in enumerate(order)}
        incoming = _incoming(genome)
        links = [tuple((index[src], w) for src, w in incoming.get(node_id, ()))
                 for node_id in order[genome.num_inputs + 1:]]
        return cls(genome.num_inputs, genome.num_outputs, links, genome.slope, order)

    def reset(self) -> None:
        """Zero every activation (the network forgets its past)."""
        self._state = (0.0,) * len(self.links)
        self._inputs = [0.0] * self.num_inputs

    def step(self, inputs) -> list[float]:
        """Advance one time step; returns the output activations in (0, 1)."""
        return self._step(self, inputs)

    activate = step

    def compile(self) -> None:
        """Switch to the compiled step now (it happens by itself after COMPILE_AFTER steps).

        Short-lived networks (a few steps of a failing episode) never pay for
        the compilation; the outputs are the same bits either way.
        """
        source = _step_source(self.num_inputs, self.num_outputs, self.links, -self.slope)
        self._step = _compiled_step(source)

    def _reference_step(self, inputs) -> list[float]:
        """Interpreted twin of the compiled step (same operations, NaN-safe)."""
        values = _as_floats(inputs, self.num_inputs)
        current = [*values, 1.0, *self._state]
        neg_slope = -self.slope
        self._state = tuple(_sigmoid_z(_net_input(links, current) * neg_slope) if links
                            else 0.5 for links in self.links)
        self._inputs = values
        return list(self._state[:self.num_outputs])

    @property
    def state(self) -> list[float]:
        """All activations in node order: inputs of the last step, bias, then the rest."""
        return [*(float(v) for v in self._inputs), 1.0, *self._state]

    @property
    def activations(self) -> dict[int, float]:
        """Give the current activation of every node, by node id (for inspection)."""
        return dict(zip(self.node_ids, self.state))

    def __getstate__(self) -> dict:
        """Copy without the compiled function (it is rebuilt from the links)."""
        return {k: v for k, v in self.__dict__.items() if k != "_step"}

    def __setstate__(self, data: dict) -> None:
        """Restore; the step is compiled again once due."""
        self.__dict__.update(data)
        self._step = _interpreting_step


def _interpreting_step(network: RecurrentNetwork, inputs) -> list[float]:
    """Interpreted step of a network not compiled yet; compiles it when it is due."""
    network._calls += 1
    if network._calls >= COMPILE_AFTER:
        network.compile()
    return network._reference_step(inputs)


def _validated_links(links_by_node, num_slots: int, num_inputs: int):
    """``links_by_node`` as tuples of (int slot, finite float weight), checked."""
    result = []
    for links in links_by_node:
        checked = []
        for slot, weight in links:
            slot, weight = int(slot), float(weight)
            if not 0 <= slot < num_slots or not math.isfinite(weight):
                raise ValueError(f"bad link ({slot}, {weight!r}) for {num_slots} nodes")
            checked.append((slot, weight))
        result.append(tuple(checked))
    if len(result) != num_slots - num_inputs - 1:
        raise ValueError(f"{len(result)} link lists for {num_slots - num_inputs - 1} "
                         "non-input nodes")
    return tuple(result)


# ------------------------------------------------------------------ feed-forward

class FeedForwardNetwork:
    """Acyclic network evaluated node by node in topological order.

    Only nodes that can reach an output are evaluated.  ``activate`` accepts one
    input vector (shape ``(I,)``) and returns a ``list`` of ``O`` Python floats,
    or a batch (shape ``(B, I)``) and returns a float64 array ``(B, O)``.  A
    genome whose enabled connections form a cycle is refused with ValueError
    (use RecurrentNetwork for those).  Same arithmetic as RecurrentNetwork
    (sums in innovation order, :func:`fixed_exp`), interpreted: a network is
    usually built for a handful of patterns, where compiling would not pay.
    """

    def __init__(self, num_inputs: int, num_outputs: int, slope: float,
                 plan: list[tuple[int, tuple[tuple[int, float], ...]]], num_slots: int):
        """``plan``: (slot, links) in evaluation order; links as in RecurrentNetwork."""
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        self.slope = _check_slope(slope)
        self.plan = plan
        self.num_slots = num_slots

    @classmethod
    def from_genome(cls, genome: Genome) -> "FeedForwardNetwork":
        """Decode the part of ``genome`` that feeds an output; refuse cycles."""
        incoming = _incoming(genome)
        needed = required_nodes(genome, incoming)
        order = topological_order(genome, incoming, needed)
        slots = {node_id: i for i, node_id in enumerate(_node_order(genome))}
        plan = [(slots[node_id], tuple((slots[s], w) for s, w in incoming.get(node_id, ())))
                for node_id in order]       # every source of a needed node is needed
        return cls(genome.num_inputs, genome.num_outputs, genome.slope, plan, len(slots))

    def reset(self) -> None:
        """Stateless; present so both network kinds share one interface."""

    def _one(self, values: list[float]) -> list[float]:
        """Compute the outputs for one input vector (already a list of floats)."""
        first = self.num_inputs + 1
        slots = values + [1.0] + [0.5] * (self.num_slots - first)  # unfed outputs: f(0)
        neg_slope = -self.slope
        for slot, links in self.plan:
            slots[slot] = _sigmoid_z(_net_input(links, slots) * neg_slope) if links else 0.5
        return slots[first:first + self.num_outputs]

    def activate(self, inputs):
        """Compute outputs for one vector (list of floats) or a batch ((B, O) float64 array)."""
        batch = np.asarray(inputs, dtype=np.float64)
        if batch.ndim == 1:
            return self._one(_as_floats(batch, self.num_inputs))
        if batch.ndim != 2 or batch.shape[1] != self.num_inputs:
            raise ValueError(f"expected {self.num_inputs} inputs, got shape {batch.shape}")
        rows = [self._one(row) for row in batch.tolist()]
        return np.array(rows, dtype=np.float64).reshape(len(rows), self.num_outputs)

    step = activate
