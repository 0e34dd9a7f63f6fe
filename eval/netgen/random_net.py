"""Random layouts (netgenerate --rand): irregular two-way streets, each of a random class."""
from __future__ import annotations

import random
from pathlib import Path

from eval.netgen.netgenerate import street_net, topology
from eval.netgen.plain import PlainNet
from eval.netgen.roads import draw_style

KIND = "random"


def generate(rng: random.Random, workdir: Path) -> PlainNet:
    style = draw_style(rng)
    iterations = rng.randint(25, 60)
    args = ["--rand", "--rand.iterations", iterations, "--rand.min-distance", 120, "--rand.max-distance", 280,
            "--rand.min-angle", 45, "--bidi-probability", 1.0, "--seed", rng.randrange(1 << 30)]
    if rng.random() < 0.5:
        args += ["--rand.grid", "true"]
    nodes, edges = topology(workdir, args)
    streets = sorted({tuple(sorted((s, d))) for _, s, d in edges})
    weights = {"arterial": 1, "collector": 2, "local": 2}
    classes = {frozenset(s): rng.choices(list(weights), list(weights.values()))[0] for s in streets}
    net = street_net(KIND, nodes, edges, classes, style, rng)
    net.params = {"iterations": iterations, "grid_placed": "--rand.grid" in args, **style.record()}
    return net
