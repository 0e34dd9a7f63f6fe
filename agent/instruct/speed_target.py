"""The chain's speed target (prompts with an `output.target` line): the speed the plan reaches, and what it holds.

The final action says accelerate / keep speed / decelerate; the target says to what: the speed over the plan's
step that ends at `rules.accel_horizon` (the step the final action's acceleration class is judged by). A trajectory
keeps to its chain when its progress follows the straight ramp of speed from the ego's speed now to the target
(each step's middle on it): the target step within `rules.target_tolerance` metres, the steps before it within
`rules.ramp_tolerance` (a steady change of speed that starts now, not a cruise and a late brake); after `keep in
place` the ramp goes to 0 and no step moves more than `rules.keep_in_place_speed` above it. The grammar-constrained
decoders choose each progress number inside these windows, so the trajectory carries out the decision the chain
wrote; the parser checks the same windows for answers from other decoders.
"""
from __future__ import annotations

import numpy as np

from agent.instruct.route_frame import poses_to_route, reference_of
from agent.instruct.settings import KEEP_IN_PLACE, PromptSettings
from agent.types import PLAN_POSES, PLAN_STEP, Scene

WINDOW_SLACK = 1e-6  # m: a number this little outside a window the chain sets (float rounding) still lies in it


def in_window(value: float, window: tuple[float, float]) -> bool:
    """Whether a number lies in a (low, high) window the chain sets, within WINDOW_SLACK."""
    return window[0] - WINDOW_SLACK <= value <= window[1] + WINDOW_SLACK


def target_index(settings: PromptSettings) -> int:
    """The 0-based plan step whose speed is the target (it ends at rules.accel_horizon)."""
    return max(int(round(settings.rules.accel_horizon / PLAN_STEP)), 2) - 1


def pose_step_speeds(future: np.ndarray) -> np.ndarray:
    """The mean speed (m/s) over each 0.5 s step of a future (16, 3) from the ego's centre: the distance between
    box-centre poses."""
    pts = np.vstack([[0.0, 0.0], np.asarray(future, dtype=float)[:, :2]])
    return np.linalg.norm(np.diff(pts, axis=0), axis=1) / PLAN_STEP


def _step_speeds(scene: Scene, future: np.ndarray, settings: PromptSettings) -> np.ndarray:
    """pose_step_speeds, but along the route path in the route format (the progress the trajectory writes)."""
    if settings.trajectory_format == "route":
        return poses_to_route(np.asarray(future, dtype=float), reference_of(scene))[:, 0] / PLAN_STEP
    return pose_step_speeds(future)


def target_speed(scene: Scene, future: np.ndarray, settings: PromptSettings) -> float:
    """The target a future's chain writes: its speed over step target_index, rounded to precision.speed."""
    speed = max(float(_step_speeds(scene, future, settings)[target_index(settings)]), 0.0)
    return round(speed, settings.precision.speed) + 0.0


def progress_window(final: str | None, target: float | None, speed: float | None, index: int,
                    settings: PromptSettings) -> tuple[float, float] | None:
    """(lowest, highest) metres of progress step `index` (0-based) may take after a chain's final action and
    target, from the ego's `speed` (m/s); None where the chain sets no bound."""
    r, n = settings.rules, target_index(settings)
    if final is None or speed is None or (target is None and final != KEEP_IN_PLACE):
        return None
    goal = 0.0 if final == KEEP_IN_PLACE else target
    ramp = PLAN_STEP * (speed + (goal - speed) * min((index + 0.5) / (n + 0.5), 1.0))  # at the step's middle
    if final == KEEP_IN_PLACE:
        return 0.0, ramp + r.keep_in_place_speed * PLAN_STEP
    if index < n:
        return ramp - r.ramp_tolerance, ramp + r.ramp_tolerance
    if index == n:
        return ramp - r.target_tolerance, ramp + r.target_tolerance
    return None


def speed_agreement(final: str | None, target: float | None, speed: float | None, progress: np.ndarray,
                    settings: PromptSettings) -> str:
    """'ok', or which step's progress (metres per 0.5 s, as written) leaves the window of the chain's target."""
    progress = np.asarray(progress, dtype=float)
    for k in range(min(len(progress), PLAN_POSES)):
        window = progress_window(final, target, speed, k, settings)
        if window is not None and not in_window(progress[k], window):
            said = "keeps in place" if final == KEEP_IN_PLACE else f"reaches {target:g} m/s"
            return (f"the chain {said} but step {k + 1} moves {progress[k]:.1f} m "
                    f"(between {window[0]:.2f} and {window[1]:.2f} m)")
    return "ok"
