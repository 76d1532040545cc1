"""PNG drawing of a NEAT network (genome JSON, schema version 1; see docs/DESIGN.md).

Works from plain data only: a genome dict, an object with ``to_dict()``, or a
path to a genome JSON file.  Layout:

* inputs and the bias node in a column on the left, outputs in a column on the
  right, hidden nodes in columns in between, placed by their longest
  feed-forward depth from the inputs (cycles are broken deterministically by a
  depth-first search in node-id order; the removed edges are the recurrent ones);
* feed-forward edges are straight, coloured by sign (blue excitatory, red
  inhibitory), width proportional to ``|weight|``;
* recurrent edges (back edges of cycles, self loops, edges from an output back
  into the network, edges within one column) are curved and dashed, in their
  own colours (green / orange);
* disabled connections are hidden unless ``show_disabled=True`` (grey, dotted).

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend
change).  CLI: ``python -m neat_brain.draw GENOME.json --out network.png``.
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

try:  # the project's shared names; fall back so drawing never depends on it
    from msg_config.interface import FOOT_FLAG_NAMES, JOINT_NAMES
except Exception:  # pragma: no cover - only when msg_config is unavailable
    FOOT_FLAG_NAMES = ("left_foot", "right_foot")
    JOINT_NAMES = ("neck", "left_shoulder", "left_elbow", "right_shoulder", "right_elbow",
                   "left_hip", "left_knee", "left_ankle", "right_hip", "right_knee",
                   "right_ankle")

__all__ = ["draw_network", "load_genome_data", "network_layout", "NetworkDrawError",
           "NetworkLayout", "main"]


class NetworkDrawError(ValueError):
    """The genome cannot be drawn (malformed data); the message says what is wrong."""


# Colours (colour-blind friendly-ish: blue/red for sign, green/orange for recurrent).
COLOR_POS = "#1f5fbf"
COLOR_NEG = "#d62728"
COLOR_REC_POS = "#2ca02c"
COLOR_REC_NEG = "#ff7f0e"
COLOR_DISABLED = "#9a9a9a"
NODE_STYLE = {  # face, edge
    "input": ("#cfe3ff", "#1f4e99"),
    "bias": ("#fff2b3", "#9c7a00"),
    "hidden": ("#e6e6e6", "#444444"),
    "output": ("#d9f2d9", "#2a7a2a"),
}


# --------------------------------------------------------------------------- data

def load_genome_data(genome: Any) -> dict:
    """Genome as a plain dict: from a dict, an object with ``to_dict()``, or a JSON path."""
    if isinstance(genome, (str, os.PathLike)):
        p = Path(genome)
        if not p.is_file():
            raise NetworkDrawError(f"genome file not found: {p}")
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise NetworkDrawError(f"{p}: not valid JSON ({exc})") from exc
        source = str(p)
    elif isinstance(genome, Mapping):
        data, source = genome, "genome"
    elif callable(getattr(genome, "to_dict", None)):
        data, source = genome.to_dict(), f"{type(genome).__name__}.to_dict()"
    elif all(hasattr(genome, a) for a in ("num_inputs", "num_outputs", "nodes", "connections")):
        data, source = _genome_object_to_dict(genome), type(genome).__name__
    else:
        raise NetworkDrawError(
            f"genome must be a dict, an object with to_dict() (or a neat_brain Genome) or a "
            f"JSON file path, got {type(genome).__name__}")
    if not isinstance(data, Mapping):
        raise NetworkDrawError(f"{source}: genome must be a JSON object, got {type(data).__name__}")
    return dict(data)


def _genome_object_to_dict(g: Any) -> dict:
    """Duck-typed neat_brain.genome.Genome (nodes/connections dicts of gene objects)."""
    def values(x):
        return list(x.values()) if isinstance(x, Mapping) else list(x)
    try:
        data = {
            "format": "neat-genome", "key": getattr(g, "key", None),
            "fitness": getattr(g, "fitness", None),
            "num_inputs": g.num_inputs, "num_outputs": g.num_outputs,
            "nodes": [{"id": n.id, "type": n.type} for n in values(g.nodes)],
            "connections": [{"innovation": c.innovation, "in": c.in_node, "out": c.out_node,
                             "weight": c.weight, "enabled": c.enabled}
                            for c in values(g.connections)],
        }
    except AttributeError as exc:
        raise NetworkDrawError(f"{type(g).__name__}: not a genome object ({exc})") from exc
    if isinstance(getattr(g, "metadata", None), Mapping):
        data["metadata"] = dict(g.metadata)
    return data


def _int_field(data: Mapping, key: str, source: str, minimum: int) -> int:
    if key not in data:
        raise NetworkDrawError(f"{source}: missing key '{key}'")
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise NetworkDrawError(f"{source}: '{key}' must be an integer >= {minimum}, got {v!r}")
    return v


@dataclass(frozen=True)
class Edge:
    innovation: Any
    src: int
    dst: int
    weight: float
    enabled: bool


def _parse(data: Mapping, source: str = "genome"):
    fmt = data.get("format")
    if fmt is not None and fmt != "neat-genome":
        raise NetworkDrawError(f"{source}: 'format' must be 'neat-genome', got {fmt!r}")
    n_in = _int_field(data, "num_inputs", source, 0)
    n_out = _int_field(data, "num_outputs", source, 1)
    for key in ("nodes", "connections"):
        if key not in data:
            raise NetworkDrawError(f"{source}: missing key '{key}'")
        if not isinstance(data[key], list):
            raise NetworkDrawError(f"{source}: '{key}' must be a list, got {type(data[key]).__name__}")
    bias = n_in
    first_hidden = n_in + 1 + n_out
    hidden: set[int] = set()
    for i, node in enumerate(data["nodes"]):
        if not isinstance(node, Mapping) or "id" not in node:
            raise NetworkDrawError(f"{source}: nodes[{i}] must be an object with an 'id'")
        nid = node["id"]
        if isinstance(nid, bool) or not isinstance(nid, int) or nid < 0:
            raise NetworkDrawError(f"{source}: nodes[{i}].id must be a non-negative integer, got {nid!r}")
        ntype = node.get("type")
        expected = ("input" if nid < n_in else "bias" if nid == bias
                    else "output" if nid < first_hidden else "hidden")
        if ntype is not None and ntype != expected:
            raise NetworkDrawError(
                f"{source}: nodes[{i}] id {nid} has type {ntype!r} but ids give {expected!r} "
                f"(inputs 0..{n_in - 1}, bias {bias}, outputs {bias + 1}..{first_hidden - 1}, hidden after)")
        if nid >= first_hidden:
            hidden.add(nid)
    edges: list[Edge] = []
    for i, c in enumerate(data["connections"]):
        if not isinstance(c, Mapping):
            raise NetworkDrawError(f"{source}: connections[{i}] must be an object")
        for key in ("in", "out", "weight"):
            if key not in c:
                raise NetworkDrawError(f"{source}: connections[{i}] missing key '{key}'")
        src, dst, w = c["in"], c["out"], c["weight"]
        for name, v in (("in", src), ("out", dst)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise NetworkDrawError(f"{source}: connections[{i}].{name} must be a node id, got {v!r}")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w):
            raise NetworkDrawError(f"{source}: connections[{i}].weight must be a finite number, got {w!r}")
        if dst <= bias:
            raise NetworkDrawError(
                f"{source}: connections[{i}] targets {'bias' if dst == bias else 'input'} node {dst}")
        for v in (src, dst):
            if v >= first_hidden:
                hidden.add(v)  # tolerate nodes only named by connections
        edges.append(Edge(c.get("innovation", i), src, dst, float(w), bool(c.get("enabled", True))))
    return n_in, n_out, sorted(hidden), edges


# --------------------------------------------------------------------------- layout

@dataclass
class NetworkLayout:
    """Result of :func:`network_layout` (column per node, recurrent edge set)."""
    num_inputs: int
    num_outputs: int
    hidden: list[int]
    column: dict[int, int]           # node id -> column (0 = inputs/bias, last = outputs)
    num_columns: int
    back_edges: set[tuple[int, int]]  # (src, dst) pairs removed to break cycles (incl. self loops)
    edges: list[Edge]

    def is_recurrent(self, e: Edge) -> bool:
        """Drawn as recurrent: back edge, self loop, or pointing to a column <= its source's."""
        return ((e.src, e.dst) in self.back_edges or e.src == e.dst
                or self.column[e.dst] <= self.column[e.src])


