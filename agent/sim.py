"""The simulator adapter: the only module that talks to SUMO, through one of two backends chosen at start:
libsumo in-process (TraCI for the GUI) for a simulation this process starts, or a TraCI client of a SUMO that
another program runs (`Simulation.attach`). Both speak the same API; nothing above this module knows which runs.

Everything leaving this module is in SI units and box-centre poses with math yaw; SUMO's degrees and front-bumper
positions are converted here, through agent.geometry (and agent.sim_types).
"""
from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import time as wallclock
from pathlib import Path

import numpy as np

from agent import geometry
from agent.roadmap import Lane, RoadMap
from agent.sim_replay import BackgroundReplay, replay_free_demand
from agent.sim_types import (EGO_ID, BackgroundRecord, EgoReading, PersonRecord,  # noqa: F401 (re-exported)
                             RawNeighbor, RemoteSumo, SimulationEnded, SimulationError, VehicleRecord, box_pose,
                             signal_state)
from agent.sumocfg import redirected_outputs

STEP_LENGTH = 0.1  # s
INSTANT_LATERAL_SPEED = 1000.0  # m/s: SUMO's lateral speed limit for the ego once the planner drives it
EGO_TYPE = "ego_type"
EGO_ROUTE = "ego_route"
_CROSSING_EDGE = re.compile(r"^:.+_c\d+$")  # SUMO's internal edges of pedestrian crossings (':J_c0')
CONTEXT_RADIUS = 60.0  # m around the ego in which neighbours are read every step
CONNECT_ATTEMPTS = 6  # tries to reach a running SUMO, CONNECT_WAIT apart
CONNECT_WAIT = 0.5  # s

# Options that keep SUMO from hiding what the monitors measure (see the project's SUMO notes).
MEASUREMENT_OPTIONS = (
    "--collision.action", "warn",
    "--collision.check-junctions", "true",
    "--collision.mingap-factor", "0",
    "--time-to-teleport", "-1",
    "--lanechange.duration", "3",  # lane changes take 3 s instead of one step (SUMO jumps sideways otherwise)
)
# SUMO's console text that a scenario's own configuration may switch on (verbose loading, trip statistics)
QUIET_OPTIONS = ("--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
                 "--duration-log.statistics", "false")
SUMO_LOG = "sumo.log"  # SUMO's messages, in the output folder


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


def _connect(remote: RemoteSumo):
    """A TraCI connection to a running SUMO, registered as client `remote.order`."""
    import traci

    for attempt in range(CONNECT_ATTEMPTS):
        try:
            connection = traci.connect(remote.port, numRetries=0, host=remote.host)
            break
        except traci.exceptions.FatalTraCIError:
            if attempt + 1 == CONNECT_ATTEMPTS:
                raise SimulationError(f"nothing listens on {remote.host}:{remote.port} (start SUMO with "
                                      f"--remote-port {remote.port} --num-clients K)") from None
            wallclock.sleep(CONNECT_WAIT)
    try:
        connection.setOrder(remote.order)
    except Exception as exc:
        connection.close()
        raise SimulationError(f"{remote.host}:{remote.port} refused client order {remote.order}: {exc}") from exc
    return connection


def _connection_closed(exc: Exception) -> bool:
    import traci
    return isinstance(exc, traci.exceptions.FatalTraCIError)


