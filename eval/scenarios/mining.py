"""Scenario mining: tag candidate start frames of an expert (reference) log with nuPlan-like scenario types.

A tagger sees the log rows from the start frame on (0.1 s apart; agents in the world frame) and the lane samples the
`LaneSampler` observer took at each planning instant; it says whether the 15 s that follow are of its type.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from agent.sumocfg import config_files, open_xml
from agent.types import Plan, Scene

STEPS_PER_S = 10
CANDIDATE_EVERY = 1.0  # s between candidate start frames
MIN_HISTORY = 3.0  # s of expert driving before a start frame (the planner's history)
WINDOW = 15.0  # s

SCENARIO_TYPES = (
    "starting_left_turn", "starting_right_turn", "starting_straight_traffic_light_intersection_traversal",
    "stopping_with_lead", "following_lane_with_lead", "changing_lane", "near_multiple_vehicles",
    "high_magnitude_speed", "low_magnitude_speed", "stationary_in_traffic", "waiting_for_pedestrian_to_cross",
    "behind_long_vehicle", "merging_from_ramp", "traversing_roundabout",
)
VEHICLES = ("vehicle", "truck", "bus")


@dataclass(frozen=True, slots=True)
class LaneSample:
    t: float
    lane: str  # the ego's current lane ('' when unknown)
    dead_end: bool  # the current lane cannot continue the route (a lane change is due)
    signal: tuple[str, float] | None  # (state, distance to the stop line in m) of the next signal


class LaneSampler:
    """Episode observer: the ego's lane and next signal at each planning instant."""

    def __init__(self):
        self.samples: list[LaneSample] = []

    def on_plan(self, scene: Scene, plan: Plan | None, origin) -> None:
        path = scene.paths[0] if scene.paths else None
        self.samples.append(LaneSample(round(scene.time, 2), path.lane_ids[0] if path and path.lane_ids else "",
                                       bool(path.dead_end) if path else False,
                                       (tl.state, tl.distance) if (tl := scene.traffic_light) else None))

    def on_step(self, frame, events) -> None:
        pass


def roundabout_edges(sumocfg: Path) -> frozenset[str]:
    """Edges SUMO marks as roundabout edges in the scenario's network file (plain or gzipped)."""
    edges: set[str] = set()
    for path in config_files(sumocfg, "net-file"):
        with open_xml(path) as f:
            for _, el in ElementTree.iterparse(f):
                if el.tag == "roundabout":
                    edges.update(el.get("edges", "").split())
    return frozenset(edges)


class Window:
    """The rows and lane samples of one candidate scenario, with the ego's signals as arrays."""

    def __init__(self, rows: list[dict], samples: list[LaneSample], roundabout: frozenset[str]):
        self.rows = rows
        self.samples = samples
        self.roundabout = roundabout
        ego = np.array([r["ego"] for r in rows], float)
        self.x, self.y, self.yaw = ego[:, 0], ego[:, 1], np.unwrap(ego[:, 2])
        self.v = np.array([r["v"] for r in rows], float)
        self.progress = np.array([r["progress"] for r in rows], float)

    def at(self, seconds: float) -> int:
        return min(len(self.rows) - 1, int(round(seconds * STEPS_PER_S)))

    def dyaw(self, a: float, b: float) -> float:
        return float(self.yaw[self.at(b)] - self.yaw[self.at(a)])

    def ahead(self, i: int, max_x: float, max_y: float, categories=VEHICLES) -> list[list]:
        """Agents of the given categories in front of the ego at row i: 0 < x < max_x, |y| < max_y (ego frame),
        roughly in the ego's direction for vehicles. Each item: [id, category, x, y, yaw, length, width, speed]."""
        x0, y0, yaw0 = self.x[i], self.y[i], self.yaw[i]
        c, s = math.cos(yaw0), math.sin(yaw0)
        out = []
        for a in self.rows[i]["agents"]:
            if a[1] not in categories:
                continue
            dx, dy = a[2] - x0, a[3] - y0
            lx, ly = dx * c + dy * s, -dx * s + dy * c
            same_way = abs((a[4] - yaw0 + math.pi) % (2 * math.pi) - math.pi) < 0.6
            if 0 < lx < max_x and abs(ly) < max_y and (same_way or categories != VEHICLES):
                out.append([*a[:2], lx, ly, *a[4:]])
        return sorted(out, key=lambda a: a[2])

    def lead(self, i: int, max_x: float = 30.0) -> list | None:
        found = self.ahead(i, max_x, 1.8)
        return found[0] if found else None

    def lanes(self, until: float) -> list[LaneSample]:
        t0 = self.rows[0]["t"]
        return [s for s in self.samples if t0 - 1e-6 <= s.t <= t0 + until + 1e-6]


