"""Demand of a generated network: randomTrips for cars, trucks, bicycles and pedestrians at a drawn density, a bus
line with bus stops, all routed by one duarouter call that fails if any trip does not route (no trip is dropped)."""
from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

from eval.netgen.egoroutes import Route
from eval.netgen.tools import run_tool, strip_header

END = 3600  # s of demand, as the bundled networks
DENSITIES = {"light": 50.0, "medium": 90.0, "dense": 140.0}  # cars per hour and lane-km at 50 km/h
REFERENCE_SPEED = 50 / 3.6  # m/s: faster roads carry proportionally more cars per lane-km
MAX_CARS_PER_HOUR = 3000.0
VTYPES = "<routes>\n" + "".join(f"    {t}\n" for t in (
    '<vType id="car" vClass="passenger" length="4.5" minGap="2.5"'
    ' accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1"/>',
    '<vType id="truck" vClass="truck" length="10.0" minGap="3.0"'
    ' accel="1.3" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>',
    '<vType id="bus" vClass="bus" length="12.0" minGap="3.0"'
    ' accel="1.2" decel="4.0" sigma="0.5" maxSpeed="22.0" speedDev="0.05"/>',
    '<vType id="bike" vClass="bicycle" length="1.8" minGap="1.0"'
    ' accel="1.2" decel="3.0" sigma="0.5" maxSpeed="6.0" speedDev="0.15"/>',
)) + "</routes>\n"
BUS_STOP_LENGTH = 20.0  # m
BUS_STOP_DURATION = 20  # s


@dataclass
class Demand:
    """What a network's demand holds: per hour by class, the density level and the bus stops."""

    density: str
    per_hour: dict[str, float] = field(default_factory=dict)  # car, truck, bicycle, pedestrian, bus
    motor_only: bool = False
    bus_stops: int = 0


def _car_lanes(net) -> list:
    return [lane for e in net.getEdges() for lane in e.getLanes() if lane.allows("passenger")]


def _lane_km(net) -> float:
    """Car lane-km weighted by each lane's limit over REFERENCE_SPEED."""
    return sum(ln.getLength() * ln.getSpeed() / REFERENCE_SPEED for ln in _car_lanes(net)) / 1000


def draw_demand(net, rng: random.Random, has_sidewalks: bool, has_bike_lanes: bool) -> Demand:
    """The classes' rates for a built network (sumolib), from its car lane-km and a drawn density level; motor-only
    networks (motorways) get neither bicycles nor pedestrians nor a bus line."""
    level = rng.choice(tuple(DENSITIES))
    cars = min(MAX_CARS_PER_HOUR, round(_lane_km(net) * DENSITIES[level], -1))
    motor_only = all(not e.allows("pedestrian") and not e.allows("bicycle") for e in net.getEdges())
    per_hour = {"car": cars, "truck": round(cars * rng.choice((0.0, 0.05, 0.1, 0.15)), -1)}
    if not motor_only:
        per_hour["bicycle"] = float(rng.choice((0, 30, 60, 120) if has_bike_lanes else (0, 0, 20, 40)))
    if has_sidewalks:
        per_hour["pedestrian"] = float(rng.choice((60, 120, 240, 360)))
    return Demand(level, {k: v for k, v in per_hour.items() if v > 0}, motor_only=motor_only)


def _random_trips(workdir: Path, netfile: str, cls: str, per_hour: float, seed: int) -> str:
    """randomTrips for one class (validated: each trip it keeps has a route); the trip file's name."""
    out = f"trips_{cls}.xml"
    args = ["-n", netfile, "-o", out, "--route-file", f"routed_{cls}.xml", "--seed", seed, "--begin", 0,
            "--end", END, "--insertion-rate", per_hour, "--prefix", f"{cls}_", "--validate",
            "--additional-files", "vtypes.xml"]
    if cls == "pedestrian":
        args += ["--pedestrians", "--min-distance", 100, "--max-distance", 1500]
    else:
        vtype, vclass = {"car": ("car", "passenger"), "truck": ("truck", "truck"),
                         "bicycle": ("bike", "bicycle")}[cls]
        speed = "desired" if cls == "bicycle" else "max"
        args += ["--vclass", vclass, "--fringe-factor", 10, "--min-distance", 300,
                 "--trip-attributes", f'type="{vtype}" departLane="best" departSpeed="{speed}"']
    run_tool("randomTrips.py", args, workdir)
    (workdir / f"routed_{cls}.xml").unlink()  # duarouter routes all classes together below
    return out


