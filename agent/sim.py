"""The simulator adapter: the only module that talks to SUMO (libsumo in-process, TraCI for the GUI).

Everything leaving this module is in SI units and box-centre poses with math yaw; SUMO's degrees and front-bumper
positions are converted here, through agent.geometry.
"""
from __future__ import annotations

import math
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from agent import geometry
from agent.roadmap import Lane, RoadMap

STEP_LENGTH = 0.1  # s
EGO_ID = "ego"
INSTANT_LATERAL_SPEED = 1000.0  # m/s: SUMO's lateral speed limit for the ego once the planner drives it
EGO_TYPE = "ego_type"
EGO_ROUTE = "ego_route"
_CROSSING_EDGE = re.compile(r"^:.+_c\d+$")  # SUMO's internal edges of pedestrian crossings (':J_c0')
CONTEXT_RADIUS = 60.0  # m around the ego in which neighbours are read every step

# Options that keep SUMO from hiding what the monitors measure (see the project's SUMO notes).
MEASUREMENT_OPTIONS = (
    "--collision.action", "warn",
    "--collision.check-junctions", "true",
    "--collision.mingap-factor", "0",
    "--time-to-teleport", "-1",
    "--lanechange.duration", "3",  # lane changes take 3 s instead of one step (SUMO jumps sideways otherwise)
)


VEHICLE_DEMAND_TAGS = ("vehicle", "flow", "trip")
PERSON_DEMAND_TAGS = ("person", "personFlow")
REPLAY_DROPPED_TAGS = VEHICLE_DEMAND_TAGS + PERSON_DEMAND_TAGS  # what a replay run drops from the demand (types stay)
REPLAY_ROUTE_PREFIX = "replay_route_"
# A replayed person is placed with moveToXY(keepRoute=2, matchThreshold=0): no lane is matched, so SUMO puts it
# exactly at the given position and angle and its pedestrian model leaves it there. Matching a lane instead snaps
# persons on walking areas about 1 m aside, and libsumo 1.28 crashed in the next step when one was mapped from a
# crossing onto a walking area. A person placed so stays on the edge it was added on, and the ego's person context
# subscription finds persons through their edge: a replayed person is re-added whenever its recorded edge changes.
PERSON_REPLAY_KEEP_ROUTE = 2
PERSON_REPLAY_MATCH_THRESHOLD = 0.0


class SimulationError(RuntimeError):
    """SUMO refused to start or failed during an episode."""


def _backend(gui: bool):
    if gui:
        import traci as backend  # the GUI needs the TraCI client and a sumo-gui binary
    else:
        import libsumo as backend
    return backend


def _sumo_binary(gui: bool) -> str:
    if not gui:
        return "sumo"
    try:
        import sumo  # eclipse-sumo, the optional extra
    except ImportError as exc:
        raise SimulationError("--gui needs the optional 'sumo' extra: pip install 'sumo-drive[sumo]'") from exc
    path = Path(sumo.SUMO_HOME) / "bin" / "sumo-gui"
    if not path.exists() and shutil.which("sumo-gui") is None:
        raise SimulationError(f"sumo-gui not found at {path}")
    return str(path)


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


def replay_free_demand(sumocfg: str | Path, out_path: Path) -> Path:
    """Write the scenario's route files minus every vehicle, flow, trip, person and personFlow (vTypes, routes and
    the rest stay) to out_path: a replay run adds and places the whole recorded background itself."""
    sumocfg = Path(sumocfg)
    node = ElementTree.parse(sumocfg).getroot().find("./input/route-files")
    merged = ElementTree.Element("routes")
    for name in (node.get("value", "").split(",") if node is not None else []):
        if name.strip():
            for child in ElementTree.parse(sumocfg.parent / name.strip()).getroot():
                if child.tag not in REPLAY_DROPPED_TAGS:
                    merged.append(child)
    ElementTree.ElementTree(merged).write(out_path, encoding="unicode")
    return out_path