def _changes_lane(w: Window, until: float, direction: int = 0) -> bool:
    """The ego moves to another lane of the same edge within `until` s (direction +1 left, -1 right, 0 either)."""
    samples = [s for s in w.lanes(until) if s.lane and not s.lane.startswith(":")]
    for a, b in zip(samples, samples[1:]):
        ea, _, ia = a.lane.rpartition("_")
        eb, _, ib = b.lane.rpartition("_")
        if ea == eb and ia != ib and (direction == 0 or (int(ib) - int(ia)) * direction > 0):
            return True
    return False


def _in_roundabout(w: Window, until: float) -> bool:
    return any(s.lane.rpartition("_")[0] in w.roundabout for s in w.lanes(until))


def starting_left_turn(w: Window) -> bool:
    return w.dyaw(0, 10) > 0.8 and abs(w.dyaw(0, 1)) < 0.2 and not _in_roundabout(w, 10)


def starting_right_turn(w: Window) -> bool:
    return w.dyaw(0, 10) < -0.8 and abs(w.dyaw(0, 1)) < 0.2 and not _in_roundabout(w, 10)


def starting_straight_traffic_light_intersection_traversal(w: Window) -> bool:
    first = w.lanes(0.5)
    if not first or first[0].signal is None or not first[0].signal[1] < 40.0:
        return False
    crossed = w.progress[-1] - w.progress[0] > first[0].signal[1] + 10.0
    return crossed and abs(w.dyaw(0, WINDOW)) < 0.3


def stopping_with_lead(w: Window) -> bool:
    return w.v[0] > 3.0 and float(w.v[: w.at(10)].min()) < 0.3 and w.lead(0) is not None


def following_lane_with_lead(w: Window) -> bool:
    moving = float(w.v[: w.at(8)].min()) > 3.0
    return (moving and w.lead(0) is not None and w.lead(w.at(5)) is not None and abs(w.dyaw(0, 8)) < 0.3
            and not _changes_lane(w, 8))


def changing_lane(w: Window) -> bool:
    return _changes_lane(w, 8) and abs(w.dyaw(0, 8)) < 0.5 and not _in_roundabout(w, 8)


def near_multiple_vehicles(w: Window) -> bool:
    x0, y0 = w.x[0], w.y[0]
    near = [a for a in w.rows[0]["agents"] if a[1] in VEHICLES and math.hypot(a[2] - x0, a[3] - y0) < 20.0]
    return len(near) >= 6 and w.v[0] > 0.5


def high_magnitude_speed(w: Window) -> bool:
    return w.v[0] >= 16.0


def low_magnitude_speed(w: Window) -> bool:
    head = w.v[: w.at(3)]
    return 0.3 <= w.v[0] <= 3.0 and 0.3 <= float(head.mean()) <= 3.0


def stationary_in_traffic(w: Window) -> bool:
    if float(w.v[: w.at(2)].max()) > 0.1:
        return False
    lead = w.lead(0, 12.0)
    first = w.lanes(0.5)
    red = bool(first and first[0].signal and first[0].signal[0] == "red" and first[0].signal[1] < 15.0)
    return (lead is not None and lead[7] < 0.5) or red


def waiting_for_pedestrian_to_cross(w: Window) -> bool:
    return w.v[0] < 3.0 and bool(w.ahead(0, 15.0, 6.0, ("pedestrian",)))


def behind_long_vehicle(w: Window) -> bool:
    lead = w.lead(0)
    return lead is not None and lead[5] >= 7.5


def merging_from_ramp(w: Window) -> bool:
    dead = any(s.dead_end for s in w.lanes(8))
    fast = any((r.get("limit") or 0.0) >= 20.0 for r in w.rows[: w.at(10)])
    return dead and fast and _changes_lane(w, 10, direction=+1)


def traversing_roundabout(w: Window) -> bool:
    return _in_roundabout(w, 8)


TAGGERS = {name: globals()[name] for name in SCENARIO_TYPES}


def tag_log(rows: list[dict], samples: list[LaneSample], roundabout: frozenset[str]) -> list[tuple[float, list[str]]]:
    """(start time, scenario types) for every candidate start frame of an expert log that has a full window ahead."""
    if not rows:
        return []
    n = int(round(WINDOW * STEPS_PER_S))
    first = int(round(MIN_HISTORY * STEPS_PER_S))
    every = int(round(CANDIDATE_EVERY * STEPS_PER_S))
    out = []
    for i in range(first, len(rows) - n, every):
        w = Window(rows[i:i + n + 1], samples, roundabout)
        types = [name for name, tagger in TAGGERS.items() if tagger(w)]
        if types:
            out.append((round(float(rows[i]["t"]), 1), types))
    return out
