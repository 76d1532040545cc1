"""Run configuration files: ``extends`` chains and what the packaged presets derive."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from evolution_manager.run_config import load_run_config, save_run_config  # noqa: E402
from msg_config.config import ConfigError, flatten  # noqa: E402


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def flat(config) -> dict:
    """Dotted key -> value, so two configs can be diffed key by key."""
    return flatten(config.to_dict())


def differing_keys(a, b) -> set:
    fa, fb = flat(a), flat(b)
    return {key for key in fa if fa[key] != fb[key]}


def test_extends_merges_mappings_and_replaces_lists_and_scalars(tmp_path):
    write(tmp_path / "base.yaml", "seed: 4\nepisode:\n  max_steps: 500\n  fall:\n"
          "    bodies: [torso, head, left_thigh]\nneat:\n  population_size: 30\n")
    child = write(tmp_path / "child.yaml", "extends: base.yaml\nepisode:\n  fall:\n"
                  "    bodies: [torso]\nneat:\n  add_node_rate: 0.1\n")
    config = load_run_config(child)
    assert config.seed == 4
    assert config.episode.max_steps == 500                  # kept from the parent
    assert list(config.episode.fall.bodies) == ["torso"]    # a list replaces whole
    assert config.neat.population_size == 30
    assert config.neat.add_node_rate == 0.1


def test_extends_chains_and_accepts_a_preset_name(tmp_path):
    middle = write(tmp_path / "middle.yaml", "extends: paper_exp1\nrun:\n  generations: 7\n")
    leaf = write(tmp_path / "leaf.yaml", f"extends: {middle.name}\nneat:\n  population_size: 12\n")
    config = load_run_config(leaf)
    assert differing_keys(config, load_run_config("paper_exp1")) == {
        "run.generations", "neat.population_size"}


def test_a_saved_run_config_holds_no_extends_and_loads_back_equal(tmp_path):
    config = load_run_config("walker_flags_long")
    save_run_config(config, tmp_path / "config.yaml")
    assert "extends" not in (tmp_path / "config.yaml").read_text()
    assert load_run_config(tmp_path / "config.yaml") == config


@pytest.mark.parametrize("files, expected", [
    ({"a.yaml": "extends: b.yaml\n", "b.yaml": "extends: a.yaml\n"}, "a.yaml -> b.yaml -> a.yaml"),
    ({"a.yaml": "extends: missing.yaml\n"}, "missing.yaml"),
    ({"a.yaml": "extends: no_such_preset\n"}, "no_such_preset"),
    ({"a.yaml": "extends: [paper_exp1]\n"}, "paper_exp1"),
])
def test_broken_extends_names_the_file_and_the_key(tmp_path, files, expected):
    for name, text in files.items():
        write(tmp_path / name, text)
    with pytest.raises(ConfigError) as info:
        load_run_config(tmp_path / "a.yaml")
    message = str(info.value)
    assert "a.yaml" in message and "extends" in message and expected in message


def test_a_parents_bad_key_is_reported_against_the_child(tmp_path):
    write(tmp_path / "base.yaml", "neat:\n  population_sise: 30\n")
    child = write(tmp_path / "child.yaml", "extends: base.yaml\n")
    with pytest.raises(ConfigError) as info:
        load_run_config(child)
    assert "neat.population_sise" in str(info.value)


@pytest.mark.parametrize("preset, parent, keys", [
    ("paper_exp2", "paper_exp1", {"neat.population_size", "neat.kmeans_species",
                                  "neat.target_species", "run.generations"}),
    ("walker_long", "walker", {"seed", "episode.max_steps", "episode.stalled.enabled",
                               "episode.stalled.min_progress", "fitness.speed_cap",
                               "run.generations"}),
    ("walker_flags", "walker", {"seed", "episode.stalled.enabled",
                                "episode.stalled.min_progress", "inputs.extra"}),
    ("walker_flags_long", "walker_long", {"inputs.extra"}),
    ("walker_worlds", "walker", {"episode.max_steps", "worlds.names", "run.generations"}),
    ("walker_frame", "walker_flags", {"episode.max_steps", "brain.frame"}),
    ("walker_frame_worlds", "walker_frame", {"worlds.names"}),
    ("walker_frame_long", "walker_frame_worlds", {"episode.max_steps", "fitness.speed_cap",
                                                  "run.generations"}),
    ("walker_frame_walk", "walker_frame_long", {"worlds.names", "fitness.flight_weight"}),
    ("walker_frame_realtime", "walker_frame_long", {"worlds.names"}),
    ("walker_frame_soft", "walker_frame_long", {"fitness.penetration_weight"}),
    ("walker_frame_gait", "walker_frame_soft", {"fitness.flight_weight",
                                                "fitness.chatter_weight"}),
    ("walker_frame_gait_realtime", "walker_frame_gait", {"worlds.names", "worlds.draws"}),
    ("walker_frame_phase", "walker_frame", {"brain.phase_steps"}),
    ("walker_frame_phase_gait", "walker_frame_gait_realtime", {"brain.phase_steps"}),
    ("walker_frame_phase_walk", "walker_frame_phase_gait", {"fitness.flight_weight",
                                                            "fitness.flight_measure"}),
    ("walker_frame_phase_walk_latency", "walker_frame_phase_walk", {"worlds.names"}),
    ("walker_frame_phase_speed", "walker_frame_phase_walk", {"fitness.flight_weight",
                                                             "fitness.flight_allowance"}),
])
def test_presets_differ_from_their_parents_only_where_documented(preset, parent, keys):
    assert differing_keys(load_run_config(preset), load_run_config(parent)) == keys


# ------------------------------------------------- bounds and names (issue #13, item 14)

@pytest.mark.parametrize("prefix", ["/w", "w/", "w//x", "9w", "w-x", "w x", "", "ü"])
def test_a_namespace_prefix_that_makes_no_ros_namespace_is_refused(tmp_path, prefix):
    bad = write(tmp_path / "ns.yaml", f"graph:\n  namespace_prefix: {prefix!r}\n")
    with pytest.raises(ConfigError, match="graph.namespace_prefix"):
        load_run_config(bad)


@pytest.mark.parametrize("prefix", ["w", "farm/w", "_pair_", "W2x"])
def test_valid_namespace_prefixes_load(tmp_path, prefix):
    ok = write(tmp_path / "ns.yaml", f"graph:\n  namespace_prefix: {prefix}\n")
    assert load_run_config(ok).graph.namespace_prefix == prefix


@pytest.mark.parametrize("text, key", [
    ("neat:\n  population_size: 100001\n", "neat.population_size"),
    ("run:\n  workers: 257\n", "run.workers"),
])
def test_population_and_workers_have_upper_bounds(tmp_path, text, key):
    with pytest.raises(ConfigError, match=key):
        load_run_config(write(tmp_path / "big.yaml", text))


@pytest.mark.parametrize("name", ["a/b", "..", ".hidden", "-x", "a b", "x" * 129])
def test_run_names_must_be_one_plain_folder_name(tmp_path, name):
    with pytest.raises(ConfigError, match="run.name"):
        load_run_config(write(tmp_path / "n.yaml", f"run:\n  name: {name!r}\n"))
    assert load_run_config(write(tmp_path / "ok.yaml", "run:\n  name: x.jsonl\n")).run.name


def test_config_yaml_is_written_atomically(tmp_path, monkeypatch):
    import msg_config.files as files
    target = write(tmp_path / "config.yaml", "seed: 3\n")

    def crash(*_args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", crash)
    with pytest.raises(OSError):
        save_run_config(load_run_config("quick"), target)
    assert target.read_text() == "seed: 3\n" and list(tmp_path.iterdir()) == [target]
