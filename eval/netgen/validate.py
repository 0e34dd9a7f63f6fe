"""Checks a generated network folder must pass before it is kept: the net loads and has lanes, every ego route exists,
is drivable by a car, connects, starts on an edge of at least 100 m and is at least 600 m long (the bundled networks'
rules), every vehicle and person of the demand carries a route, and the demand holds a route of at least 300 m a car
may drive (what `--route auto` picks from); and a smoke run in SUMO shows no jam and no insertion backlog."""
from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

from agent.config_files import ConfigError
from agent.networks import check_net_file, check_sumocfg, load_bundled
from eval.netgen.egoroutes import MIN_FIRST_EDGE, MIN_ROUTE
from eval.netgen.tools import run_tool

MIN_AUTO_ROUTE = 300.0  # m, as agent.episode's --route auto rule
SMOKE_END = 600  # s of simulation in the smoke run (episodes and scenarios start well before)
SMOKE_STEP = 1.0  # s
SMOKE_FILE = "smoke.xml"


def route_problems(net, edges: tuple[str, ...], name: str) -> list[str]:
    """What is wrong with an ego route on a sumolib net (empty when nothing)."""
    missing = [e for e in edges if not net.hasEdge(e)]
    if missing:
        return [f"route {name}: unknown edge {missing[0]}"]
    problems = [f"route {name}: {e} forbids cars" for e in edges if not net.getEdge(e).allows("passenger")]
    for a, b in zip(edges, edges[1:]):
        conns = net.getEdge(a).getOutgoing().get(net.getEdge(b), [])
        if not any(c.getFromLane().allows("passenger") and c.getToLane().allows("passenger") for c in conns):
            problems.append(f"route {name}: no car connection {a} -> {b}")
    first = net.getEdge(edges[0]).getLength()
    total = sum(net.getEdge(e).getLength() for e in edges)
    if first < MIN_FIRST_EDGE:
        problems.append(f"route {name}: first edge only {first:.0f} m")
    if total < MIN_ROUTE:
        problems.append(f"route {name}: only {total:.0f} m")
    return problems


def demand_problems(net, rou: Path) -> list[str]:
    """Vehicles or persons without a route, no car route of MIN_AUTO_ROUTE m."""
    problems, longest = [], 0.0
    for el in ElementTree.parse(rou).getroot():
        if el.tag in ("vehicle", "flow"):
            route = el.find("route")
            if route is None or not route.get("edges"):
                problems.append(f"{rou.name}: {el.tag} {el.get('id')} has no route")
                continue
            edges = [net.getEdge(e) for e in route.get("edges").split()]
            if el.get("type") == "car" and all(e.allows("passenger") for e in edges):
                longest = max(longest, sum(e.getLength() for e in edges))
        elif el.tag == "person" and not any(w.get("edges") for w in el.iter("walk")):
            problems.append(f"{rou.name}: person {el.get('id')} has no walk")
    if longest < MIN_AUTO_ROUTE:
        problems.append(f"{rou.name}: no car route of {MIN_AUTO_ROUTE:.0f} m (longest {longest:.0f} m)")
    return problems[:3]


def folder_problems(folder: Path, net) -> list[str]:
    """Everything wrong with a generated network folder (its net loaded as `net` by sumolib), as short lines (empty
    when it passes)."""
    name = folder.name
    try:
        check_sumocfg(folder / f"{name}.sumocfg")
        check_net_file(folder / f"{name}.net.xml")
        routes = load_bundled(folder).routes
    except ConfigError as exc:
        return [str(exc)]
    problems = [] if len(routes) >= 2 else [f"{len(routes)} ego route(s), need 2"]
    for route in routes.values():
        problems += route_problems(net, route.edges, route.name)
    return problems + demand_problems(net, folder / f"{name}.rou.xml")


def smoke_problems(folder: Path) -> list[str]:
    """Run the scenario's first SMOKE_END s in SUMO (SMOKE_STEP steps): a teleport (SUMO's sign of a vehicle stuck for
    300 s: a jam or a deadlock) or vehicles still waiting to enter at the end are problems."""
    run_tool("sumo", ["-c", f"{folder.name}.sumocfg", "--end", SMOKE_END, "--step-length", SMOKE_STEP, "--no-step-log",
                      "true", "--no-warnings", "true", "--duration-log.disable", "true", "--statistic-output",
                      SMOKE_FILE], folder)
    root = ElementTree.parse(folder / SMOKE_FILE).getroot()
    (folder / SMOKE_FILE).unlink()
    teleports, vehicles = root.find("teleports"), root.find("vehicles")
    problems = []
    if int(teleports.get("total")) > 0:
        problems.append(f"{teleports.get('total')} teleport(s) in {SMOKE_END} s of traffic (a jam)")
    waiting, loaded = int(vehicles.get("waiting")), int(vehicles.get("loaded"))
    if waiting > 0.05 * loaded + 5:
        problems.append(f"{waiting} of {loaded} vehicles still waiting to enter after {SMOKE_END} s")
    return problems