def network_layout(genome: Any) -> NetworkLayout:
    """Columns from the longest feed-forward depth over *enabled* connections.

    Cycles are broken by an iterative depth-first search starting from the
    inputs and bias, then the remaining nodes, always in ascending id order
    (successors too), so the result is deterministic.  Edges leaving an output
    node do not push their target to the right (outputs are the last column).
    """
    data = load_genome_data(genome)
    n_in, n_out, hidden, edges = _parse(data)
    outputs = list(range(n_in + 1, n_in + 1 + n_out))
    out_set = set(outputs)
    nodes = list(range(n_in + 1)) + outputs + hidden
    succ: dict[int, list[int]] = {v: [] for v in nodes}
    for e in edges:
        if e.enabled and e.src not in out_set and e.dst not in succ[e.src]:
            succ[e.src].append(e.dst)
    for v in succ:
        succ[v].sort()

    # iterative DFS: back edges = edges to a node on the stack
    state: dict[int, int] = {}  # 1 on stack, 2 done
    back: set[tuple[int, int]] = set()
    order = list(range(n_in + 1)) + hidden + outputs
    for root in order:
        if root in state:
            continue
        stack = [(root, iter(succ[root]))]
        state[root] = 1
        while stack:
            v, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[v] = 2
                stack.pop()
                continue
            s = state.get(nxt)
            if s == 1:
                back.add((v, nxt))
            elif s is None:
                state[nxt] = 1
                stack.append((nxt, iter(succ[nxt])))

    # longest path over the DAG (forward edges between input/bias/hidden sources)
    preds: dict[int, list[int]] = {v: [] for v in nodes}
    for v, ss in succ.items():
        for s in ss:
            if (v, s) not in back:
                preds[s].append(v)
    depth: dict[int, int] = {v: 0 for v in range(n_in + 1)}
    hidden_set = set(hidden)
    # Kahn's algorithm restricted to hidden nodes
    indeg = {h: sum(1 for p in preds[h] if p in hidden_set) for h in hidden}
    ready = sorted(h for h in hidden if indeg[h] == 0)
    seen = 0
    heapq.heapify(ready)
    while ready:
        h = heapq.heappop(ready)
        seen += 1
        depth[h] = 1 + max((depth[p] for p in preds[h]), default=0)
        for s in succ[h]:
            if s in hidden_set and (h, s) not in back:
                indeg[s] -= 1
                if indeg[s] == 0:
                    heapq.heappush(ready, s)
    assert seen == len(hidden), "cycle left after DFS"  # cannot happen
    last = 1 + max((depth[h] for h in hidden), default=0)
    column = dict(depth)
    for o in outputs:
        column[o] = last
    for h in hidden:
        column[h] = depth[h]
    return NetworkLayout(n_in, n_out, hidden, column, last + 1, back, edges)


