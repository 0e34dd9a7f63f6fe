"""Arterial corridors (plain-XML template): a west-east arterial through three to five junctions with side streets,
speed zones from 30 to 80 km/h, most junctions signalised (left pockets, protected or permissive lefts)."""
from __future__ import annotations

import random
from pathlib import Path

from eval.netgen.plain import PlainNet
from eval.netgen.roads import control_junctions, draw_style

KIND = "arterial"
ZONES_KMH = (30, 50, 50, 60, 70, 80)


def two_way(net: PlainNet, style, a: str, b: str, cls: str, **kw) -> None:
    """Edges a_b and b_a of class cls."""
    net.add(style.road(f"{a}_{b}", a, b, cls, **kw))
    net.add(style.road(f"{b}_{a}", b, a, cls, **kw))


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng, junctions=("signals", "mixed"))
    net = PlainNet(KIND)
    count = rng.randint(3, 5)
    x = 0.0
    net.node("w", x, 0.0)
    main = ["w"]
    for k in range(1, count + 1):
        x += rng.choice((250, 300, 350)) if k == 1 else rng.choice((150, 200, 250, 300, 400))
        signal = rng.random() < (0.85 if style.junctions == "signals" else 0.6)
        net.node(f"j{k}", x, 0.0, "traffic_light" if signal else "priority")
        main.append(f"j{k}")
        sides = rng.choice((("n", "s"), ("n", "s"), ("n",), ("s",)))
        for side in sides:
            length = rng.choice((150, 200, 300))
            net.node(f"j{k}{side}", x + rng.uniform(-20, 20), length if side == "n" else -length)
            two_way(net, style, f"j{k}", f"j{k}{side}", rng.choice(("collector", "local")))
    x += rng.choice((250, 300, 350))
    net.node("e", x, 0.0)
    main.append("e")
    zones = []
    for a, b in zip(main, main[1:]):
        zone = rng.choice(ZONES_KMH)
        zones.append(zone)
        two_way(net, style, a, b, "arterial", speed_kmh=zone)
    control_junctions(net, style, rng)
    net.options = style.netconvert_options()
    net.params = {"junctions": count, "signals": sum(net.nodes[j].type == "traffic_light" for j in main[1:-1]),
                  "zones_kmh": zones, "length_m": round(x), **style.record()}
    return net
