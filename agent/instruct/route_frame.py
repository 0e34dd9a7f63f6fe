"""The route-relative trajectory (`trajectory_format: route`): 16 steps [progress, offset] along the route.

The reference is the scene's route path in the ego's current lane (`scene.paths[0]`; past the end of a lane
that leaves the route, the lane beside it that goes on; without one the lane centreline, else a straight line
ahead), extended straight past both ends. Step k says how far the ego's box centre moves along the reference in
the k-th 0.5 s (m) and how far left of its centre it then is (m, right negative); a lane change is an offset
toward the neighbouring lane's centre. Converting to and from the Plan's ego-frame poses is pure geometry
(agent.geometry), so planners, the follower and the monitors stay as they are. Written steps are made drivable
first (smooth_steps): the progress a car can drive from the ego's speed and acceleration, slower in curves and
never over the lane's limit, and offsets that move only as the car moves on.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.optimize import lsq_linear

from agent import geometry
from agent.types import PLAN_STEP, PLAN_TIMES, Scene

STRAIGHT_AHEAD = np.array([[-10.0, 0.0], [300.0, 0.0]])  # ego frame: the reference without any lane
SMOOTHING = 0.03  # the offsets' smoothing spline's weight on curvature: takes out 0.1 m rounding
ACCEL_RANGE = (-6.0, 2.4)  # m/s^2 a planned progress profile keeps to (nuPlan's comfort bound when speeding up)
LATERAL_ACCEL = 3.0  # m/s^2: a curve caps the planned speed at sqrt(LATERAL_ACCEL / curvature)
LIMIT_MARGIN = 0.1  # m/s a planned speed stays below the lane's limit (the follower may overshoot a little)
CAP_ROUNDS = 2  # refits with the speed caps where the fitted progress goes
CURVATURE_CHORD = 2.0  # m either side of a point over which the reference's curvature is measured
JERK_WEIGHT = 0.03  # m^2 of step-progress error the fit trades for a 1 m/s^2 change of acceleration between steps
POSITION_WEIGHT = 0.3  # the weight of the cumulative progress error beside each step's
SPEED_BOUND_WEIGHT = 30.0  # a broken speed bound's row: 1 m/s over it weighs as 30 m of step progress
BOUND_ROUNDS = 4  # fits at most, each holding the speed bounds the one before broke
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
    if scene.route_path is not None:
        base = np.asarray(scene.route_path.points, dtype=float)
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


def _fit_matrices() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The progress fit's constant matrices over the plan's steps, per m/s^2 held over step j: `reach` (progress at
    t_i), `gain` (speed at the end of step i) and the least-squares rows (each step's progress, the weighted
    cumulative progress, the weighted changes of acceleration)."""
    dt, n = PLAN_STEP, len(PLAN_TIMES)
    i, j = np.meshgrid(np.arange(1, n + 1), np.arange(n), indexing="ij")
    reach = np.where(j < i, dt * dt * (i - j - 0.5), 0.0)
    per_step = np.diff(np.vstack([np.zeros(n), reach]), axis=0)
    change = np.eye(n) - np.eye(n, k=-1)
    rows = np.vstack([per_step, np.sqrt(POSITION_WEIGHT) * reach, np.sqrt(JERK_WEIGHT) * change])
    return reach, np.tril(np.ones((n, n))) * dt, rows


_FIT_MATRICES = _fit_matrices()


def feasible_progress(progress: np.ndarray, speed: float, accel: float = 0.0,
                      caps: np.ndarray | None = None) -> np.ndarray:
    """The cumulative progress at PLAN_TIMES a car can drive from `speed` (m/s) and `accel` (m/s^2) that comes
    closest to the written one, each step's speed capped at caps[k] (m/s) where given. The car holds one
    acceleration per 0.5 s step, within ACCEL_RANGE; its speed stays at or above 0 and, over step k, at or below
    caps[k] (where braking from `speed` gets there). Bounded least squares (scipy's lsq_linear) on each step's
    progress, POSITION_WEIGHT on the cumulative progress and JERK_WEIGHT on each change of acceleration (the first
    from `accel`); a speed bound the fit breaks is held by a stiff row and the fit repeated (BOUND_ROUNDS)."""
    dt, n = PLAN_STEP, len(PLAN_TIMES)
    steps = np.diff(np.concatenate([[0.0], np.asarray(progress, dtype=float)]))
    top = np.full(n, 1e3)
    if caps is not None:
        steps = np.minimum(steps, np.asarray(caps) * dt)
        top = np.minimum(top, np.minimum(caps, np.append(caps[1:], np.inf)))  # a knot ends one step, starts the next
    top = np.maximum(top, speed + ACCEL_RANGE[0] * dt * np.arange(1, n + 1))
    reach, gain, rows = _FIT_MATRICES
    goal = np.concatenate([steps - speed * dt, np.sqrt(POSITION_WEIGHT) * (np.cumsum(steps) - speed * PLAN_TIMES),
                           np.sqrt(JERK_WEIGHT) * accel * np.eye(n)[0]])
    low, high = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)  # speed bounds held as stiff rows
    w = SPEED_BOUND_WEIGHT
    for _ in range(BOUND_ROUNDS):
        a = lsq_linear(np.vstack([rows, w * gain[low], w * gain[high]]),
                       np.concatenate([goal, w * np.full(low.sum(), -speed), w * (top[high] - speed)]),
                       bounds=ACCEL_RANGE, method="bvls").x
        v = speed + gain @ a
        below, above = (v < -1e-3) & ~low, (v > top + 1e-3) & ~high
        if not (below.any() or above.any()):
            break
        low, high = low | below, high | above
    return np.maximum.accumulate(np.maximum(speed * PLAN_TIMES + reach @ a, 0.0))


