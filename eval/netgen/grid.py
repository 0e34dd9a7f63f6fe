"""Grid layouts (netgenerate --grid): one or two arterials through the grid, the other streets collectors or local."""
from __future__ import annotations

import random
from pathlib import Path

from eval.netgen.netgenerate import street_net, topology
from eval.netgen.plain import PlainNet
from eval.netgen.roads import draw_style

KIND = "grid"


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng)
    nx, ny = rng.randint(3, 5), rng.randint(3, 5)
    lx, ly = rng.choice((150, 180, 200, 250)), rng.choice((150, 180, 200, 250))
    attach = rng.choice((150, 200, 250))
    nodes, edges = topology(workdir, ["--grid", "--grid.x-number", nx, "--grid.y-number", ny, "--grid.x-length", lx,
                                      "--grid.y-length", ly, "--grid.attach-length", attach])

    def street(src: str, dst: str) -> tuple[str, int]:  # ('h', y) for an east-west street, ('v', x) north-south
        (x0, y0), (x1, y1) = nodes[src], nodes[dst]
        return ("h", round(y0)) if abs(y1 - y0) < 1.0 else ("v", round(x0))

    streets = sorted({street(s, d) for _, s, d in edges})
    inner = [s for s in streets if s[0] == "h"][1:-1] + [s for s in streets if s[0] == "v"][1:-1]
    arterials = set(rng.sample(inner, k=min(len(inner), rng.randint(0, 2))))
    classes = {s: "arterial" if s in arterials else rng.choice(("collector", "local")) for s in streets}
    class_of = {frozenset((s, d)): classes[street(s, d)] for _, s, d in edges}
    net = street_net(KIND, nodes, edges, class_of, style, rng)
    net.params = {"junctions": f"{nx}x{ny}", "block_m": [lx, ly], "attach_m": attach, "arterials": len(arterials),
                  **style.record()}
    return net
