"""The topology of a netgenerate layout (grid, spider, random): netgenerate writes plain XML, of which the node
positions and the edges' end nodes are kept; the layout then gives each street its road class."""
from __future__ import annotations

import math
import random
import shutil
from pathlib import Path
from xml.etree import ElementTree

from eval.netgen.plain import PlainNet
from eval.netgen.roads import Style, control_junctions
from eval.netgen.tools import run_tool

TOPOLOGY_DIR = "netgenerate"


def topology(workdir: Path, args: list) -> tuple[dict[str, tuple[float, float]], list[tuple[str, str, str]]]:
    """(node id -> (x, y), [(edge id, from, to)]) of what netgenerate builds with `args`."""
    tmp = workdir / TOPOLOGY_DIR
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        run_tool("netgenerate", [*args, "--no-turnarounds", "true", "--offset.disable-normalization", "true",
                                 "--xml-validation", "never", "--output-file", "topology.net.xml",
                                 "--plain-output-prefix", "topology"], tmp)
        nodes = {n.get("id"): (float(n.get("x")), float(n.get("y")))
                 for n in ElementTree.parse(tmp / "topology.nod.xml").getroot().iter("node")}
        edges = [(e.get("id"), e.get("from"), e.get("to"))
                 for e in ElementTree.parse(tmp / "topology.edg.xml").getroot().iter("edge")]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return nodes, edges


def street_net(kind: str, nodes: dict[str, tuple[float, float]], edges: list[tuple[str, str, str]],
               class_of: dict[frozenset, str], style: Style, rng: random.Random) -> PlainNet:
    """A PlainNet of the topology: each edge gets the class of its street (the unordered pair of its end nodes),
    junctions are controlled by the style (a right-before-left style has no arterials: they become collectors)."""
    net = PlainNet(kind)
    for nid, (x, y) in sorted(nodes.items()):
        net.node(nid, x, y)
    for eid, src, dst in sorted(edges):
        cls = class_of[frozenset((src, dst))]
        if style.junctions == "right_before_left" and cls == "arterial":
            cls = "collector"
        net.add(style.road(eid, src, dst, cls))
    control_junctions(net, style, rng)
    net.options = style.netconvert_options()
    return net


def direction(nodes: dict[str, tuple[float, float]], src: str, dst: str) -> float:
    """The heading of the straight line src -> dst (rad)."""
    (x0, y0), (x1, y1) = nodes[src], nodes[dst]
    return math.atan2(y1 - y0, x1 - x0)
