"""Headless pictures: strip PNG and GIF, the CLI, and rendering leaving the physics alone."""

import json

import pytest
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


def hand_genome(output_map=None) -> dict:
    """Two inputs, eleven outputs, one link each; ``output_map`` stored when given."""
    nodes = ([{"id": 0, "type": "input"}, {"id": 1, "type": "input"}, {"id": 2, "type": "bias"}]
             + [{"id": 3 + i, "type": "output"} for i in range(11)])
    connections = [{"innovation": i + 1, "in": i % 3, "out": 3 + i, "weight": 0.2,
                    "enabled": True} for i in range(11)]
    genome = {"format": "neat-genome", "version": 1, "key": 1, "fitness": None,
              "num_inputs": 2, "num_outputs": 11,
              "activation": {"function": "steepened_sigmoid", "slope": 4.9},
              "nodes": nodes, "connections": connections,
              "metadata": {"input_names": ["left_foot", "right_foot"]}}
    if output_map is not None:
        genome["output_map"] = output_map
    return genome


def widened(margin: float) -> dict:
    from evolution_manager.run_config import RunConfig, output_map_for, override
    return output_map_for(override(RunConfig(), **{"brain.output_margin": margin})).to_dict()


def test_a_genome_renders_with_exactly_the_map_stored_in_it(tmp_path):
    from evolution_manager.render import genome_controller, main as render_main
    from neat_brain.controller import BrainController, OutputMap
    from neat_brain.genome import genome_from_dict
    stored = widened(0.02)       # the paper presets' margin, not the library's old 0.05
    path = tmp_path / "genome.json"
    path.write_text(json.dumps(hand_genome(stored)))
    assert genome_controller(path)[0].output_map.to_dict() == stored
    out = tmp_path / "genome"
    assert render_main(["--genome", str(path), "--out", str(out), "--steps", "30",
                        "--no-termination", "--width", "64", "--height", "48"]) == 0
    rendered = json.loads((out / "walk.json").read_text())

    def episode(output_map):
        brain = BrainController(genome_from_dict(hand_genome()), OutputMap.from_dict(output_map))
        with EpisodeRunner(episode=EpisodeConfig(max_steps=30).only_rules()) as runner:
            return runner.run(brain).to_dict()
    assert {k: rendered[k] for k in episode(stored)} == episode(stored)
    assert episode(widened(0.05)) != episode(stored)   # another map is another motion


def test_a_genome_renders_in_the_physics_and_rules_it_records(tmp_path):
    # walker_frame seed 2's first 20 s champion fell after 105 steps when rendered with
    # the library's rules instead of its own (feet-only fall rule): another motion
    from evolution_manager.biped_task import controller_for, make_runner, recorded_settings
    from evolution_manager.render import main as render_main
    from evolution_manager.run_config import load_run_config, override
    from neat_brain.genome import genome_from_dict
    config = override(load_run_config("physics_v1"), **{"episode.max_steps": 30,
                                                        "episode.fall.bodies": ["head"]})
    data = hand_genome(widened(0.02))
    data["metadata"]["sim_settings"] = config.to_dict()
    path = tmp_path / "genome.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    assert render_main(["--genome", str(path), "--out", str(out), "--steps", "30",
                        "--width", "64", "--height", "48"]) == 0
    rendered = json.loads((out / "walk.json").read_text())
    genome = genome_from_dict(data)
    assert recorded_settings(genome).sim.physics_hz == 240

    def episode(run_config):
        runner = make_runner(run_config)
        try:
            return runner.run(controller_for(genome, run_config)).to_dict()
        finally:
            runner.close()
    assert {k: rendered[k] for k in episode(config)} == episode(config)
    library = override(load_run_config("paper_exp1"), **{"episode.max_steps": 30})
    assert episode(library) != episode(config)    # v2 physics: another motion


def test_a_genome_without_its_map_is_refused(tmp_path, capsys):
    from evolution_manager.render import main as render_main
    path = tmp_path / "bare.json"
    path.write_text(json.dumps(hand_genome()))
    with pytest.raises(SystemExit) as refused:
        render_main(["--genome", str(path), "--out", str(tmp_path / "out")])
    assert refused.value.code == 2
    assert "no output_map" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_biped_sim_render_points_genomes_to_the_manager(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(["--genome", str(tmp_path / "g.json"), "--out", str(tmp_path)])
    assert refused.value.code == 2
    assert "evolution_manager.render" in capsys.readouterr().err
