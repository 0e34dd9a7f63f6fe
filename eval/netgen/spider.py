"""Spider layouts (netgenerate --spider): radial roads (arterials or collectors) and rings (collectors or local)."""
from __future__ import annotations

import math
import random
from pathlib import Path

from eval.netgen.netgenerate import direction, street_net, topology
from eval.netgen.plain import PlainNet
from eval.netgen.roads import draw_style

KIND = "spider"


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng)
    arms, circles = rng.randint(4, 6), rng.randint(2, 4)
    radius = rng.choice((100, 130, 160))
    omit_center = rng.random() < 0.3
    args = ["--spider", "--spider.arm-number", arms, "--spider.circle-number", circles, "--spider.space-radius",
            radius, "--spider.attach-length", rng.choice((150, 200))]
    nodes, edges = topology(workdir, args + (["--spider.omit-center", "true"] if omit_center else []))
    cx = sum(x for x, _ in nodes.values()) / len(nodes)
    cy = sum(y for _, y in nodes.values()) / len(nodes)
    radial_cls, ring_cls = rng.choice((("arterial", "collector"), ("collector", "local"), ("arterial", "local")))

    def is_radial(src: str, dst: str) -> bool:
        outward = math.atan2(nodes[src][1] - cy, nodes[src][0] - cx)
        if math.dist(nodes[src], (cx, cy)) < 1.0:
            return True
        return abs(math.sin(direction(nodes, src, dst) - outward)) < 0.3

    class_of = {frozenset((s, d)): radial_cls if is_radial(s, d) else ring_cls for _, s, d in edges}
    net = street_net(KIND, nodes, edges, class_of, style, rng)
    net.params = {"arms": arms, "circles": circles, "ring_spacing_m": radius, "omit_center": omit_center,
                  "radial": radial_cls, "ring": ring_cls, **style.record()}
    return net
