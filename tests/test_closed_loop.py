"""Closed-loop episodes in SUMO (fixed seeds). Each runs in its own process: libsumo holds one simulation each."""
import json
import os
import subprocess
import sys

import pytest

from tests.conftest import REPO


def drive(tmp_path, *args: str) -> dict:
    out = tmp_path / "ep"
    result = subprocess.run([sys.executable, "-m", "sumo_drive.cli", "run", "--quiet", "--out", str(out), *args],
                            capture_output=True, text=True, cwd=REPO, timeout=600)
    assert result.returncode == 0, result.stderr + result.stdout
    return json.loads((out / "metrics.json").read_text())


def test_rule_planner_turns_left_at_the_intersection_safely(tmp_path):
    m = drive(tmp_path, "--net", "intersection", "--route", "north_left", "--planner", "rule", "--seed", "0",
              "--duration", "50")
    assert m["status"] in ("completed", "route_complete")
    assert m["at_fault_collisions"] == 0
    assert m["red_light_crossings"] == 0
    assert m["offroad_seconds"] == 0
    assert m["wrong_way_max_1s"] < 2.0
    assert m["route_progress"] > 150


def test_constant_speed_planner_makes_the_monitors_fire(tmp_path):
    m = drive(tmp_path, "--net", "intersection", "--route", "north_straight", "--planner", "constant", "--seed", "0",
              "--duration", "20")
    assert m["red_light_crossings"] >= 1
    assert m["collisions"] >= 1 and m["at_fault_collisions"] >= 1
    assert m["speeding_seconds"] > 10


def test_log_has_a_line_per_step_with_plans_and_events(tmp_path):
    drive(tmp_path, "--net", "intersection", "--route", "north_straight", "--planner", "constant", "--seed", "0",
          "--duration", "20")
    rows = [json.loads(line) for line in (tmp_path / "ep" / "log.jsonl").read_text().splitlines()]
    assert len(rows) == 200
    assert sum("plan" in r for r in rows) == 40
    assert len(rows[0]["plan"]) == 16
    kinds = {e["kind"] for r in rows for e in r.get("events", [])}
    assert {"collision", "red_light", "speeding"} <= kinds


def test_same_seed_gives_byte_identical_metrics(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        result = subprocess.run([sys.executable, "-m", "sumo_drive.cli", "run", "--quiet", "--net", "arterial",
                                 "--planner", "rule", "--seed", "3", "--duration", "15", "--out", str(out)],
                                capture_output=True, text=True, cwd=REPO, timeout=600)
        assert result.returncode == 0, result.stderr
        outs.append((out / "metrics.json").read_bytes())
    assert outs[0] == outs[1]


def _sumo_tool(name: str) -> str:
    sumo = pytest.importorskip("sumo", reason="needs the eclipse-sumo extra to build a scenario")
    return os.path.join(sumo.SUMO_HOME, "bin", name)


def test_drives_a_scenario_that_is_not_bundled(tmp_path):
    """A netgenerate grid with randomTrips demand: --route auto picks a route from the scenario's own demand."""
    import sumo
    env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
    subprocess.run([_sumo_tool("netgenerate"), "--grid", "--grid.number", "3", "--grid.length", "150",
                    "--default.lanenumber", "2", "--tls.guess", "true", "--seed", "7", "-o", "city.net.xml"],
                   cwd=tmp_path, check=True, capture_output=True, env=env)
    subprocess.run([sys.executable, os.path.join(sumo.SUMO_HOME, "tools", "randomTrips.py"), "-n", "city.net.xml",
                    "-r", "city.rou.xml", "-e", "400", "-p", "2", "--seed", "7", "--min-distance", "300",
                    "--validate"], cwd=tmp_path, check=True, capture_output=True, env=env)
    (tmp_path / "city.sumocfg").write_text(
        "<configuration><input><net-file value='city.net.xml'/><route-files value='city.rou.xml'/></input>"
        "<time><begin value='0'/><end value='1000'/></time></configuration>\n")
    m = drive(tmp_path, "--net", str(tmp_path / "city.sumocfg"), "--route", "auto", "--planner", "rule",
              "--duration", "30")
    assert m["route"] == "auto" and len(m["route_edges"]) >= 2
    assert m["status"] in ("completed", "route_complete")
    assert m["route_progress"] > 50
    assert m["at_fault_collisions"] == 0 and m["offroad_seconds"] == 0


TAKE_OVER_MID_LANE_CHANGE = """
from agent.episode import Episode, EpisodeConfig
from agent.networks import resolve_network, resolve_route
from agent.planners import make_planner
net = resolve_network("grid")
config = EpisodeConfig(network=net, route=resolve_route(net, "zigzag"), seed=0, duration=2.0, start_time=230.3)
result = Episode(config, make_planner("rule")).run()
print(result.status)
"""


def test_taking_over_during_sumos_lane_change_does_not_crash_libsumo():
    """SUMO's driver is 0.5 s into a lane change at 230.3 s; 0.9 s later the planner's moveToXY carries the ego
    across the lane line."""
    result = subprocess.run([sys.executable, "-c", TAKE_OVER_MID_LANE_CHANGE], capture_output=True, text=True,
                            cwd=REPO, timeout=300)
    assert result.returncode == 0, f"exit {result.returncode}: {result.stderr[-500:]}"
    assert result.stdout.strip() == "completed"
