"""Generated networks: the same seed gives the same bytes, a dataset drives them, and a held-out seed never becomes
training data (the generator does not write it into a training folder and the dataset refuses it)."""
import json
import shutil

import pytest

from agent.config_files import ConfigError
from tests.conftest import GENERATED_SEEDS, run_cli

pytest.importorskip("sumo")

from eval.netgen.generator import HELD_OUT_FIRST, generate, network_name, prepare_folder  # noqa: E402


def test_the_same_seed_gives_byte_identical_network_and_demand_files(generated_networks, tmp_path):
    seed = GENERATED_SEEDS[0]
    first = generated_networks[seed]
    prepare_folder(tmp_path, held_out=False)
    again = tmp_path / generate(seed, tmp_path)["name"]
    names = sorted(p.name for p in first.iterdir())
    assert names == sorted(p.name for p in again.iterdir())
    assert {f"{first.name}.{ext}" for ext in ("net.xml", "rou.xml", "sumocfg", "nod.xml", "edg.xml")} <= set(names)
    for name in names:
        assert (first / name).read_bytes() == (again / name).read_bytes(), name
    assert b"generated on" not in (first / f"{first.name}.net.xml").read_bytes()  # no timestamp header


def test_every_trip_of_the_demand_routes(generated_networks):
    from xml.etree import ElementTree

    for folder in generated_networks.values():
        record = json.loads((folder / "network.json").read_text())
        root = ElementTree.parse(folder / f"{folder.name}.rou.xml").getroot()
        vehicles = [el for el in root if el.tag in ("vehicle", "flow")]
        assert vehicles and all(el.find("route") is not None for el in vehicles)
        assert all(any(w.get("edges") for w in el.iter("walk")) for el in root if el.tag == "person")
        assert record["demand"]["routed"]["car"] == record["demand"]["per_hour"]["car"]  # none dropped in an hour


def test_the_generator_refuses_a_held_out_seed_for_a_training_folder(tmp_path):
    result = run_cli("networks", "--seeds", f"{HELD_OUT_FIRST - 1}-{HELD_OUT_FIRST}", "--out", str(tmp_path / "nets"))
    assert result.returncode == 2
    assert f"seed {HELD_OUT_FIRST} is held out for the unseen suite" in result.stderr
    assert not (tmp_path / "nets").exists()


def test_a_folder_holds_training_or_held_out_networks_never_both(tmp_path):
    prepare_folder(tmp_path, held_out=True)
    with pytest.raises(ConfigError, match="holds held-out"):
        prepare_folder(tmp_path, held_out=False)


def test_the_dataset_drives_generated_networks(generated_networks, tmp_path):
    nets = tmp_path / "nets"
    prepare_folder(nets, held_out=False)
    for folder in generated_networks.values():
        shutil.copytree(folder, nets / folder.name)
    result = run_cli("dataset", "--nets", str(nets), "--seeds", "0", "--duration", "10", "--workers", "1",
                     "--quiet", "--out", str(tmp_path / "data"), timeout=600)
    assert result.returncode == 0, result.stderr + result.stdout
    for seed in GENERATED_SEEDS:  # every frame is in the episode's shard (near-duplicates are dropped later)
        lines = [json.loads(line) for line in (tmp_path / "data" / "episodes" / f"{network_name(seed)}__s0.jsonl")
                 .read_text().splitlines()]
        assert lines[-1]["_episode"]["status"] == "completed" and len(lines) > 1
    rows = [json.loads(line) for line in (tmp_path / "data" / "train.jsonl").read_text().splitlines()]
    assert rows and {r["meta"]["network"] for r in rows} <= {network_name(s) for s in GENERATED_SEEDS}


def test_the_dataset_refuses_held_out_networks(generated_networks, tmp_path):
    source = generated_networks[GENERATED_SEEDS[0]]
    held = tmp_path / "held"
    prepare_folder(held, held_out=True)
    shutil.copytree(source, held / source.name)
    out = tmp_path / "data"
    result = run_cli("dataset", "--nets", str(held), "--seeds", "0", "--out", str(out), "--quiet")
    assert result.returncode == 2 and "held-out networks: never training data" in result.stderr, result.stderr

    smuggled = tmp_path / "train"  # a held-out seed's network copied into a training folder
    prepare_folder(smuggled, held_out=False)
    shutil.copytree(source, smuggled / source.name)
    record_file = smuggled / source.name / "network.json"
    record = json.loads(record_file.read_text())
    record_file.write_text(json.dumps({**record, "seed": HELD_OUT_FIRST + 6}))
    result = run_cli("dataset", "--nets", f"intersection,{smuggled}", "--seeds", "0", "--out", str(out), "--quiet")
    assert result.returncode == 2 and f"seed {HELD_OUT_FIRST + 6} is held out" in result.stderr, result.stderr
    assert not out.exists()
