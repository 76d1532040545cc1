"""Headless pictures: strip PNG and GIF, the CLI, and rendering leaving the physics alone."""

import json

from PIL import Image

from biped_sim.config import EpisodeConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.render import SineController, main, render_episode


def test_render_episode_writes_strip_gif_and_summary(tmp_path):
    with EpisodeRunner(episode=EpisodeConfig(max_steps=40).only_rules()) as runner:
        plain = runner.run(SineController(runner))
        paths = render_episode(runner, SineController(runner), tmp_path, every=10, width=80,
                               height=60, strip_frames=4)
        rendered = runner.result()
    assert rendered == plain   # the camera and its ground ticks never touch the physics
    strip = Image.open(paths["strip"])
    assert strip.size == (4 * 80, 60)
    gif = Image.open(paths["gif"])
    assert gif.n_frames == 5   # steps 0, 10, 20, 30, 40
    summary = json.loads(paths["summary"].read_text())
    assert summary["steps"] == 40 and summary["frames"] == 5


def test_cli_renders_each_builtin_controller(tmp_path, capsys):
    for name in ("stand", "random", "sine"):
        out = tmp_path / name
        assert main(["--controller", name, "--out", str(out), "--steps", "12", "--every", "6",
                     "--width", "64", "--height", "48"]) == 0
        assert (out / "walk.png").is_file() and (out / "walk.gif").is_file()
    assert "fitness" in capsys.readouterr().out


def test_cli_drives_a_genome_when_neat_brain_is_there(tmp_path):
    import pytest
    pytest.importorskip("neat_brain.controller")
    nodes = ([{"id": 0, "type": "input"}, {"id": 1, "type": "input"}, {"id": 2, "type": "bias"}]
             + [{"id": 3 + i, "type": "output"} for i in range(11)])
    connections = [{"innovation": i + 1, "in": i % 3, "out": 3 + i, "weight": 0.2,
                    "enabled": True} for i in range(11)]
    genome = {"format": "neat-genome", "version": 1, "key": 1, "fitness": None,
              "num_inputs": 2, "num_outputs": 11,
              "activation": {"function": "steepened_sigmoid", "slope": 4.9},
              "nodes": nodes, "connections": connections,
              "metadata": {"input_names": ["left_foot", "right_foot"]}}
    path = tmp_path / "genome.json"
    path.write_text(json.dumps(genome))
    out = tmp_path / "genome"
    assert main(["--genome", str(path), "--out", str(out), "--steps", "12", "--width", "64",
                 "--height", "48"]) == 0
    assert json.loads((out / "walk.json").read_text())["reason"]
