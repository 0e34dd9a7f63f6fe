"""Reference paths: every RoutePath of the scene on a 1 m grid in the ego frame, with what proposals need along it.

u is the arc length from the ego's projection onto the path (the grid runs from GRID_BACK m behind it). Along the
grid: the smoothed centreline, its curvature, the lane width, the lane limit over the whole ego box and the speed
profile (the highest target speed: the limit fraction, capped in curves, slowing before lower limits ahead). At
u = 0: the ego's lateral offset, heading and curvature relative to the path, where the proposals' lateral blend
starts. And where the path makes the ego stop: the signal lines it stops for (stop_lines.py decides which), a dead
end or the end of the route.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.planners import kinematics as kin
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import RoutePath, Scene, StopLine

GRID_STEP = 1.0  # m between grid points (du)
GRID_BACK = 30.0  # m of grid behind the ego
EXTENSION = 80.0  # m each path is extended straight beyond its ends (projections and long horizons stay defined)
SMOOTHING = 5  # grid points of the moving average over the centreline and its curvature


@dataclass
class Reference:
    """One RoutePath prepared on a uniform grid (u = arc length from the ego's projection)."""

    index: int
    path: RoutePath
    line: kin.GridLine  # centreline, grid u from -GRID_BACK to u_hi
    kappa: np.ndarray
    width: np.ndarray
    limit: np.ndarray  # the lane limit (m/s) over the whole ego box centred at each grid point
    vprof: np.ndarray  # highest target speed: fraction x limit, curvature cap, slowing before lower limits
    lat0: float  # ego's lateral offset from the path (m, left +)
    slope0: float  # d(lateral)/du of the ego's heading relative to the path at u = 0
    curv0: float  # d2(lateral)/du2 of the ego's current curvature relative to the path's
    end_u: float  # u of the path's last point
    stops: list[tuple[float, StopLine]]  # (u of the line, line) the ego must stop for
    static_u: float  # u of the nearest stationary obstacle (inf if none), shifted for the IDM's jam distance
    i0: int  # grid index of u = 0

    def stop_segment(self, u_line: float):
        """The stop line across the path at u: endpoints a, b (half a lane width each side), centre, tangent."""
        q = np.array([self.line.sample(self.line.xy[:, 0], u_line), self.line.sample(self.line.xy[:, 1], u_line)])
        h = float(self.line.sample(self.line.heading, u_line))
        hw = 0.5 * float(self.line.sample(self.width, u_line))
        n = np.array([-math.sin(h), math.cos(h)])
        a, b = q + hw * n, q - hw * n
        return (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), q, np.array([math.cos(h), math.sin(h)])


def build_references(scene: Scene, v0: float, config: RulePlannerConfig,
                     stop_lines: StopLineDecisions) -> list[Reference]:
    """The scene's paths (with at least two points; else the fallback path) as References, long enough for the
    farthest any proposal gets in the horizon."""
    paths = [p for p in scene.paths if len(p.points) >= 2] or [fallback_path(scene, config)]
    limits = [clean_limits(p.speed_limit, scene, config) for p in paths]
    vmax = max(float(lim.max()) for lim in limits) * config.speed_limit_fraction
    reach = max(v0, vmax) * config.horizon + 10.0  # no proposal gets farther than this
    u_hi = max(reach + 30.0, 60.0)
    return [prepare(k, p, lim, scene, v0, u_hi, config, stop_lines) for k, (p, lim) in enumerate(zip(paths, limits))]


def clean_limits(lim: np.ndarray, scene: Scene, config: RulePlannerConfig) -> np.ndarray:
    """A path's speed limits with missing or non-positive values replaced by the scene's (or the default) limit."""
    default = scene.speed_limit if np.isfinite(scene.speed_limit) and scene.speed_limit > 0 else \
        config.default_speed_limit
    lim = np.asarray(lim, dtype=float)
    return np.where(np.isfinite(lim) & (lim > 0), lim, default)


def fallback_path(scene: Scene, config: RulePlannerConfig) -> RoutePath:
    """Without route paths: the current lane centreline (or a straight line), the approach limit, the signal."""
    cfg = config
    pts = np.asarray(scene.lane_centerline, dtype=float) if scene.lane_centerline is not None else np.zeros((0, 2))
    if len(pts) < 2 or geometry.arc_length(pts)[-1] < 1.0:
        pts = np.array([[-10.0, 0.0], [300.0, 0.0]])
    s = geometry.arc_length(pts)
    s_ego, _ = geometry.project_to_polyline(np.zeros((1, 2)), pts, s)
    stops = ()
    tl = scene.traffic_light
    if tl is not None and np.isfinite(tl.distance):
        stops = (StopLine(float(s_ego[0] + tl.distance + 0.5 * scene.ego.length), tl.tls_id, tl.link_index,
                          tl.state),)
    n = len(pts)
    lim = scene.speed_limit if np.isfinite(scene.speed_limit) and scene.speed_limit > 0 else cfg.default_speed_limit
    return RoutePath(points=pts, s=s, speed_limit=np.full(n, lim), width=np.full(n, cfg.default_lane_width),
                     lane_ids=(), lane_offset=0, dead_end=False, stop_lines=stops)


def prepare(index: int, path: RoutePath, lim: np.ndarray, scene: Scene, v0: float, u_hi: float,
            config: RulePlannerConfig, stop_lines: StopLineDecisions) -> Reference:
    """One path on the grid from -GRID_BACK to u_hi (see the module docstring)."""
    cfg = config
    du = GRID_STEP
    pts = np.asarray(path.points, dtype=float)
    s_pts = np.asarray(path.s, dtype=float)
    # extend straight at both ends so that projections and long horizons stay defined
    t0 = pts[1] - pts[0]
    t0 = t0 / max(np.linalg.norm(t0), 1e-9)
    t1 = pts[-1] - pts[-2]
    t1 = t1 / max(np.linalg.norm(t1), 1e-9)
    back, fwd = EXTENSION, u_hi + EXTENSION
    ext_pts = np.vstack([pts[0] - back * t0, pts, pts[-1] + fwd * t1])
    ext_s = np.concatenate([[s_pts[0] - back], s_pts, [s_pts[-1] + fwd]])
    s0_arr, lat0_arr = geometry.project_to_polyline(np.zeros((1, 2)), ext_pts, ext_s)
    s0, lat0 = float(s0_arr[0]), float(lat0_arr[0])

    u = np.arange(-GRID_BACK, u_hi + du, du)
    s_grid = s0 + u
    xy = np.stack([np.interp(s_grid, ext_s, ext_pts[:, 0]), np.interp(s_grid, ext_s, ext_pts[:, 1])], axis=1)
    xy = kin.moving_average(xy, SMOOTHING)
    d = np.gradient(xy, du, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    kappa = kin.moving_average(np.gradient(heading, du), SMOOTHING)
    line = kin.GridLine(u, xy, heading)
    i0 = int(round(GRID_BACK / du))

    # lane limit per grid point: the lower of the two points around it (never above the limit where you are)
    n = len(s_pts)
    idx = np.clip(np.searchsorted(s_pts, s_grid, side="right") - 1, 0, n - 2)
    limit = np.minimum(lim[idx], lim[idx + 1])
    # the whole box obeys every limit it overlaps (the lane reported for the ego is its front bumper's)
    half = int(math.ceil(0.5 * scene.ego.length / du))
    padded = np.concatenate([np.full(half, limit[0]), limit, np.full(half, limit[-1])])
    box_limit = padded[half:half + len(limit)].copy()
    for k in range(1, half + 1):
        box_limit = np.minimum(box_limit, np.minimum(padded[half - k:half - k + len(limit)],
                                                     padded[half + k:half + k + len(limit)]))
    wid = np.asarray(path.width, dtype=float)
    wid = np.where(np.isfinite(wid) & (wid > 0.5), wid, cfg.default_lane_width)
    width = np.interp(s_grid, s_pts, wid)
    cap = np.maximum(box_limit * cfg.speed_limit_fraction - cfg.limit_margin, 0.5)
    cap = np.minimum(cap, np.sqrt(cfg.max_lateral_accel / np.maximum(np.abs(kappa), 1e-6)))
    vprof = np.zeros_like(cap)
    vprof[i0:] = kin.speed_profile(cap[i0:], du, cfg.limit_decel)
    vprof[:i0] = vprof[i0]

    end_u = float(s_pts[-1] - s0)
    h0 = float(heading[i0])
    max_slope = math.tan(cfg.max_blend_heading_error)
    slope0 = float(np.clip(math.tan(geometry.wrap_angle(-h0)), -max_slope, max_slope))
    curv0 = 0.0
    if cfg.use_ego_yaw_rate and v0 > 2.0 and np.isfinite(scene.ego.yaw_rate):
        curv0 = float(np.clip(scene.ego.yaw_rate / v0 - kappa[i0], -cfg.max_blend_curvature,
                              cfg.max_blend_curvature))
    stops = stop_lines.stops(path, s0, scene, v0)
    static_u = static_obstacle_u(path, stops, end_u, scene, cfg)
    return Reference(index, path, line, kappa, width, box_limit, vprof, lat0, slope0, curv0, end_u, stops, static_u,
                     i0)


def static_obstacle_u(path: RoutePath, stops: list[tuple[float, StopLine]], end_u: float, scene: Scene,
                      config: RulePlannerConfig) -> float:
    """u of the nearest place the ego must stop at on this path (a stop line, a dead end, the route's end), shifted
    so that the IDM, which keeps idm_s0 to it, ends with the front bumper `stop_margin` before it; inf if none."""
    static_u = min([u for u, _ in stops], default=math.inf)
    route_end = np.isfinite(scene.route_remaining) and end_u <= scene.route_remaining + config.route_end_slack
    if path.dead_end or route_end:
        static_u = min(static_u, end_u)
    return static_u - config.stop_margin + config.idm_s0


def sample_along(refs: list[Reference], attr: str, p_path: np.ndarray, u: np.ndarray) -> np.ndarray:
    """A per-grid-point array (`attr` of Reference) of each proposal's path (refs share one grid) at u (P, ...)."""
    table = np.stack([getattr(r, attr) for r in refs])
    i, w = refs[0].line.index(u)
    rows = p_path.reshape((-1,) + (1,) * (u.ndim - 1))
    return table[rows, i] * (1 - w) + table[rows, i + 1] * w
