"""Roundabouts (plain-XML template): three to five arms at irregular angles around a ring of one or two lanes, entering
traffic yielding to the ring."""
from __future__ import annotations

import math
import random
from pathlib import Path

from eval.netgen.plain import PlainNet
from eval.netgen.roads import KMH, draw_style

KIND = "roundabout"
ARC_STEP = math.radians(10)


def arc(radius: float, a0: float, a1: float) -> tuple[tuple[float, float], ...]:
    """Inner points of the counter-clockwise arc from angle a0 to a1 (rad) around the origin."""
    sweep = (a1 - a0) % (2 * math.pi)
    n = max(2, int(sweep / ARC_STEP))
    return tuple((radius * math.cos(a0 + sweep * i / n), radius * math.sin(a0 + sweep * i / n)) for i in range(1, n))


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng, junctions=("priority",))
    arms = rng.randint(3, 5)
    radius = rng.choice((15.0, 20.0, 25.0, 30.0, 35.0))
    ring_lanes = rng.choice((1, 1, 2))
    ring_kmh = rng.choice((30, 40))
    arm_cls = rng.choice(("arterial", "collector"))
    step = 2 * math.pi / arms
    angles = sorted((i * step + rng.uniform(-0.25, 0.25) * step) % (2 * math.pi) for i in range(arms))
    net = PlainNet(KIND)
    for i, a in enumerate(angles):
        length = radius + rng.choice((300, 350, 400, 450))
        net.node(f"r{i}", radius * math.cos(a), radius * math.sin(a), "priority")
        net.node(f"a{i}", length * math.cos(a), length * math.sin(a), "priority")
        net.add(style.road(f"a{i}_in", f"a{i}", f"r{i}", arm_cls))
        net.add(style.road(f"a{i}_out", f"r{i}", f"a{i}", arm_cls))
    ring = []
    for i, a in enumerate(angles):
        j = (i + 1) % arms
        edge = style.road(f"ring{i}", f"r{i}", f"r{j}", "local", shape=arc(radius, a, angles[j]), lanes=ring_lanes,
                          speed_kmh=ring_kmh)
        edge.priority = 10
        edge.bike_lane = False
        ring.append(net.add(edge).id)
    net.roundabouts.append((tuple(f"r{i}" for i in range(arms)), tuple(ring)))
    net.options = style.netconvert_options()
    record = style.record()
    net.params = {"arms": arms, "radius_m": radius, "ring_lanes": ring_lanes, "ring_kmh": ring_kmh,
                  "arm_class": arm_cls, "arm_kmh": round(style.speed[arm_cls] / KMH),
                  "arm_lanes": style.lanes[arm_cls], "sidewalk": record["sidewalk"][arm_cls]}
    return net