def _names(data: Mapping, n_in: int, n_out: int, input_names, output_names):
    meta = data.get("metadata") or {}
    if not isinstance(meta, Mapping):
        meta = {}
    if input_names is not None:
        input_names = [str(x) for x in input_names]
        if len(input_names) != n_in:
            raise NetworkDrawError(f"input_names has {len(input_names)} names, genome has {n_in} inputs")
    else:
        meta_in = meta.get("input_names")
        meta_in = [str(x) for x in meta_in] if isinstance(meta_in, (list, tuple)) else None
        if meta_in is not None and len(meta_in) == n_in:
            input_names = meta_in
        else:
            base = list(FOOT_FLAG_NAMES[:n_in])
            extras = meta_in if (meta_in is not None and len(meta_in) == n_in - len(base)) else [
                f"input_{i}" for i in range(len(base), n_in)]
            input_names = base + list(extras)
    if output_names is not None:
        output_names = [str(x) for x in output_names]
        if len(output_names) != n_out:
            raise NetworkDrawError(f"output_names has {len(output_names)} names, genome has {n_out} outputs")
    else:
        meta_out = meta.get("output_names")
        if isinstance(meta_out, (list, tuple)) and len(meta_out) == n_out:
            output_names = [str(x) for x in meta_out]
        elif n_out == len(JOINT_NAMES):
            output_names = list(JOINT_NAMES)
        else:
            output_names = [f"output_{i}" for i in range(n_out)]
    return input_names, output_names


