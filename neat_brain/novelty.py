"""Novelty search: reward being different, not only being good (Lehman & Stanley 2011).

A task reports each genome's *behaviour* (``EvalResult.info["behaviour"]``: a list
of floats, the same length for every genome; the task decides what it holds).
A genome's novelty is the mean Euclidean distance from its behaviour to its
``novelty_neighbours`` nearest neighbours among this generation's behaviours and
an archive of past ones (Lehman & Stanley 2011, eq. 1; k = 15 in their biped).

The archive (Lehman & Stanley 2008, section 4): a genome whose novelty exceeds
the threshold rho_min joins it.  rho_min rises by 20 % in a generation that adds
more than ``novelty_archive_raise_above`` genomes and falls by 5 % after
``novelty_archive_patience`` generations that added none, so the archive grows at
a steady pace whatever the scale of the behaviours.

What reproduction ranks by (``NeatConfig.selection``):

- ``fitness``: the task's fitness (NEAT).
- ``novelty``: novelty alone (Lehman & Stanley's novelty search).
- ``blend``: (1 - w) * fitness' + w * novelty', each scaled to [0, 1] over the
  generation (min-max), w = ``novelty_weight`` (Cuccu & Gomez 2011, "When novelty
  is not enough").

The fitness stays the task's everywhere else (statistics, the best genome,
champions, a run's goal): only selection changes.  Determinism: distances are
summed coordinate by coordinate with elementwise float operations (correctly
rounded on every CPU, no BLAS reduction), neighbours are sorted, means are
``math.fsum``, and genomes join the archive in population order.
"""

from __future__ import annotations

import math

import numpy as np

SELECTIONS = ("fitness", "novelty", "blend")
RAISE_FACTOR = 1.2     # Lehman & Stanley 2008: rho_min up 20 % after too many additions
LOWER_FACTOR = 0.95    # ... and down 5 % after a while with none
MAX_ARCHIVE = 100_000  # a checkpoint's archive is refused beyond this (hostile files)
MAX_BEHAVIOUR = 100_000


class BehaviourError(ValueError):
    """A result without a usable behaviour while selection needs one."""


def behaviours_of(results) -> list[list[float] | None]:
    """Each result's ``info["behaviour"]`` as floats, None where it has none.

    A result without one (a genome the task refused to run) gets novelty 0 and never
    joins the archive.  Behaviours of different lengths, non-finite values, or no
    behaviour at all in the generation are a task's bug: BehaviourError.
    """
    behaviours: list[list[float] | None] = []
    length = None
    for index, result in enumerate(results):
        raw = result.info.get("behaviour")
        if raw is None:
            behaviours.append(None)
            continue
        values = [float(v) for v in raw]
        if not values or not all(math.isfinite(v) for v in values):
            raise BehaviourError(f"result {index}: behaviour is empty or holds a non-finite "
                                 "value")
        if length is not None and len(values) != length:
            raise BehaviourError(f"result {index}: behaviour of {len(values)} values, the "
                                 f"others' {length}")
        length = len(values)
        behaviours.append(values)
    if length is None:
        raise BehaviourError("novelty needs info['behaviour'] (a list of floats) from the "
                             "evaluator: no result of this generation has one")
    return behaviours


def distances(behaviours: list[list[float]], reference: list[list[float]]) -> np.ndarray:
    """(len(behaviours), len(reference)) Euclidean distances, the same bits on any CPU."""
    rows = np.asarray(behaviours, dtype=np.float64)
    refs = np.asarray(reference, dtype=np.float64)
    total = np.zeros((len(rows), len(refs)))
    for column in range(rows.shape[1]):   # a fixed order of correctly rounded operations
        diff = rows[:, column, None] - refs[None, :, column]
        total += diff * diff
    return np.sqrt(total)


