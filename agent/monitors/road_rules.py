"""Rules of the road: red and yellow stop lines, speed limits, the drivable area and the direction of traffic."""
from __future__ import annotations

import math
from collections import deque
from typing import Any

import shapely

from agent import geometry
from agent.monitors.base import ego_corners
from agent.roadmap import RoadMap
from agent.types import Event, StepFrame

OVERSPEED_NORMALISER = 2.23  # m/s: nuPlan's max_overspeed_value_threshold

WRONG_WAY_WINDOW = 1.0  # s
WRONG_WAY_FULL = 2.0  # m against traffic in a window below which the score is 1
WRONG_WAY_HALF = 6.0  # m below which the score is 0.5


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


class TrafficLightMonitor:
    """Stop-line crossings on red and on yellow, counted apart.

    A crossing: the front bumper's path this step (`ego_front_prev` -> `ego_front`) meets a candidate stop line
    (`geometry.segments_intersect`) and ends strictly off the line (a bumper that stops on the line has not crossed
    it yet; it crosses on the step that leaves it). State 'red' (or 'r') -> 'red_light', 'yellow' (or 'y') ->
    'yellow_light'; other states are passes. The same (tls, link) is counted at most once per `rearm_time` s.
    """

    name = "traffic_light"

    def __init__(self, rearm_time: float = 2.0):
        self.rearm_time = rearm_time
        self.red = 0
        self.yellow = 0
        self._last: dict[tuple[str, int], float] = {}

    def update(self, frame: StepFrame) -> list[Event]:
        events: list[Event] = []
        p, q = frame.ego_front_prev, frame.ego_front
        if not frame.stop_lines or (p[0] == q[0] and p[1] == q[1]):
            return events
        for line in frame.stop_lines:
            state = line.state.lower()
            if state in ("red", "r"):
                kind = "red_light"
            elif state in ("yellow", "y"):
                kind = "yellow_light"
            else:
                continue
            if not geometry.segments_intersect(p, q, line.a, line.b) or _orient(line.a, line.b, q) == 0.0:
                continue
            key = (line.tls_id, line.link_index)
            last = self._last.get(key)
            if last is not None and frame.time - last < self.rearm_time:
                continue
            self._last[key] = frame.time
            if kind == "red_light":
                self.red += 1
            else:
                self.yellow += 1
            events.append(Event(frame.time, kind, {"tls_id": line.tls_id, "link_index": int(line.link_index),
                                                   "ego_speed": float(frame.ego_speed)}))
        return events

    def summary(self) -> dict[str, Any]:
        return {"red_light_crossings": int(self.red), "yellow_light_crossings": int(self.yellow)}


class SpeedingMonitor:
    """The commanded speed against the approach lane's limit (frames with a nan limit count as not speeding).

    overspeed_i = max(0, ego_speed_i - (speed_limit_i + tolerance)) at step i, with dt_i its step length.
    speeding_seconds = sum of dt_i where overspeed_i > 0; max_overspeed = max_i overspeed_i;
    speed_limit_compliance = clip(1 - (sum_i overspeed_i dt_i / sum_i dt_i) / 2.23, 0, 1), i.e. one minus the
    time-weighted mean overspeed over the whole episode (nan-limit steps included as 0) normalised by nuPlan's
    2.23 m/s. One 'speeding' event when a spell of overspeed starts.
    """

    name = "speeding"

    def __init__(self, tolerance: float = 0.0):
        self.tolerance = tolerance
        self.seconds = 0.0
        self.max_over = 0.0
        self.over_integral = 0.0
        self.duration = 0.0
        self._speeding = False

    def update(self, frame: StepFrame) -> list[Event]:
        dt = float(frame.dt)
        self.duration += dt
        limit = frame.speed_limit
        over = 0.0
        if limit is not None and not math.isnan(limit):
            over = float(frame.ego_speed) - float(limit) - self.tolerance
            over = over if over > 1e-9 else 0.0
        events: list[Event] = []
        if over > 0.0:
            self.seconds += dt
            self.over_integral += over * dt
            self.max_over = max(self.max_over, over)
            if not self._speeding:
                events.append(Event(frame.time, "speeding", {"speed": float(frame.ego_speed),
                                                             "speed_limit": float(limit)}))
        self._speeding = over > 0.0
        return events

    def summary(self) -> dict[str, Any]:
        mean_over = self.over_integral / self.duration if self.duration > 0 else 0.0
        score = min(1.0, max(0.0, 1.0 - mean_over / OVERSPEED_NORMALISER))
        return {"speeding_seconds": float(self.seconds), "max_overspeed": float(self.max_over),
                "speed_limit_compliance": float(score)}


