"""Plain data types shared by every layer: the Scene a planner sees, the Plan it returns, events and step frames.

Conventions (SI inside): metres, seconds, m/s, radians. Poses are [x, y, yaw] of the **box centre**.
The ego frame has its origin at the ego's box centre, +x forward, +y left, yaw counter-clockwise from +x.
Nothing here imports libsumo.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

PLAN_STEP = 0.5  # s between plan poses
PLAN_POSES = 16  # poses per plan (8 s horizon)
PLAN_TIMES = np.arange(1, PLAN_POSES + 1) * PLAN_STEP
HISTORY_TIMES = np.array([-2.0, -1.5, -1.0, -0.5])  # ego history poses in the Scene

CATEGORIES = ("vehicle", "truck", "bus", "bicycle", "pedestrian")


@dataclass(frozen=True, slots=True)
class Pose:
    """A box-centre pose: position (m) and yaw (rad, CCW from +x)."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True, slots=True)
class AgentState:
    """A neighbouring road user in the ego frame (box-centre pose)."""

    id: str
    category: str  # one of CATEGORIES
    sumo_class: str  # SUMO vClass as reported ('' if unknown)
    x: float
    y: float
    yaw: float
    vx: float  # velocity in the ego frame (m/s)
    vy: float
    accel: float  # longitudinal acceleration along its own heading (m/s^2)
    length: float
    width: float

    @property
    def speed(self) -> float:
        return float(np.hypot(self.vx, self.vy))


@dataclass(frozen=True, slots=True)
class EgoState:
    """The ego in its own frame: pose is (0, 0, 0) by definition."""

    speed: float  # m/s along the heading
    accel: float  # m/s^2 along the heading
    yaw_rate: float  # rad/s
    length: float
    width: float
    history: tuple[Pose, ...]  # poses at HISTORY_TIMES, ego frame


@dataclass(frozen=True, slots=True)
class TrafficLight:
    """The next signal on the ego's route."""

    tls_id: str
    link_index: int
    state: str  # 'red', 'yellow', 'green' or 'off'
    distance: float  # from the ego's front bumper to the stop line along the route (m)
    switch_in: float = float("inf")  # s until the link's state next changes (inf: unknown or never)
    next_state: str = ""  # the state it changes to ('' when unknown)


@dataclass(frozen=True, slots=True)
class StopLine:
    """A signalised stop line on a RoutePath, at arc length s (m) from the path start."""

    s: float
    tls_id: str
    link_index: int
    state: str  # 'red', 'yellow', 'green' or 'off'


@dataclass(frozen=True, slots=True)
class Crossing:
    """A pedestrian crossing over a RoutePath: where the path meets its walking line, and the line itself."""

    s: float  # arc length on the path (m) where the path crosses the crossing's centreline
    width: float  # m, the crossing's width (along the path)
    line: np.ndarray  # (N, 2) the crossing's centreline in the ego frame


@dataclass(frozen=True, slots=True)
class RoutePath:
    """A lane-level centreline that follows the ego's route, in the ego frame.

    `lane_offset` is 0 for the ego's current lane, +1 for the lane to its left, -1 to its right.
    `dead_end` is True when the route cannot be continued from this path's last lane (a lane change is needed
    before `points[-1]`). Arrays have one row per point.
    """

    points: np.ndarray  # (N, 2) ego frame
    s: np.ndarray  # (N,) arc length from points[0]
    speed_limit: np.ndarray  # (N,) m/s
    width: np.ndarray  # (N,) lane width (m)
    lane_ids: tuple[str, ...]  # the lanes the path runs along, in order
    lane_offset: int
    dead_end: bool
    stop_lines: tuple[StopLine, ...]
    crossings: tuple[Crossing, ...] = ()

    @property
    def length(self) -> float:
        return float(self.s[-1])


@dataclass(frozen=True, slots=True)
class Scene:
    """Everything a planner may use at one planning instant, in the ego frame."""

    time: float
    ego_world: Pose  # ego box-centre pose in the world frame (for logging; planners plan in the ego frame)
    ego: EgoState
    agents: tuple[AgentState, ...]
    traffic_light: TrafficLight | None
    speed_limit: float  # approach lane limit (m/s)
    lane_centerline: np.ndarray  # (N, 2) current lane, ego frame
    lane_boundaries: tuple[np.ndarray, ...]  # nearby lane boundary polylines, ego frame
    paths: tuple[RoutePath, ...]  # route-following candidate centrelines; paths[0] is the lane the ego follows
    drivable_area: Any  # shapely geometry in the ego frame (lanes and junctions near the ego)
    route_remaining: float  # m of route left ahead of the ego

    @property
    def route_path(self) -> RoutePath | None:
        """The route path in the ego's current lane (`paths[0]`), None when there is none of two points or more."""
        return self.paths[0] if self.paths and len(self.paths[0].points) >= 2 else None


@dataclass(frozen=True, slots=True)
class Plan:
    """A planner's answer: PLAN_POSES box-centre poses at PLAN_TIMES in the ego frame of the Scene it answers."""

    poses: np.ndarray  # (PLAN_POSES, 3): x, y, yaw
    chain: str = ""  # InstructChain text ('' for planners that do not explain themselves)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.poses.shape != (PLAN_POSES, 3):
            raise ValueError(f"a plan needs {PLAN_POSES} poses [x, y, yaw], got shape {self.poses.shape}")


@dataclass(frozen=True, slots=True)
class Event:
    """Something a monitor saw at a given sim time."""

    time: float
    kind: str  # e.g. 'collision', 'red_light', 'yellow_light', 'speeding', 'offroad', 'wrong_way'
    details: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Neighbors:
    """Neighbours in the world frame as arrays (one row per road user), for monitors."""

    ids: tuple[str, ...]
    categories: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    width: np.ndarray

    @staticmethod
    def empty() -> "Neighbors":
        z = np.zeros(0)
        return Neighbors((), (), z, z, z, z, z, z)

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True, slots=True)
class StopLineCrossingCandidate:
    """A signalised stop line near the ego in the world frame, with the state of the ego's link over it."""

    a: tuple[float, float]
    b: tuple[float, float]
    tls_id: str
    link_index: int
    state: str  # 'red', 'yellow', 'green' or 'off'


@dataclass(frozen=True, slots=True)
class StepFrame:
    """World-frame facts about one simulation step, the monitors' only input."""

    time: float
    dt: float
    ego: Pose  # box centre
    ego_length: float
    ego_width: float
    ego_speed: float  # commanded speed (m/s): the true speed, not SUMO's clamped report
    ego_front_prev: tuple[float, float]  # front bumper centre at the previous step
    ego_front: tuple[float, float]  # front bumper centre now
    speed_limit: float  # approach lane's limit (m/s), nan when unknown
    route_progress: float  # m along the route since the planner took over
    neighbors: Neighbors
    stop_lines: tuple[StopLineCrossingCandidate, ...]
    sumo_collisions: tuple[tuple[str, str], ...]  # (collider, victim) pairs SUMO reported this step
    signal_ahead: StopLineCrossingCandidate | None = None  # the next signal on the route at any distance (for logs)


@dataclass(frozen=True)
class SpeedHold:
    """SUMO's driver of the ego held to at most `speed` (m/s) from `start` to `start + duration` (s after the
    take-over instant), then let go."""

    start: float
    duration: float
    speed: float

    @property
    def end(self) -> float:
        return self.start + self.duration