class NoveltyArchive:
    """Past behaviours worth remembering, and the threshold rho_min for joining them."""

    def __init__(self, threshold: float, behaviours: list[list[float]] | None = None,
                 generations_without_addition: int = 0):
        self.threshold = float(threshold)
        self.behaviours: list[list[float]] = list(behaviours or [])
        self.generations_without_addition = int(generations_without_addition)

    def novelty(self, behaviours: list[list[float] | None], neighbours: int) -> list[float]:
        """Mean distance of each behaviour to its nearest others (generation + archive).

        None (no behaviour) scores 0.0 and is nobody's neighbour.
        """
        present = [b for b in behaviours if b is not None]
        if self.behaviours and len(self.behaviours[0]) != len(present[0]):
            raise BehaviourError(f"behaviours of {len(present[0])} values, the archive's "
                                 f"{len(self.behaviours[0])}")
        table = distances(present, present + self.behaviours)
        scores, row = [], 0
        for behaviour in behaviours:
            if behaviour is None:
                scores.append(0.0)
                continue
            others = np.sort(np.delete(table[row], row))[:neighbours]   # not itself
            scores.append(math.fsum(others.tolist()) / len(others) if len(others) else 0.0)
            row += 1
        return scores

    def update(self, behaviours: list[list[float] | None], novelty: list[float],
               config) -> int:
        """Archive the behaviours more novel than rho_min, then adjust it; returns how many."""
        added = [b for b, score in zip(behaviours, novelty)
                 if b is not None and score > self.threshold]
        self.behaviours.extend(added)
        if len(added) > config.novelty_archive_raise_above:
            self.threshold *= RAISE_FACTOR
        if added:
            self.generations_without_addition = 0
        else:
            self.generations_without_addition += 1
            if self.generations_without_addition >= config.novelty_archive_patience:
                self.threshold *= LOWER_FACTOR
                self.generations_without_addition = 0
        return len(added)

    def to_dict(self) -> dict:
        return {"threshold": self.threshold, "behaviours": self.behaviours,
                "generations_without_addition": self.generations_without_addition}

    @classmethod
    def from_dict(cls, data, source: str) -> "NoveltyArchive":
        """Rebuild from :meth:`to_dict`'s form; ValueError (naming ``source``) if it is not."""
        def bad(problem: str):
            return ValueError(f"{source}: invalid novelty archive: {problem}")
        if not isinstance(data, dict):
            raise bad("not a JSON object")
        threshold = data.get("threshold")
        if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or \
                not math.isfinite(threshold) or threshold <= 0:
            raise bad(f"'threshold' must be a finite number > 0, got {threshold!r:.80}")
        stale = data.get("generations_without_addition")
        if isinstance(stale, bool) or not isinstance(stale, int) or stale < 0:
            raise bad(f"'generations_without_addition' must be an integer >= 0, got "
                      f"{stale!r:.80}")
        behaviours = data.get("behaviours")
        if not isinstance(behaviours, list) or len(behaviours) > MAX_ARCHIVE:
            raise bad(f"'behaviours' must be a list of at most {MAX_ARCHIVE} behaviours")
        for index, behaviour in enumerate(behaviours):
            if not isinstance(behaviour, list) or not 0 < len(behaviour) <= MAX_BEHAVIOUR \
                    or len(behaviour) != len(behaviours[0]) or not all(
                        not isinstance(v, bool) and isinstance(v, (int, float))
                        and math.isfinite(v) for v in behaviour):
                raise bad(f"behaviours[{index}] is not a list of finite numbers as long as "
                          f"behaviours[0]")
        return cls(threshold, [[float(v) for v in b] for b in behaviours], stale)


def min_max(values: list[float]) -> list[float]:
    """Scale to [0, 1] over the list (all 0.0 when every value is the same)."""
    low, high = min(values), max(values)
    if high <= low:
        return [0.0] * len(values)
    return [(v - low) / (high - low) for v in values]


def selection_scores(config, fitness: list[float], novelty: list[float]) -> list[float]:
    """Give what reproduction ranks by under ``config.selection`` (novelty or blend)."""
    if config.selection == "novelty":
        return list(novelty)
    weight = config.novelty_weight
    return [(1.0 - weight) * f + weight * n
            for f, n in zip(min_max(fitness), min_max(novelty))]