class OffRoadMonitor:
    """`geometry.is_offroad` of the ego box against `roadmap.drivable_area` (a corner more than 0.3 m outside).

    Fast path: when all four corners lie inside the (prepared) drivable area the distance is 0 and no distance query
    runs. 'offroad' event on entry; offroad_seconds, max_offroad_distance (m, largest corner distance seen, within the
    tolerance included), drivable_area_compliant (never off-road).
    """

    name = "offroad"

    def __init__(self, roadmap: RoadMap):
        self.drivable = roadmap.drivable_area
        shapely.prepare(self.drivable)
        self.seconds = 0.0
        self.max_dist = 0.0
        self._off = False
        self.entries = 0

    def update(self, frame: StepFrame) -> list[Event]:
        corners = ego_corners(frame)
        if bool(shapely.contains_xy(self.drivable, corners[:, 0], corners[:, 1]).all()):
            dist, off = 0.0, False
        else:
            dist = float(geometry.offroad_distance(corners, self.drivable))
            off = bool(geometry.is_offroad(corners, self.drivable))
        self.max_dist = max(self.max_dist, dist)
        events: list[Event] = []
        if off:
            self.seconds += float(frame.dt)
            if not self._off:
                self.entries += 1
                events.append(Event(frame.time, "offroad", {"distance": dist}))
        self._off = off
        return events

    def summary(self) -> dict[str, Any]:
        return {"offroad_seconds": float(self.seconds), "max_offroad_distance": float(self.max_dist),
                "drivable_area_compliant": self.entries == 0}


class WrongWayMonitor:
    """Driving against traffic: the ego centre is on normal lanes and its heading differs by more than pi/2 from each.

    The distance driven at such a step (the centre's displacement since the previous frame) counts as against
    traffic. wrong_way_max_1s is the largest sum of those distances over any 1 s window of steps (times in (t-1, t]);
    driving_direction_compliance (nuPlan) = 1 if it is < 2 m, 0.5 if < 6 m, else 0. Junctions (no normal lane under
    the centre) never count. 'wrong_way' event on entry.
    """

    name = "wrong_way"

    def __init__(self, roadmap: RoadMap, window: float = WRONG_WAY_WINDOW):
        self.roadmap = roadmap
        self.window = window
        self._recent: deque[tuple[float, float]] = deque()
        self._sum = 0.0
        self.max_window = 0.0
        self.total = 0.0
        self._prev: tuple[float, float] | None = None
        self._against = False

    def against_traffic(self, x: float, y: float, yaw: float) -> tuple[bool, list[str]]:
        lanes = self.roadmap.normal_lanes_at(x, y)
        if not lanes:
            return False, lanes
        for lane_id in lanes:
            if abs(float(geometry.wrap_angle(yaw - self.roadmap.lane_heading_at(lane_id, x, y)))) <= 0.5 * math.pi:
                return False, lanes
        return True, lanes

    def update(self, frame: StepFrame) -> list[Event]:
        e = frame.ego
        step = 0.0 if self._prev is None else math.hypot(e.x - self._prev[0], e.y - self._prev[1])
        self._prev = (e.x, e.y)
        against, lanes = self.against_traffic(e.x, e.y, e.yaw)
        events: list[Event] = []
        if against:
            self._recent.append((frame.time, step))
            self._sum += step
            self.total += step
            if not self._against:
                events.append(Event(frame.time, "wrong_way", {"lanes": list(lanes)}))
        self._against = against
        while self._recent and self._recent[0][0] <= frame.time - self.window + 1e-6:
            self._sum -= self._recent.popleft()[1]
        if not self._recent:
            self._sum = 0.0  # no float drift
        self.max_window = max(self.max_window, self._sum)
        return events

    def summary(self) -> dict[str, Any]:
        m = self.max_window
        score = 1.0 if m < WRONG_WAY_FULL else (0.5 if m < WRONG_WAY_HALF else 0.0)
        return {"wrong_way_max_1s": float(m), "wrong_way_distance": float(self.total),
                "driving_direction_compliance": score}
