"""Headless pictures of an episode: a walking-sequence strip PNG and an animated GIF.

    python -m biped_sim.render --controller stand|random|sine --out DIR [--steps N] [--every N]

:func:`render_episode` takes any controller object (``controller(obs) ->
targets``, optional ``reset()``); this module knows only the built-in ones.  A
NEAT genome is rendered by ``ros2 run evolution_manager render --genome FILE``
(``python -m evolution_manager.render``), which drives this same CLI with the
genome's brain.

Frames come from PyBullet's TinyRenderer (no display needed), seen from the
walker's right side, with the camera following the torso's x.  ``shadow=0`` is
passed on every call because the shadow flag sticks across calls and shadows
cost twice the time.  Ground ticks every 0.5 m make forward motion visible.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pybullet as p
from PIL import Image, ImageDraw

from biped_sim.config import EpisodeConfig, InputsConfig, SimConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.skeleton import TICK_SPACING, TICKS
from msg_config.files import write_text_atomic
from msg_config.interface import JOINT_NAMES


# ------------------------------------------------------------------ controllers

class StandController:
    """Holds the standing pose."""

    def __init__(self, runner: EpisodeRunner):
        self.targets = runner.standing_pose.copy()

    def __call__(self, obs):
        return self.targets


class RandomController:
    """Uniform random targets within the joint limits, a new set every ``hold`` steps."""

    def __init__(self, runner: EpisodeRunner, seed: int = 0, hold: int = 15):
        self.lower, self.upper = runner.joint_lower, runner.joint_upper
        self.seed, self.hold = seed, hold
        self.reset()

    def reset(self):
        self.rng = np.random.default_rng(self.seed)
        self.targets = None

    def __call__(self, obs):
        if self.targets is None or obs.step % self.hold == 0:
            self.targets = self.rng.uniform(self.lower, self.upper)
        return self.targets


class SineController:
    """A crude open-loop gait: hips and shoulders swing in antiphase, knees fold in swing."""

    def __init__(self, runner: EpisodeRunner, frequency: float = 0.8, amplitude_deg: float = 25.0):
        self.lower, self.upper = runner.joint_lower, runner.joint_upper
        self.base = runner.standing_pose.copy()
        self.dt = runner.control_dt
        self.omega = 2 * math.pi * frequency
        self.amp = math.radians(amplitude_deg)
        self.index = {name: i for i, name in enumerate(JOINT_NAMES)}

    def __call__(self, obs):
        phase = self.omega * obs.step * self.dt
        t = self.base.copy()
        for side, shift in (("left", 0.0), ("right", math.pi)):
            s = math.sin(phase + shift)
            t[self.index[f"{side}_hip"]] += self.amp * s
            t[self.index[f"{side}_knee"]] += self.amp * max(0.0, math.cos(phase + shift)) * 1.5
            t[self.index[f"{side}_shoulder"]] -= 0.6 * self.amp * s
            t[self.index[f"{side}_elbow"]] += math.radians(20)
        return np.clip(t, self.lower, self.upper)


def make_controller(name: str, runner: EpisodeRunner, seed: int = 0):
    """Build a built-in controller by name: stand, random or sine."""
    controllers = {"stand": StandController, "random": lambda r: RandomController(r, seed),
                   "sine": SineController}
    return controllers[name](runner)


# ------------------------------------------------------------------ rendering

class Camera:
    """Side view from -y (the walker's right) that follows the torso's x."""

    def __init__(self, runner: EpisodeRunner, width=320, height=240, distance=3.6, fov=45.0):
        self.runner, self.width, self.height, self.distance = runner, width, height, distance
        self.client = runner.skeleton.client
        self.projection = p.computeProjectionMatrixFOV(fov, width / height, 0.1, 50.0,
                                                       physicsClientId=self.client)
        self.ticks = runner.skeleton.ticks

    def frame(self, obs) -> Image.Image:
        x = float(obs.body_positions[0, 0])
        start = (math.floor(x / TICK_SPACING) - TICKS // 2) * TICK_SPACING
        p.resetBasePositionAndOrientation(self.ticks, [start, 0, 0], [0, 0, 0, 1],
                                          physicsClientId=self.client)
        view = p.computeViewMatrix([x, -self.distance, 0.95], [x, 0, 0.95], [0, 0, 1],
                                   physicsClientId=self.client)
        _, _, rgba, _, _ = p.getCameraImage(self.width, self.height, view, self.projection,
                                            shadow=0, renderer=p.ER_TINY_RENDERER,
                                            physicsClientId=self.client)
        pixels = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        image = Image.fromarray(pixels[:, :, :3].copy())
        ImageDraw.Draw(image).text((4, 4), f"t={obs.time:5.2f}s  x={x:+.2f}m", fill=(0, 0, 0))
        return image


def strip_image(frames: list[Image.Image], count: int = 8) -> Image.Image:
    """``count`` frames evenly spread over the episode, side by side."""
    picks = [frames[i]
             for i in np.linspace(0, len(frames) - 1, min(count, len(frames))).astype(int)]
    w, h = picks[0].size
    strip = Image.new("RGB", (w * len(picks), h), "white")
    for i, frame in enumerate(picks):
        strip.paste(frame, (i * w, 0))
    return strip


def render_episode(runner: EpisodeRunner, controller, out_dir, every: int = 6,
                   max_steps: int | None = None, width: int = 320, height: int = 240,
                   strip_frames: int = 8, name: str = "walk") -> dict:
    """Run one episode, capturing a frame every ``every`` control steps.

    Writes ``<name>.png`` (strip), ``<name>.gif`` (real-time animation) and
    ``<name>.json`` (the EpisodeResult); returns their paths by kind.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    camera = Camera(runner, width, height)
    obs = runner.reset()
    if callable(getattr(controller, "reset", None)):
        controller.reset()
    frames = [camera.frame(obs)]
    while not runner.done and (max_steps is None or runner.step_count < max_steps):
        obs = runner.step(controller(obs))
        if runner.step_count % every == 0 or runner.done:
            frames.append(camera.frame(obs))
    paths = {"strip": out / f"{name}.png", "gif": out / f"{name}.gif",
             "summary": out / f"{name}.json"}
    strip_image(frames, strip_frames).save(paths["strip"])
    frames[0].save(paths["gif"], save_all=True, append_images=frames[1:], loop=0,
                   duration=max(20, int(round(1000 * every * runner.control_dt))))
    summary = runner.result().to_dict() | {"finished": runner.done, "frames": len(frames)}
    write_text_atomic(paths["summary"], json.dumps(summary, indent=2) + "\n")
    return paths


# ------------------------------------------------------------------ CLI

GENOME_ELSEWHERE = ("biped_sim's render knows no brains: render a genome with "
                    "`ros2 run evolution_manager render --genome FILE` "
                    "(python -m evolution_manager.render)")


def build_parser(prog: str = "render") -> argparse.ArgumentParser:
    """Build the render CLI's options (evolution_manager.render reuses them for genomes)."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=("stand", "random", "sine"), default="stand")
    parser.add_argument("--genome", default=None,
                        help="NEAT genome JSON with its output_map (overrides --controller; "
                             "evolution_manager.render only)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--steps", type=int, default=600, help="control steps at most")
    parser.add_argument("--every", type=int, default=6, help="a frame every N control steps")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random controller")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--no-termination", action="store_true",
                        help="switch the early-termination rules off (see the whole motion)")
    return parser


def run_cli(args, controller_factory=None, inputs: InputsConfig | None = None,
            sim: SimConfig | None = None, episode: EpisodeConfig | None = None) -> int:
    """Render one episode as the parsed ``args`` say and print where the pictures went.

    ``controller_factory(runner)`` gives the controller (default: ``--controller``);
    ``inputs`` configures the sensors the controller expects; ``sim`` and ``episode``
    are the physics and the rules to run (default: the library's), ``--steps`` caps
    the episode and ``--no-termination`` switches its rules off.
    """
    episode = dataclasses.replace(episode or EpisodeConfig(), max_steps=args.steps)
    if args.no_termination:
        episode = episode.only_rules()
    factory = controller_factory or (lambda r: make_controller(args.controller, r, args.seed))
    inputs = inputs or InputsConfig()
    with EpisodeRunner(sim=sim or SimConfig(), episode=episode, inputs=inputs) as runner:
        paths = render_episode(runner, factory(runner), args.out, every=args.every,
                               width=args.width, height=args.height)
        result = runner.result()
    print(f"{result.reason} after {result.steps} steps, fitness {result.fitness:.4f}")
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def main(argv=None) -> int:
    """Render a built-in controller's episode (``python -m biped_sim.render``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.genome:
        parser.error(GENOME_ELSEWHERE)
    return run_cli(args)


if __name__ == "__main__":
    raise SystemExit(main())
