"""Closed-loop monitors: pure functions of the per-step `StepFrame`s, no simulator.

Every simulation step the episode calls `update(frame)` on each monitor; each returns the `Event`s it saw at that step.
At the end `summary()` gives a flat dict of plain Python values (int, float, bool, None) and `summarize` merges the
summaries of a monitor set into one dict. All geometric rules come from `agent.geometry` and `agent.roadmap`, so the
monitors judge with the same definitions the planner uses.

One module per job: base.py (the Monitor protocol, shared helpers), collisions.py (collisions and their at-fault
type, time to collision), road_rules.py (red and yellow lights, speeding, off-road, wrong way), motion.py (progress,
comfort) and monitor_set.py (the episode's set, feeding and summarising it).

The scores follow nuPlan's closed-loop metrics (see shared/reference/METHOD_FACTS.md); where this project simplifies
one, the monitor's docstring says how.
"""
from agent.monitors.base import STOPPED_SPEED, Monitor, ego_corners
from agent.monitors.collisions import COLLISION_TYPES, VRU_CATEGORIES, CollisionMonitor, TTCMonitor
from agent.monitors.monitor_set import default_monitors, summarize, update_all
from agent.monitors.motion import (LON_ACCEL_BOUNDS, MAX_ABS_JERK, MAX_ABS_LAT_ACCEL, MAX_ABS_LON_JERK,
                                   MAX_ABS_YAW_ACCEL, MAX_ABS_YAW_RATE, ComfortMonitor, ProgressMonitor)
from agent.monitors.road_rules import (OVERSPEED_NORMALISER, WRONG_WAY_FULL, WRONG_WAY_HALF, WRONG_WAY_WINDOW,
                                       OffRoadMonitor, SpeedingMonitor, TrafficLightMonitor, WrongWayMonitor)

__all__ = ["COLLISION_TYPES", "LON_ACCEL_BOUNDS", "MAX_ABS_JERK", "MAX_ABS_LAT_ACCEL", "MAX_ABS_LON_JERK",
           "MAX_ABS_YAW_ACCEL", "MAX_ABS_YAW_RATE", "OVERSPEED_NORMALISER", "STOPPED_SPEED", "VRU_CATEGORIES",
           "WRONG_WAY_FULL", "WRONG_WAY_HALF", "WRONG_WAY_WINDOW", "CollisionMonitor", "ComfortMonitor", "Monitor",
           "OffRoadMonitor", "ProgressMonitor", "SpeedingMonitor", "TTCMonitor", "TrafficLightMonitor",
           "WrongWayMonitor", "default_monitors", "ego_corners", "summarize", "update_all"]
