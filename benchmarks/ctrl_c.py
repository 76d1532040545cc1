"""How often a Ctrl-C of a graph evolution ends as a Ctrl-C: exit 130, nothing else.

    python benchmarks/ctrl_c.py [--runs 80] [--seed 1] [--domain 203]

Starts a small graph evolution (``evolve``, 2 spawned pairs, population 12,
episodes of 240 steps, 200 generations) ``--runs`` times and sends it SIGINT
at a random moment: after its 1st to 4th checkpoint, plus 0-0.5 s, so some
land while the pairs start and most while genomes are scored.  Prints one line
per run (exit code, seconds from the signal to the exit) and, at the end, how
many did not exit 130 and what they printed last.  A Ctrl-C that is lost
shows as exit 0 after the run's last generation (about 45 s later); one that
lands in rclpy's code used to show as exit 1, "evaluation failed"
(``msg_config.interrupts`` says what it does about both).

Measured 2026-12-25 on the 2-core VM beside two evolutions: before
``msg_config.interrupts``, 3 of 80 and 3 of 100 (the previous commit, from a
git worktree, side by side with the next line); with it, 0 of 100, twice.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def as_at_a_terminal() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)   # a background job inherits it ignored


def one_run(rng: random.Random, domain: str) -> tuple[int, float, str]:
    """One evolution stopped by SIGINT: (exit code, seconds to exit, its output)."""
    out = Path(tempfile.mkdtemp(prefix="ctrl_c_"))
    env = dict(os.environ, ROS_DOMAIN_ID=domain, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "evolution_manager.evolve", "--output-dir", str(out),
           "--population", "12", "--max-steps", "240", "--workers", "2", "--no-render",
           "--quiet", "--generations", "200", "--name", "stopped"]
    try:
        proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, preexec_fn=as_at_a_terminal)
        checkpoints = out / "stopped" / "checkpoints"
        wanted = rng.randint(1, 4)
        while not (checkpoints.exists()
                   and sum(p.suffix == ".json" for p in checkpoints.iterdir()) >= wanted):
            if proc.poll() is not None:
                break
            time.sleep(0.01)
        time.sleep(rng.random() * 0.5)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        output, _ = proc.communicate(timeout=300)
        return proc.returncode, time.monotonic() - sent, output
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=80)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--domain", default="203", help="ROS_DOMAIN_ID of the runs")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    wrong = []
    for index in range(args.runs):
        code, seconds, output = one_run(rng, args.domain)
        print(f"run {index:3d}: exit {code} after {seconds:.1f} s", flush=True)
        if code != 130:
            wrong.append((index, code, output))
    print(f"\n{len(wrong)} of {args.runs} Ctrl-Cs did not end with exit 130")
    for index, code, output in wrong:
        print(f"--- run {index}, exit {code}, its last lines:")
        print("\n".join(output.splitlines()[-8:]))


if __name__ == "__main__":
    main()
