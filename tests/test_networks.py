"""Static checks of the bundled SUMO networks in sumo_nets/ and of generated ones (no simulation)."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import pytest
import yaml

from tests.conftest import GENERATED_SEEDS

sumolib = pytest.importorskip("sumolib")

NETS_DIR = Path(__file__).resolve().parents[1] / "sumo_nets"
BUNDLED = sorted(p.name for p in NETS_DIR.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))
NETWORKS = BUNDLED + [f"generated-{seed}" for seed in GENERATED_SEEDS]


@pytest.fixture
def folder(request) -> Path:
    """A bundled network's folder, or a generated network's (built once per session)."""
    name = request.param
    if name.startswith("generated-"):
        return request.getfixturevalue("generated_networks")[int(name.removeprefix("generated-"))]
    return NETS_DIR / name


@lru_cache(maxsize=None)
def load_net(folder: Path):
    return sumolib.net.readNet(str(folder / f"{folder.name}.net.xml"), withInternal=False)


def load_routes(folder: Path) -> dict:
    with open(folder / "routes.yaml", encoding="utf-8") as f:
        return yaml.safe_load(f)


def test_networks_found():
    assert {"intersection", "arterial", "highway", "grid", "roundabout"} <= set(BUNDLED)


@pytest.mark.parametrize("folder", NETWORKS, indirect=True)
def test_routes_yaml_schema(folder):
    doc = load_routes(folder)
    assert isinstance(doc.get("description"), str) and doc["description"].strip()
    routes = doc.get("routes")
    assert isinstance(routes, dict) and len(routes) >= 2
    for rname, r in routes.items():
        assert set(r) == {"edges", "depart", "description"}, rname
        assert isinstance(r["edges"], list) and len(r["edges"]) >= 2, rname
        assert all(isinstance(e, str) for e in r["edges"]), rname
        assert isinstance(r["depart"], (int, float)) and r["depart"] >= 0, rname
        assert isinstance(r["description"], str) and r["description"].strip(), rname


@pytest.mark.parametrize("folder", NETWORKS, indirect=True)
def test_route_edges_exist_and_connect(folder):
    net, name = load_net(folder), folder.name
    for rname, r in load_routes(folder)["routes"].items():
        edges = r["edges"]
        for eid in edges:
            assert net.hasEdge(eid), f"{name}/{rname}: unknown edge {eid}"
            assert net.getEdge(eid).allows("passenger"), f"{name}/{rname}: {eid} forbids passenger cars"
        for a, b in zip(edges, edges[1:]):
            ea, eb = net.getEdge(a), net.getEdge(b)
            conns = ea.getOutgoing().get(eb, [])
            drivable = [c for c in conns if c.getFromLane().allows("passenger") and c.getToLane().allows("passenger")]
            assert drivable, f"{name}/{rname}: no passenger connection {a} -> {b}"
        first = net.getEdge(edges[0]).getLength()
        total = sum(net.getEdge(e).getLength() for e in edges)
        assert first >= 100.0, f"{name}/{rname}: first edge only {first:.0f} m before the first junction"
        assert total >= 600.0, f"{name}/{rname}: route only {total:.0f} m"


@pytest.mark.parametrize("folder", NETWORKS, indirect=True)
def test_sumocfg_references_existing_files(folder):
    name = folder.name
    cfg = folder / f"{name}.sumocfg"
    assert cfg.is_file()
    root = ET.parse(cfg).getroot()
    values = {el.tag: el.get("value") for el in root.iter() if el.get("value") is not None}
    assert values.get("net-file") == f"{name}.net.xml"
    assert values.get("route-files")
    for key in ("net-file", "route-files", "additional-files"):
        for fname in (values.get(key) or "").replace(",", " ").split():
            assert (folder / fname).is_file(), f"{name}: {key} {fname} missing"
    assert float(values["begin"]) == 0 and float(values["end"]) == 3600 and float(values["step-length"]) == 0.1
    for opt in ("collision.action", "time-to-teleport", "collision.check-junctions"):
        assert opt not in values, f"{name}: {opt} belongs to the adapter, not the sumocfg"
