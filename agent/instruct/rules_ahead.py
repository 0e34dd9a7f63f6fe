"""What the route ahead holds for the rules: the next speed-limit change, the next pedestrian crossing and the
cyclists in or beside the ego's lane, all measured along the current lane's route path (`scene.paths[0]`).

Pure functions of a Scene and the prompts' rules, shared by the prompt renderer and the chain labeller.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from agent import geometry
from agent.instruct.objects import RenderedObject, corrected_category
from agent.instruct.settings import Rules
from agent.types import Scene

LIMIT_CHANGE = 0.05  # m/s: a smaller difference is the same limit


@dataclass(frozen=True)
class LimitChange:
    distance: float  # m from the ego's front bumper along the route to where the new limit starts
    limit: float  # m/s


@dataclass(frozen=True)
class CrossingAhead:
    distance: float  # m from the ego's front bumper to the crossing's near edge (0 once on it)
    pedestrians: int  # pedestrians on it or within the rules' margin of it


@dataclass(frozen=True)
class CyclistBeside:
    object: RenderedObject
    along: float  # m from the ego's centre along the route to the cyclist's (negative: behind)
    offset: float  # m left of the lane centre (right negative)


@dataclass(frozen=True)
class LaneFacts:
    width: float  # m
    offset: float  # m of the ego's centre left of the lane centre
    left: int  # lanes beside it (left, right) that also follow the route
    right: int
    length: float  # m from the front bumper along which the lane follows the route (capped at rules.limit_range)


def lane_facts(scene: Scene, rules: Rules) -> LaneFacts | None:
    """The ego's lane along its route (`scene.paths[0]`), or None without one."""
    path = scene.route_path
    if path is None:
        return None
    s_ego, lateral = _ego_on(path)
    offsets = {p.lane_offset for p in scene.paths}
    ahead = path.length - s_ego if path.dead_end else scene.route_remaining
    length = min(max(float(ahead) - 0.5 * float(scene.ego.length), 0.0), rules.limit_range) \
        if math.isfinite(ahead) else rules.limit_range
    return LaneFacts(float(path.width[0]), lateral, int(1 in offsets), int(-1 in offsets), length)


def _ego_on(path) -> tuple[float, float]:
    """(s, lateral offset) of the ego's centre on a route path (a scene's paths start at it; s is measured, not
    assumed)."""
    s, lateral = geometry.project_to_polyline(np.zeros((1, 2)), np.asarray(path.points, dtype=float),
                                              np.asarray(path.s, dtype=float))
    return float(s[0]), float(lateral[0])


def _front_s(scene: Scene) -> float:
    """Arc length of the ego's front bumper on its current lane's route path."""
    return _ego_on(scene.paths[0])[0] + 0.5 * float(scene.ego.length)


def limit_change_ahead(scene: Scene, rules: Rules) -> LimitChange | None:
    """The first point within `rules.limit_range` of the front bumper where the route path's limit differs from
    the limit the ego is under (`scene.speed_limit`); None when there is none or no path."""
    path = scene.route_path
    if path is None or not math.isfinite(scene.speed_limit):
        return None
    s, limits = np.asarray(path.s, dtype=float), np.asarray(path.speed_limit, dtype=float)
    front = _front_s(scene)
    ahead = (s > front) & (s <= front + rules.limit_range) & np.isfinite(limits)
    changed = np.flatnonzero(ahead & (np.abs(limits - scene.speed_limit) > LIMIT_CHANGE))
    if not len(changed):
        return None
    k = int(changed[0])
    return LimitChange(float(s[k] - front), float(limits[k]))


def must_brake_for_limit(scene: Scene, rules: Rules) -> bool:
    """Whether a lower limit ahead needs braking now: reaching `fraction x limit` by its start takes at least
    `rules.limit_decel`."""
    change = limit_change_ahead(scene, rules)
    if change is None or change.limit >= scene.speed_limit:
        return False
    target = rules.speed_limit_fraction * change.limit
    v = max(float(scene.ego.speed), 0.0)
    return v > target and v * v - target * target >= 2.0 * rules.limit_decel * change.distance


def crossing_ahead(scene: Scene, rules: Rules) -> CrossingAhead | None:
    """The nearest pedestrian crossing on the route path whose far edge the front bumper has not passed, within
    `rules.crossing_range`, and how many pedestrians are on or at it."""
    path = scene.route_path
    if path is None:
        return None
    front = _front_s(scene)
    for crossing in path.crossings:
        near_edge = crossing.s - 0.5 * crossing.width
        if crossing.s + 0.5 * crossing.width < front or near_edge - front > rules.crossing_range:
            continue
        line = shapely.LineString(crossing.line) if len(crossing.line) >= 2 else shapely.Point(crossing.line[0])
        reach = 0.5 * crossing.width + rules.crossing_margin
        walkers = [a for a in scene.agents if corrected_category(a) == "pedestrian"]
        count = int(np.count_nonzero(shapely.distance(line, shapely.points([(a.x, a.y) for a in walkers])) <= reach)) \
            if walkers else 0
        return CrossingAhead(max(near_edge - front, 0.0), count)
    return None


def cyclists_beside(scene: Scene, objects: list[RenderedObject], rules: Rules) -> list[CyclistBeside]:
    """The shown cyclists within `rules.cyclist_range` along the route path (ahead or behind) whose centre lies
    in the ego's lane or within `rules.cyclist_margin` beside its edge, nearest first."""
    if scene.route_path is None:
        return []
    bikes = [o for o in objects if o.category == "bicycle"]
    if not bikes:
        return []
    path = scene.paths[0]
    line, s_line = geometry.extended_polyline(np.asarray(path.points, dtype=float), back=rules.cyclist_range)
    s, lateral = geometry.project_to_polyline(np.array([[0.0, 0.0]] + [[o.agent.x, o.agent.y] for o in bikes]),
                                              line, s_line)
    half_lane = 0.5 * float(path.width[0]) if len(path.width) else 1.6
    out = []
    for o, s_b, lat_b in zip(bikes, s[1:], lateral[1:]):
        along = float(s_b - s[0])
        if abs(along) <= rules.cyclist_range and abs(lat_b) <= half_lane + rules.cyclist_margin + 0.5 * o.agent.width:
            out.append(CyclistBeside(o, along, float(lat_b)))
    return sorted(out, key=lambda c: abs(c.along))
