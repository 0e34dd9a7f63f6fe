"""Log replay (the non-reactive background): the demand without its road users, and the records that place every
vehicle and person exactly where a reference run had them. A part of the simulator adapter: `BackgroundReplay` is
mixed into agent.sim.Simulation and works on its SUMO handle (`_sim`), its ego id and its person sizes.
"""
from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

from agent import geometry
from agent.sim_types import BackgroundRecord, PersonRecord, SimulationError, VehicleRecord, box_pose
from agent.sumocfg import config_files, parse_xml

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


def replay_free_demand(sumocfg: str | Path, out_path: Path) -> Path:
    """Write the scenario's route files minus every vehicle, flow, trip, person and personFlow (vTypes, routes and
    the rest stay) to out_path: a replay run adds and places the whole recorded background itself."""
    merged = ElementTree.Element("routes")
    for path in config_files(Path(sumocfg), "route-files"):
        for child in parse_xml(path):
            if child.tag not in REPLAY_DROPPED_TAGS:
                merged.append(child)
    ElementTree.ElementTree(merged).write(out_path, encoding="unicode")
    return out_path


class BackgroundReplay:
    """Recording and replaying the background of a simulation (the host class provides `_sim`, `ego_id`,
    `_person_size`, `ego_present`, `move_ego` and `time`)."""

    def __init__(self) -> None:
        self._replayed: set[str] = set()
        self._replayed_persons: dict[str, str] = {}  # id -> the edge it was added on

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
        records = [r for r in records if r.id != self.ego_id]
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
            if r.id == self.ego_id and isinstance(r, VehicleRecord) and self.ego_present():
                self.move_ego(r.x, r.y, r.yaw, r.length)
