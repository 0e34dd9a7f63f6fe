"""The route-relative trajectory (`trajectory_format: route`): 16 steps [progress, offset] along the route.

The reference is the scene's route path in the ego's current lane (`scene.paths[0]`; without one the lane
centreline, else a straight line ahead), extended straight past both ends. Step k says how far the ego's box
centre moves along the reference in the k-th 0.5 s (m) and how far left of its centre it then is (m, right
negative); a lane change is an offset toward the neighbouring lane's centre. Converting to and from the Plan's
ego-frame poses is pure geometry (agent.geometry), so planners, the follower and the monitors stay as they are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline

from agent import geometry
from agent.types import PLAN_TIMES, Scene

STRAIGHT_AHEAD = np.array([[-10.0, 0.0], [300.0, 0.0]])  # ego frame: the reference without any lane
SMOOTHING = 0.03  # the smoothing spline's weight on curvature: takes out 0.1 m rounding, keeps a hard stop
LATERAL_SLOPE = 0.25  # a car moves sideways only as it moves on: at most 0.25 m of offset per metre of progress


@dataclass(frozen=True)
class Reference:
    """A reference line in the ego frame with its arc lengths, and where the ego's box centre lies on it."""

    line: np.ndarray  # (N, 2)
    s: np.ndarray  # (N,)
    s_ego: float
    d_ego: float


def reference_of(scene: Scene) -> Reference:
    """The line a route-relative trajectory is measured along: the current lane's route path, else the lane
    centreline, else straight ahead; extended straight 20 m back and 200 m ahead."""
    if scene.paths and len(scene.paths[0].points) >= 2:
        base = np.asarray(scene.paths[0].points, dtype=float)
    elif scene.lane_centerline is not None and len(scene.lane_centerline) >= 2 \
            and geometry.arc_length(np.asarray(scene.lane_centerline, dtype=float))[-1] >= 1.0:
        base = np.asarray(scene.lane_centerline, dtype=float)
    else:
        base = STRAIGHT_AHEAD
    return reference_along(base)


def reference_along(base: np.ndarray) -> Reference:
    """The reference along a polyline in the ego frame (straight ahead when none is known)."""
    line, s = geometry.extended_polyline(base)
    s_ego, d_ego = geometry.project_to_polyline(np.zeros((1, 2)), line, s)
    return Reference(line, s, float(s_ego[0]), float(d_ego[0]))


def poses_to_route(poses: np.ndarray, ref: Reference, decimals: int | None = None) -> np.ndarray:
    """Ego-frame poses (16, 3) -> (16, 2) [progress step, offset]. With `decimals` each progress step is rounded
    and the next one is measured from the rounded sum, so rounding errors do not add up."""
    sd = geometry.poses_to_path_frame(poses, ref.line, ref.s, ref.s_ego)
    progress = np.diff(np.concatenate([[ref.s_ego], sd[:, 0]]))
    if decimals is None:
        return np.stack([progress, sd[:, 1]], axis=1)
    steps, reached = [], ref.s_ego
    for s, d in sd:
        step = round(s - reached, decimals) + 0.0
        reached += step
        steps.append((step, round(float(d), decimals) + 0.0))
    return np.array(steps).reshape(-1, 2)


def route_to_poses(steps: np.ndarray, ref: Reference) -> np.ndarray:
    """(16, 2) [progress step, offset] -> ego-frame box-centre poses (16, 3) along the reference."""
    steps = np.asarray(steps, dtype=float).reshape(-1, 2)
    sd = np.stack([ref.s_ego + np.cumsum(steps[:, 0]), steps[:, 1]], axis=1)
    return geometry.path_frame_to_poses(sd, ref.line, ref.s, ref.s_ego, ref.d_ego)


def smooth_steps(steps: np.ndarray, d_ego: float) -> np.ndarray:
    """The written steps with their rounding taken out: the cumulative progress and the offsets, each anchored at
    the ego's state at t = 0, through a cubic smoothing spline over the plan's times. Steps written to 0.1 m make
    the speed alternate by up to 0.2 m/s from one 0.5 s step to the next, which a follower turns into jerk; the
    spline keeps the profile within a few centimetres (about 0.15 m in a 4 m/s^2 stop) and never moves backwards.
    The offset then changes by at most LATERAL_SLOPE per metre of progress (no sideways hop at a standstill)."""
    steps = np.asarray(steps, dtype=float).reshape(-1, 2)
    t = np.concatenate([[0.0], PLAN_TIMES])
    weights = np.ones_like(t)
    weights[0] = 1e3  # the start is where the ego is
    progress = make_smoothing_spline(t, np.concatenate([[0.0], np.cumsum(steps[:, 0])]), w=weights,
                                     lam=SMOOTHING)(PLAN_TIMES)
    progress = np.maximum.accumulate(np.maximum(progress, 0.0))
    wanted = make_smoothing_spline(t, np.concatenate([[d_ego], steps[:, 1]]), w=weights, lam=SMOOTHING)(PLAN_TIMES)
    advance = np.diff(np.concatenate([[0.0], progress]))
    offset, d = np.empty_like(wanted), d_ego
    for k, (goal, ds) in enumerate(zip(wanted, advance)):
        d += float(np.clip(goal - d, -LATERAL_SLOPE * ds, LATERAL_SLOPE * ds))
        offset[k] = d
    return np.stack([advance, offset], axis=1)
