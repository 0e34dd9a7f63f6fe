"""Closed-loop monitors: pure functions of the per-step `StepFrame`s, no simulator.

Every simulation step the episode calls `update(frame)` on each monitor; each returns the `Event`s it saw at that step.
At the end `summary()` gives a flat dict of plain Python values (int, float, bool, None) and `summarize` merges the
summaries of a monitor set into one dict. All geometric rules come from `agent.geometry` and `agent.roadmap`, so the
monitors judge with the same definitions the planner uses.

The scores follow nuPlan's closed-loop metrics (see shared/reference/METHOD_FACTS.md); where this project simplifies
one, the monitor's docstring says how.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Any, Protocol, runtime_checkable

import numpy as np
import shapely
from scipy.signal import savgol_filter

from agent import geometry
from agent.roadmap import RoadMap
from agent.types import Event, StepFrame

STOPPED_SPEED = 0.05  # m/s: below this a road user counts as stopped (nuPlan's threshold)
VRU_CATEGORIES = frozenset({"pedestrian", "bicycle"})
COLLISION_TYPES = ("stopped_ego", "stopped_other", "active_front", "active_rear", "active_lateral")

OVERSPEED_NORMALISER = 2.23  # m/s: nuPlan's max_overspeed_value_threshold

WRONG_WAY_WINDOW = 1.0  # s
WRONG_WAY_FULL = 2.0  # m against traffic in a window below which the score is 1
WRONG_WAY_HALF = 6.0  # m below which the score is 0.5

# nuPlan's comfort bounds
LON_ACCEL_BOUNDS = (-4.05, 2.40)  # m/s^2
MAX_ABS_LAT_ACCEL = 4.89  # m/s^2
MAX_ABS_JERK = 8.37  # m/s^3
MAX_ABS_LON_JERK = 4.13  # m/s^3
MAX_ABS_YAW_ACCEL = 1.93  # rad/s^2
MAX_ABS_YAW_RATE = 0.95  # rad/s


@runtime_checkable
class Monitor(Protocol):
    """A closed-loop monitor: fed every StepFrame, summarised once at the end."""

    name: str

    def update(self, frame: StepFrame) -> list[Event]:
        """Digest one step; return the events seen at it."""
        ...

    def summary(self) -> dict[str, Any]:
        """Flat, JSON-able summary of the whole episode so far."""
        ...


# ---------------------------------------------------------------- shared helpers
_ego_cache: list[Any] = [None, None]  # (frame, corners): the ego box is shared by the monitors of one step


def ego_corners(frame: StepFrame) -> np.ndarray:
    """The ego's box corners (4, 2) in the world frame for a frame (cached for the last frame; do not mutate)."""
    if _ego_cache[0] is frame:
        return _ego_cache[1]
    e = frame.ego
    corners = geometry.box_corners(e.x, e.y, e.yaw, frame.ego_length, frame.ego_width)
    _ego_cache[0], _ego_cache[1] = frame, corners
    return corners


def _near_neighbors(frame: StepFrame, extra_reach) -> np.ndarray:
    """Indices of neighbours whose bounding circle comes within `extra_reach` (m, scalar or per neighbour) of the
    ego's bounding circle: the cheap pre-filter before any box test."""
    nb, e = frame.neighbors, frame.ego
    dx, dy = nb.x - e.x, nb.y - e.y
    reach = 0.5 * math.hypot(frame.ego_length, frame.ego_width) + 0.5 * np.hypot(nb.length, nb.width) + extra_reach
    return np.flatnonzero(dx * dx + dy * dy <= reach * reach)


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


