"""The one geometry module: frames, reference points, oriented boxes, polylines and the geometric rules.

Monitors, the rule planner's proposal scoring and the InstructChain's collision step all call these functions, so
"is this a collision", "is this off-road" and "did it cross the stop line" have exactly one definition each.
All functions are pure numpy/shapely; angles in radians, CCW from +x, unless a name says SUMO.
"""
from __future__ import annotations

import math

import numpy as np
import shapely

OFFROAD_TOLERANCE = 0.3  # m a box corner may lie outside the drivable area (nuPlan's tolerance)
WHEELBASE_FRACTION = 0.6  # wheelbase as a fraction of the vehicle length


# ---------------------------------------------------------------- angles and frames
def wrap_angle(a):
    """Wrap angle(s) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def sumo_angle_to_yaw(angle_deg: float) -> float:
    """SUMO heading (degrees, 0 = north, clockwise) -> yaw (rad, 0 = east, CCW)."""
    return float(wrap_angle(math.radians(90.0 - angle_deg)))


def yaw_to_sumo_angle(yaw: float) -> float:
    """Yaw (rad, CCW from east) -> SUMO heading (degrees, 0 = north, clockwise), in [0, 360)."""
    return (90.0 - math.degrees(yaw)) % 360.0


def to_frame(points: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """World points (..., 2) into the frame whose pose in the world is `origin` (x, y, yaw)."""
    ox, oy, oyaw = origin
    c, s = math.cos(oyaw), math.sin(oyaw)
    d = np.asarray(points, dtype=float) - (ox, oy)
    return np.stack([d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c], axis=-1)


def from_frame(points: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """Points (..., 2) given in the frame `origin` back into the world frame."""
    ox, oy, oyaw = origin
    c, s = math.cos(oyaw), math.sin(oyaw)
    p = np.asarray(points, dtype=float)
    return np.stack([ox + p[..., 0] * c - p[..., 1] * s, oy + p[..., 0] * s + p[..., 1] * c], axis=-1)


def poses_to_frame(poses: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """World poses (..., 3) into the frame `origin`."""
    poses = np.asarray(poses, dtype=float)
    xy = to_frame(poses[..., :2], origin)
    return np.concatenate([xy, wrap_angle(poses[..., 2:3] - origin[2])], axis=-1)


def poses_from_frame(poses: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """Poses (..., 3) in the frame `origin` back into the world frame."""
    poses = np.asarray(poses, dtype=float)
    xy = from_frame(poses[..., :2], origin)
    return np.concatenate([xy, wrap_angle(poses[..., 2:3] + origin[2])], axis=-1)


def advance_pose(pose: tuple[float, float, float], step) -> tuple[float, float, float]:
    """The pose after a move [forward, left, turn] given in the frame of `pose`."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return x + step[0] * c - step[1] * s, y + step[0] * s + step[1] * c, float(wrap_angle(yaw + step[2]))


def steps_to_poses(steps: np.ndarray) -> np.ndarray:
    """(N, 3) moves [forward, left, turn], each in the frame of the pose before it (the first from the origin)
    -> (N, 3) poses in the origin's frame."""
    poses, at = [], (0.0, 0.0, 0.0)
    for step in np.asarray(steps, dtype=float):
        at = advance_pose(at, step)
        poses.append(at)
    return np.array(poses).reshape(-1, 3)


def poses_to_steps(poses: np.ndarray, decimals: tuple[int, int] | None = None) -> np.ndarray:
    """The inverse of steps_to_poses. With decimals (position, yaw) each move is rounded and the next one is
    measured from the pose the rounded moves reach, so rounding errors do not add up along the trajectory."""
    steps, at = [], (0.0, 0.0, 0.0)
    for pose in np.asarray(poses, dtype=float):
        fwd, left = to_frame(pose[:2], at)
        step = np.array([fwd, left, float(wrap_angle(pose[2] - at[2]))])
        if decimals is not None:
            step = np.array([float(f"{v:.{nd}f}") for v, nd in zip(step, (decimals[0], decimals[0], decimals[1]))])
        steps.append(step)
        at = advance_pose(at, step)
    return np.array(steps).reshape(-1, 3)


# ---------------------------------------------------------------- reference points of a vehicle
def front_bumper_to_center(x: float, y: float, yaw: float, length: float) -> tuple[float, float]:
    """SUMO reports the front bumper centre; the box centre lies length/2 behind it."""
    return x - 0.5 * length * math.cos(yaw), y - 0.5 * length * math.sin(yaw)


def center_to_front_bumper(x: float, y: float, yaw: float, length: float) -> tuple[float, float]:
    """Box centre -> front bumper centre (what moveToXY expects)."""
    return x + 0.5 * length * math.cos(yaw), y + 0.5 * length * math.sin(yaw)


def wheelbase(length: float) -> float:
    """Wheelbase (m) assumed for a vehicle of this length."""
    return WHEELBASE_FRACTION * length


# ---------------------------------------------------------------- oriented boxes
_CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])  # corners in units of (hl, hw)


