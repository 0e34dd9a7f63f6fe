"""What every monitor shares: the Monitor protocol, the stopped-speed threshold and the per-step ego box helpers."""
from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np

from agent import geometry
from agent.types import Event, StepFrame

STOPPED_SPEED = 0.05  # m/s: below this a road user counts as stopped (nuPlan's threshold)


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


_ego_cache: list[Any] = [None, None]  # (frame, corners): the ego box is shared by the monitors of one step


def ego_corners(frame: StepFrame) -> np.ndarray:
    """The ego's box corners (4, 2) in the world frame for a frame (cached for the last frame; do not mutate)."""
    if _ego_cache[0] is frame:
        return _ego_cache[1]
    e = frame.ego
    corners = geometry.box_corners(e.x, e.y, e.yaw, frame.ego_length, frame.ego_width)
    _ego_cache[0], _ego_cache[1] = frame, corners
    return corners

def near_neighbors(frame: StepFrame, extra_reach) -> np.ndarray:
    """Indices of neighbours whose bounding circle comes within `extra_reach` (m, scalar or per neighbour) of the
    ego's bounding circle: the cheap pre-filter before any box test."""
    nb, e = frame.neighbors, frame.ego
    dx, dy = nb.x - e.x, nb.y - e.y
    reach = 0.5 * math.hypot(frame.ego_length, frame.ego_width) + 0.5 * np.hypot(nb.length, nb.width) + extra_reach
    return np.flatnonzero(dx * dx + dy * dy <= reach * reach)