# ---------------------------------------------------------------- 1. collisions
class CollisionMonitor:
    """Oriented-box overlap of the ego against every neighbour, every step (SUMO misses side-swipes and pedestrians).

    One 'collision' event per contact: a pair that stays in contact is reported once and re-arms after it separates
    (after `rearm_time` s apart; 0 = the first step apart). Classification (nuPlan), in this order:
    ego speed < 0.05 m/s -> 'stopped_ego' (not at fault); other speed < 0.05 -> 'stopped_other' (at fault);
    the ego's front bumper segment touches the other box -> 'active_front' (at fault); its rear bumper segment touches
    -> 'active_rear' (not at fault); else 'active_lateral', at fault only while the ego box touches more than one
    normal lane (`RoadMap.normal_lanes_touching`; 0 lanes, i.e. inside a junction, counts as not at fault).

    SUMO's reported pairs (`frame.sumo_collisions`, collider/victim in either order) that involve the ego are matched
    by the other's id: `sumo_reported` in the event says whether SUMO listed the pair at first contact;
    `sumo_confirmed_collisions` counts our contacts SUMO listed at any step of the contact; pairs SUMO lists while our
    box test sees no contact count as `sumo_only_collisions` (once per spell) and give a 'sumo_only_collision' event,
    never a collision. `ego_id` is the ego's SUMO id in those pairs.
    """

    name = "collision"

    def __init__(self, roadmap: RoadMap, ego_id: str = "ego", rearm_time: float = 0.0):
        self.roadmap = roadmap
        self.ego_id = ego_id
        self.rearm_time = rearm_time
        self._contact: dict[str, bool] = {}  # other id in contact -> SUMO has listed this contact
        self._apart: dict[str, tuple[float, bool]] = {}  # other id -> (time it separated, SUMO listed it)
        self._confirmed = 0  # finished contacts SUMO listed
        self._sumo_only: set[str] = set()
        self.collisions = 0
        self.at_fault = 0
        self.at_fault_vru = 0
        self.sumo_only = 0
        self.by_type = dict.fromkeys(COLLISION_TYPES, 0)

    def _overlapping(self, frame: StepFrame, ego_c: np.ndarray) -> dict[str, int]:
        nb = frame.neighbors
        if len(nb) == 0:
            return {}
        cand = _near_neighbors(frame, 0.0)
        if cand.size == 0:
            return {}
        corners = geometry.box_corners(nb.x[cand], nb.y[cand], nb.yaw[cand], nb.length[cand], nb.width[cand])
        hit = geometry.boxes_overlap(ego_c[None], corners)
        return {nb.ids[i]: int(i) for i in cand[hit]}

    def classify(self, frame: StepFrame, ego_c: np.ndarray, other_c: np.ndarray,
                 other_speed: float) -> tuple[str, bool]:
        """nuPlan collision type and whether the ego is at fault, for an ego box touching `other_c` (4, 2)."""
        if frame.ego_speed < STOPPED_SPEED:
            return "stopped_ego", False
        if other_speed < STOPPED_SPEED:
            return "stopped_other", True
        front, rear = geometry.bumper_lines(ego_c)
        if bool(geometry.segment_hits_box(front, other_c)):
            return "active_front", True
        if bool(geometry.segment_hits_box(rear, other_c)):
            return "active_rear", False
        return "active_lateral", len(self.roadmap.normal_lanes_touching(ego_c)) > 1

    def update(self, frame: StepFrame) -> list[Event]:
        ego_id = self.ego_id
        sumo_ids = set()
        for a, b in frame.sumo_collisions:
            if a == ego_id:
                sumo_ids.add(b)
            elif b == ego_id:
                sumo_ids.add(a)
        ego_c = ego_corners(frame)
        now = self._overlapping(frame, ego_c)
        events: list[Event] = []
        nb = frame.neighbors
        for oid, i in now.items():
            if oid in self._contact:
                self._contact[oid] |= oid in sumo_ids
                continue
            apart = self._apart.pop(oid, None)
            if apart is not None:
                if frame.time - apart[0] < self.rearm_time:  # flicker: the same contact goes on
                    self._contact[oid] = apart[1] or oid in sumo_ids
                    continue
                self._confirmed += apart[1]
            other_c = geometry.box_corners(nb.x[i], nb.y[i], nb.yaw[i], nb.length[i], nb.width[i])
            other_speed = float(nb.speed[i])
            kind, at_fault = self.classify(frame, ego_c, other_c, other_speed)
            category = nb.categories[i]
            self.collisions += 1
            self.by_type[kind] += 1
            if at_fault:
                self.at_fault += 1
                if category in VRU_CATEGORIES:
                    self.at_fault_vru += 1
            self._contact[oid] = oid in sumo_ids
            events.append(Event(frame.time, "collision", {
                "other_id": oid, "category": category, "ego_speed": float(frame.ego_speed),
                "other_speed": other_speed, "collision_type": kind, "at_fault": bool(at_fault),
                "sumo_reported": oid in sumo_ids}))
        for oid in [o for o in self._contact if o not in now]:
            self._apart[oid] = (frame.time, self._contact.pop(oid))
        if self._apart:
            for oid in [o for o, (t, _) in self._apart.items() if frame.time - t >= self.rearm_time]:
                self._confirmed += self._apart.pop(oid)[1]
        sumo_only = sumo_ids - now.keys()
        for oid in sorted(sumo_only - self._sumo_only):
            self.sumo_only += 1
            events.append(Event(frame.time, "sumo_only_collision", {"other_id": oid}))
        self._sumo_only = sumo_only
        return events

    def summary(self) -> dict[str, Any]:
        out = {
            "collisions": int(self.collisions),
            "at_fault_collisions": int(self.at_fault),
            "at_fault_collisions_vru": int(self.at_fault_vru),
            "sumo_only_collisions": int(self.sumo_only),
            "sumo_confirmed_collisions": int(self._confirmed + sum(self._contact.values())
                                             + sum(f for _, f in self._apart.values())),
            "no_at_fault_collisions": self.at_fault == 0,
        }
        out.update({f"collisions_{k}": int(v) for k, v in self.by_type.items()})
        return out