def box_corners(x, y, yaw, length, width) -> np.ndarray:
    """Corners (..., 4, 2) of oriented boxes, counter-clockwise from front-left. Inputs broadcast."""
    x, y, yaw, length, width = (np.asarray(v, dtype=float) for v in (x, y, yaw, length, width))
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    lx = _CORNER_SIGNS[:, 0] * (0.5 * length)[..., None]
    ly = _CORNER_SIGNS[:, 1] * (0.5 * width)[..., None]
    cx = x[..., None] + lx * c - ly * s
    cy = y[..., None] + lx * s + ly * c
    if cx.shape != cy.shape:
        cx, cy = np.broadcast_arrays(cx, cy)
    return np.stack([cx, cy], axis=-1)


def _axes(corners: np.ndarray) -> np.ndarray:
    """The two unit edge directions (..., 2, 2) of boxes given by their corners (each the other edge's normal)."""
    e = corners[..., 1:3, :] - corners[..., 0:2, :]  # corner 0 -> 1, corner 1 -> 2
    return e / np.maximum(np.sqrt((e * e).sum(-1, keepdims=True)), 1e-12)


def _separated(axes: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether point sets a and b (..., C, 2) lie apart along one of the axes (..., K, 2). Inputs broadcast."""
    pa = np.einsum("...kd,...cd->...kc", axes, a)
    pb = np.einsum("...kd,...cd->...kc", axes, b)
    return ((pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))).any(-1)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether oriented boxes overlap (separating-axis test). a, b: corners (..., 4, 2), broadcast; touching counts."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axes_a, axes_b = _axes(a), _axes(b)
    if axes_a.shape != axes_b.shape:
        axes_a, axes_b = np.broadcast_arrays(axes_a, axes_b)
    return ~_separated(np.concatenate([axes_a, axes_b], axis=-2), a, b)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.einsum("...d,...d->...", p - a, ab) / np.maximum(np.einsum("...d,...d->...", ab, ab), 1e-12), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def box_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimum distance (m) between oriented boxes (..., 4, 2); 0 where they overlap."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    a_edges0, a_edges1 = a, np.roll(a, -1, axis=-2)
    b_edges0, b_edges1 = b, np.roll(b, -1, axis=-2)
    # corners of a against edges of b, and the reverse: (..., 4 corners, 4 edges)
    d_ab = _point_segment_distance(a[..., :, None, :], b_edges0[..., None, :, :], b_edges1[..., None, :, :])
    d_ba = _point_segment_distance(b[..., :, None, :], a_edges0[..., None, :, :], a_edges1[..., None, :, :])
    d = np.minimum(d_ab.min(axis=(-1, -2)), d_ba.min(axis=(-1, -2)))
    return np.where(boxes_overlap(a, b), 0.0, d)


def bumper_lines(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear bumper segments (..., 2, 2) of boxes from box_corners' corner order."""
    return corners[..., [0, 3], :], corners[..., [1, 2], :]


def segment_hits_box(seg: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Whether a segment (..., 2, 2) touches or enters an oriented box (..., 4, 2)."""
    seg, corners = np.asarray(seg, dtype=float), np.asarray(corners, dtype=float)
    d = seg[..., 1, :] - seg[..., 0, :]
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    normal = normal / np.maximum(np.sqrt((normal * normal).sum(-1, keepdims=True)), 1e-12)
    # SAT with the segment as a degenerate (zero-width) box: the box's axes and the segment's own normal
    return ~_separated(np.concatenate([_axes(corners), normal[..., None, :]], axis=-2), seg, corners)


# ---------------------------------------------------------------- polylines
def arc_length(line: np.ndarray) -> np.ndarray:
    """Cumulative arc length (N,) of a polyline (N, 2), starting at 0."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def headings(line: np.ndarray) -> np.ndarray:
    """Heading (N,) at each vertex of a polyline (N, 2): of the segment leaving it (the last repeats)."""
    d = np.diff(line, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.concatenate([h, h[-1:]]) if len(h) else np.zeros(len(line))


def interpolate_along(line: np.ndarray, s_line: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Poses (..., 3) at arc lengths s on a polyline with cumulative lengths s_line; clamps beyond the ends."""
    s = np.clip(s, s_line[0], s_line[-1])
    x = np.interp(s, s_line, line[:, 0])
    y = np.interp(s, s_line, line[:, 1])
    idx = np.clip(np.searchsorted(s_line, s, side="right") - 1, 0, len(line) - 2)
    d = line[idx + 1] - line[idx]
    return np.stack([x, y, np.arctan2(d[..., 1], d[..., 0])], axis=-1)


def project_to_polyline(points: np.ndarray, line: np.ndarray, s_line: np.ndarray | None = None):
    """Project points (M, 2) onto a polyline (N, 2). Returns (s, lateral): arc length and signed offset (left +)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if s_line is None:
        s_line = arc_length(line)
    a, b = line[:-1], line[1:]
    ab = b - a
    ab2 = np.maximum(np.einsum("nd,nd->n", ab, ab), 1e-12)
    ap = pts[:, None, :] - a[None]
    t = np.clip(np.einsum("mnd,nd->mn", ap, ab) / ab2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    dist = np.linalg.norm(pts[:, None, :] - closest, axis=-1)
    k = dist.argmin(axis=1)
    rows = np.arange(len(pts))
    s = s_line[k] + t[rows, k] * np.sqrt(ab2[k])
    cross = ab[k, 0] * ap[rows, k, 1] - ab[k, 1] * ap[rows, k, 0]
    lateral = np.sign(cross) * dist[rows, k]
    return s, lateral


def extended_polyline(line: np.ndarray, back: float = 20.0, ahead: float = 200.0) -> tuple[np.ndarray, np.ndarray]:
    """A polyline (N >= 2, 2) extended straight by `back` m before its start and `ahead` m past its end, and its
    arc lengths measured from the original start (negative behind it)."""
    line = np.asarray(line, dtype=float)
    t0, t1 = line[1] - line[0], line[-1] - line[-2]
    t0, t1 = t0 / max(float(np.linalg.norm(t0)), 1e-9), t1 / max(float(np.linalg.norm(t1)), 1e-9)
    ext = np.vstack([line[0] - back * t0, line, line[-1] + ahead * t1])
    return ext, arc_length(ext) - back


def smooth_heading(line: np.ndarray, s_line: np.ndarray, s: np.ndarray, window: float = 2.0) -> np.ndarray:
    """Heading of a polyline at arc lengths s, from the chord between s - window and s + window (kinks between
    lane shapes do not make it jump)."""
    a = interpolate_along(line, s_line, np.asarray(s, dtype=float) - window)
    b = interpolate_along(line, s_line, np.asarray(s, dtype=float) + window)
    return np.arctan2(b[..., 1] - a[..., 1], b[..., 0] - a[..., 0])


def poses_to_path_frame(poses: np.ndarray, line: np.ndarray, s_line: np.ndarray, s_start: float,
                        reach: float = 30.0) -> np.ndarray:
    """Box-centre poses (N, 3) along a trajectory -> (N, 2) [arc length s, lateral offset d (left +)] on a
    polyline. Each pose is projected onto the part of the line between the previous pose's s (from `s_start`)
    and `reach` m beyond it, so a line that loops back (a U-turn) is followed in order."""
    out, s_prev = [], float(s_start)
    for x, y, _ in np.asarray(poses, dtype=float):
        lo = max(int(np.searchsorted(s_line, s_prev - 2.0, side="right")) - 1, 0)
        hi = min(max(int(np.searchsorted(s_line, s_prev + reach)) + 1, lo + 2), len(line))
        s, d = project_to_polyline(np.array([[x, y]]), line[lo:hi], s_line[lo:hi])
        s_prev = float(s[0])
        out.append((s_prev, float(d[0])))
    return np.array(out).reshape(-1, 2)


def path_frame_to_poses(sd: np.ndarray, line: np.ndarray, s_line: np.ndarray, s_start: float,
                        d_start: float, max_slope: float = 0.5) -> np.ndarray:
    """(N, 2) [s, d] points along a polyline -> (N, 3) box-centre poses: the point d m left of the line at s,
    headed along the line plus the slope of d over s (central differences from (s_start, d_start); a slope over
    less than 1 m of travel counts as none, and slopes are clipped to +-max_slope)."""
    sd = np.asarray(sd, dtype=float).reshape(-1, 2)
    s, d = sd[:, 0], sd[:, 1]
    centre = interpolate_along(line, s_line, s)[:, :2]
    heading = smooth_heading(line, s_line, s)
    xy = centre + d[:, None] * np.stack([-np.sin(heading), np.cos(heading)], axis=1)
    s_all, d_all = np.concatenate([[s_start], s, s[-1:]]), np.concatenate([[d_start], d, d[-1:]])
    ds, dd = s_all[2:] - s_all[:-2], d_all[2:] - d_all[:-2]
    slope = np.where(ds > 1.0, dd / np.maximum(ds, 1e-9), 0.0)
    yaw = wrap_angle(heading + np.arctan(np.clip(slope, -max_slope, max_slope)))
    return np.concatenate([xy, yaw[:, None]], axis=1)


def segments_intersect(p1, p2, q1, q2) -> bool:
    """Whether segment p1-p2 crosses or touches segment q1-q2 (2-D points)."""
    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return (d1 * d2 <= 0) and (d3 * d4 <= 0) and not (d1 == d2 == 0 and d3 == d4 == 0)


# ---------------------------------------------------------------- the drivable area
def offroad_distance(corners: np.ndarray, drivable) -> np.ndarray:
    """Largest distance (m) by which any corner of each box (..., 4, 2) lies outside the drivable geometry."""
    corners = np.asarray(corners, dtype=float)
    pts = shapely.points(corners.reshape(-1, 2))
    d = shapely.distance(drivable, pts).reshape(corners.shape[:-1])
    return d.max(axis=-1)


def is_offroad(corners: np.ndarray, drivable) -> np.ndarray:
    """The off-road rule: some corner lies more than OFFROAD_TOLERANCE outside the drivable area."""
    return offroad_distance(corners, drivable) > OFFROAD_TOLERANCE