def _order_columns(lay: NetworkLayout, y_of: dict[int, float], cols: dict[int, list[int]],
                   edges: Sequence[Edge], span: tuple[float, float], row: float) -> None:
    """Place hidden nodes near the mean height of their neighbours (a few sweeps).

    Keeps ``row`` spacing inside a column and staggers alternate columns by
    half a row so that chains of hidden nodes do not line up with long edges.
    Deterministic (ties broken by node id).
    """
    nbrs: dict[int, list[int]] = {h: [] for h in lay.hidden}
    for e in edges:
        if e.src == e.dst:
            continue
        if e.dst in nbrs:
            nbrs[e.dst].append(e.src)
        if e.src in nbrs:
            nbrs[e.src].append(e.dst)
    lo, hi = span
    for sweep in range(5):
        for c in (sorted(cols) if sweep % 2 == 0 else sorted(cols, reverse=True)):
            ids = cols[c]
            stagger = (0.5 if c % 2 else -0.5) * row
            desired = {}
            for h in ids:
                ys = [y_of[n] for n in nbrs[h] if n in y_of and n != h]
                desired[h] = (sum(ys) / len(ys) if ys else (lo + hi) / 2) + stagger
            ids.sort(key=lambda h: (-desired[h], h))
            ys = [desired[h] for h in ids]
            ys[0] = min(ys[0], hi)
            for i in range(1, len(ys)):
                ys[i] = min(ys[i], ys[i - 1] - row)
            if ys[-1] < lo:
                ys[-1] = lo
                for i in range(len(ys) - 2, -1, -1):
                    ys[i] = max(ys[i], ys[i + 1] + row)
            if ys[0] > hi + 1e-9:
                _place_column(ids, y_of, span)
            else:
                for h, y in zip(ids, ys):
                    y_of[h] = y


def _place_column(ids: Sequence[int], y_of: dict[int, float], span: tuple[float, float]) -> None:
    lo, hi = span
    n = len(ids)
    for i, v in enumerate(ids):
        y_of[v] = (lo + hi) / 2 if n == 1 else hi - i * (hi - lo) / (n - 1)


# --------------------------------------------------------------------------- drawing