# ---------------------------------------------------------------- 2. traffic lights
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


# ---------------------------------------------------------------- 3. speeding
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


# ---------------------------------------------------------------- 4. off-road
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


# ---------------------------------------------------------------- 5. wrong way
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


# ---------------------------------------------------------------- 6. progress
class ProgressMonitor:
    """route_progress (m, the last frame's value), mean_speed (time-weighted commanded speed) and duration (s)."""

    name = "progress"

    def __init__(self):
        self.progress = 0.0
        self.distance = 0.0
        self.duration = 0.0

    def update(self, frame: StepFrame) -> list[Event]:
        self.progress = float(frame.route_progress)
        self.distance += float(frame.ego_speed) * float(frame.dt)
        self.duration += float(frame.dt)
        return []

    def summary(self) -> dict[str, Any]:
        mean = self.distance / self.duration if self.duration > 0 else 0.0
        return {"route_progress": self.progress, "mean_speed": float(mean), "duration": float(self.duration)}


# ---------------------------------------------------------------- 7. comfort
class ComfortMonitor:
    """nuPlan's comfort metrics from the ego pose sequence and the commanded speed.

    Signals (computed at `summary`): S = Savitzky-Golay smoothing (scipy.signal.savgol_filter, polyorder 2, window
    the odd number of samples nearest `window` s, 1.0 s = 11 samples at 0.1 s, 'interp' edges; shrunk to the series
    length on short episodes), D = finite difference over the frame times (numpy.gradient).
    lon_accel = D(S(v)); lon_jerk = D(S(lon_accel)); yaw_rate = D(S(unwrap(yaw))); yaw_accel = D(S(yaw_rate));
    lat_accel = S(v) * yaw_rate; jerk = D(S(hypot(lon_accel, lat_accel))) (rate of change of the acceleration
    magnitude, as nuPlan). Bounds: lon_accel in [-4.05, 2.40], |lat_accel| <= 4.89, |jerk| <= 8.37,
    |lon_jerk| <= 4.13, |yaw_accel| <= 1.93, |yaw_rate| <= 0.95. comfortable: every step within every bound;
    comfort_fraction: the fraction of steps within all bounds. Fewer than 3 frames: all zeros, comfortable.
    """

    name = "comfort"

    def __init__(self, window: float = 1.0, polyorder: int = 2):
        self.window = window
        self.polyorder = polyorder
        self._t: list[float] = []
        self._yaw: list[float] = []
        self._v: list[float] = []

    def update(self, frame: StepFrame) -> list[Event]:
        self._t.append(float(frame.time))
        self._yaw.append(float(frame.ego.yaw))
        self._v.append(float(frame.ego_speed))
        return []

    def signals(self) -> dict[str, np.ndarray]:
        """The six comfort signals (one value per frame)."""
        t = np.asarray(self._t)
        n = len(t)
        if n < 3:
            z = np.zeros(n)
            return {k: z for k in ("lon_accel", "lat_accel", "jerk", "lon_jerk", "yaw_rate", "yaw_accel")}
        dt = float(np.median(np.diff(t)))
        win = int(round(self.window / dt)) if dt > 0 else 3
        win = min(win | 1, n if n % 2 else n - 1)

        def smooth(sig: np.ndarray) -> np.ndarray:
            return savgol_filter(sig, win, self.polyorder, mode="interp") if win > self.polyorder else sig

        def diff(sig: np.ndarray) -> np.ndarray:
            return np.gradient(sig, t)

        v = smooth(np.asarray(self._v))
        lon_accel = diff(v)
        lon_jerk = diff(smooth(lon_accel))
        yaw_rate = diff(smooth(np.unwrap(np.asarray(self._yaw))))
        yaw_accel = diff(smooth(yaw_rate))
        lat_accel = v * yaw_rate
        jerk = diff(smooth(np.hypot(lon_accel, lat_accel)))
        return {"lon_accel": lon_accel, "lat_accel": lat_accel, "jerk": jerk, "lon_jerk": lon_jerk,
                "yaw_rate": yaw_rate, "yaw_accel": yaw_accel}

    def summary(self) -> dict[str, Any]:
        s = self.signals()
        n = len(s["lon_accel"])
        if n == 0:
            ok = np.zeros(0, bool)
        else:
            ok = ((s["lon_accel"] >= LON_ACCEL_BOUNDS[0]) & (s["lon_accel"] <= LON_ACCEL_BOUNDS[1])
                  & (np.abs(s["lat_accel"]) <= MAX_ABS_LAT_ACCEL) & (np.abs(s["jerk"]) <= MAX_ABS_JERK)
                  & (np.abs(s["lon_jerk"]) <= MAX_ABS_LON_JERK) & (np.abs(s["yaw_accel"]) <= MAX_ABS_YAW_ACCEL)
                  & (np.abs(s["yaw_rate"]) <= MAX_ABS_YAW_RATE))

        def mx(a: np.ndarray) -> float:
            return float(np.abs(a).max()) if a.size else 0.0

        return {
            "max_abs_lon_accel": mx(s["lon_accel"]),
            "min_lon_accel": float(s["lon_accel"].min()) if n else 0.0,
            "max_lon_accel": float(s["lon_accel"].max()) if n else 0.0,
            "max_abs_lat_accel": mx(s["lat_accel"]),
            "max_abs_jerk": mx(s["jerk"]),
            "max_abs_lon_jerk": mx(s["lon_jerk"]),
            "max_abs_yaw_rate": mx(s["yaw_rate"]),
            "max_abs_yaw_accel": mx(s["yaw_accel"]),
            "comfortable": bool(ok.all()),
            "comfort_fraction": float(ok.mean()) if n else 1.0,
        }


