"""What a generated network holds (speed limits, lanes, signals and their left turns, junction control, crossings,
sidewalks, bike lanes, bus stops, demand per hour) and the table over many networks, by layout kind."""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from xml.etree import ElementTree

KMH = 3.6
LEFT = ("l", "L")


def _signal_lefts(net) -> tuple[int, int]:
    """(signals with a protected left phase, signals with permissive lefts): a left-turn link green with priority
    ('G') in some phase, or green without it ('g')."""
    protected = permissive = 0
    for tls in net.getTrafficLights():
        lefts = {idx for in_lane, out_lane, idx in tls.getConnections() for c in in_lane.getOutgoing()
                 if c.getToLane() == out_lane and c.getDirection() in LEFT}
        states = [p.state for prog in tls.getPrograms().values() for p in prog.getPhases()]
        protected += any(s[i] == "G" for s in states for i in lefts if i < len(s))
        permissive += any(s[i] == "g" for s in states for i in lefts if i < len(s))
    return protected, permissive


def _crossings(net_file: Path) -> int:
    return sum(el.get("function") == "crossing" for _, el in ElementTree.iterparse(net_file) if el.tag == "edge")


def network_stats(net, net_file: Path) -> dict:
    """Counts of a built network (sumolib, read without internal edges) and its file."""
    edges = [e for e in net.getEdges() if not e.isSpecial()]
    car_lanes = [ln for e in edges for ln in e.getLanes() if ln.allows("passenger")]
    per_edge = [sum(ln.allows("passenger") for ln in e.getLanes()) for e in edges]
    junctions = defaultdict(int)
    for node in net.getNodes():
        junctions[node.getType()] += 1
    protected, permissive = _signal_lefts(net)
    sidewalk = sum(ln.getLength() for e in edges for ln in e.getLanes() if ln.getPermissions() == {"pedestrian"})
    bike = sum(ln.getLength() for e in edges for ln in e.getLanes() if ln.getPermissions() == {"bicycle"})
    return {
        "edges": len(edges), "road_km": round(sum(e.getLength() for e in edges) / 1000, 2),
        "car_lane_km": round(sum(ln.getLength() for ln in car_lanes) / 1000, 2),
        "speed_limits_kmh": sorted({round(ln.getSpeed() * KMH) for ln in car_lanes}),
        "lanes": [min(n for n in per_edge if n), max(per_edge)] if any(per_edge) else [0, 0],
        "signals": junctions.get("traffic_light", 0), "protected_left_signals": protected,
        "permissive_left_signals": permissive, "priority_junctions": junctions.get("priority", 0),
        "right_before_left_junctions": junctions.get("right_before_left", 0),
        "crossings": _crossings(net_file),
        "sidewalk_km": round(sidewalk / 1000, 2), "bike_lane_km": round(bike / 1000, 2),
        "roundabouts": len(net.getRoundabouts()),
    }


COLUMNS = ("kind", "networks", "speed limits km/h", "lanes", "signals", "protected / permissive lefts",
           "priority / right-before-left junctions", "crossings", "sidewalk km", "bike lane km", "bus stops",
           "vehicles / h", "pedestrians / h")


def _range(values) -> str:
    values = list(values)
    return f"{min(values):g}-{max(values):g}" if values and min(values) != max(values) else \
        (f"{values[0]:g}" if values else "-")


def table_rows(records: list[dict]) -> list[list[str]]:
    """One row per layout kind (and a total) over network records (network.json contents)."""
    by_kind = defaultdict(list)
    for r in records:
        by_kind[r["kind"]].append(r)
    rows = []
    for kind, recs in [*sorted(by_kind.items()), ("all", records)]:
        st = [r["stats"] for r in recs]
        vehicles = [sum(v for k, v in r["demand"]["per_hour"].items() if k != "pedestrian") for r in recs]

        def total(key: str) -> int:
            return sum(x[key] for x in st)

        rows.append([kind, str(len(recs)), _range(s for x in st for s in x["speed_limits_kmh"]),
                     _range(n for x in st for n in x["lanes"]), str(total("signals")),
                     f"{total('protected_left_signals')} / {total('permissive_left_signals')}",
                     f"{total('priority_junctions')} / {total('right_before_left_junctions')}",
                     str(total("crossings")), f"{sum(x['sidewalk_km'] for x in st):.0f}",
                     f"{sum(x['bike_lane_km'] for x in st):.0f}", str(sum(r["demand"]["bus_stops"] for r in recs)),
                     _range(round(v) for v in vehicles),
                     _range(round(r["demand"]["per_hour"].get("pedestrian", 0)) for r in recs)])
    return rows


def markdown_table(records: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(records)]
    return "\n".join(lines) + "\n"
