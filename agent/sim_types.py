"""What the simulator adapter (agent/sim.py) hands out and takes in: readings of SUMO in SI units and box-centre
poses, background records for log replay, where to find a running SUMO, and its errors. Nothing here talks to
SUMO; SUMO's degrees and front-bumper positions are converted here, through agent.geometry.
"""
from __future__ import annotations

from dataclasses import dataclass

from agent import geometry

EGO_ID = "ego"  # the id of the ego the adapter adds itself (a demand vehicle taken over keeps its own)


class SimulationError(RuntimeError):
    """SUMO refused to start or failed during an episode."""


class SimulationEnded(SimulationError):
    """The SUMO an episode was attached to ended the simulation (its end time, or its last client left)."""


@dataclass(frozen=True)
class RemoteSumo:
    """A SUMO that another program started with `--remote-port PORT --num-clients K`, joined as TraCI client
    number `order` (clients step in the order of these numbers)."""

    port: int
    host: str = "127.0.0.1"
    order: int = 1


def signal_state(char: str) -> str:
    """One SUMO link-state character -> 'red', 'yellow', 'green' or 'off'."""
    if char in "rRu":
        return "red"
    if char in "yY":
        return "yellow"
    if char in "gGs":
        return "green"
    return "off"


@dataclass(frozen=True, slots=True)
class RawNeighbor:
    """A road user as read from SUMO, already in SI units and box-centre pose (world frame)."""

    id: str
    kind: str  # 'vehicle' or 'person'
    vclass: str
    x: float
    y: float
    yaw: float
    speed: float
    accel: float
    length: float
    width: float


@dataclass(frozen=True, slots=True)
class EgoReading:
    """The ego as SUMO sees it after a step (box-centre pose)."""

    x: float
    y: float
    yaw: float
    speed: float  # SUMO's reported speed (clamped for moveToXY vehicles)
    lane_id: str
    lane_pos: float
    road_id: str
    length: float
    width: float


@dataclass(frozen=True, slots=True)
class RecordedPose:
    """One road user at one step, recorded for log replay (box-centre pose as the Scene reads it, SI units)."""

    id: str
    type_id: str
    x: float
    y: float
    yaw: float
    speed: float
    length: float


@dataclass(frozen=True, slots=True)
class VehicleRecord(RecordedPose):
    """A background vehicle, with the route it was added on."""

    route: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class PersonRecord(RecordedPose):
    """A person; `length` is its type's (the Scene sizes persons per type), `edge` the edge (sidewalk, crossing or
    walking area) SUMO had it on, which decides whether the ego's context subscription sees it."""

    edge: str


BackgroundRecord = VehicleRecord | PersonRecord


def box_pose(front: tuple[float, float], sumo_angle: float, length: float) -> tuple[float, float, float]:
    """(x, y, yaw) of a box centre from SUMO's front position and angle (vehicles and persons alike)."""
    yaw = geometry.sumo_angle_to_yaw(sumo_angle)
    cx, cy = geometry.front_bumper_to_center(front[0], front[1], yaw, length)
    return float(cx), float(cy), float(yaw)
