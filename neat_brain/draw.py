"""The ``draw`` command: a genome JSON file -> its network PNG.

    python -m neat_brain.draw GENOME.json --out network.png
    ros2 run neat_brain draw GENOME.json

The picture is :func:`neat_brain.pictures.network.draw_network` (re-exported
here with :class:`NetworkDrawError`, where callers have always found them).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Iterable

from neat_brain.pictures.network import NetworkDrawError, draw_network

__all__ = ["NetworkDrawError", "draw_network", "main"]


def main(argv: Iterable[str] | None = None) -> int:
    """Draw the genome file named on the command line.

    Exit 2 for a genome that cannot be drawn (the genome parser's refusal, with
    its caps), 1 for a picture that cannot be written; one line on stderr each.
    """
    args = _parser().parse_args(None if argv is None else list(argv))
    out = args.out or str(Path(args.genome).with_suffix(".png"))
    try:
        # A path goes through neat_brain.genome.load_genome: the strict parser, size cap
        # and node/connection caps included.
        path = draw_network(args.genome, out, input_names=_names(args.input_names),
                            output_names=_names(args.output_names), title=args.title,
                            show_disabled=args.show_disabled, dpi=args.dpi)
    except NetworkDrawError as exc:
        print(f"draw: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"draw: error: cannot write {exc.filename or out}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
    print(path)
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="draw",
                                     description="Draw a NEAT genome JSON as a network PNG.")
    parser.add_argument("genome", help="genome JSON file (format neat-genome, version 1)")
    parser.add_argument("--out", "-o", help="output PNG (default: the genome path with .png)")
    parser.add_argument("--title", help="figure title (default: genome key, generation, "
                                        "fitness)")
    parser.add_argument("--show-disabled", action="store_true",
                        help="draw disabled connections")
    parser.add_argument("--input-names", help="comma-separated input names (default: the "
                                              "genome's metadata, else input_<i>)")
    parser.add_argument("--output-names", help="comma-separated output names (default: the "
                                               "genome's metadata, else output_<i>)")
    parser.add_argument("--dpi", type=int, default=130)
    return parser


def _names(text: str | None) -> list[str] | None:
    return text.split(",") if text else None


if __name__ == "__main__":
    sys.exit(main())
