"""PNG drawing of a genome's network.

The genome comes through :mod:`neat_brain.genome` (the one parser and its
validation): a :class:`~neat_brain.genome.Genome`, a genome dict (schema
version 1), an object with ``to_dict()`` or a path to a genome JSON file.
Columns and recurrent links come from :func:`neat_brain.graph.layers`, node
positions from :mod:`.network_page` and link styles from :mod:`.network_links`.
Labels are the genome's ``metadata`` ``input_names`` / ``output_names`` (champions
carry them), else ``input_<i>`` / ``output_<i>``.  Disabled connections are
hidden unless ``show_disabled=True``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from neat_brain.controller import OutputMap
from neat_brain.genome import Genome, GenomeFormatError, genome_from_dict, load_genome
from neat_brain.graph import layers as graph_layers
from neat_brain.pictures.canvas import new_figure, save_png
from neat_brain.pictures.network_links import (COLOR_DISABLED, COLOR_NEG, COLOR_POS,
                                               COLOR_REC_NEG, COLOR_REC_POS, DASHED, DOTTED,
                                               add_links)
from neat_brain.pictures.network_page import NODE_RADIUS, PAD, Labels, Page, layout_page

__all__ = ["NetworkDrawError", "as_genome", "draw_network", "node_labels"]

NODE_STYLE = {  # face, edge
    "input": ("#cfe3ff", "#1f4e99"),
    "bias": ("#fff2b3", "#9c7a00"),
    "hidden": ("#e6e6e6", "#444444"),
    "output": ("#d9f2d9", "#2a7a2a"),
}
CAPTION = {"ha": "center", "va": "bottom", "fontsize": 9, "color": "#555555", "style": "italic"}
MAX_PIXELS = 60e6            # huge networks are saved at a lower dpi


class NetworkDrawError(ValueError):
    """The genome cannot be drawn (malformed data); the message says what is wrong."""


def draw_network(genome: Any, path: str | os.PathLike, input_names: Sequence[str] | None = None,
                 output_names: Sequence[str] | None = None, title: str | None = None,
                 show_disabled: bool = False, dpi: int = 130) -> Path:
    """Draw ``genome`` to a PNG at ``path`` and return the path (as ``Path``).

    Raises :class:`NetworkDrawError` (a ``ValueError``) for a genome that
    :mod:`neat_brain.genome` refuses, and for names that do not fit it.
    """
    genome = as_genome(genome)
    labels = node_labels(genome, input_names, output_names)
    layers = graph_layers(genome)
    page = layout_page(genome, layers, labels)
    links = [g for g in genome.connections.values() if g.enabled or show_disabled]
    strongest = max((abs(g.weight) for g in links), default=1.0) or 1.0
    fig = new_figure(page.width, page.height, dpi=dpi)
    ax = _page_axes(fig, page)
    recurrent = add_links(ax, page, layers, links, strongest)
    _add_nodes(ax, page, genome, labels)
    _add_captions(ax, page, bool(genome.hidden_ids))
    disabled = len(genome.connections) - genome.num_enabled()
    _add_title(ax, page, default_title(genome) if title is None else title,
               _summary(genome, recurrent, disabled, show_disabled))
    _add_legend(fig, page, strongest, show_disabled and disabled > 0)
    return save_png(fig, path, dpi=_saving_dpi(page, dpi))


def _saving_dpi(page: Page, dpi: int) -> int:
    """``dpi``, lowered for huge networks so that the PNG stays under ``MAX_PIXELS``."""
    return min(dpi, max(40, int(math.sqrt(MAX_PIXELS / (page.width * page.height)))))


def as_genome(genome: Any) -> Genome:
    """Read a Genome, a genome dict, an object with ``to_dict()`` or a JSON path as a Genome."""
    try:
        if isinstance(genome, Genome):
            return genome
        if isinstance(genome, (str, os.PathLike)):
            return load_genome(genome)
        if isinstance(genome, Mapping):
            return genome_from_dict(dict(genome), source="genome")
        if callable(getattr(genome, "to_dict", None)):
            return genome_from_dict(genome.to_dict(), source=f"{type(genome).__name__}.to_dict()")
    except GenomeFormatError as exc:
        raise NetworkDrawError(str(exc)) from exc
    raise NetworkDrawError(
        f"genome must be a dict, an object with to_dict() (or a neat_brain Genome) or a "
        f"JSON file path, got {type(genome).__name__}")


def node_labels(genome: Genome, input_names: Sequence[str] | None = None,
                output_names: Sequence[str] | None = None) -> Labels:
    """Given names, else the genome's recorded ones, else ``input_<i>`` / ``output_<i>``."""
    return Labels(_names(input_names, _recorded_input_names(genome), genome.num_inputs, "input"),
                  _names(output_names, genome.metadata.get("output_names"),
                         genome.num_outputs, "output"))


def _recorded_input_names(genome: Genome) -> Any:
    """Give the sensors' names the genome records, then those its frame adds (a clock)."""
    recorded = genome.metadata.get("input_names")
    if isinstance(recorded, (list, tuple)) and genome.output_map is not None:
        return [*recorded, *OutputMap.from_dict(genome.output_map).added_input_names()]
    return recorded


