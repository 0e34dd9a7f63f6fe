"""The monitor set of an episode, feeding it a frame, and merging its summaries into one flat dict."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from agent.monitors.base import Monitor
from agent.monitors.collisions import CollisionMonitor, TTCMonitor
from agent.monitors.motion import ComfortMonitor, ProgressMonitor
from agent.monitors.road_rules import OffRoadMonitor, SpeedingMonitor, TrafficLightMonitor, WrongWayMonitor
from agent.roadmap import RoadMap
from agent.types import Event, StepFrame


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
