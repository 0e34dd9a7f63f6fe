"""Which objects a prompt shows (the nearest K within a radius, and always the one in the ego's way), their
categories corrected from box size, and which of them leads the ego along its route."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.instruct.settings import PromptSettings
from agent.types import AgentState, Scene

PEDESTRIAN_MAX_AREA = 1.0  # m^2 of box: smaller is a pedestrian
BICYCLE_MAX_AREA = 4.0  # m^2: smaller is a bicycle (or a motorbike)
TRUCK_MIN_LENGTH = 7.5  # m: longer is a truck (a bus when SUMO says so)
VRU = ("pedestrian", "bicycle")
LEADER_MARGIN = 0.4  # m added to the ego's half width: a box reaching into this corridor is in the ego's way


@dataclass(frozen=True)
class RenderedObject:
    """An object as the prompt shows it: 1-based index in the input and its (possibly corrected) category."""

    index: int
    category: str
    agent: AgentState


def size_category(length: float, width: float) -> str:
    """The category a box of this size suggests."""
    area = length * width
    if area < PEDESTRIAN_MAX_AREA:
        return "pedestrian"
    if area < BICYCLE_MAX_AREA:
        return "bicycle"
    return "truck" if length > TRUCK_MIN_LENGTH else "vehicle"


def corrected_category(agent: AgentState) -> str:
    """The scene's category unless SUMO gave no class or the box contradicts it (a 'vehicle' the size of a
    pedestrian, a 'pedestrian' the size of a car, a 40 m^2 'vehicle'); a long bus stays a bus."""
    by_size = size_category(agent.length, agent.width)
    if not agent.sumo_class:
        return by_size
    if (agent.category in VRU) != (by_size in VRU):
        return by_size
    if agent.category == "vehicle" and by_size == "truck":
        return "truck"
    return agent.category


def select_objects(scene: Scene, settings: PromptSettings, correct_categories: bool = True) -> list[RenderedObject]:
    """The nearest `objects.max_count` agents within `objects.radius` (box centre distance), nearest first; when
    the agent in the ego's way along its route is not among them, it takes the last place (it is the one object a
    prompt must not drop: a car standing in the junction ahead behind a crowd of nearer walkers and followers)."""
    radius, count = settings.objects.radius, settings.objects.max_count
    near = sorted((math.hypot(a.x, a.y), k) for k, a in enumerate(scene.agents) if math.hypot(a.x, a.y) <= radius)
    chosen = [scene.agents[k] for _, k in near[:count]]
    if len(near) > count > 0:
        blocking = in_the_way(scene, [scene.agents[k] for _, k in near])
        if blocking is not None and blocking[0] >= count:
            chosen[-1] = scene.agents[near[blocking[0]][1]]
    return [RenderedObject(i + 1, corrected_category(a) if correct_categories else a.category, a)
            for i, a in enumerate(chosen)]


@dataclass(frozen=True)
class Leader:
    """The nearest shown object in the ego's way along its route path, and how fast the ego closes on it."""

    object: RenderedObject
    gap: float  # m from the ego's front bumper to the object's nearest corner, along the path (0 when touching)
    closing: float  # m/s: ego speed minus the object's speed along the path (positive: the gap shrinks)

    def time_to_contact(self, cap: float) -> float:
        """gap / closing speed in s, at most `cap` (also when the gap does not shrink)."""
        return min(self.gap / self.closing, cap) if self.closing > 0 else cap


def in_the_way(scene: Scene, agents: list[AgentState]) -> tuple[int, float, float] | None:
    """The nearest agent whose box reaches into the ego's corridor (its width plus LEADER_MARGIN each side, around
    the ego's offset from the path) ahead of its front bumper on the current route path: its index, the gap (m,
    along the path from the front bumper to its nearest corner, 0 when touching) and the path's heading there (rad);
    None when none is in the way or the scene has no path."""
    path = scene.route_path
    if not agents or path is None:
        return None
    line, s_line = np.asarray(path.points, dtype=float), np.asarray(path.s, dtype=float)
    corners = geometry.box_corners(np.array([a.x for a in agents]), np.array([a.y for a in agents]),
                                   np.array([a.yaw for a in agents]), np.array([a.length for a in agents]),
                                   np.array([a.width for a in agents]))
    s, lat = geometry.project_to_polyline(np.vstack([[0.0, 0.0], corners.reshape(-1, 2)]), line, s_line)
    s_ego, lat_ego = float(s[0]), float(lat[0])
    s, lat = s[1:].reshape(len(agents), 4), lat[1:].reshape(len(agents), 4) - lat_ego
    half = 0.5 * scene.ego.width + LEADER_MARGIN
    front = s_ego + 0.5 * scene.ego.length
    in_way = (lat.max(axis=1) > -half) & (lat.min(axis=1) < half) & (s.max(axis=1) > front) \
        & (s.min(axis=1) < s_line[-1])
    if not in_way.any():
        return None
    k = int(np.argmin(np.where(in_way, s.min(axis=1), np.inf)))
    s_near = float(s[k].min())
    heading = float(geometry.interpolate_along(line, s_line, np.array([s_near]))[0, 2])
    return k, max(s_near - front, 0.0), heading


def leader_of(scene: Scene, objects: list[RenderedObject]) -> Leader | None:
    """The nearest shown object in the ego's way along its route path (`in_the_way`) and how fast the ego closes on
    it; None when no shown object is in the way or the scene has no path."""
    found = in_the_way(scene, [o.agent for o in objects])
    if found is None:
        return None
    k, gap, heading = found
    along = objects[k].agent.vx * math.cos(heading) + objects[k].agent.vy * math.sin(heading)
    return Leader(objects[k], gap, max(float(scene.ego.speed), 0.0) - along)
