"""Curved rural roads (plain-XML template): straights and circular curves of 60-400 m radius, lower limits in the
tight curves, a village stretch at 50 km/h with sidewalks now and then, and side roads at priority junctions."""
from __future__ import annotations

import math
import random
from pathlib import Path

from eval.netgen.arterial import two_way
from eval.netgen.plain import PlainNet
from eval.netgen.roads import control_junctions, draw_style

KIND = "curves"
POINT_SPACING = 15.0  # m between shape points along a curve
TIGHT_RADIUS = 150.0  # m: below it a curve gets a lower limit


def _piece(x: float, y: float, heading: float, length: float, radius: float, turn: int):
    """Points along a straight (turn 0) or a circular curve (turn +1 left, -1 right) of the given length; the end
    pose."""
    n = max(1, int(length / POINT_SPACING))
    points = []
    for i in range(1, n + 1):
        s = length * i / n
        if turn == 0:
            points.append((x + s * math.cos(heading), y + s * math.sin(heading)))
        else:
            a = s / radius * turn
            cx, cy = x - turn * radius * math.sin(heading), y + turn * radius * math.cos(heading)
            points.append((cx + turn * radius * math.sin(heading + a), cy - turn * radius * math.cos(heading + a)))
    end_heading = heading + (length / radius * turn if turn else 0.0)
    return points, points[-1][0], points[-1][1], end_heading


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng, junctions=("priority",))
    net = PlainNet(KIND)
    x = y = heading = 0.0
    net.node("p0", 0.0, 0.0)
    pieces, curve_kmh = rng.randint(4, 7), rng.choice((50, 60, 70))
    village = rng.randrange(1, pieces) if rng.random() < 0.4 else None
    sides = set(rng.sample(range(1, pieces), k=min(pieces - 1, rng.randint(1, 2))))
    record, headings = [], [0.0]
    for k in range(pieces):
        turn = 0 if k == 0 or rng.random() < 0.35 else rng.choice((1, -1))
        radius = rng.choice((60.0, 100.0, 150.0, 250.0, 400.0))
        angle = math.radians(rng.uniform(25, 80))
        if turn and abs(heading + turn * angle) > math.radians(100):
            turn = -turn  # keep the road heading east overall
        length = radius * angle if turn else rng.choice((200.0, 300.0, 400.0))
        points, x, y, heading = _piece(x, y, heading, length, radius, turn)
        headings.append(heading)
        net.node(f"p{k + 1}", x, y)
        cls, kmh = "rural", None
        if k == village:
            cls, kmh = "collector", 50
        elif turn and radius < TIGHT_RADIUS:
            kmh = curve_kmh
        two_way_curve(net, style, f"p{k}", f"p{k + 1}", cls, points[:-1], kmh)
        record.append(f"{'L' if turn > 0 else 'R' if turn < 0 else 'S'}{round(radius) if turn else round(length)}")
    for k in sorted(sides):
        node = net.nodes[f"p{k}"]
        length = rng.choice((250, 350))
        a = headings[k] + rng.choice((1, -1)) * math.pi / 2  # to the left or right of the road
        net.node(f"p{k}s", node.x + length * math.cos(a), node.y + length * math.sin(a))
        two_way(net, style, f"p{k}", f"p{k}s", rng.choice(("rural", "local")))
    control_junctions(net, style, rng)
    net.options = style.netconvert_options()
    net.params = {"pieces": record, "curve_kmh": curve_kmh, "village": village is not None,
                  "side_roads": len(sides), "rural_kmh": style.record()["speed_kmh"]["rural"],
                  "lanes": style.lanes["rural"]}
    return net


def two_way_curve(net: PlainNet, style, a: str, b: str, cls: str, inner, kmh) -> None:
    """Edges a_b along the inner points and b_a back along them."""
    if not inner:
        two_way(net, style, a, b, cls, speed_kmh=kmh)
        return
    net.add(style.road(f"{a}_{b}", a, b, cls, shape=inner, speed_kmh=kmh))
    net.add(style.road(f"{b}_{a}", b, a, cls, shape=tuple(reversed(inner)), speed_kmh=kmh))
