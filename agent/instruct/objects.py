"""Which objects a prompt shows (the nearest K within a radius) and their categories, corrected from box size."""
from __future__ import annotations

import math
from dataclasses import dataclass

from agent.instruct.settings import PromptSettings
from agent.types import AgentState, Scene

PEDESTRIAN_MAX_AREA = 1.0  # m^2 of box: smaller is a pedestrian
BICYCLE_MAX_AREA = 4.0  # m^2: smaller is a bicycle (or a motorbike)
TRUCK_MIN_LENGTH = 7.5  # m: longer is a truck (a bus when SUMO says so)
VRU = ("pedestrian", "bicycle")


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
    """The nearest `objects.max_count` agents within `objects.radius` (box centre distance), nearest first."""
    radius = settings.objects.radius
    near = sorted((math.hypot(a.x, a.y), k) for k, a in enumerate(scene.agents) if math.hypot(a.x, a.y) <= radius)
    chosen = [scene.agents[k] for _, k in near[:settings.objects.max_count]]
    return [RenderedObject(i + 1, corrected_category(a) if correct_categories else a.category, a)
            for i, a in enumerate(chosen)]