def box_pose(front: tuple[float, float], sumo_angle: float, length: float) -> tuple[float, float, float]:
    """(x, y, yaw) of a box centre from SUMO's front position and angle (vehicles and persons alike)."""
    yaw = geometry.sumo_angle_to_yaw(sumo_angle)
    cx, cy = geometry.front_bumper_to_center(front[0], front[1], yaw, length)
    return float(cx), float(cy), float(yaw)


class Simulation:
    """One running SUMO simulation (libsumo allows one per process)."""

    def __init__(self, sumocfg: str | Path, seed: int, gui: bool = False, extra_args: tuple[str, ...] = (),
                 demand_vehicles: bool = True):
        """`demand_vehicles` False loads the scenario's demand without its vehicles and persons (for a replayed
        background)."""
        self._sim = _backend(gui)
        self._tc = self._sim.constants
        self._tmp = None
        if not demand_vehicles:
            self._tmp = tempfile.TemporaryDirectory(prefix="sumo-drive-")
            demand = replay_free_demand(sumocfg, Path(self._tmp.name) / "demand.rou.xml")
            extra_args = (*extra_args, "--route-files", str(demand))
        args = [_sumo_binary(gui), "-c", str(sumocfg), "--step-length", str(STEP_LENGTH), "--seed", str(int(seed)),
                *MEASUREMENT_OPTIONS, "--no-step-log", "true", "--no-warnings", "true",
                "--duration-log.disable", "true", *extra_args]
        if gui:
            args += ["--start", "--quit-on-end"]
        try:
            self._sim.start(args)
        except Exception as exc:  # libsumo raises its own TraCIException / FatalTraCIError
            raise SimulationError(f"SUMO could not start {sumocfg}: {exc}") from exc
        self._subscribed = False
        self._type_sizes: dict[str, tuple[float, float]] = {}
        self._replayed: set[str] = set()
        self._replayed_persons: dict[str, str] = {}  # id -> the edge it was added on
        self._programs: dict[tuple[str, str], list[tuple[float, str]]] = {}  # (tls, programme) -> phases
        self.roadmap = self._read_roadmap()

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Close SUMO even when the ego is gone or the simulation failed (the next one in this process needs it)."""
        if self._subscribed:
            try:
                self.unsubscribe_ego()
            except Exception:
                pass  # the ego was removed: nothing to unsubscribe
        try:
            self._sim.close()
        except Exception:
            pass  # closing a simulation that already failed must not raise
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def step(self) -> None:
        try:
            self._sim.simulationStep()
        except Exception as exc:
            raise SimulationError(f"simulation step failed at t={self.time:.1f}s: {exc}") from exc

    @property
    def time(self) -> float:
        return float(self._sim.simulation.getTime())

    # ------------------------------------------------------------ static network
    def _read_roadmap(self) -> RoadMap:
        lane_api = self._sim.lane
        lanes: dict[str, Lane] = {}
        for lane_id in lane_api.getIDList():
            edge_id = lane_api.getEdgeID(lane_id)
            allowed = lane_api.getAllowed(lane_id)
            disallowed = lane_api.getDisallowed(lane_id)
            drivable = ("passenger" in allowed) if allowed else ("passenger" not in disallowed)
            links = lane_api.getLinks(lane_id)
            # a normal lane's link leads through its internal (via) lane when there is one
            successors = tuple((lk[4] if lk[4] else lk[0]) for lk in links)
            lanes[lane_id] = Lane(
                id=lane_id, edge_id=edge_id, index=int(lane_id.rsplit("_", 1)[-1]) if "_" in lane_id else 0,
                shape=np.asarray(lane_api.getShape(lane_id), dtype=float), width=float(lane_api.getWidth(lane_id)),
                speed_limit=float(lane_api.getMaxSpeed(lane_id)), internal=edge_id.startswith(":"),
                drivable=drivable, successors=successors,
                crossing=bool(_CROSSING_EDGE.match(edge_id)) and tuple(allowed) == ("pedestrian",))
        junctions = [np.asarray(self._sim.junction.getShape(j), dtype=float)
                     for j in self._sim.junction.getIDList() if not j.startswith(":")]
        controlled: dict[tuple[str, str], tuple[str, int]] = {}
        for tls in self._sim.trafficlight.getIDList():
            for index, group in enumerate(self._sim.trafficlight.getControlledLinks(tls)):
                for incoming, outgoing, _via in group:
                    controlled[(incoming, outgoing)] = (tls, index)
        return RoadMap(lanes, junctions, controlled)

    def edge_length(self, edge_id: str) -> float:
        return float(self._sim.lane.getLength(f"{edge_id}_0"))

    def demand_routes(self) -> list[list[str]]:
        """Edge lists of the routes SUMO knows (from the scenario's demand), longest first."""
        routes = [list(self._sim.route.getEdges(r)) for r in self._sim.route.getIDList()]
        return sorted(routes, key=lambda r: -sum(self.edge_length(e) for e in r))

    def find_route(self, from_edge: str, to_edge: str) -> list[str]:
        """Fastest passenger route between two edges ([] when there is none)."""
        try:
            return list(self._sim.simulation.findRoute(from_edge, to_edge, vType="DEFAULT_VEHTYPE").edges)
        except Exception:
            return []

    # ------------------------------------------------------------ the ego
    def add_ego(self, edges: list[str], depart: float, speed_factor: float = 1.0) -> None:
        """Queue the ego on a route; SUMO drives it (the expert, aiming at `speed_factor` x the lane limit) until
        take_over()."""
        sim = self._sim
        try:
            sim.route.add(EGO_ROUTE, edges)
            sim.vehicletype.copy("DEFAULT_VEHTYPE", EGO_TYPE)
            sim.vehicletype.setSpeedDeviation(EGO_TYPE, 0.0)  # before any speed-factor change (SUMO hangs otherwise)
            if speed_factor != 1.0:
                sim.vehicletype.setSpeedFactor(EGO_TYPE, speed_factor)
            sim.vehicletype.setColor(EGO_TYPE, (255, 40, 40, 255))
            sim.vehicle.add(EGO_ID, EGO_ROUTE, typeID=EGO_TYPE, depart=f"{depart:.1f}", departLane="best",
                            departSpeed="max")
        except Exception as exc:
            raise SimulationError(f"could not add the ego on route {edges}: {exc}") from exc

    def ego_present(self) -> bool:
        return EGO_ID in self._sim.vehicle.getIDList()

    def take_over(self) -> None:
        """Hand the ego from SUMO's driver to the planner: no SUMO speed or lane-change logic, true speeds shown."""
        v = self._sim.vehicle
        v.setSpeedMode(EGO_ID, 0)
        v.setLaneChangeMode(EGO_ID, 0)
        v.setSpeedFactor(EGO_ID, 2.0)
        v.setMaxSpeed(EGO_ID, 70.0)
        # A lane change SUMO's driver has begun ends at once: when moveToXY later carries the ego across a lane
        # line while SUMO's 3 s manoeuvre still runs, libsumo 1.28 segfaults.
        v.setMaxSpeedLat(EGO_ID, INSTANT_LATERAL_SPEED)

    def move_ego(self, x: float, y: float, yaw: float, length: float) -> None:
        """Place the ego's box centre at (x, y) with heading yaw for the next step (moveToXY, keepRoute=2)."""
        fx, fy = geometry.center_to_front_bumper(x, y, yaw, length)
        self._sim.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, geometry.yaw_to_sumo_angle(yaw), 2)

    def read_ego(self) -> EgoReading:
        v = self._sim.vehicle
        length = float(v.getLength(EGO_ID))
        cx, cy, yaw = box_pose(v.getPosition(EGO_ID), v.getAngle(EGO_ID), length)
        return EgoReading(x=cx, y=cy, yaw=yaw, speed=float(v.getSpeed(EGO_ID)), lane_id=v.getLaneID(EGO_ID),
                          lane_pos=float(v.getLanePosition(EGO_ID)), road_id=v.getRoadID(EGO_ID), length=length,
                          width=float(v.getWidth(EGO_ID)))

    def ego_route(self) -> tuple[str, ...]:
        return tuple(self._sim.vehicle.getRoute(EGO_ID))

    def set_ego_route(self, edges: list[str]) -> None:
        """Keep SUMO's route equal to the planner's so getNextTLS keeps seeing the route's signals."""
        try:
            self._sim.vehicle.setRoute(EGO_ID, edges)
        except Exception:
            pass  # SUMO refuses while the ego is mapped onto a foe lane inside a junction; retried next step

    def next_signal(self) -> tuple[str, int, float, str, float, str] | None:
        """(tls id, link index, distance from the front bumper to the stop line, state, s until that state
        changes, the state it changes to) of the next signal on the ego's route."""
        tls = self._sim.vehicle.getNextTLS(EGO_ID)
        if not tls:
            return None
        tls_id, index, dist, char = tls[0]
        return (tls_id, int(index), float(dist), signal_state(char), *self.signal_switch(tls_id, int(index)))

    def signal_switch(self, tls_id: str, link_index: int) -> tuple[float, str]:
        """(s until the link's state next changes, the state it changes to) from the signal's programme: the
        current phase's remaining time plus the durations of the following phases that keep the link's state.
        (inf, '') when the programme never changes it within one cycle."""
        tl = self._sim.trafficlight
        now = self.time
        program = tl.getProgram(tls_id)
        phases = self._programs.get((tls_id, program))
        if phases is None:
            logic = next((lg for lg in tl.getAllProgramLogics(tls_id) if lg.programID == program), None)
            phases = [] if logic is None else [(float(p.duration), p.state) for p in logic.phases]
            self._programs[(tls_id, program)] = phases
        if not phases or link_index >= len(phases[0][1]):
            return math.inf, ""
        k = int(tl.getPhase(tls_id))
        state = signal_state(phases[k][1][link_index])
        wait = max(float(tl.getNextSwitch(tls_id)) - now, 0.0)
        for step in range(1, len(phases) + 1):
            duration, chars = phases[(k + step) % len(phases)]
            nxt = signal_state(chars[link_index])
            if nxt != state:
                return wait, nxt
            wait += duration
        return math.inf, ""

    def signal_states(self, tls_ids) -> dict[str, str]:
        """Raw state strings (one char per link) of the given signals."""
        get = self._sim.trafficlight.getRedYellowGreenState
        return {t: get(t) for t in tls_ids}

    def all_signal_states(self) -> dict[str, str]:
        return self.signal_states(self._sim.trafficlight.getIDList())

    # ------------------------------------------------------------ neighbours
    def subscribe_ego(self, radius: float = CONTEXT_RADIUS) -> None:
        tc = self._tc
        v_vars = [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_ACCELERATION, tc.VAR_LENGTH, tc.VAR_WIDTH,
                  tc.VAR_VEHICLECLASS]
        p_vars = [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED]  # person size comes per type (see _person_size)
        self._sim.vehicle.subscribeContext(EGO_ID, tc.CMD_GET_VEHICLE_VARIABLE, radius, v_vars)
        self._sim.vehicle.subscribeContext(EGO_ID, tc.CMD_GET_PERSON_VARIABLE, radius, p_vars)
        self._subscribed = True

    def unsubscribe_ego(self) -> None:
        tc = self._tc
        for domain in (tc.CMD_GET_VEHICLE_VARIABLE, tc.CMD_GET_PERSON_VARIABLE):
            try:
                self._sim.vehicle.unsubscribeContext(EGO_ID, domain, CONTEXT_RADIUS)
            except Exception:
                pass
        self._subscribed = False

    def read_neighbors(self) -> list[RawNeighbor]:
        """Vehicles and persons within the context radius (box-centre poses), sorted by id for determinism."""
        tc = self._tc
        results = self._sim.vehicle.getContextSubscriptionResults(EGO_ID) or {}
        out = []
        for obj_id in sorted(results):
            r = results[obj_id]
            if obj_id == EGO_ID or tc.VAR_POSITION not in r:
                continue  # libsumo also files stray type entries in the person context results
            is_vehicle = tc.VAR_VEHICLECLASS in r
            length, width = (float(r[tc.VAR_LENGTH]), float(r[tc.VAR_WIDTH])) if is_vehicle else \
                self._person_size(obj_id)
            cx, cy, yaw = box_pose(r[tc.VAR_POSITION], r[tc.VAR_ANGLE], length)  # persons too: SUMO uses the front
            out.append(RawNeighbor(
                id=obj_id, kind="vehicle" if is_vehicle else "person",
                vclass=r[tc.VAR_VEHICLECLASS] if is_vehicle else "pedestrian", x=cx, y=cy, yaw=yaw,
                speed=float(r[tc.VAR_SPEED]), accel=float(r.get(tc.VAR_ACCELERATION, 0.0)) if is_vehicle else 0.0,
                length=length, width=width))
        return out

    def _person_size(self, person_id: str) -> tuple[float, float]:
        type_id = self._sim.person.getTypeID(person_id)
        if type_id not in self._type_sizes:
            vt = self._sim.vehicletype
            self._type_sizes[type_id] = (float(vt.getLength(type_id)), float(vt.getWidth(type_id)))
        return self._type_sizes[type_id]

    def collisions_with_ego(self) -> tuple[tuple[str, str], ...]:
        """(collider, victim) pairs involving the ego that SUMO reported in the last step."""
        pairs = {(c.collider, c.victim) for c in self._sim.simulation.getCollisions()
                 if EGO_ID in (c.collider, c.victim)}
        return tuple(sorted(pairs))

    def teleported_or_removed(self) -> bool:
        """Whether SUMO teleported the ego or removed it (arrived, vaporised) in the last step."""
        return (EGO_ID in self._sim.simulation.getStartingTeleportIDList()
                or EGO_ID in self._sim.simulation.getArrivedIDList())


    # ------------------------------------------------------------ log replay (non-reactive background)
    def record_vehicles(self) -> list[VehicleRecord]:
        """Every vehicle now, the ego included (box-centre poses), sorted by id, for a later replay."""
        v = self._sim.vehicle
        out = []
        for vid in sorted(v.getIDList()):
            length = float(v.getLength(vid))
            cx, cy, yaw = box_pose(v.getPosition(vid), v.getAngle(vid), length)
            out.append(VehicleRecord(vid, v.getTypeID(vid), cx, cy, yaw, float(v.getSpeed(vid)), length,
                                     tuple(v.getRoute(vid))))
        return out

    def replay_vehicles(self, records: list[VehicleRecord]) -> None:
        """Place the background for the next step exactly as recorded: new ids are added (speed mode 0, no lane
        changes), every recorded vehicle gets one moveToXY(keepRoute=2), vehicles no longer recorded are removed.
        The ego's record is left to `replay_ego`."""
        v = self._sim.vehicle
        records = [r for r in records if r.id != EGO_ID]
        wanted = {r.id for r in records}
        for vid in sorted(self._replayed - wanted):
            try:
                v.remove(vid)
            except Exception:
                pass  # already gone (SUMO may remove a vehicle placed past its route's end)
        self._replayed &= wanted
        for r in records:
            try:
                if r.id not in self._replayed:
                    route_id = REPLAY_ROUTE_PREFIX + r.id
                    self._sim.route.add(route_id, list(r.route))
                    v.add(r.id, route_id, typeID=r.type_id, depart="now", departLane="best")
                    v.setSpeedMode(r.id, 0)
                    v.setLaneChangeMode(r.id, 0)
                    self._replayed.add(r.id)
                fx, fy = geometry.center_to_front_bumper(r.x, r.y, r.yaw, r.length)
                v.moveToXY(r.id, "", -1, fx, fy, geometry.yaw_to_sumo_angle(r.yaw), 2)
            except Exception as exc:
                raise SimulationError(f"could not replay vehicle '{r.id}' at t={self.time:.1f}s: {exc}") from exc

    def record_background(self) -> list[BackgroundRecord]:
        """Every vehicle (the ego included) and every person now, for a later replay."""
        return [*self.record_vehicles(), *self.record_persons()]

    def record_persons(self) -> list[PersonRecord]:
        """Every person now (box-centre poses from SUMO's front position and the type's length), sorted by id."""
        p = self._sim.person
        out = []
        for pid in sorted(p.getIDList()):
            length = self._person_size(pid)[0]
            cx, cy, yaw = box_pose(p.getPosition(pid), p.getAngle(pid), length)
            out.append(PersonRecord(pid, p.getTypeID(pid), cx, cy, yaw, float(p.getSpeed(pid)), length,
                                    p.getRoadID(pid)))
        return out

    def replay_background(self, records: list[BackgroundRecord]) -> None:
        """Place the recorded vehicles and persons for the next step (see replay_vehicles, replay_persons)."""
        self.replay_vehicles([r for r in records if isinstance(r, VehicleRecord)])
        self.replay_persons([r for r in records if isinstance(r, PersonRecord)])

    def replay_persons(self, records: list[PersonRecord]) -> None:
        """Place every recorded person for the next step exactly as recorded (moveToXY off the lanes, so SUMO's
        pedestrian model never moves it and it cannot react to the ego); new ids are added with a walking stage on
        their recorded edge (and re-added when it changes), persons no longer recorded are removed."""
        p = self._sim.person
        wanted = {r.id: r.edge for r in records}
        for pid in sorted(pid for pid, edge in self._replayed_persons.items() if wanted.get(pid) != edge):
            try:
                p.remove(pid)
            except Exception:
                pass  # already gone
            del self._replayed_persons[pid]
        for r in records:
            try:
                if r.id not in self._replayed_persons:
                    p.add(r.id, r.edge, 0.0, depart=-3, typeID=r.type_id)  # -3: depart now
                    p.appendWalkingStage(r.id, self._walk_from(r.edge), -1)
                    self._replayed_persons[r.id] = r.edge
                fx, fy = geometry.center_to_front_bumper(r.x, r.y, r.yaw, r.length)
                p.moveToXY(r.id, "", fx, fy, geometry.yaw_to_sumo_angle(r.yaw), PERSON_REPLAY_KEEP_ROUTE,
                           PERSON_REPLAY_MATCH_THRESHOLD)
            except Exception as exc:
                raise SimulationError(f"could not replay person '{r.id}' at t={self.time:.1f}s: {exc}") from exc

    def _walk_from(self, edge: str) -> list[str]:
        """A walk that starts on `edge`: an internal one (crossing, walking area) gets the edge after it too
        (a walk of a walking area alone crashed libsumo 1.28)."""
        if not edge.startswith(":"):
            return [edge]
        links = self._sim.lane.getLinks(f"{edge}_0")
        return [edge, self._sim.lane.getEdgeID(links[0][0])] if links else [edge]

    def replay_ego(self, records: list[BackgroundRecord]) -> None:
        """Place the ego where the records have it for the next step (when they have it and it is in the network)."""
        for r in records:
            if r.id == EGO_ID and isinstance(r, VehicleRecord) and self.ego_present():
                self.move_ego(r.x, r.y, r.yaw, r.length)