class Simulation(BackgroundReplay):
    """One running SUMO simulation (libsumo allows one per process)."""

    def __init__(self, sumocfg: str | Path, seed: int, gui: bool = False, extra_args: tuple[str, ...] = (),
                 demand_vehicles: bool = True, output_dir: Path | None = None, verbose: bool = False):
        """Start SUMO on `sumocfg`. `demand_vehicles` False loads the scenario's demand without its vehicles and
        persons (for a replayed background). SUMO's console text goes to `output_dir`/sumo.log (nowhere without
        one), and to the console too with `verbose`; the outputs and logs the configuration sets go into
        `output_dir` (else a temporary folder), never beside the scenario's files."""
        backend = _backend(gui)
        tmp = tempfile.TemporaryDirectory(prefix="sumo-drive-")
        if not demand_vehicles:
            demand = replay_free_demand(sumocfg, Path(tmp.name) / "demand.rou.xml")
            extra_args = (*extra_args, "--route-files", str(demand))
        outputs = Path(output_dir) if output_dir is not None else Path(tmp.name)
        outputs.mkdir(parents=True, exist_ok=True)
        log = outputs / SUMO_LOG if output_dir is not None else Path(os.devnull)
        args = [_sumo_binary(gui), "-c", str(sumocfg), "--step-length", str(STEP_LENGTH), "--seed", str(int(seed)),
                *MEASUREMENT_OPTIONS, *redirected_outputs(Path(sumocfg), outputs), "--log", str(log),
                "--verbose", str(verbose).lower(), *QUIET_OPTIONS, *extra_args]
        if gui:
            args += ["--start", "--quit-on-end"]
        try:
            backend.start(args)
        except Exception as exc:  # libsumo raises its own TraCIException / FatalTraCIError
            tmp.cleanup()
            raise SimulationError(f"SUMO could not start {sumocfg}: {exc}") from exc
        self._setup(backend, backend.constants, tmp, remote=False)

    @classmethod
    def attach(cls, remote: RemoteSumo) -> "Simulation":
        """Join a SUMO that another program runs, as one more TraCI client: every step() waits for the other
        clients' steps; close() disconnects and leaves SUMO running for them."""
        import traci

        sim = cls.__new__(cls)
        sim._setup(_connect(remote), traci.constants, None, remote=True)
        step = float(sim._sim.simulation.getDeltaT())
        if not math.isclose(step, STEP_LENGTH):
            sim.close()
            raise SimulationError(f"{remote.host}:{remote.port} steps {step:g} s; sumo-drive drives at "
                                  f"{STEP_LENGTH:g} s steps (start SUMO with --step-length {STEP_LENGTH:g})")
        return sim

    def _setup(self, handle, constants, tmp: tempfile.TemporaryDirectory | None, remote: bool) -> None:
        BackgroundReplay.__init__(self)
        self._sim, self._tc, self._tmp, self._remote = handle, constants, tmp, remote
        self.ego_id = EGO_ID
        self._subscribed = False
        self._type_sizes: dict[str, tuple[float, float]] = {}
        self._programs: dict[tuple[str, str], list[tuple[float, str]]] = {}  # (tls, programme) -> phases
        self.roadmap = self._read_roadmap()

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Close SUMO (detach from it, when attached) even when the ego is gone or the simulation failed (the next
        one in this process needs it)."""
        if self._subscribed:
            try:
                self.unsubscribe_ego()
            except Exception:
                pass  # the ego was removed: nothing to unsubscribe
        try:
            self._sim.close()
        except Exception:
            pass  # closing a simulation that already failed (or that SUMO ended) must not raise
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def step(self) -> None:
        """One step; attached, it returns when every client has stepped. SimulationEnded when SUMO has ended."""
        try:
            self._sim.simulationStep()
        except Exception as exc:
            if self._remote and _connection_closed(exc):
                raise SimulationEnded("SUMO ended the simulation (or closed the connection)") from exc
            raise SimulationError(f"simulation step failed at t={self.time:.1f}s: {exc}") from exc

    @property
    def time(self) -> float:
        return float(self._sim.simulation.getTime())

    @property
    def net_file(self) -> Path | None:
        """The network file SUMO runs on (as SUMO names it), None when it does not say."""
        try:
            value = self._sim.simulation.getOption("net-file")
        except Exception:
            return None
        return Path(value.split(",")[0]) if value else None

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
        self.ego_id = EGO_ID
        try:
            sim.route.add(EGO_ROUTE, edges)
            sim.vehicletype.copy("DEFAULT_VEHTYPE", EGO_TYPE)
            sim.vehicletype.setSpeedDeviation(EGO_TYPE, 0.0)  # before any speed-factor change (SUMO hangs otherwise)
            if speed_factor != 1.0:
                sim.vehicletype.setSpeedFactor(EGO_TYPE, speed_factor)
            sim.vehicletype.setColor(EGO_TYPE, (255, 40, 40, 255))
            sim.vehicle.add(self.ego_id, EGO_ROUTE, typeID=EGO_TYPE, depart=f"{depart:.1f}", departLane="best",
                            departSpeed="max")
        except Exception as exc:
            raise SimulationError(f"could not add the ego on route {edges}: {exc}") from exc

    def ego_present(self) -> bool:
        return self.ego_id in self._sim.vehicle.getIDList()

    def adopt_ego(self, vehicle_id: str) -> bool:
        """Make a vehicle of the scenario's own demand the ego once it is in the network (SUMO keeps driving it
        until take_over()); False while it has not departed."""
        if vehicle_id not in self._sim.vehicle.getIDList():
            return False
        self.ego_id = vehicle_id
        return True

    def ego_route_ahead(self) -> tuple[str, ...]:
        """The ego's route from the edge it is on (or will enter) to its end."""
        index = max(int(self._sim.vehicle.getRouteIndex(self.ego_id)), 0)
        return tuple(self._sim.vehicle.getRoute(self.ego_id))[index:]

    def hold_ego_speed(self, speed: float | None) -> None:
        """Have SUMO's driver of the ego go no faster than `speed` (m/s; it still brakes for leaders and signals and
        within its deceleration), or with None drive as it likes again."""
        self._sim.vehicle.setSpeed(self.ego_id, -1.0 if speed is None else speed)

    def take_over(self) -> None:
        """Hand the ego from SUMO's driver to the planner: no SUMO speed or lane-change logic, true speeds shown."""
        v = self._sim.vehicle
        v.setSpeedMode(self.ego_id, 0)
        v.setLaneChangeMode(self.ego_id, 0)
        v.setSpeedFactor(self.ego_id, 2.0)
        v.setMaxSpeed(self.ego_id, 70.0)
        # A lane change SUMO's driver has begun ends at once: when moveToXY later carries the ego across a lane
        # line while SUMO's 3 s manoeuvre still runs, libsumo 1.28 segfaults.
        v.setMaxSpeedLat(self.ego_id, INSTANT_LATERAL_SPEED)

    def move_ego(self, x: float, y: float, yaw: float, length: float) -> None:
        """Place the ego's box centre at (x, y) with heading yaw for the next step (moveToXY, keepRoute=2)."""
        fx, fy = geometry.center_to_front_bumper(x, y, yaw, length)
        self._sim.vehicle.moveToXY(self.ego_id, "", -1, fx, fy, geometry.yaw_to_sumo_angle(yaw), 2)

    def read_ego(self) -> EgoReading:
        v, ego = self._sim.vehicle, self.ego_id
        length = float(v.getLength(ego))
        cx, cy, yaw = box_pose(v.getPosition(ego), v.getAngle(ego), length)
        return EgoReading(x=cx, y=cy, yaw=yaw, speed=float(v.getSpeed(ego)), lane_id=v.getLaneID(ego),
                          lane_pos=float(v.getLanePosition(ego)), road_id=v.getRoadID(ego), length=length,
                          width=float(v.getWidth(ego)))

    def ego_route(self) -> tuple[str, ...]:
        return tuple(self._sim.vehicle.getRoute(self.ego_id))

    def set_ego_route(self, edges: list[str]) -> None:
        """Keep SUMO's route equal to the planner's so getNextTLS keeps seeing the route's signals."""
        try:
            self._sim.vehicle.setRoute(self.ego_id, edges)
        except Exception:
            pass  # SUMO refuses while the ego is mapped onto a foe lane inside a junction; retried next step

    def next_signal(self) -> tuple[str, int, float, str] | None:
        """(tls id, link index, distance from the front bumper to the stop line, state) of the next signal."""
        tls = self._sim.vehicle.getNextTLS(self.ego_id)
        if not tls:
            return None
        tls_id, index, dist, char = tls[0]
        return tls_id, int(index), float(dist), signal_state(char)

    def next_signal_timed(self) -> tuple[str, int, float, str, float, str] | None:
        """next_signal() and when it switches: (..., s until its state changes, the state it changes to)."""
        signal = self.next_signal()
        return None if signal is None else (*signal, *self.signal_switch(signal[0], signal[1]))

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
        self._sim.vehicle.subscribeContext(self.ego_id, tc.CMD_GET_VEHICLE_VARIABLE, radius, v_vars)
        self._sim.vehicle.subscribeContext(self.ego_id, tc.CMD_GET_PERSON_VARIABLE, radius, p_vars)
        self._subscribed = True

    def unsubscribe_ego(self) -> None:
        tc = self._tc
        for domain in (tc.CMD_GET_VEHICLE_VARIABLE, tc.CMD_GET_PERSON_VARIABLE):
            try:
                self._sim.vehicle.unsubscribeContext(self.ego_id, domain, CONTEXT_RADIUS)
            except Exception:
                pass
        self._subscribed = False

    def read_neighbors(self) -> list[RawNeighbor]:
        """Vehicles and persons within the context radius (box-centre poses), sorted by id for determinism."""
        tc = self._tc
        results = self._sim.vehicle.getContextSubscriptionResults(self.ego_id) or {}
        out = []
        for obj_id in sorted(results):
            r = results[obj_id]
            if obj_id == self.ego_id or tc.VAR_POSITION not in r:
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
                 if self.ego_id in (c.collider, c.victim)}
        return tuple(sorted(pairs))

    def teleported_or_removed(self) -> bool:
        """Whether SUMO teleported the ego or removed it (arrived, vaporised) in the last step."""
        return (self.ego_id in self._sim.simulation.getStartingTeleportIDList()
                or self.ego_id in self._sim.simulation.getArrivedIDList())


