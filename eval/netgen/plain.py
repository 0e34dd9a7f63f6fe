"""A network in SUMO's plain-XML terms (nodes, edges, optional lane connections and roundabouts) and its build into
a `.net.xml` with netconvert."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from eval.netgen.tools import run_tool, strip_header

SIDEWALK_WIDTH = 2.0  # m
BIKE_LANE_WIDTH = 1.5  # m
MOTOR_ONLY = "pedestrian bicycle"  # what a motorway or ramp disallows
# the bundled networks' options (sumo_nets/README.md), for every generated network
NETCONVERT_OPTIONS = ["--offset.disable-normalization", "true", "--no-turnarounds", "true", "--tls.allred.time", "2",
                      "--xml-validation", "never", "--no-warnings", "true"]


@dataclass
class Node:
    id: str
    x: float
    y: float
    type: str | None = None  # traffic_light, priority, right_before_left, ...; None: the style decides


@dataclass
class Edge:
    id: str
    src: str
    dst: str
    road: str  # the road class (eval.netgen.roads)
    lanes: int  # car lanes
    speed: float  # m/s
    priority: int = 1
    sidewalk: bool = False
    bike_lane: bool = False
    motor_only: bool = False  # no pedestrians, no bicycles (motorways, ramps)
    shape: tuple[tuple[float, float], ...] = ()  # inner geometry points, from src to dst
    pocket: float = 0.0  # m of an extra left-turn lane before dst (0: none)

    @property
    def side_lanes(self) -> int:
        """Lanes right of the car lanes (sidewalk, bike lane): connection indices start after them."""
        return int(self.sidewalk) + int(self.bike_lane)


@dataclass(frozen=True)
class Connection:
    src: str
    dst: str
    from_lane: int  # car-lane indices (motor-only edges have no side lanes)
    to_lane: int


@dataclass
class PlainNet:
    """What a layout builds: nodes, edges, lane connections where netconvert's guess is not wanted, roundabouts,
    netconvert options of its own (signal programmes) and the parameters it drew (for the network's record)."""

    kind: str
    nodes: dict[str, Node] = field(default_factory=dict)
    edges: dict[str, Edge] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    roundabouts: list[tuple[tuple[str, ...], tuple[str, ...]]] = field(default_factory=list)  # (nodes, edges)
    options: list[str] = field(default_factory=list)
    params: dict = field(default_factory=dict)

    def node(self, id: str, x: float, y: float, type: str | None = None) -> Node:
        self.nodes[id] = Node(id, round(x, 2), round(y, 2), type)
        return self.nodes[id]

    def add(self, edge: Edge) -> Edge:
        if edge.id in self.edges:
            raise ValueError(f"edge {edge.id} defined twice")
        self.edges[edge.id] = edge
        return edge

    def length(self, edge: Edge) -> float:
        """The edge's geometric length from node to node through its shape points (m)."""
        a, b = self.nodes[edge.src], self.nodes[edge.dst]
        pts = [(a.x, a.y), *edge.shape, (b.x, b.y)]
        return sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))


def _edge_xml(net: PlainNet, e: Edge) -> str:
    attrs = {"id": e.id, "from": e.src, "to": e.dst, "priority": e.priority, "numLanes": e.lanes,
             "speed": f"{e.speed:.2f}"}
    if e.shape:
        a, b = net.nodes[e.src], net.nodes[e.dst]
        attrs["shape"] = " ".join(f"{x:.2f},{y:.2f}" for x, y in [(a.x, a.y), *e.shape, (b.x, b.y)])
    if e.sidewalk:
        attrs["sidewalkWidth"] = f"{SIDEWALK_WIDTH:.2f}"
    if e.bike_lane:
        attrs["bikeLaneWidth"] = f"{BIKE_LANE_WIDTH:.2f}"
    if e.motor_only:
        attrs["disallow"] = MOTOR_ONLY
    head = "    <edge " + " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items())
    if e.pocket <= 0:
        return head + "/>"
    lanes = " ".join(str(i) for i in range(e.side_lanes + e.lanes + 1))  # one more lane on the left
    return f'{head}>\n        <split pos="{-e.pocket:.1f}" lanes="{lanes}"/>\n    </edge>'


def write_plain(net: PlainNet, folder: Path, name: str) -> list[str]:
    """NAME.nod.xml, NAME.edg.xml and (with connections) NAME.con.xml in folder; netconvert's input options."""
    nodes = [f'    <node id={quoteattr(n.id)} x="{n.x:.2f}" y="{n.y:.2f}" type="{n.type or "priority"}"/>'
             for n in sorted(net.nodes.values(), key=lambda n: n.id)]
    (folder / f"{name}.nod.xml").write_text("<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
    edges = [_edge_xml(net, e) for e in sorted(net.edges.values(), key=lambda e: e.id)]
    edges += [f'    <roundabout nodes="{" ".join(ns)}" edges="{" ".join(es)}"/>' for ns, es in net.roundabouts]
    (folder / f"{name}.edg.xml").write_text("<edges>\n" + "\n".join(edges) + "\n</edges>\n")
    args = ["--node-files", f"{name}.nod.xml", "--edge-files", f"{name}.edg.xml"]
    if net.connections:
        for c in net.connections:
            if net.edges[c.src].side_lanes or net.edges[c.dst].side_lanes:
                raise ValueError(f"connection {c.src} -> {c.dst}: explicit connections are for motor-only edges")
        cons = [f'    <connection from="{c.src}" to="{c.dst}" fromLane="{c.from_lane}" toLane="{c.to_lane}"/>'
                for c in net.connections]
        (folder / f"{name}.con.xml").write_text("<connections>\n" + "\n".join(cons) + "\n</connections>\n")
        args += ["--connection-files", f"{name}.con.xml"]
    return args


def build_net(net: PlainNet, folder: Path, name: str) -> Path:
    """Write the plain files and run netconvert in folder: NAME.net.xml, header comment removed."""
    inputs = write_plain(net, folder, name)
    crossings = ["--crossings.guess", "true"] if any(e.sidewalk for e in net.edges.values()) else []
    run_tool("netconvert", [*inputs, *NETCONVERT_OPTIONS, *crossings, *net.options, "--output-file",
                            f"{name}.net.xml"], folder)
    path = folder / f"{name}.net.xml"
    strip_header(path)
    return path