def curvature(ref: Reference, s: np.ndarray) -> np.ndarray:
    """The reference's curvature (1/m, left positive) at arc lengths s, from headings CURVATURE_CHORD m apart."""
    before = geometry.smooth_heading(ref.line, ref.s, s - CURVATURE_CHORD, CURVATURE_CHORD)
    after = geometry.smooth_heading(ref.line, ref.s, s + CURVATURE_CHORD, CURVATURE_CHORD)
    return geometry.wrap_angle(after - before) / (2 * CURVATURE_CHORD)


def _step_stretches(ref: Reference, progress: np.ndarray) -> np.ndarray:
    """Five arc lengths on the reference over each 0.5 s step ending at cumulative `progress` (steps x 5)."""
    ends = ref.s_ego + np.concatenate([[0.0], np.asarray(progress, dtype=float)])
    return ends[:-1, None] + np.diff(ends)[:, None] * np.linspace(0.0, 1.0, 5)[None]


def curve_speed_caps(ref: Reference, progress: np.ndarray) -> np.ndarray:
    """The highest speed (m/s) of each 0.5 s step ending at cumulative `progress`: sqrt(LATERAL_ACCEL / curvature)
    over the stretch of the reference the step covers."""
    kappa = np.abs(curvature(ref, _step_stretches(ref, progress))).max(axis=1)
    return np.sqrt(LATERAL_ACCEL / np.maximum(kappa, 1e-6))


def limits_of(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """The lane limits (m/s) along the reference of reference_of(scene), as (arc lengths, limit from there on);
    without a route path the approach lane's limit throughout; None when the scene knows no limit."""
    path = scene.route_path
    if path is not None:
        return np.asarray(path.s, dtype=float), np.asarray(path.speed_limit, dtype=float)
    if np.isfinite(scene.speed_limit) and scene.speed_limit > 0:
        return np.zeros(1), np.array([float(scene.speed_limit)])
    return None


def limit_speed_caps(ref: Reference, limits: tuple[np.ndarray, np.ndarray], progress: np.ndarray) -> np.ndarray:
    """The highest speed (m/s) of each 0.5 s step ending at cumulative `progress`: the lowest lane limit over the
    stretch of the reference the step covers, less LIMIT_MARGIN (an unknown limit caps nothing)."""
    s_limits, limit = limits
    at = np.clip(np.searchsorted(s_limits, _step_stretches(ref, progress), side="right") - 1, 0, len(limit) - 1)
    caps = np.where(np.isfinite(limit) & (limit > 0), limit - LIMIT_MARGIN, np.inf)
    return caps[at].min(axis=1)


def speed_caps(ref: Reference, limits: tuple[np.ndarray, np.ndarray] | None, progress: np.ndarray) -> np.ndarray:
    """Each step's highest speed (m/s): curve_speed_caps, and limit_speed_caps where the limits are known."""
    caps = curve_speed_caps(ref, progress)
    return caps if limits is None else np.minimum(caps, limit_speed_caps(ref, limits, progress))


def smooth_steps(steps: np.ndarray, ref: Reference, speed: float, accel: float = 0.0,
                 limits: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The written steps as a car drives them from the ego's state along `ref`. The progress goes through
    feasible_progress, its speed capped in curves and at the lane `limits` (limits_of; speed_caps where the written
    steps go, then CAP_ROUNDS times where the fitted ones go); the fit also takes out the 0.1 m rounding (written
    steps make the speed alternate by up to 0.2 m/s from one step to the next, which a follower turns into jerk).
    The offsets go through a cubic smoothing spline anchored at the ego's offset, then change by at most
    LATERAL_SLOPE per metre of progress (no sideways hop at a standstill)."""
    steps = np.asarray(steps, dtype=float).reshape(-1, 2)
    written = np.cumsum(steps[:, 0])
    caps = speed_caps(ref, limits, written)
    progress = feasible_progress(written, speed, accel, caps)
    for _ in range(CAP_ROUNDS):  # the caps where the fitted steps go, then the fit again
        caps = np.minimum(caps, speed_caps(ref, limits, progress))
        progress = feasible_progress(written, speed, accel, caps)
    t = np.concatenate([[0.0], PLAN_TIMES])
    weights = np.ones_like(t)
    weights[0] = 1e3  # the start is where the ego is
    wanted = make_smoothing_spline(t, np.concatenate([[ref.d_ego], steps[:, 1]]), w=weights,
                                   lam=SMOOTHING)(PLAN_TIMES)
    advance = np.diff(np.concatenate([[0.0], progress]))
    offset, d = np.empty_like(wanted), ref.d_ego
    for k, (goal, ds) in enumerate(zip(wanted, advance)):
        d += float(np.clip(goal - d, -LATERAL_SLOPE * ds, LATERAL_SLOPE * ds))
        offset[k] = d
    return np.stack([advance, offset], axis=1)
