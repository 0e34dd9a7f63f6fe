"""Synthetic scenes without SUMO: a straight two-lane road (current lane y = 0, left lane y = 3.2)."""
from __future__ import annotations

import numpy as np
import shapely

from agent.types import AgentState, EgoState, Pose, RoutePath, Scene, StopLine

LIMIT = 13.89
LANE_W = 3.2
EGO_L, EGO_W = 5.0, 1.8
X0 = -50.0  # paths start 50 m behind the ego


def path(y: float, x_end: float = 300.0, offset: int = 0, dead_end: bool = False, stops=(), limit=LIMIT) -> RoutePath:
    xs = np.arange(X0, x_end + 1e-9, 2.0)
    n = len(xs)
    lim = np.asarray(limit(xs) if callable(limit) else np.full(n, limit), dtype=float)
    return RoutePath(points=np.stack([xs, np.full(n, y)], axis=1), s=xs - X0, speed_limit=lim,
                     width=np.full(n, LANE_W), lane_ids=(f"lane{offset}",), lane_offset=offset, dead_end=dead_end,
                     stop_lines=tuple(StopLine(s=x - X0, tls_id="tl", link_index=i, state=st)
                                      for i, (x, st) in enumerate(stops)))


def vehicle(id_, x, y, vx=0.0, vy=0.0, yaw=None, length=4.5, width=1.8, category="vehicle") -> AgentState:
    if yaw is None:
        yaw = float(np.arctan2(vy, vx)) if np.hypot(vx, vy) > 0.1 else 0.0
    return AgentState(id=id_, category=category, sumo_class="passenger", x=x, y=y, yaw=yaw, vx=vx, vy=vy, accel=0.0,
                      length=length, width=width)


def scene(speed=10.0, agents=(), stops=(), dead_end=False, left=True, limit=LIMIT, t=0.0, accel=0.0) -> Scene:
    x_end0 = 120.0 if dead_end else 300.0
    paths = [path(0.0, x_end0, 0, dead_end, stops, limit)]
    if left:
        paths.append(path(LANE_W, 300.0, 1, False, stops, limit))
    hist = tuple(Pose(speed * tt, 0.0, 0.0) for tt in (-2.0, -1.5, -1.0, -0.5))
    ego = EgoState(speed=speed, accel=accel, yaw_rate=0.0, length=EGO_L, width=EGO_W, history=hist)
    area = shapely.box(X0, -0.5 * LANE_W, 300.0, 1.5 * LANE_W if left else 0.5 * LANE_W)
    return Scene(time=t, ego_world=Pose(0.0, 0.0, 0.0), ego=ego, agents=tuple(agents), traffic_light=None,
                 speed_limit=LIMIT if not callable(limit) else float(limit(np.zeros(1))[0]),
                 lane_centerline=paths[0].points, lane_boundaries=(), paths=tuple(paths), drivable_area=area,
                 route_remaining=1000.0)