def _names(given: Sequence[str] | None, recorded: Any, count: int, kind: str) -> list[str]:
    if given is not None:
        names = [str(x) for x in given]
        if len(names) != count:
            raise NetworkDrawError(f"{kind}_names has {len(names)} names, genome has "
                                   f"{count} {kind}s")
        return names
    if isinstance(recorded, (list, tuple)) and len(recorded) == count:
        return [str(x) for x in recorded]
    return [f"{kind}_{i}" for i in range(count)]


def default_title(genome: Genome) -> str:
    """Return 'Genome <key>, generation <g>, fitness <f>' with what the genome records."""
    parts = [f"Genome {genome.key}"]
    if genome.metadata.get("generation") is not None:
        parts.append(f"generation {genome.metadata['generation']}")
    if genome.fitness is not None:
        parts.append(f"fitness {genome.fitness:.4g}")
    return ", ".join(parts)


def _summary(genome: Genome, recurrent: int, disabled: int, show_disabled: bool) -> str:
    hidden, enabled = genome.num_hidden(), genome.num_enabled()
    text = (f"{hidden} hidden node{'s' if hidden != 1 else ''}, "
            f"{enabled} enabled connection{'s' if enabled != 1 else ''} ({recurrent} recurrent)")
    if disabled:
        text += f", {disabled} disabled{'' if show_disabled else ' (not drawn)'}"
    return text


def _page_axes(fig, page: Page):
    """Axes over the whole figure, one data unit per inch."""
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, page.width)
    ax.set_ylim(0, page.height)
    ax.set_axis_off()
    return ax


def _add_nodes(ax, page: Page, genome: Genome, labels: Labels) -> None:
    for node, name in zip(genome.input_ids, labels.inputs):
        _add_node(ax, page.position[node], node, "input", name, "left")
    _add_node(ax, page.position[genome.bias_id], genome.bias_id, "bias", "bias", "left")
    for node, name in zip(genome.output_ids, labels.outputs):
        _add_node(ax, page.position[node], node, "output", name, "right")
    for node in sorted(genome.hidden_ids):
        _add_node(ax, page.position[node], node, "hidden", None, "")


def _add_node(ax, centre: tuple[float, float], node: int, kind: str, label: str | None,
              side: str) -> None:
    face, edge = NODE_STYLE[kind]
    x, y = centre
    ax.add_patch(Circle((x, y), NODE_RADIUS, facecolor=face, edgecolor=edge, lw=1.3, zorder=5))
    ax.text(x, y, str(node), ha="center", va="center", fontsize=6.5 if node < 100 else 5.2,
            color="#222222", zorder=6)
    if label and side == "left":
        ax.text(x - NODE_RADIUS - 0.08, y, label, ha="right", va="center", fontsize=9, zorder=6)
    elif label:
        ax.text(x + NODE_RADIUS + 0.08, y, label, ha="left", va="center", fontsize=9, zorder=6)


def _add_captions(ax, page: Page, has_hidden: bool) -> None:
    y = page.span[1] + PAD * 0.55
    ax.text(page.column_x(0), y, "inputs", **CAPTION)
    ax.text(page.column_x(page.output_column), y, "outputs", **CAPTION)
    if has_hidden:
        middle = (page.column_x(1) + page.column_x(page.output_column - 1)) / 2
        ax.text(middle, y, "hidden", **CAPTION)


def _add_title(ax, page: Page, title: str, summary: str) -> None:
    ax.text(page.width / 2, page.height - 0.28, title, ha="center", va="center", fontsize=12,
            weight="bold")
    ax.text(page.width / 2, page.height - 0.58, summary, ha="center", va="center",
            fontsize=9.5, color="#333333")


def _add_legend(fig, page: Page, strongest: float, show_disabled: bool) -> None:
    """Link colours, node kinds and the width scale, in the band at the bottom."""
    handles = [
        Line2D([], [], color=COLOR_POS, lw=2, label="excitatory (w > 0)"),
        Line2D([], [], color=COLOR_NEG, lw=2, label="inhibitory (w < 0)"),
        Line2D([], [], color=COLOR_REC_POS, lw=2, ls=DASHED, label="recurrent, w > 0"),
        Line2D([], [], color=COLOR_REC_NEG, lw=2, ls=DASHED, label="recurrent, w < 0"),
    ]
    if show_disabled:
        handles.append(Line2D([], [], color=COLOR_DISABLED, lw=1.5, ls=DOTTED,
                              label="disabled"))
    for kind, (face, edge) in NODE_STYLE.items():
        handles.append(Line2D([], [], ls="", marker="o", markersize=9, markerfacecolor=face,
                              markeredgecolor=edge, label=f"{kind} node"))
    handles.append(Rectangle((0, 0), 0, 0, fill=False, edgecolor="none",
                             label=f"width \u221d |w| (max {strongest:.3g})"))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.02),
               ncol=max(2, min(5, int(page.width // 1.9))), fontsize=8, frameon=False,
               handlelength=2.6, columnspacing=1.4)
