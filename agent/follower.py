"""The trajectory follower: turns the last Plan into one world pose per simulation step.

The plan's 0.5 s poses are joined by a cubic spline in time whose start velocity and yaw rate equal the ego's
current ones, so replanning every few steps does not put steps into speed or heading.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from agent import geometry
from agent.types import PLAN_TIMES, Plan

STANDSTILL = 0.05  # m: a plan that moves less than this over 8 s holds the ego in place


def plan_splines(xy: np.ndarray, yaws: np.ndarray, speed: float, yaw_rate: float) -> tuple[CubicSpline, CubicSpline]:
    """Splines in time through the start pose and a plan's poses (rows at 0, PLAN_TIMES) that leave the start
    with the given speed (along the start yaw) and yaw rate and end without acceleration."""
    times = np.concatenate([[0.0], PLAN_TIMES])
    v0 = speed * np.array([math.cos(yaws[0]), math.sin(yaws[0])])
    return (CubicSpline(times, xy, bc_type=((1, v0), (2, np.zeros(2)))),
            CubicSpline(times, np.unwrap(yaws), bc_type=((1, yaw_rate), (2, 0.0))))


def is_standstill(poses: np.ndarray) -> bool:
    """A plan (ego frame) the follower holds in place."""
    return float(np.hypot(*poses[-1, :2])) < STANDSTILL


class TrajectoryFollower:
    """Tracks the most recent plan; pose_at(t) gives the world box-centre pose at sim time t."""

    def __init__(self) -> None:
        self._t0 = 0.0
        self._xy: CubicSpline | None = None
        self._yaw: CubicSpline | None = None
        self._hold: tuple[float, float, float] | None = None
        self._last: tuple[float, float, float] | None = None

    def set_plan(self, plan: Plan, origin: tuple[float, float, float], t0: float, speed: float,
                 yaw_rate: float) -> None:
        """Follow `plan`, made at sim time t0 in the ego frame whose world pose is `origin`."""
        world = geometry.poses_from_frame(plan.poses, origin)
        xy = np.vstack([np.array(origin[:2])[None], world[:, :2]])
        self._t0 = t0
        self._last = origin
        if is_standstill(plan.poses):
            self._hold, self._xy, self._yaw = origin, None, None
            return
        self._hold = None
        self._xy, self._yaw = plan_splines(xy, np.concatenate([[origin[2]], world[:, 2]]), speed, yaw_rate)

    def pose_at(self, t: float) -> tuple[float, float, float]:
        """World pose at sim time t; never moves backwards against its own heading."""
        if self._hold is not None or self._xy is None:
            return self._hold if self._hold is not None else self._last
        tau = min(max(t - self._t0, 0.0), float(PLAN_TIMES[-1]))
        x, y = self._xy(tau)
        yaw = float(geometry.wrap_angle(self._yaw(tau)))
        lx, ly, lyaw = self._last
        if (x - lx) * math.cos(lyaw) + (y - ly) * math.sin(lyaw) < 0.0:
            x, y, yaw = lx, ly, lyaw  # a spline overshooting a stop: stay where we are
        self._last = (float(x), float(y), yaw)
        return self._last
