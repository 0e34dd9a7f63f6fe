"""A user's own SUMO scenario as it comes: gzipped net and route files, several route files, relative paths, a
configuration with its own outputs, log and verbosity."""
from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path
from xml.etree import ElementTree

import pytest

from agent.config_files import ConfigError
from agent.networks import resolve_network
from tests.conftest import REPO, run_cli
from tests.shared_scenarios import copy_scenario

OWN_OPTIONS = """
    <report>
        <verbose value="true"/>
        <duration-log.statistics value="true"/>
        <log value="own.log"/>
    </report>
    <output>
        <tripinfo-output value="trips.xml"/>
    </output>
"""


def _user_scenario(root: Path) -> Path:
    """The bundled intersection laid out as users ship scenarios: cfg/, a gzipped net in net/, the vehicle types and
    the (gzipped) flows in two route files under demand/, all referenced relative to cfg/."""
    source = REPO / "sumo_nets" / "intersection"
    for folder in ("cfg", "net", "demand"):
        (root / folder).mkdir(parents=True)
    with gzip.open(root / "net" / "inter.net.xml.gz", "wb") as f:
        f.write((source / "intersection.net.xml").read_bytes())
    demand = ElementTree.parse(source / "intersection.rou.xml").getroot()
    types, flows = ElementTree.Element("routes"), ElementTree.Element("routes")
    for child in demand:
        (types if child.tag == "vType" else flows).append(child)
    ElementTree.ElementTree(types).write(root / "demand" / "types.rou.xml")
    with gzip.open(root / "demand" / "flows.rou.xml.gz", "wb") as f:
        ElementTree.ElementTree(flows).write(f)
    cfg = root / "cfg" / "scenario.sumocfg"
    cfg.write_text("<configuration>\n    <input>\n        <net-file value='../net/inter.net.xml.gz'/>\n"
                   "        <route-files value='../demand/types.rou.xml, ../demand/flows.rou.xml.gz'/>\n"
                   f"    </input>{OWN_OPTIONS}</configuration>\n")
    return cfg


def _files(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")}


def test_gzipped_files_relative_paths_and_the_configs_own_outputs(tmp_path):
    cfg = _user_scenario(tmp_path / "scenario")
    before = _files(tmp_path / "scenario")
    out = tmp_path / "out"
    result = run_cli("run", "--net", str(cfg), "--route", "auto", "--duration", "5", "--out", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["route_progress"] > 10
    # SUMO's own console text (verbose loading lines, trip statistics) is in the log file, not in the output
    assert "Loading" not in result.stdout + result.stderr and "Statistics" not in result.stdout + result.stderr
    assert "Loading net-file" in (out / "sumo" / "sumo.log").read_text()
    # the configuration's own outputs land in the run folder; nothing is written beside the scenario's files
    assert (out / "sumo" / "trips.xml").is_file()
    assert _files(tmp_path / "scenario") == before


def test_verbose_shows_sumos_console_text(tmp_path):
    cfg = _user_scenario(tmp_path / "scenario")
    result = run_cli("run", "--net", str(cfg), "--route", "auto", "--duration", "1", "--quiet", "--verbose")
    assert result.returncode == 0, result.stderr
    assert "Loading net-file" in result.stdout + result.stderr


def test_a_truncated_gzipped_route_file_is_one_line_naming_it(tmp_path):
    cfg = _user_scenario(tmp_path / "scenario")
    flows = tmp_path / "scenario" / "demand" / "flows.rou.xml.gz"
    flows.write_bytes(flows.read_bytes()[:200])
    with pytest.raises(ConfigError, match="flows.rou.xml.gz"):
        resolve_network(str(cfg))
    result = run_cli("run", "--net", str(cfg), "--route", "auto")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "flows.rou.xml.gz" in result.stderr and "Traceback" not in result.stderr


def test_a_missing_route_file_among_several_is_named(tmp_path):
    cfg = _user_scenario(tmp_path / "scenario")
    (tmp_path / "scenario" / "demand" / "types.rou.xml").unlink()
    with pytest.raises(ConfigError, match=r"route-file '\.\./demand/types\.rou\.xml' not found"):
        resolve_network(str(cfg))


def test_the_shared_real_scenario_drives_60_s_with_an_auto_route(tmp_path):
    """TAVF-Hamburg as it comes: gzipped net and demand, four route files, verbose, statistics, its own log."""
    scenario = copy_scenario("TAVF-Hamburg", tmp_path)
    before = _files(scenario)
    out = tmp_path / "out"
    result = run_cli("run", "--net", str(scenario / "run_simulation.sumocfg"), "--route", "auto", "--duration", "60",
                     "--out", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "completed", metrics["reason"]
    assert metrics["sim_seconds"] == 60.0 and metrics["route_progress"] > 100
    assert metrics["at_fault_collisions"] == 0
    assert "Loading" not in result.stdout and "Statistics" not in result.stdout
    assert _files(scenario) == before  # its own log (simulation.log.txt) went to out/sumo/ instead


def test_the_shared_real_scenario_drives_60_s_with_one_of_its_own_vehicles(tmp_path):
    scenario = copy_scenario("TAVF-Hamburg", tmp_path)
    out = tmp_path / "out"
    result = run_cli("run", "--net", str(scenario / "run_simulation.sumocfg"), "--ego", "PKW9", "--duration", "60",
                     "--out", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "completed", metrics["reason"]
    assert metrics["route"] == "PKW9" and metrics["route_edges"][0] == "-gneE114"  # its own route, from its start
    assert metrics["sim_seconds"] == 60.0 and metrics["route_progress"] > 300
    assert metrics["at_fault_collisions"] == 0


def test_ego_takes_over_a_flow_vehicle_of_the_demand(tmp_path):
    cfg = _user_scenario(tmp_path / "scenario")
    out = tmp_path / "out"
    result = run_cli("run", "--net", str(cfg), "--ego", "n_straight.2", "--duration", "5", "--out", str(out),
                     "--quiet")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["route"] == "n_straight.2" and metrics["route_edges"][-1] == "s_exit"
    assert metrics["status"] == "completed" and metrics["route_progress"] > 10


@pytest.mark.parametrize("args,message", [
    (("--ego", "nobody"), "vehicle 'nobody' is not in the demand of"),
    (("--ego", "n_straight.x"), "vehicle 'n_straight.x' is not in the demand of"),
    (("--ego", "n_straight.2", "--route", "auto"), "--ego and --route both name the ego's route"),
])
def test_bad_ego_is_one_line_before_sumo_starts(tmp_path, args, message):
    cfg = _user_scenario(tmp_path / "scenario")
    result = run_cli("run", "--net", str(cfg), *args)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"sumo-drive: error: {message}")


def test_a_routes_yaml_edge_the_network_lacks_is_refused_before_sumo_starts(tmp_path):
    nets = tmp_path / "nets"
    shutil.copytree(REPO / "sumo_nets" / "intersection", nets / "intersection")
    (nets / "intersection" / "routes.yaml").write_text(
        "routes:\n  typo: {edges: [n_approach, n_inn, s_out, s_exit], depart: 120}\n")
    result = run_cli("run", "--net", "intersection", "--route", "typo", env={"SUMO_DRIVE_NETS": str(nets)})
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"sumo-drive: error: {nets / 'intersection' / 'routes.yaml'}: route 'typo' names edge 'n_inn', which the "
        "network does not have"]
