"""T and Y junctions (plain-XML template): a through road with one or two three-arm junctions, the side arm at a
right angle (T) or an acute or obtuse one (Y), each junction signalised, priority-controlled or right before left."""
from __future__ import annotations

import math
import random
from pathlib import Path

from eval.netgen.arterial import two_way
from eval.netgen.plain import PlainNet
from eval.netgen.roads import control_junctions, draw_style

KIND = "junction"
Y_ANGLES_DEG = (35, 45, 60, 120, 135, 145)
CONTROL = {"signals": ("traffic_light",), "mixed": ("traffic_light", "priority"), "priority": ("priority",),
           "right_before_left": ("right_before_left",)}


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng)
    main_cls = rng.choice(("arterial", "collector"))
    side_cls = "local" if style.junctions == "right_before_left" else rng.choice(("collector", "local"))
    if style.junctions == "right_before_left":
        main_cls = "collector"
    net = PlainNet(KIND)
    count = rng.randint(1, 2)
    x = 0.0
    net.node("w", x, 0.0)
    main, shapes = ["w"], []
    for k in range(1, count + 1):
        x += rng.choice((300, 350, 400, 450))
        net.node(f"j{k}", x, 0.0, rng.choice(CONTROL[style.junctions]))
        main.append(f"j{k}")
        shape = rng.choice(("T", "Y"))
        angle = math.radians(90.0 if shape == "T" else rng.choice(Y_ANGLES_DEG))
        angle *= rng.choice((1, -1))  # north or south of the through road
        length = rng.choice((300, 400, 500))
        net.node(f"j{k}s", x + length * math.cos(angle), length * math.sin(angle))
        two_way(net, style, f"j{k}", f"j{k}s", side_cls)
        shapes.append(f"{shape}{round(math.degrees(angle))}")
    x += rng.choice((300, 400, 450))
    net.node("e", x, 0.0)
    main.append("e")
    for a, b in zip(main, main[1:]):
        two_way(net, style, a, b, main_cls)
    control_junctions(net, style, rng)
    net.options = style.netconvert_options()
    net.params = {"junctions": shapes, "control": [net.nodes[j].type for j in main[1:-1]], "main": main_cls,
                  "side": side_cls, **style.record()}
    return net
