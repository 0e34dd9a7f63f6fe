"""Longitudinal and lateral building blocks of the rule planner: IDM, the quintic lateral blend, speed profiles, a
curvature-limited kinematic bicycle (pure pursuit), grid polylines with fast projection, and agent forecasts.

Everything is pure numpy and vectorised over proposals; no Scene types are imported here.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree


# ---------------------------------------------------------------- IDM
def idm_accel(v, v0, gap, v_lead, *, a_max: float, b: float, s0, t_headway: float, delta: float) -> np.ndarray:
    """Intelligent Driver Model acceleration (m/s^2), vectorised.

    v: own speed, v0: desired speed (> 0), gap: bumper-to-bumper distance to the leader (m; inf = free road),
    v_lead: the leader's speed along the path, s0: jam distance (scalar or per row).
    """
    v = np.asarray(v, dtype=float)
    v0 = np.maximum(np.asarray(v0, dtype=float), 1e-3)
    s_star = s0 + np.maximum(0.0, v * t_headway + v * (v - v_lead) / (2.0 * math.sqrt(a_max * b)))
    interaction = np.where(np.isfinite(gap), (s_star / np.maximum(gap, 0.1)) ** 2, 0.0)
    return a_max * (1.0 - (v / v0) ** delta - interaction)


# ---------------------------------------------------------------- lateral blend
def quintic_offset(u, blend, d0, slope0, d1, curv0=0.0, derivative: bool = False):
    """Quintic lateral transition over `blend` metres; inputs broadcast.

    d(0) = d0, d'(0) = slope0, d''(0) = curv0, d(blend) = d1, d'(blend) = d''(blend) = 0; d = d1 beyond the blend and
    d0 before 0. Returns d(u), or (d(u), d'(u)) with `derivative`.
    """
    x = np.minimum(np.maximum(u / blend, 0.0), 1.0)
    x2 = x * x
    x3 = x2 * x
    h5 = x3 * (10.0 + x * (-15.0 + 6.0 * x))
    h1 = x - x3 * (6.0 + x * (-8.0 + 3.0 * x))
    h2 = x2 * (0.5 + x * (-1.5 + x * (1.5 - 0.5 * x)))
    m = slope0 * blend
    c = curv0 * blend * blend
    d = d0 + (d1 - d0) * h5 + m * h1 + c * h2
    if not derivative:
        return d
    g5 = x2 * (30.0 + x * (-60.0 + 30.0 * x))
    g1 = 1.0 + x2 * (-18.0 + x * (32.0 - 15.0 * x))
    g2 = x * (1.0 + x * (-4.5 + x * (6.0 - 2.5 * x)))
    inside = (u >= 0.0) & (u <= blend)
    dd = np.where(inside, ((d1 - d0) * g5 + m * g1 + c * g2) / blend, 0.0)
    return d, dd


# ---------------------------------------------------------------- polylines on a uniform grid
def moving_average(a: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 with linear extrapolation at the ends (keeps straight lines exact)."""
    if window <= 1 or len(a) < 3:
        return a.copy()
    h = window // 2
    n = len(a)
    h = min(h, n - 1)
    head = a[0] - (a[1:h + 1][::-1] - a[0])  # point reflection keeps the end slope
    tail = a[-1] - (a[-h - 1:-1][::-1] - a[-1])
    padded = np.concatenate([head, a, tail], axis=0)
    c = np.cumsum(np.concatenate([np.zeros((1,) + a.shape[1:]), padded], axis=0), axis=0)
    w = 2 * h + 1
    return (c[w:] - c[:-w]) / w


def speed_profile(cap: np.ndarray, du: float, decel: float) -> np.ndarray:
    """Highest speed at each grid point from which every later cap can be met braking at `decel`.

    v(u) = min over u' >= u of sqrt(cap(u')^2 + 2 decel (u' - u)), computed with a suffix minimum.
    """
    u = np.arange(len(cap)) * du
    q = cap ** 2 + 2.0 * decel * u
    suffix = np.minimum.accumulate(q[::-1])[::-1]
    return np.sqrt(np.maximum(suffix - 2.0 * decel * u, 0.0))


def max_curvature(wheelbase: float, max_steer: float) -> float:
    """Largest path curvature (1/m) of a kinematic bicycle with this wheelbase and steering limit."""
    return math.tan(max_steer) / max(wheelbase, 1e-3)


def track_line(xy: np.ndarray, ds: float, kappa_max: float, lookahead: float,
               start: tuple[float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Drive a kinematic bicycle (curvature <= kappa_max, pure pursuit) along a polyline sampled every `ds` metres.

    Starts at `start` (x, y, heading; default: the line's first point and heading) and moves `ds` per point, so
    that it returns one pose per reference point: (points (G, 2), unwrapped headings (G,)). Used where a reference
    line is sharper than the bicycle can follow, or where the ego starts far off the line's heading.
    """
    n = len(xy)
    out = np.empty_like(xy)
    head = np.empty(n)
    if start is None:
        d0 = xy[1] - xy[0] if n > 1 else np.array([1.0, 0.0])
        x, y, th = float(xy[0, 0]), float(xy[0, 1]), math.atan2(d0[1], d0[0])
    else:
        x, y, th = (float(v) for v in start)
    k_look = max(int(round(lookahead / ds)), 1)
    j = 0  # progress along the reference: its point nearest the bicycle, searched forwards
    for i in range(n):
        out[i] = (x, y)
        head[i] = th
        while j + 1 < n and (xy[j + 1, 0] - x) ** 2 + (xy[j + 1, 1] - y) ** 2 <= (xy[j, 0] - x) ** 2 + (xy[j, 1] - y) ** 2:
            j += 1
        t = min(j + k_look, n - 1)
        tx, ty = xy[t, 0] - x, xy[t, 1] - y
        c, s = math.cos(th), math.sin(th)
        lx, ly = tx * c + ty * s, -tx * s + ty * c
        d2 = max(lx * lx + ly * ly, 1e-6)
        kappa = min(max(2.0 * ly / d2, -kappa_max), kappa_max)
        dth = kappa * ds  # an exact arc of length ds
        if abs(dth) < 1e-9:
            x += ds * c
            y += ds * s
        else:
            x += (math.sin(th + dth) - s) / kappa
            y += (c - math.cos(th + dth)) / kappa
        th += dth
    return out, np.unwrap(head)


# ---------------------------------------------------------------- projection
class GridLine:
    """A polyline sampled on a uniform arc-length grid with a KD-tree for fast projection."""

    def __init__(self, u: np.ndarray, xy: np.ndarray, heading: np.ndarray):
        self.u = u
        self.xy = xy
        self.heading = heading
        self.du = float(u[1] - u[0])
        self._tree = cKDTree(xy)

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, lateral) of points (..., 2): nearest vertex, then the better of its two adjacent segments."""
        shape = pts.shape[:-1]
        p = pts.reshape(-1, 2)
        _, k = self._tree.query(p)
        n = len(self.xy)
        best_u = np.zeros(len(p))
        best_lat = np.zeros(len(p))
        best_d = np.full(len(p), np.inf)
        for off in (-1, 0):
            i = np.clip(k + off, 0, n - 2)
            a = self.xy[i]
            ab = self.xy[i + 1] - a
            ab2 = np.maximum(np.einsum("nd,nd->n", ab, ab), 1e-12)
            ap = p - a
            t = np.einsum("nd,nd->n", ap, ab) / ab2
            # beyond the grid ends the line extends straight
            t = np.clip(t, np.where(i == 0, -np.inf, 0.0), np.where(i == n - 2, np.inf, 1.0))
            closest = a + t[:, None] * ab
            d = np.linalg.norm(p - closest, axis=1)
            cross = ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0]
            lat = np.sign(cross) * d
            u = self.u[i] + t * np.sqrt(ab2)
            better = d < best_d
            best_d = np.where(better, d, best_d)
            best_u = np.where(better, u, best_u)
            best_lat = np.where(better, lat, best_lat)
        return best_u.reshape(shape), best_lat.reshape(shape)

    def index(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid index and fraction for arc lengths u (clamped to the grid)."""
        f = (np.asarray(u, dtype=float) - self.u[0]) / self.du
        f = np.clip(f, 0.0, len(self.u) - 1.000001)
        i = f.astype(np.intp)
        return i, f - i

    def sample(self, values: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Linear interpolation of per-grid-point values at u."""
        i, w = self.index(u)
        return values[i] * (1 - w) + values[i + 1] * w


# ---------------------------------------------------------------- agent forecasts
def ctrv_forecast(x, y, yaw, vx, vy, yaw_rate, times: np.ndarray) -> np.ndarray:
    """Constant turn-rate forecasts: (A, T, 3) poses for agents (A,) at times (T,).

    The velocity vector (vx, vy) and the heading both rotate at yaw_rate; yaw_rate 0 is constant velocity.
    """
    x, y, yaw, vx, vy, w = (np.asarray(a, dtype=float)[:, None] for a in (x, y, yaw, vx, vy, yaw_rate))
    t = np.asarray(times, dtype=float)[None, :]
    straight = np.abs(w) < 1e-4
    w_safe = np.where(straight, 1.0, w)
    wt = w * t
    sx = np.where(straight, t, np.sin(wt) / w_safe)  # integral of cos(w t)
    cx = np.where(straight, 0.0, (1.0 - np.cos(wt)) / w_safe)  # integral of sin(w t)
    xs = x + vx * sx - vy * cx
    ys = y + vx * cx + vy * sx
    return np.stack([xs, ys, yaw + wt], axis=-1)
