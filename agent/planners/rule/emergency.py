"""The emergency brake: the plan when every proposal fails a multiplier within emergency_time.

The ego brakes at emergency_decel to a stop along the line of path 0's centreline proposal (the lane it is in).
"""
from __future__ import annotations

import numpy as np

from agent import geometry
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.proposals import Line
from agent.planners.rule.reference import GRID_STEP
from agent.types import PLAN_POSES, PLAN_STEP


def emergency_poses(lines: list[Line], v0: float, config: RulePlannerConfig) -> np.ndarray:
    """Maximum braking to a stop along paths[0] (its centreline proposal's line): PLAN_POSES ego-frame poses."""
    du = GRID_STEP
    lg = next((ln for ln in lines if ln.ref.index == 0 and ln.offset == 0.0), lines[0])
    t = PLAN_STEP * np.arange(1, PLAN_POSES + 1)
    t_stop = v0 / config.emergency_decel
    tt = np.minimum(t, t_stop)
    s = v0 * tt - 0.5 * config.emergency_decel * tt ** 2
    # arc length along the line -> grid u
    g = lg.g
    s_line = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * du)])
    u_grid = np.arange(len(g)) * du
    u = np.interp(s, s_line, u_grid)
    x = np.interp(u, u_grid, lg.xy[:, 0])
    y = np.interp(u, u_grid, lg.xy[:, 1])
    yaw = np.interp(u, u_grid, lg.yaw)
    return np.stack([x, y, geometry.wrap_angle(yaw)], axis=1)
