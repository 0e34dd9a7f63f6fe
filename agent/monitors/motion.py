"""How the ego moves: route progress and speed, and nuPlan's comfort metrics from its poses and speeds."""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy.signal import savgol_filter

from agent.types import Event, StepFrame

# nuPlan's comfort bounds
LON_ACCEL_BOUNDS = (-4.05, 2.40)  # m/s^2
MAX_ABS_LAT_ACCEL = 4.89  # m/s^2
MAX_ABS_JERK = 8.37  # m/s^3
MAX_ABS_LON_JERK = 4.13  # m/s^3
MAX_ABS_YAW_ACCEL = 1.93  # rad/s^2
MAX_ABS_YAW_RATE = 0.95  # rad/s


class ProgressMonitor:
    """route_progress (m, the last frame's value), mean_speed (time-weighted commanded speed) and duration (s)."""

    name = "progress"

    def __init__(self):
        self.progress = 0.0
        self.distance = 0.0
        self.duration = 0.0

    def update(self, frame: StepFrame) -> list[Event]:
        self.progress = float(frame.route_progress)
        self.distance += float(frame.ego_speed) * float(frame.dt)
        self.duration += float(frame.dt)
        return []

    def summary(self) -> dict[str, Any]:
        mean = self.distance / self.duration if self.duration > 0 else 0.0
        return {"route_progress": self.progress, "mean_speed": float(mean), "duration": float(self.duration)}


class ComfortMonitor:
    """nuPlan's comfort metrics from the ego pose sequence and the commanded speed.

    Signals (computed at `summary`): S = Savitzky-Golay smoothing (scipy.signal.savgol_filter, polyorder 2, window
    the odd number of samples nearest `window` s, 1.0 s = 11 samples at 0.1 s, 'interp' edges; shrunk to the series
    length on short episodes), D = finite difference over the frame times (numpy.gradient).
    lon_accel = D(S(v)); lon_jerk = D(S(lon_accel)); yaw_rate = D(S(unwrap(yaw))); yaw_accel = D(S(yaw_rate));
    lat_accel = S(v) * yaw_rate; jerk = D(S(hypot(lon_accel, lat_accel))) (rate of change of the acceleration
    magnitude, as nuPlan). Bounds: lon_accel in [-4.05, 2.40], |lat_accel| <= 4.89, |jerk| <= 8.37,
    |lon_jerk| <= 4.13, |yaw_accel| <= 1.93, |yaw_rate| <= 0.95. comfortable: every step within every bound;
    comfort_fraction: the fraction of steps within all bounds. Fewer than 3 frames: all zeros, comfortable.
    """

    name = "comfort"

    def __init__(self, window: float = 1.0, polyorder: int = 2):
        self.window = window
        self.polyorder = polyorder
        self._t: list[float] = []
        self._yaw: list[float] = []
        self._v: list[float] = []

    def update(self, frame: StepFrame) -> list[Event]:
        self._t.append(float(frame.time))
        self._yaw.append(float(frame.ego.yaw))
        self._v.append(float(frame.ego_speed))
        return []

    def signals(self) -> dict[str, np.ndarray]:
        """The six comfort signals (one value per frame)."""
        t = np.asarray(self._t)
        n = len(t)
        if n < 3:
            z = np.zeros(n)
            return {k: z for k in ("lon_accel", "lat_accel", "jerk", "lon_jerk", "yaw_rate", "yaw_accel")}
        dt = float(np.median(np.diff(t)))
        win = int(round(self.window / dt)) if dt > 0 else 3
        win = min(win | 1, n if n % 2 else n - 1)

        def smooth(sig: np.ndarray) -> np.ndarray:
            return savgol_filter(sig, win, self.polyorder, mode="interp") if win > self.polyorder else sig

        def diff(sig: np.ndarray) -> np.ndarray:
            return np.gradient(sig, t)

        v = smooth(np.asarray(self._v))
        lon_accel = diff(v)
        lon_jerk = diff(smooth(lon_accel))
        yaw_rate = diff(smooth(np.unwrap(np.asarray(self._yaw))))
        yaw_accel = diff(smooth(yaw_rate))
        lat_accel = v * yaw_rate
        jerk = diff(smooth(np.hypot(lon_accel, lat_accel)))
        return {"lon_accel": lon_accel, "lat_accel": lat_accel, "jerk": jerk, "lon_jerk": lon_jerk,
                "yaw_rate": yaw_rate, "yaw_accel": yaw_accel}

    def summary(self) -> dict[str, Any]:
        s = self.signals()
        n = len(s["lon_accel"])
        if n == 0:
            ok = np.zeros(0, bool)
        else:
            ok = ((s["lon_accel"] >= LON_ACCEL_BOUNDS[0]) & (s["lon_accel"] <= LON_ACCEL_BOUNDS[1])
                  & (np.abs(s["lat_accel"]) <= MAX_ABS_LAT_ACCEL) & (np.abs(s["jerk"]) <= MAX_ABS_JERK)
                  & (np.abs(s["lon_jerk"]) <= MAX_ABS_LON_JERK) & (np.abs(s["yaw_accel"]) <= MAX_ABS_YAW_ACCEL)
                  & (np.abs(s["yaw_rate"]) <= MAX_ABS_YAW_RATE))

        def mx(a: np.ndarray) -> float:
            return float(np.abs(a).max()) if a.size else 0.0

        return {
            "max_abs_lon_accel": mx(s["lon_accel"]),
            "min_lon_accel": float(s["lon_accel"].min()) if n else 0.0,
            "max_lon_accel": float(s["lon_accel"].max()) if n else 0.0,
            "max_abs_lat_accel": mx(s["lat_accel"]),
            "max_abs_jerk": mx(s["jerk"]),
            "max_abs_lon_jerk": mx(s["lon_jerk"]),
            "max_abs_yaw_rate": mx(s["yaw_rate"]),
            "max_abs_yaw_accel": mx(s["yaw_accel"]),
            "comfortable": bool(ok.all()),
            "comfort_fraction": float(ok.mean()) if n else 1.0,
        }
