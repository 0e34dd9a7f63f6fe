"""Multi-lane motorways with ramps (plain-XML template): an eastbound carriageway of two to four lanes at 100-130 km/h
with on-ramps joining an acceleration lane that ends (its merging traffic must change lanes) and off-ramps leaving
from a deceleration lane, as in the bundled highway; lane connections are written out."""
from __future__ import annotations

import math
import random
from pathlib import Path

from eval.netgen.plain import Connection, PlainNet
from eval.netgen.roads import draw_style

KIND = "highway"
PATTERNS = (("on", "off"), ("off", "on"), ("on", "off", "on"), ("off", "on", "off"), ("on", "on", "off"))
RAMP_OFFSET = 120.0  # m south of the carriageway where a ramp starts or ends


def _bend(x0: float, x1: float, y: float, amplitude: float) -> tuple[tuple[float, float], ...]:
    """Inner points of a gentle S-shaped bend of the given amplitude between x0 and x1 (at height y)."""
    if amplitude == 0.0:
        return ()
    n = 8
    return tuple((x0 + (x1 - x0) * i / n, y + amplitude * math.sin(2 * math.pi * i / n)) for i in range(1, n))


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng, junctions=("priority",))
    lanes = style.lanes["motorway"]
    net = PlainNet(KIND)
    pattern = rng.choice(PATTERNS)
    x, k, ramps = 0.0, 0, 0
    net.node("m0", x, 0.0, "priority")
    prev = None  # the mainline edge that ends at the current node

    def mainline(length: float, extra_lanes: int = 0, bend: float = 0.0) -> str:
        nonlocal x, k, prev
        src = f"m{k}"
        k += 1
        net.node(f"m{k}", x + length, 0.0, "priority")
        edge = net.add(style.road(f"hw{k}", src, f"m{k}", "motorway", shape=_bend(x, x + length, 0.0, bend),
                                  lanes=lanes + extra_lanes))
        x += length
        prev = edge.id
        return edge.id

    mainline(rng.choice((500, 700, 900)), bend=rng.choice((0.0, 0.0, 25.0, -40.0)))
    for event in pattern:
        ramps += 1
        if event == "on":
            merge_len = rng.choice((200, 250, 300))
            before = prev
            ramp_start = f"on{ramps}"
            net.node(ramp_start, x - rng.choice((250, 350)), -RAMP_OFFSET, "priority")
            net.add(style.road(f"ramp_on{ramps}", ramp_start, f"m{k}", "ramp"))
            merge = mainline(merge_len, extra_lanes=1)
            net.connections += [Connection(before, merge, i, i + 1) for i in range(lanes)]
            net.connections.append(Connection(f"ramp_on{ramps}", merge, 0, 0))
            after = mainline(rng.choice((400, 600, 800)))
            net.connections += [Connection(merge, after, i + 1, i) for i in range(lanes)]  # lane 0 ends
        else:
            before = prev
            diverge = mainline(rng.choice((150, 200, 250)), extra_lanes=1)
            net.connections += [Connection(before, diverge, 0, 0)]
            net.connections += [Connection(before, diverge, i, i + 1) for i in range(lanes)]
            ramp_end = f"off{ramps}"
            net.node(ramp_end, x + rng.choice((250, 350)), -RAMP_OFFSET, "priority")
            net.add(style.road(f"ramp_off{ramps}", f"m{k}", ramp_end, "ramp"))
            after = mainline(rng.choice((400, 600, 800)))
            net.connections.append(Connection(diverge, f"ramp_off{ramps}", 0, 0))
            net.connections += [Connection(diverge, after, i + 1, i) for i in range(lanes)]
    net.options = style.netconvert_options()
    record = style.record()
    net.params = {"lanes": lanes, "ramps": list(pattern), "length_m": round(x),
                  "speed_kmh": {c: record["speed_kmh"][c] for c in ("motorway", "ramp")}}
    return net