def bus_line(net, routes: list[Route], rng: random.Random, name: str) -> tuple[str, str, int] | None:
    """(additional file text with the bus stops, the bus flow's XML, number of stops) along the longest route buses
    may drive, or None when no route has two edges long enough for a stop."""
    usable = [r for r in routes if all(net.getEdge(e).allows("bus") for e in r.edges)]
    if not usable:
        return None
    route = max(usable, key=lambda r: (r.length, r.edges))
    stops = []
    for eid in route.edges[1:-1]:
        edge = net.getEdge(eid)
        if edge.getLength() >= 4 * BUS_STOP_LENGTH and len(stops) < 3:
            lane = next(ln for ln in edge.getLanes() if ln.allows("bus"))
            start = round(edge.getLength() * rng.uniform(0.35, 0.6), 1)
            stops.append((f"bs{len(stops)}", lane.getID(), start))
    if len(stops) < 2:
        return None
    additional = "<additional>\n" + "".join(
        f'    <busStop id="{sid}" lane="{lane}" startPos="{start:.1f}" endPos="{start + BUS_STOP_LENGTH:.1f}"'
        f'/>\n' for sid, lane, start in stops) + "</additional>\n"
    period = rng.choice((180, 300, 600))
    flow = (f'    <flow id="bus_{name}" type="bus" begin="0" end="{END}" period="{period}" '
            f'departLane="best" departSpeed="max">\n        <route edges="{" ".join(route.edges)}"/>\n'
            + "".join(f'        <stop busStop="{sid}" duration="{BUS_STOP_DURATION}"/>\n' for sid, _, _ in stops)
            + "    </flow>\n")
    return additional, flow, len(stops)


def write_demand(workdir: Path, name: str, net, demand: Demand, routes: list[Route], rng: random.Random) -> list[str]:
    """NAME.rou.xml (and NAME.add.xml with bus stops when there is a bus line) in workdir; the additional files."""
    (workdir / "vtypes.xml").write_text(VTYPES)
    netfile = f"{name}.net.xml"
    trips = [_random_trips(workdir, netfile, cls, rate, rng.randrange(1 << 30))
             for cls, rate in demand.per_hour.items()]
    additional = []
    line = None if demand.motor_only else bus_line(net, routes, rng, name)
    if line is not None:
        (workdir / f"{name}.add.xml").write_text(line[0])
        (workdir / "bus.xml").write_text("<routes>\n" + line[1] + "</routes>\n")
        trips.append("bus.xml")
        additional.append(f"{name}.add.xml")
        demand.bus_stops = line[2]
        period = float(line[1].split('period="')[1].split('"')[0])
        demand.per_hour["bus"] = round(END / period, 1)
    run_tool("duarouter", ["-n", netfile, "--route-files", ",".join(trips), "--additional-files",
                           ",".join(["vtypes.xml", *additional]), "--output-file", f"{name}.rou.xml",
                           "--begin", 0, "--end", END, "--no-step-log", "true", "--write-license", "false",
                           "--no-warnings", "true", "--keep-flows", "true", "--xml-validation", "never"], workdir)
    strip_header(workdir / f"{name}.rou.xml")
    for f in [*trips, "vtypes.xml"]:
        (workdir / f).unlink()
    (workdir / f"{name}.rou.alt.xml").unlink(missing_ok=True)
    return additional


def count_demand(rou: Path) -> dict[str, int]:
    """Vehicles (by vType, a flow's vehicles counted) and persons in a route file."""
    counts: dict[str, int] = {}
    for el in ElementTree.parse(rou).getroot():
        n = 1
        if el.tag == "flow":
            n = int((float(el.get("end")) - float(el.get("begin"))) // float(el.get("period")))
        if el.tag in ("vehicle", "flow", "person"):
            key = "pedestrian" if el.tag == "person" else el.get("type")
            counts[key] = counts.get(key, 0) + n
    return counts
