"""Ctrl-C for the commands that drive rclpy (evolve, deploy): raised where it is safe, never lost.

Python raises KeyboardInterrupt at whatever bytecode the main thread runs when
SIGINT lands.  In a process that spins rclpy and spawns node processes, that
may be code where an exception cannot travel.  Measured in 180 Ctrl-Cs of a
small graph evolution (six went wrong, ``benchmarks/ctrl_c.py``):

- inside rclpy's pybind11 code converting a service response: a SystemError
  ("returned a result with an exception set") or "Unable to convert call
  argument", and Ctrl-C read as a failed evaluation (exit 1);
- inside an at-fork hook that ``subprocess`` runs while it starts a pair (its
  ``preexec_fn``): Python prints "Exception ignored" and drops the interrupt,
  and the run went on to its last generation and exited 0;
- inside the import of rclpy's C extension: "ImportError: initialization failed".

So a command calls :func:`install` once, in its main thread.  Outside a
:func:`deferred` region, SIGINT (and SIGTERM) raise KeyboardInterrupt at once,
as before.  Inside one, the signal is only noted, and raised at the region's
next :func:`check` (a polling loop's safe point) or when the outermost region
ends.  Without :func:`install` (a library user, a test) nothing changes.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager

_depth = 0          # how many deferred() regions the main thread is in
_pending = False    # a signal came in a region and has not been raised yet


def _on_signal(_signum, _frame) -> None:
    global _pending
    if _depth:
        _pending = True
        return
    raise KeyboardInterrupt


def install(signals=(signal.SIGINT, signal.SIGTERM)) -> None:
    """Make ``signals`` a KeyboardInterrupt that waits for the end of a deferred region."""
    for signum in signals:
        signal.signal(signum, _on_signal)


@contextmanager
def deferred():
    """Hold a Ctrl-C that lands in the block until :func:`check` or the block's end."""
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
    if _depth == 0:
        check()


def check() -> None:
    """Raise the KeyboardInterrupt a deferred region has held, if any."""
    global _pending
    if _pending:
        _pending = False
        raise KeyboardInterrupt