# ---------------------------------------------------------------- 8. time to collision
class TTCMonitor:
    """Time to collision under constant-velocity projection (nuPlan's TTC, sampled every `step` s up to `horizon`).

    While the ego moves (speed >= 0.05 m/s), the ego and every neighbour are projected along their headings at their
    current speeds to t = step, 2 step, ..., horizon. For each neighbour the first projected time its box overlaps the
    ego's counts when the neighbour is ahead (its centre has positive x in the ego frame now) or that first contact
    touches the ego's front bumper segment. Neighbours already overlapping the ego now are collisions, not TTC, and
    are skipped. The step's TTC is the earliest such time (inf if none). min_ttc: the smallest over the episode (None
    when never finite); ttc_compliant: min_ttc >= threshold or None. 'low_ttc' event when the TTC drops below the
    threshold (entry).
    """

    name = "ttc"

    def __init__(self, horizon: float = 3.0, step: float = 0.3, threshold: float = 0.95):
        self.horizon = horizon
        self.step = step
        self.threshold = threshold
        n = int(math.floor(horizon / step + 1e-9))
        self.times = np.arange(0, n + 1) * step  # t = 0 (now) first
        self.min_ttc = math.inf
        self.low_steps = 0
        self._low = False
        self.last_ttc = math.inf

    def ttc(self, frame: StepFrame) -> tuple[float, str | None]:
        """(TTC in s, the neighbour's id) at a frame; (inf, None) when no projected collision."""
        nb = frame.neighbors
        v = float(frame.ego_speed)
        if v < STOPPED_SPEED or len(nb) == 0:
            return math.inf, None
        e = frame.ego
        cand = _near_neighbors(frame, (v + np.abs(nb.speed)) * self.horizon)
        if cand.size == 0:
            return math.inf, None
        t = self.times
        c, s = math.cos(e.yaw), math.sin(e.yaw)
        nyaw, nsp = nb.yaw[cand], np.asarray(nb.speed[cand], float)
        nlen, nwid = nb.length[cand], nb.width[cand]
        rel_vx, rel_vy = nsp * np.cos(nyaw) - v * c, nsp * np.sin(nyaw) - v * s  # (K,)
        rx = (nb.x[cand] - e.x)[None] + rel_vx[None] * t[:, None]  # (T, K) centre offsets over time
        ry = (nb.y[cand] - e.y)[None] + rel_vy[None] * t[:, None]
        r_sum = 0.5 * math.hypot(frame.ego_length, frame.ego_width) + 0.5 * np.hypot(nlen, nwid)
        close = rx * rx + ry * ry <= (r_sum * r_sum)[None]  # boxes can only touch where the circles do
        ti, ki = np.nonzero(close)  # row-major: ascending time
        if ti.size == 0 or not (ti > 0).any():
            return math.inf, None
        # oriented-box test on the close (time, neighbour) pairs only
        ex, ey = e.x + v * c * t[ti], e.y + v * s * t[ti]
        ego_c = geometry.box_corners(ex, ey, e.yaw, frame.ego_length, frame.ego_width)  # (P, 4, 2)
        nb_c = geometry.box_corners(ex + rx[ti, ki], ey + ry[ti, ki], nyaw[ki], nlen[ki], nwid[ki])
        hit = geometry.boxes_overlap(ego_c, nb_c)
        now_hit = np.zeros(cand.size, bool)
        now_hit[ki[(ti == 0) & hit]] = True  # already in contact: a collision, not a TTC
        valid = hit & (ti > 0) & ~now_hit[ki]
        if not valid.any():
            return math.inf, None
        p = np.flatnonzero(valid)
        _, first = np.unique(ki[p], return_index=True)  # each neighbour's first contact (pairs in time order)
        p = p[first]
        k = ki[p]
        ahead = ((nb.x[cand][k] - e.x) * c + (nb.y[cand][k] - e.y) * s) > 0.0
        front_hit = geometry.segment_hits_box(geometry.bumper_lines(ego_c[p])[0], nb_c[p])
        ok = ahead | front_hit
        if not ok.any():
            return math.inf, None
        j = p[ok][np.argmin(ti[p[ok]])]
        return float(t[ti[j]]), nb.ids[int(cand[ki[j]])]

    def update(self, frame: StepFrame) -> list[Event]:
        ttc, other = self.ttc(frame)
        self.last_ttc = ttc
        self.min_ttc = min(self.min_ttc, ttc)
        low = ttc < self.threshold
        events: list[Event] = []
        if low:
            self.low_steps += 1
            if not self._low:
                events.append(Event(frame.time, "low_ttc", {"ttc": ttc, "other_id": other}))
        self._low = low
        return events

    def summary(self) -> dict[str, Any]:
        finite = math.isfinite(self.min_ttc)
        return {"min_ttc": float(self.min_ttc) if finite else None,
                "ttc_compliant": (not finite) or self.min_ttc >= self.threshold,
                "low_ttc_steps": int(self.low_steps)}


# ---------------------------------------------------------------- the set
def default_monitors(roadmap: RoadMap, ego_id: str = "ego") -> list[Monitor]:
    """The full monitor set of an episode, in a fixed order."""
    return [CollisionMonitor(roadmap, ego_id=ego_id), TrafficLightMonitor(), SpeedingMonitor(), OffRoadMonitor(roadmap),
            WrongWayMonitor(roadmap), ProgressMonitor(), ComfortMonitor(), TTCMonitor()]


def _plain(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


def summarize(monitors: list[Monitor]) -> dict[str, Any]:
    """Merge the monitors' summaries into one flat dict of plain Python values (a key twice is an error)."""
    out: dict[str, Any] = {}
    for m in monitors:
        for k, v in m.summary().items():
            if k in out:
                raise ValueError(f"summary key {k!r} from monitor {m.name!r} is already taken")
            out[k] = _plain(v)
    return out


def update_all(monitors: list[Monitor], frame: StepFrame) -> list[Event]:
    """Feed one frame to every monitor; their events in monitor order."""
    events: list[Event] = []
    for m in monitors:
        events.extend(m.update(frame))
    return events
