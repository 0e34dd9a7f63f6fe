"""Road classes and a network's style: the speed limit, lanes, sidewalks and bike lanes of each class, how junctions
are controlled (signals with protected or permissive lefts, priority, right before left) and turn pockets. A layout
draws one style per network and makes its edges with `Style.road`."""
from __future__ import annotations

import random
from dataclasses import dataclass, field

from eval.netgen.plain import Edge, PlainNet

KMH = 1 / 3.6


@dataclass(frozen=True)
class RoadClass:
    speeds_kmh: tuple[int, ...]  # the limits a network may draw for this class
    lanes: tuple[int, int]  # car lanes per direction, min and max
    sidewalk: float  # probability that a network gives this class sidewalks
    bike_lane: float  # probability of bike lanes (where there are sidewalks)
    priority: int  # right of way at priority junctions (higher wins)
    motor_only: bool = False


ROAD_CLASSES = {
    "local": RoadClass((30, 40, 50), (1, 1), 0.9, 0.4, 1),
    "collector": RoadClass((40, 50, 60), (1, 2), 0.9, 0.4, 2),
    "arterial": RoadClass((50, 60, 70, 80), (2, 3), 0.8, 0.3, 3),
    "rural": RoadClass((60, 70, 80, 90, 100), (1, 2), 0.0, 0.0, 3),
    "motorway": RoadClass((100, 110, 120, 130), (2, 4), 0.0, 0.0, 5, motor_only=True),
    "ramp": RoadClass((60, 70, 80), (1, 1), 0.0, 0.0, 4, motor_only=True),
}
RANK = {"local": 0, "collector": 1, "rural": 2, "arterial": 2, "ramp": 3, "motorway": 4}
JUNCTION_STYLES = ("signals", "mixed", "priority", "right_before_left")


@dataclass
class Style:
    """One network's draws per road class, and its junction control."""

    speed: dict[str, float] = field(default_factory=dict)  # m/s
    lanes: dict[str, int] = field(default_factory=dict)
    sidewalk: dict[str, bool] = field(default_factory=dict)
    bike_lane: dict[str, bool] = field(default_factory=dict)
    junctions: str = "signals"
    left_green: int = 0  # s of a protected left phase where a left pocket exists; 0: lefts are permissive only
    tls_layout: str = "opposites"
    cycle: int = 90  # s
    pocket: float = 0.0  # m of the left-turn pockets at signalised approaches (0: none)

    def road(self, id: str, src: str, dst: str, cls: str, shape=(), lanes: int | None = None,
             speed_kmh: float | None = None) -> Edge:
        """An edge of road class `cls` with this style's limit, lanes, sidewalks and bike lanes."""
        rc = ROAD_CLASSES[cls]
        return Edge(id, src, dst, cls, lanes or self.lanes[cls],
                    round(speed_kmh * KMH if speed_kmh else self.speed[cls], 2), rc.priority,
                    sidewalk=self.sidewalk[cls], bike_lane=self.bike_lane[cls], motor_only=rc.motor_only,
                    shape=tuple(shape))

    def netconvert_options(self) -> list[str]:
        return ["--tls.left-green.time", str(self.left_green), "--tls.layout", self.tls_layout,
                "--tls.cycle.time", str(self.cycle)]

    def record(self) -> dict:
        """What was drawn, for the network's record (limits in km/h)."""
        return {"speed_kmh": {c: round(v / KMH) for c, v in self.speed.items()}, "lanes": dict(self.lanes),
                "sidewalk": dict(self.sidewalk), "bike_lane": dict(self.bike_lane), "junctions": self.junctions,
                "left_green_s": self.left_green, "tls_layout": self.tls_layout, "cycle_s": self.cycle,
                "pocket_m": self.pocket}


def draw_style(rng: random.Random, junctions: tuple[str, ...] = JUNCTION_STYLES) -> Style:
    """A style: per class a limit, a lane count, sidewalks and bike lanes; a junction style from `junctions`."""
    style = Style()
    for name, rc in ROAD_CLASSES.items():
        style.speed[name] = round(rng.choice(rc.speeds_kmh) * KMH, 2)
        style.lanes[name] = rng.randint(*rc.lanes)
        style.sidewalk[name] = rng.random() < rc.sidewalk
        style.bike_lane[name] = style.sidewalk[name] and rng.random() < rc.bike_lane
    style.junctions = rng.choice(junctions)
    if style.junctions == "right_before_left":  # a residential area: slow, narrow streets
        for name in ("local", "collector"):
            style.speed[name] = min(style.speed[name], round(rng.choice((30, 40)) * KMH, 2))
            style.lanes[name] = 1
    style.left_green = rng.choice((0, 0, 6, 8, 10))
    style.tls_layout = rng.choice(("opposites", "opposites", "incoming"))
    style.cycle = rng.choice((60, 75, 90))
    style.pocket = rng.choice((0.0, 30.0, 45.0, 60.0))
    return style


def control_junctions(net: PlainNet, style: Style, rng: random.Random) -> None:
    """Set the type of every node where three or more roads meet from the classes meeting there and the style;
    give signalised approaches left-turn pockets."""
    for node in net.nodes.values():
        if node.type is not None:  # a layout's own choice stays
            continue
        roads = {frozenset((e.src, e.dst)): e for e in net.edges.values() if node.id in (e.src, e.dst)}
        if len(roads) < 3:
            node.type = "priority"
            continue
        top = max(RANK[e.road] for e in roads.values())
        if style.junctions == "signals":
            node.type = "traffic_light" if top >= 1 or rng.random() < 0.5 else "priority"
        elif style.junctions == "mixed":
            node.type = ("traffic_light" if top >= 2 else "priority" if top == 1 else "right_before_left")
        elif style.junctions == "right_before_left":
            node.type = "right_before_left" if top <= 1 else "priority"
        else:
            node.type = "priority"
    if style.pocket <= 0:
        return
    for e in net.edges.values():
        if (net.nodes[e.dst].type == "traffic_light" and RANK[e.road] >= 1
                and net.length(e) > style.pocket + 40.0 and len({x.src for x in net.edges.values()
                                                                  if x.dst == e.dst}) >= 3):
            e.pocket = style.pocket
