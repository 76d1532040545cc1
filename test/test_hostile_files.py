"""Hostile and broken input files are refused with one clear error, never a crash (issue #13).

Config YAML (duplicate keys, alias bombs, deep nesting, non-UTF-8, huge files,
huge values in messages), genome files (declared sizes, node and connection
caps, file size, deep nesting) and checkpoint fields out of range.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from evolution_manager.run_config import load_run_config
from msg_config import config as msg_config
from msg_config.config import ConfigError, load_yaml_file
from neat_brain import genome as genome_module
from neat_brain.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from neat_brain.config import NeatConfig
from neat_brain.genome import (GenomeFormatError, fully_connected, genome_to_dict, load_genome,
                               parse_json, save_genome)
from neat_brain.population import Population

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("biped_sim", "neat_brain", "evolution_manager", "msg_config")


# ------------------------------------------------------------------- YAML (items 6, 9)

def test_duplicate_yaml_key_is_refused_with_file_key_and_line(tmp_path):
    bad = tmp_path / "dup.yaml"
    bad.write_text("neat:\n  population_size: 30\nrun:\n  generations: 3\n"
                   "neat:\n  population_size: 40\n")
    with pytest.raises(ConfigError) as err:
        load_run_config(bad)
    message = str(err.value)
    assert "dup.yaml" in message and "'neat'" in message and "line 5" in message
    assert "line 1" in message                       # where the first one is
    bad.write_text("run: {generations: 2, generations: 3}\n")   # nested and flow style too
    with pytest.raises(ConfigError, match="generations.*line 1"):
        load_yaml_file(bad)


def test_yaml_alias_bomb_is_refused_at_once(tmp_path):
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for level in "bcdefghi":
        prev = chr(ord(level) - 1)
        lines.append(f"{level}: &{level} [" + ", ".join([f"*{prev}"] * 9) + "]")
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(lines) + "\n")
    started = time.monotonic()
    with pytest.raises(ConfigError) as err:
        load_yaml_file(bomb)
    assert time.monotonic() - started < 5.0
    assert "bomb.yaml" in str(err.value) and "aliases" in str(err.value)
    assert len(str(err.value)) < 300
    # An alias that expands to little is an ordinary YAML file.
    bomb.write_text("a: &shared {b: 1, c: [1, 2]}\nd: *shared\n")
    assert load_yaml_file(bomb)["d"] == {"b": 1, "c": [1, 2]}
    # Aliases nested in aliases count their expanded depth.
    chain = ["l0: &l0 [1]"] + [f"l{i}: &l{i} [*l{i - 1}]" for i in range(1, 40)]
    bomb.write_text("\n".join(chain) + "\n")
    with pytest.raises(ConfigError, match="levels of nesting once aliases are expanded"):
        load_yaml_file(bomb)


def test_deep_yaml_nesting_is_refused_with_the_file_name(tmp_path):
    for depth in (msg_config.MAX_YAML_DEPTH + 5, 50_000):
        deep = tmp_path / "deep.yaml"
        deep.write_text("a: " + "[" * depth + "]" * depth + "\n")
        with pytest.raises(ConfigError, match=r"deep\.yaml.*levels of nesting"):
            load_yaml_file(deep)


def test_non_utf8_yaml_names_the_file(tmp_path):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("run:\n  name: caf\u00e9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1\.yaml.*UTF-8"):
        load_yaml_file(bad)


def test_huge_yaml_file_is_refused_before_parsing(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("seed: 1\n" + "#" * msg_config.MAX_YAML_BYTES + "\n")
    with pytest.raises(ConfigError, match=r"big\.yaml.*at most"):
        load_yaml_file(big)


def test_empty_yaml_file_is_an_error_not_the_defaults(tmp_path):
    for text in ("", "# only a comment\n"):
        empty = tmp_path / "config.yaml"
        empty.write_text(text)
        with pytest.raises(ConfigError, match=r"config\.yaml.*empty file"):
            load_run_config(empty)
    (tmp_path / "defaults.yaml").write_text("{}\n")     # the way to say "all defaults"
    assert load_run_config(tmp_path / "defaults.yaml").seed == 1


def test_long_values_are_shortened_in_error_messages(tmp_path):
    bad = tmp_path / "long.yaml"
    bad.write_text("seed: " + "x" * 100_000 + "\n")
    with pytest.raises(ConfigError) as err:
        load_run_config(bad)
    assert len(str(err.value)) < 400 and "..." in str(err.value)


def test_every_yaml_load_goes_through_load_yaml_file():
    loader = ROOT / "msg_config" / "config.py"
    offenders = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text()
            if path != loader and re.search(r"yaml\.(safe_load|load|full_load|unsafe_load)\(",
                                            text):
                offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, f"YAML loaded outside msg_config.config.load_yaml_file: {offenders}"


def test_presets_still_load():
    for preset in sorted((ROOT / "evolution_manager" / "config").glob("*.yaml")):
        load_run_config(preset)


# ---------------------------------------------------------------------- genomes (item 8)

def _genome_file(tmp_path, **changes) -> Path:
    data = genome_to_dict(fully_connected(1, 2, 11, lambda a, b: 0.5))
    data.update(changes)
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    return path


def test_tiny_file_declaring_a_huge_node_count_is_refused_fast(tmp_path):
    hostile = tmp_path / "huge.json"
    hostile.write_text(json.dumps({
        "format": "neat-genome", "version": 1, "key": 0, "num_inputs": 10**12,
        "num_outputs": 11, "activation": {"function": "steepened_sigmoid", "slope": 4.9},
        "nodes": [], "connections": []}))
    assert hostile.stat().st_size < 300
    started = time.monotonic()
    with pytest.raises(GenomeFormatError, match="num_inputs"):
        load_genome(hostile)
    assert time.monotonic() - started < 1.0
    hostile.write_text(hostile.read_text().replace(str(10**12), "9000").replace(
        '"num_outputs": 11', '"num_outputs": 9000'))
    with pytest.raises(GenomeFormatError, match="cap"):
        load_genome(hostile)


def test_node_and_connection_caps(tmp_path, monkeypatch):
    monkeypatch.setattr(genome_module, "MAX_CONNECTIONS", 10)
    with pytest.raises(GenomeFormatError, match="33 connection genes, more than the cap of 10"):
        load_genome(_genome_file(tmp_path))
    monkeypatch.setattr(genome_module, "MAX_CONNECTIONS", 10**5)
    nodes = genome_to_dict(fully_connected(1, 2, 11, lambda a, b: 0.5))["nodes"]
    nodes += [{"id": 14 + k, "type": "hidden"} for k in range(genome_module.MAX_NODES)]
    with pytest.raises(GenomeFormatError, match="node genes, more than the cap"):
        load_genome(_genome_file(tmp_path, nodes=nodes))
    with pytest.raises(GenomeFormatError, match="'id' must be <="):
        load_genome(_genome_file(tmp_path, nodes=nodes[:14] + [{"id": 2**40, "type": "hidden"}]))


def test_genome_file_over_the_size_cap_is_refused_unread(tmp_path, monkeypatch):
    path = _genome_file(tmp_path)
    monkeypatch.setattr(genome_module, "MAX_GENOME_BYTES", path.stat().st_size - 1)
    with pytest.raises(GenomeFormatError, match="larger than"):
        load_genome(path)
    with pytest.raises(GenomeFormatError, match="more than"):     # the same cap as text
        parse_json(path.read_text() + " " * genome_module.MAX_GENOME_BYTES, "genome_json")


def test_deeply_nested_genome_json_is_refused(tmp_path):
    for depth in (genome_module.MAX_JSON_DEPTH + 1, 100_000):
        nested = "[" * depth + "]" * depth
        path = tmp_path / "deep.json"
        data = json.dumps(genome_to_dict(fully_connected(1, 2, 11, lambda a, b: 0.5)))
        path.write_text(data[:-1] + f', "metadata": {{"x": {nested}}}}}')
        with pytest.raises(GenomeFormatError, match="nested deeper"):
            load_genome(path)
    # brackets inside strings are text, not nesting
    path.write_text(json.dumps({**genome_to_dict(fully_connected(1, 2, 11, lambda a, b: 0.5)),
                                "metadata": {"note": "[" * 500 + '\\"{'}}))
    assert load_genome(path).metadata["note"].startswith("[[[")


def test_non_utf8_genome_is_refused_with_its_name(tmp_path):
    path = tmp_path / "bin.json"
    path.write_bytes(b'{"format": "\xff"}')
    with pytest.raises(GenomeFormatError, match=r"bin\.json.*UTF-8"):
        load_genome(path)


def test_saved_genomes_still_load(tmp_path):
    genome = fully_connected(3, 2, 11, lambda a, b: a - b / 7)
    assert load_genome(save_genome(tmp_path / "ok.json", genome)).same_genes(genome)


# ------------------------------------------------------------------ checkpoints (item 5)

@pytest.fixture(scope="module")
def checkpoint_data(tmp_path_factory):
    population = Population(NeatConfig(population_size=10), 2, 11, seed=3)
    path = save_checkpoint(tmp_path_factory.mktemp("ck") / "gen-0000.json", population)
    return json.loads(path.read_text())


def _broken(data: dict, change) -> dict:
    data = json.loads(json.dumps(data))
    change(data)
    return data


BROKEN = {
    "negative generation": lambda d: d.update(generation=-5),
    "generation string": lambda d: d.update(generation="5"),
    "negative seed": lambda d: d.update(seed=-1),
    "no genomes": lambda d: d.update(genomes=[]),
    "genome of other inputs": lambda d: d["genomes"][0].update(num_inputs=3),
    "negative evaluations": lambda d: d.update(total_evaluations=-1),
    "stall in the future": lambda d: d["stall"].update(last_improved=7),
    "negative member": lambda d: d["species_set"]["species"][0]["members"].append(-1),
    "member past the end": lambda d: d["species_set"]["species"][0]["members"].append(10),
    "member twice": lambda d: d["species_set"]["species"][0]["members"].append(
        d["species_set"]["species"][0]["members"][0]),
    "species from the future": lambda d: d["species_set"]["species"][0].update(created=4),
    "zero threshold": lambda d: d["species_set"].update(threshold=0),
    "node ids below the io nodes": lambda d: d["innovation"].update(next_node_id=3),
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_out_of_range_checkpoint_fields_are_refused(checkpoint_data, tmp_path, name):
    path = tmp_path / "gen-0000.json"
    path.write_text(json.dumps(_broken(checkpoint_data, BROKEN[name])))
    with pytest.raises(CheckpointError, match="gen-0000.json"):
        load_checkpoint(path)


def test_checkpoint_generation_must_match_its_file_name(checkpoint_data, tmp_path):
    path = tmp_path / "gen-0005.json"
    path.write_text(json.dumps(_broken(checkpoint_data, lambda d: d.update(generation=999))))
    with pytest.raises(CheckpointError, match="not the 5 of its name"):
        load_checkpoint(path)


def test_valid_checkpoint_still_loads(checkpoint_data, tmp_path):
    path = tmp_path / "gen-0000.json"
    path.write_text(json.dumps(checkpoint_data))
    assert load_checkpoint(path).generation == 0
