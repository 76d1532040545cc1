"""Ctrl-C in the commands that drive rclpy: held in a deferred region, raised at a safe point."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from graph_helpers import as_at_a_terminal

ROOT = Path(__file__).resolve().parents[1]

# Starting a process with a preexec_fn runs Python's at-fork hooks; a signal that lands
# in one is printed as "Exception ignored" and dropped.  This hook makes it land there.
SIGNAL_IN_AN_AT_FORK_HOOK = """
import os, signal, subprocess
def interrupt_now():
    os.kill(os.getpid(), signal.SIGINT)
    sum(range(1000))   # bytecodes: Python runs its handler here, inside the hook
os.register_at_fork(after_in_parent=interrupt_now)
def start_a_child():
    subprocess.run(["true"], preexec_fn=lambda: None, check=True)
"""


def run_probe(body: str) -> subprocess.CompletedProcess:
    code = SIGNAL_IN_AN_AT_FORK_HOOK + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                          capture_output=True, text=True, timeout=120,
                          preexec_fn=as_at_a_terminal)


def test_without_a_deferred_region_a_ctrl_c_in_an_at_fork_hook_is_lost():
    """The failure the module exists for: evolve went on to its last generation, exit 0."""
    done = run_probe("""
        start_a_child()
        print("went on")
    """)
    assert done.returncode == 0 and "went on" in done.stdout
    assert "Exception ignored" in done.stderr and "KeyboardInterrupt" in done.stderr


def test_a_deferred_region_holds_the_ctrl_c_to_its_next_check():
    done = run_probe("""
        from msg_config import interrupts
        interrupts.install()
        with interrupts.deferred():
            start_a_child()
            print("held")
            try:
                interrupts.check()
            except KeyboardInterrupt:
                print("raised at the check")
            interrupts.check()
            print("raised once")
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["held", "raised", "at", "the", "check", "raised", "once"]
    assert "Exception ignored" not in done.stderr


def test_the_outermost_region_raises_what_no_check_took_and_sigterm_is_a_ctrl_c_too():
    done = run_probe("""
        import signal
        from msg_config import interrupts
        interrupts.install()
        try:
            with interrupts.deferred():
                with interrupts.deferred():
                    os.kill(os.getpid(), signal.SIGTERM)
                    sum(range(1000))
                print("held by the outer region")
        except KeyboardInterrupt:
            print("raised at its end")
        try:
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(1000))
        except KeyboardInterrupt:
            print("outside: at once")
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["held by the outer region", "raised at its end",
                                        "outside: at once"]