def draw_network(genome: Any, path: str | os.PathLike, input_names: Sequence[str] | None = None,
                 output_names: Sequence[str] | None = None, title: str | None = None,
                 show_disabled: bool = False, dpi: int = 130) -> Path:
    """Draw ``genome`` to a PNG at ``path`` and return the path (as ``Path``).

    ``genome``: dict (genome JSON schema v1), object with ``to_dict()``, or JSON path.
    Raises :class:`NetworkDrawError` (a ``ValueError``) for malformed genomes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyArrowPatch, Rectangle
    from matplotlib.path import Path as MPath

    data = load_genome_data(genome)
    lay = network_layout(data)
    n_in, n_out = lay.num_inputs, lay.num_outputs
    in_names, out_names = _names(data, n_in, n_out, input_names, output_names)
    bias = n_in
    outputs = list(range(n_in + 1, n_in + 1 + n_out))

    drawn = [e for e in lay.edges if e.enabled or show_disabled]
    enabled = [e for e in lay.edges if e.enabled]

    # ---- geometry, in inches (axes cover the figure, 1 data unit = 1 inch)
    cols: dict[int, list[int]] = {}
    for h in lay.hidden:
        cols.setdefault(lay.column[h], []).append(h)
    for c in cols:
        cols[c].sort()
    r = 0.13                      # node radius
    tallest = max([n_in + 1, n_out] + [len(v) for v in cols.values()])
    row = 0.42 if tallest <= 30 else 0.32   # min vertical spacing
    graph_h = max(3.0, (tallest - 1) * row)
    n_cols = lay.num_columns
    if n_cols == 2:
        col_gap = graph_w = 3.2
    else:  # deep networks get narrower columns, up to ~16 in of graph
        col_gap = max(0.6, min(1.7, 16.0 / (n_cols - 1)))
        graph_w = max(3.2, (n_cols - 1) * col_gap)
        col_gap = graph_w / (n_cols - 1)
    char_w = 0.075                # ~9 pt DejaVu Sans
    left_lab = 0.35 + char_w * max(len(s) for s in in_names + ["bias"])
    right_lab = 0.35 + char_w * max(len(s) for s in out_names)
    top, bottom = 0.85, 1.15      # title / legend bands
    pad = 0.45                    # room for curves / self loops
    W = left_lab + pad + graph_w + pad + right_lab
    H = bottom + pad + graph_h + pad + top
    x0, y0 = left_lab + pad, bottom + pad
    span = (y0, y0 + graph_h)

    def col_x(c: int) -> float:
        return x0 + c * col_gap

    y_of: dict[int, float] = {}
    _place_column(list(range(n_in)) + [bias], y_of, span)
    _place_column(outputs, y_of, span)
    for c, ids in cols.items():
        _place_column(ids, y_of, span)
    _order_columns(lay, y_of, cols, enabled, span, row)
    pos = {v: (col_x(lay.column[v]), y_of[v]) for v in y_of}

    fig = Figure(figsize=(W, H), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_axis_off()

    wmax = max((abs(e.weight) for e in drawn), default=1.0) or 1.0
    many = len(drawn) > 120
    shrink_pt = r * 72 + 1.5
    center_y = (span[0] + span[1]) / 2
    out_col = n_cols - 1

    n_rec = 0
    for e in sorted(drawn, key=lambda e: (e.enabled, abs(e.weight))):  # strong edges on top
        rec = lay.is_recurrent(e)
        n_rec += int(rec and e.enabled)
        frac = abs(e.weight) / wmax
        lw = 0.4 + 2.8 * frac
        if not e.enabled:
            color, ls, alpha = COLOR_DISABLED, (0, (1, 2)), 0.8
        elif rec:
            color, ls = (COLOR_REC_POS if e.weight >= 0 else COLOR_REC_NEG), (0, (4, 2))
            alpha = 0.55 + 0.4 * frac
        else:
            color, ls = (COLOR_POS if e.weight >= 0 else COLOR_NEG), "-"
            alpha = (0.25 + 0.6 * frac) if many else (0.45 + 0.5 * frac)
        (xa, ya), (xb, yb) = pos[e.src], pos[e.dst]
        if e.src == e.dst:
            # self loop: a Bezier loop on the side facing away from neighbours
            c = lay.column[e.src]
            ang = math.pi if c == out_col else (0.0 if c == 0 else math.pi / 2)
            a1, a2 = ang + 0.6, ang - 0.6
            k = 5.0 * r
            verts = [(xa + r * math.cos(a1), ya + r * math.sin(a1)),
                     (xa + k * math.cos(ang + 0.9), ya + k * math.sin(ang + 0.9)),
                     (xa + k * math.cos(ang - 0.9), ya + k * math.sin(ang - 0.9)),
                     (xa + r * math.cos(a2), ya + r * math.sin(a2))]
            patch = FancyArrowPatch(path=MPath(verts, [MPath.MOVETO, MPath.CURVE4, MPath.CURVE4,
                                                       MPath.CURVE4]),
                                    arrowstyle="-|>,head_length=4,head_width=2.2",
                                    color=color, lw=lw, linestyle=ls, alpha=alpha, zorder=3)
        else:
            if rec or lay.column[e.src] == lay.column[e.dst]:
                dx, dy = xb - xa, yb - ya
                dist = math.hypot(dx, dy)
                apex = min(1.1, 0.3 + 0.09 * dist)   # bulge height (inches)
                rad = 2 * apex / max(dist, 1e-9)
                if abs(dx) < 1e-9:  # same column: bulge to the inside of the graph
                    inward = -1 if lay.column[e.src] == out_col else 1   # -1 left, +1 right
                    # arc3: control x = mid + rad*dy  -> sign(rad*dy) == inward
                    rad = abs(rad) * (inward if dy > 0 else -inward)
                else:
                    # control y = mid - rad*dx; bulge towards the centre line
                    want_up = (ya + yb) / 2 < center_y
                    rad = abs(rad) * ((-1 if dx > 0 else 1) if want_up else (1 if dx > 0 else -1))
                    rad = max(-1.5, min(1.5, rad))
                cs = f"arc3,rad={rad:.4f}"
            else:
                cs = "arc3,rad=0"
            patch = FancyArrowPatch((xa, ya), (xb, yb), connectionstyle=cs,
                                    arrowstyle="-|>,head_length=4,head_width=2.2",
                                    shrinkA=shrink_pt, shrinkB=shrink_pt, color=color, lw=lw,
                                    linestyle=ls, alpha=alpha, zorder=2 + int(rec))
        ax.add_patch(patch)

    # ---- nodes and labels
    def node(v: int, kind: str, label: str | None, side: str) -> None:
        face, edgec = NODE_STYLE[kind]
        x, y = pos[v]
        ax.add_patch(Circle((x, y), r, facecolor=face, edgecolor=edgec, lw=1.3, zorder=5))
        ax.text(x, y, str(v), ha="center", va="center", fontsize=6.5 if v < 100 else 5.2,
                color="#222222", zorder=6)
        if label:
            if side == "left":
                ax.text(x - r - 0.08, y, label, ha="right", va="center", fontsize=9, zorder=6)
            else:
                ax.text(x + r + 0.08, y, label, ha="left", va="center", fontsize=9, zorder=6)

    for i in range(n_in):
        node(i, "input", in_names[i], "left")
    node(bias, "bias", "bias", "left")
    for j, o in enumerate(outputs):
        node(o, "output", out_names[j], "right")
    for h in lay.hidden:
        node(h, "hidden", None, "")

    # column captions
    cap_y = span[1] + pad * 0.55
    ax.text(col_x(0), cap_y, "inputs", ha="center", va="bottom", fontsize=9, color="#555555",
            style="italic")
    ax.text(col_x(out_col), cap_y, "outputs", ha="center", va="bottom", fontsize=9,
            color="#555555", style="italic")
    if lay.hidden:
        mid = (col_x(1) + col_x(out_col - 1)) / 2
        ax.text(mid, cap_y, "hidden", ha="center", va="bottom", fontsize=9, color="#555555",
                style="italic")

    # ---- title
    n_hidden = len(lay.hidden)
    n_en = len(enabled)
    n_dis = len(lay.edges) - n_en
    if title is None:
        parts = ["NEAT network"]
        if data.get("key") is not None:
            parts = [f"Genome {data.get('key')}"]
        gen = (data.get("metadata") or {}).get("generation") if isinstance(
            data.get("metadata"), Mapping) else None
        if gen is not None:
            parts.append(f"generation {gen}")
        fit = data.get("fitness")
        if isinstance(fit, (int, float)) and not isinstance(fit, bool):
            parts.append(f"fitness {fit:.4g}")
        title = ", ".join(parts)
    sub = (f"{n_hidden} hidden node{'s' if n_hidden != 1 else ''}, "
           f"{n_en} enabled connection{'s' if n_en != 1 else ''} ({n_rec} recurrent)"
           + (f", {n_dis} disabled{'' if show_disabled else ' (not drawn)'}" if n_dis else ""))
    ax.text(W / 2, H - 0.28, title, ha="center", va="center", fontsize=12, weight="bold")
    ax.text(W / 2, H - 0.58, sub, ha="center", va="center", fontsize=9.5, color="#333333")

    # ---- legend (bottom band)
    handles = [
        Line2D([], [], color=COLOR_POS, lw=2, label="excitatory (w > 0)"),
        Line2D([], [], color=COLOR_NEG, lw=2, label="inhibitory (w < 0)"),
        Line2D([], [], color=COLOR_REC_POS, lw=2, ls=(0, (4, 2)), label="recurrent, w > 0"),
        Line2D([], [], color=COLOR_REC_NEG, lw=2, ls=(0, (4, 2)), label="recurrent, w < 0"),
    ]
    if show_disabled and n_dis:
        handles.append(Line2D([], [], color=COLOR_DISABLED, lw=1.5, ls=(0, (1, 2)),
                              label="disabled"))
    for kind in ("input", "bias", "hidden", "output"):
        face, edgec = NODE_STYLE[kind]
        handles.append(Line2D([], [], ls="", marker="o", markersize=9, markerfacecolor=face,
                              markeredgecolor=edgec, label=f"{kind} node"))
    handles.append(Rectangle((0, 0), 0, 0, fill=False, edgecolor="none",
                             label=f"width \u221d |w| (max {wmax:.3g})"))
    ncol = max(2, min(5, int(W // 1.9)))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.02), ncol=ncol,
               fontsize=8, frameon=False, handlelength=2.6, columnspacing=1.4)

    out = Path(path)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    dpi = min(dpi, max(40, int(math.sqrt(60e6 / (W * H)))))  # keep huge networks < ~60 Mpx
    fig.savefig(out, format="png", dpi=dpi, facecolor="white")
    return out


# --------------------------------------------------------------------------- CLI

def main(argv: Iterable[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m neat_brain.draw",
                                 description="Draw a NEAT genome JSON as a network PNG.")
    ap.add_argument("genome", help="genome JSON file (format neat-genome, version 1)")
    ap.add_argument("--out", "-o", help="output PNG (default: the genome path with .png)")
    ap.add_argument("--title", help="figure title (default: genome key, generation, fitness)")
    ap.add_argument("--show-disabled", action="store_true", help="draw disabled connections")
    ap.add_argument("--input-names", help="comma-separated input names")
    ap.add_argument("--output-names", help="comma-separated output names")
    ap.add_argument("--dpi", type=int, default=130)
    args = ap.parse_args(None if argv is None else list(argv))
    out = args.out or str(Path(args.genome).with_suffix(".png"))
    try:
        p = draw_network(args.genome, out,
                         input_names=args.input_names.split(",") if args.input_names else None,
                         output_names=args.output_names.split(",") if args.output_names else None,
                         title=args.title, show_disabled=args.show_disabled, dpi=args.dpi)
    except NetworkDrawError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
