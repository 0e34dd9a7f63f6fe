"""Scene extraction: SUMO readings (world frame) -> a Scene in the ego frame, plus the ego's route bookkeeping."""
from __future__ import annotations

import collections
import math

import numpy as np
import shapely

from agent import geometry
from agent.roadmap import LaneSequence, RoadMap
from agent.sim import EgoReading, RawNeighbor, signal_state
from agent.types import (HISTORY_TIMES, AgentState, Crossing, EgoState, Pose, RoutePath, Scene, StopLine,
                         StopLineCrossingCandidate, TrafficLight)

PATH_SPACING = 1.0  # m between RoutePath points
DRIVABLE_RADIUS = 150.0  # m of drivable area around the ego given to planners
NEIGHBOR_RADIUS = 60.0  # m
DEFAULT_SPEED_LIMIT = 13.89  # m/s (50 km/h) where no lane limit is known yet
DEAD_END_MARGIN = 1.0  # m: this close to the end of a lane that does not go on along the route, the ego is past it
DEAD_END_LOOKAHEAD = 15.0  # m along the lane it moves to: the straight way there ...
DEAD_END_OFF_ROAD = 0.5  # m: ... may leave the drivable area for at most this long

_VCLASS_CATEGORY = {
    "truck": "truck", "trailer": "truck", "bus": "bus", "coach": "bus", "tram": "bus",
    "bicycle": "bicycle", "moped": "bicycle", "pedestrian": "pedestrian",
}


def category_of(vclass: str) -> str:
    """The Scene category of a SUMO vehicle class (anything motorised and car-sized is a 'vehicle')."""
    return _VCLASS_CATEGORY.get(vclass, "vehicle")


class EgoTrack:
    """The ego's recent world poses and commanded speeds, one entry per step."""

    def __init__(self, dt: float, seconds: float = 3.0):
        self.dt = dt
        self._poses: collections.deque[tuple[float, float, float, float]] = collections.deque(
            maxlen=int(round(seconds / dt)) + 1)

    def append(self, x: float, y: float, yaw: float, speed: float) -> None:
        self._poses.append((x, y, yaw, speed))

    @property
    def last(self) -> tuple[float, float, float, float]:
        return self._poses[-1]

    def speed(self) -> float:
        return self._poses[-1][3]

    def accel(self) -> float:
        """Mean acceleration over the last 0.5 s (m/s^2)."""
        k = min(5, len(self._poses) - 1)
        return (self._poses[-1][3] - self._poses[-1 - k][3]) / (k * self.dt) if k > 0 else 0.0

    def yaw_rate(self) -> float:
        k = min(5, len(self._poses) - 1)
        if k <= 0:
            return 0.0
        return float(geometry.wrap_angle(self._poses[-1][2] - self._poses[-1 - k][2])) / (k * self.dt)

    def history(self) -> tuple[Pose, ...]:
        """Poses at HISTORY_TIMES in the current ego frame (the oldest available pose where history is short)."""
        origin = self._poses[-1][:3]
        out = []
        for t in HISTORY_TIMES:
            k = min(int(round(-t / self.dt)), len(self._poses) - 1)
            x, y, yaw, _ = self._poses[-1 - k]
            px, py = geometry.to_frame(np.array([x, y]), origin)
            out.append(Pose(float(px), float(py), float(geometry.wrap_angle(yaw - origin[2]))))
        return tuple(out)


class RouteTracker:
    """Which route edge and lane chain the ego is on, and how far along the route it has come.

    SUMO's lane mapping of a moveToXY car is reliable on normal lanes but ambiguous inside junctions (internal
    lanes overlap), so the lane chain is only re-anchored on normal lanes of the route and kept otherwise.
    """

    def __init__(self, roadmap: RoadMap, route: list[str], edge_lengths: list[float]):
        self.roadmap = roadmap
        self.route = list(route)
        self.index = 0
        self.offsets = np.concatenate([[0.0], np.cumsum(edge_lengths)])
        self.sequence: LaneSequence | None = None
        self.anchor_lane: str | None = None
        self.anchor_pos = 0.0  # m along the anchor lane
        self.approach_limit = math.nan
        self.progress = 0.0  # m along the route from its start
        self._last_xy: tuple[float, float] | None = None

    @property
    def total_length(self) -> float:
        return float(self.offsets[-1])

    def update(self, reading: EgoReading) -> None:
        """Every step: re-anchor on the ego's lane when it is a normal lane of the route; advance progress."""
        on_route_edge = (reading.lane_id in self.roadmap.lanes and not reading.lane_id.startswith(":")
                         and reading.road_id in self.route[self.index:])
        if on_route_edge:
            self.index = self.route.index(reading.road_id, self.index)
            self.anchor_lane = reading.lane_id
            self.anchor_pos = reading.lane_pos
            self.approach_limit = self.roadmap.lanes[reading.lane_id].speed_limit
            self.progress = max(self.progress, float(self.offsets[self.index]) + reading.lane_pos)
        elif self._last_xy is not None:
            self.progress += math.hypot(reading.x - self._last_xy[0], reading.y - self._last_xy[1])
        self._last_xy = (reading.x, reading.y)

    def lane_sequence(self, horizon: float) -> LaneSequence | None:
        """The lane chain ahead along the route from the anchor lane (kept while inside a junction)."""
        if self.anchor_lane is None:
            return None
        seq = self.sequence
        needed = self.anchor_pos + horizon
        if seq is None or seq.lane_ids[0] != self.anchor_lane or (seq.s[-1] < needed and not self._at_route_end(seq)):
            self.sequence = self.roadmap.lane_sequence(self.anchor_lane, self.route, self.index, needed + 50.0)
        return self.sequence

    def leave_dead_end(self, x: float, y: float, horizon: float) -> bool:
        """At the end of a lane that does not go on along the route (a lane that ends at a merge, a roundabout's
        inner lane at the exit), anchor on the nearest lane of the same edge whose chain goes on and can be reached
        over the road: the route path is then that lane's, with the ego beside it, instead of none (which leaves a
        straight line ahead). Returns whether the anchor moved."""
        seq = self.lane_sequence(horizon)
        if seq is None or not seq.dead_end:
            return False
        s_ego, _ = geometry.project_to_polyline(np.array([[x, y]]), seq.points, seq.s)
        if float(seq.s[-1] - s_ego[0]) >= DEAD_END_MARGIN:
            return False
        lane = self.roadmap.lanes[seq.lane_ids[0]]
        siblings = self.roadmap.edge_lanes[lane.edge_id]
        for j in sorted(range(len(siblings)), key=lambda j: (abs(j - lane.index), j)):
            other = self.roadmap.lanes[siblings[j]]
            if j == lane.index or not other.drivable:
                continue
            chain = self.roadmap.lane_sequence(other.id, self.route, self.index, self.anchor_pos + horizon + 50.0)
            if chain.dead_end:
                continue
            s_here = float(geometry.project_to_polyline(np.array([[x, y]]), chain.points, chain.s)[0][0])
            if not self._reachable(chain, x, y, s_here):
                continue
            first_lane_end = chain.lane_start_s[1] if len(chain.lane_ids) > 1 else chain.s[-1]
            self.anchor_lane, self.anchor_pos, self.sequence = other.id, min(s_here, float(first_lane_end)), chain
            return True
        return False

    def _reachable(self, chain: LaneSequence, x: float, y: float, s_here: float) -> bool:
        """Whether the straight way from the ego (at `s_here` along the chain) to the chain's centre
        DEAD_END_LOOKAHEAD further on stays on the drivable area (across a junction or an adjacent lane, not across
        the gore of an exit that split off)."""
        target = geometry.interpolate_along(chain.points, chain.s, np.array(s_here + DEAD_END_LOOKAHEAD))[:2]
        way = shapely.LineString([(x, y), tuple(target)])
        return way.difference(self.roadmap.drivable_area).length <= DEAD_END_OFF_ROAD

    def _at_route_end(self, seq: LaneSequence) -> bool:
        return seq.dead_end or self.roadmap.lanes[seq.lane_ids[-1]].edge_id == self.route[-1]

    def limit_or_default(self) -> float:
        """The approach lane's limit, or DEFAULT_SPEED_LIMIT before the ego has been on a lane of the route."""
        return DEFAULT_SPEED_LIMIT if math.isnan(self.approach_limit) else self.approach_limit

    def remaining(self) -> float:
        return max(self.total_length - self.progress, 0.0)

    def next_edge_after(self, edge_id: str) -> str | None:
        if edge_id in self.route:
            k = self.route.index(edge_id)
            return self.route[k + 1] if k + 1 < len(self.route) else None
        return None

    def adjacent_sequences(self, lane_id: str, horizon: float) -> list[tuple[int, LaneSequence]]:
        """Lane chains that start on the lanes beside `lane_id` and follow the route (for lane changes)."""
        lane = self.roadmap.lanes.get(lane_id)
        if lane is None or lane.internal or self.route[self.index] != lane.edge_id:
            return []
        out = []
        siblings = self.roadmap.edge_lanes[lane.edge_id]
        for offset in (+1, -1):
            j = lane.index + offset
            if 0 <= j < len(siblings) and self.roadmap.lanes[siblings[j]].drivable:
                out.append((offset, self.roadmap.lane_sequence(siblings[j], self.route, self.index,
                                                               self.anchor_pos + horizon + 50.0)))
        return out


class SceneBuilder:
    """Builds Scenes and monitor inputs from the simulator's readings."""

    def __init__(self, roadmap: RoadMap):
        self.roadmap = roadmap
        self._incoming: dict[tuple[str, int], str] = {}  # (tls, link index) -> the incoming lane it controls
        for (incoming, _outgoing), link in sorted(roadmap.controlled_links.items()):
            self._incoming.setdefault(link, incoming)

    def signal_ahead(self, next_signal: tuple[str, int, float, str] | None) -> StopLineCrossingCandidate | None:
        """The stop line of the next signal on the route, whatever its distance, with the state of the ego's link."""
        if next_signal is None:
            return None
        tls, index, _distance, state = next_signal
        lane = self._incoming.get((tls, index))
        if lane is None:
            return None
        a, b = self.roadmap.stop_line_segment(lane)
        return StopLineCrossingCandidate(a, b, tls, index, state)

    # ------------------------------------------------------------ Scene (planner input)
    def build(self, time: float, ego: EgoReading, track: EgoTrack, neighbors: list[RawNeighbor],
              tracker: RouteTracker, next_signal: tuple[str, int, float, str, float, str] | None,
              signal_states: dict[str, str]) -> Scene:
        origin = (ego.x, ego.y, ego.yaw)
        horizon = self.path_horizon(tracker)
        paths = []
        moved = tracker.leave_dead_end(ego.x, ego.y, horizon)
        sequence = tracker.lane_sequence(horizon)
        if sequence is not None:
            paths.append(self._route_path(sequence, 0, origin, horizon, ego.length, signal_states,
                                          tracker.approach_limit))
            beside = tracker.anchor_lane if moved else ego.lane_id
            for offset, seq in tracker.adjacent_sequences(beside, horizon):
                paths.append(self._route_path(seq, offset, origin, horizon, ego.length, signal_states,
                                              tracker.approach_limit))
        paths = [p for p in paths if p is not None]
        centerline = paths[0].points[: int(50 / PATH_SPACING) + 1] if paths else np.zeros((1, 2))
        return Scene(
            time=time,
            ego_world=Pose(ego.x, ego.y, ego.yaw),
            ego=EgoState(speed=track.speed(), accel=track.accel(), yaw_rate=track.yaw_rate(), length=ego.length,
                         width=ego.width, history=track.history()),
            agents=self._agents(neighbors, origin),
            traffic_light=None if next_signal is None else TrafficLight(
                tls_id=next_signal[0], link_index=next_signal[1], distance=next_signal[2], state=next_signal[3],
                switch_in=next_signal[4], next_state=next_signal[5]),
            speed_limit=tracker.limit_or_default(),
            lane_centerline=centerline,
            lane_boundaries=self._boundaries(paths),
            paths=tuple(paths),
            drivable_area=self._drivable_near(origin),
            route_remaining=tracker.remaining(),
        )

    @staticmethod
    def path_horizon(tracker: RouteTracker) -> float:
        limit = tracker.limit_or_default()
        return max(80.0, 9.0 * limit + 40.0)

    def _agents(self, neighbors: list[RawNeighbor], origin) -> tuple[AgentState, ...]:
        out = []
        c, s = math.cos(origin[2]), math.sin(origin[2])
        for n in neighbors:
            px, py = geometry.to_frame(np.array([n.x, n.y]), origin)
            if px * px + py * py > NEIGHBOR_RADIUS ** 2:
                continue
            vx_w, vy_w = n.speed * math.cos(n.yaw), n.speed * math.sin(n.yaw)
            out.append(AgentState(
                id=n.id, category=category_of(n.vclass), sumo_class=n.vclass, x=float(px), y=float(py),
                yaw=float(geometry.wrap_angle(n.yaw - origin[2])), vx=vx_w * c + vy_w * s, vy=-vx_w * s + vy_w * c,
                accel=n.accel, length=n.length, width=n.width))
        return tuple(out)

    def _effective_limits(self, seq: LaneSequence, approach_limit: float) -> np.ndarray:
        """Speed limit per lane of a sequence; inside a junction the approach lane's limit still applies (as the
        speeding monitor counts it), so a junction lane's own limit only ever lowers it."""
        out, previous = [], approach_limit
        for lane_id in seq.lane_ids:
            lane = self.roadmap.lanes[lane_id]
            if lane.internal:
                out.append(min(lane.speed_limit, previous) if not math.isnan(previous) else lane.speed_limit)
            else:
                previous = lane.speed_limit
                out.append(previous)
        return np.array(out)

    def _route_path(self, seq: LaneSequence, offset: int, origin, horizon: float, ego_length: float,
                    signal_states: dict[str, str], approach_limit: float) -> RoutePath | None:
        s0, _ = geometry.project_to_polyline(np.array(origin[:2])[None], seq.points, seq.s)
        s0 = float(s0[0])
        end = min(s0 + horizon, float(seq.s[-1]))
        if end - s0 < 1.0:
            return None
        s_world = np.arange(s0, end, PATH_SPACING)
        s_world = np.append(s_world, end) if end - s_world[-1] > 1e-3 else s_world
        world = np.stack([np.interp(s_world, seq.s, seq.points[:, 0]), np.interp(s_world, seq.s, seq.points[:, 1])], 1)
        lane_k = np.clip(np.searchsorted(seq.lane_start_s, s_world, side="right") - 1, 0, len(seq.lane_ids) - 1)
        lanes = [self.roadmap.lanes[seq.lane_ids[k]] for k in lane_k]
        limits = self._effective_limits(seq, approach_limit)[lane_k]
        stop_lines = []
        for s_line, tls, index in self.roadmap.stop_lines_on(seq):
            rel = s_line - s0
            if rel > 0.5 * ego_length - 0.2 and rel < end - s0 + 1.0 and tls in signal_states:
                stop_lines.append(StopLine(rel, tls, index, signal_state(signal_states[tls][index])))
        crossings = tuple(
            Crossing(s_cross - s0, self.roadmap.lanes[lane_id].width,
                     geometry.to_frame(self.roadmap.lanes[lane_id].shape, origin))
            for s_cross, lane_id in self.roadmap.crossings_on(seq) if -ego_length < s_cross - s0 < end - s0)
        passed = {seq.lane_ids[k] for k in range(int(lane_k[0]))}
        return RoutePath(
            points=geometry.to_frame(world, origin), s=s_world - s0,
            speed_limit=limits, width=np.array([ln.width for ln in lanes]),
            lane_ids=tuple(lid for lid in seq.lane_ids if lid not in passed), lane_offset=offset,
            dead_end=seq.dead_end, stop_lines=tuple(stop_lines), crossings=crossings)

    @staticmethod
    def _boundaries(paths: list[RoutePath]) -> tuple[np.ndarray, ...]:
        """Left and right lane lines of the current lane, and the outer lines of the lanes beside it (<= 50 m)."""
        out = []
        for path in paths:
            n = min(len(path.points), int(50 / PATH_SPACING) + 1)
            if n < 2:
                continue
            pts, w = path.points[:n], path.width[:n]
            h = geometry.headings(pts)
            normal = np.stack([-np.sin(h), np.cos(h)], axis=1) * (0.5 * w)[:, None]
            if path.lane_offset == 0:
                out += [pts + normal, pts - normal]
            elif path.lane_offset > 0:
                out.append(pts + normal)
            else:
                out.append(pts - normal)
        return tuple(out)

    def _drivable_near(self, origin):
        x, y = origin[0], origin[1]
        local = shapely.clip_by_rect(self.roadmap.drivable_area, x - DRIVABLE_RADIUS, y - DRIVABLE_RADIUS,
                                     x + DRIVABLE_RADIUS, y + DRIVABLE_RADIUS)
        return shapely.transform(local, lambda xy: geometry.to_frame(xy, origin))

    # ------------------------------------------------------------ monitor inputs
    def stop_line_candidates(self, ego: EgoReading, tracker: RouteTracker,
                             signal_states_of) -> tuple[StopLineCrossingCandidate, ...]:
        """Signalised stop lines at the end of the lane(s) under the ego centre, within 15 m of the front bumper.

        The state is that of the link the route takes from that lane; from a lane off the route, the most
        permissive of its links (so that no red-light crossing is claimed that a legal manoeuvre could explain).
        """
        fx, fy = geometry.center_to_front_bumper(ego.x, ego.y, ego.yaw, ego.length)
        out = []
        for lane_id in self.roadmap.normal_lanes_at(ego.x, ego.y):
            links = self.roadmap.signal_links.get(lane_id)
            if not links:
                continue
            end = self.roadmap.lanes[lane_id].shape[-1]
            if math.hypot(end[0] - fx, end[1] - fy) > 15.0:
                continue
            states = signal_states_of({tls for _, tls, _ in links})
            next_edge = tracker.next_edge_after(self.roadmap.lanes[lane_id].edge_id)
            on_route = [(tls, i) for out_lane, tls, i in links if self.roadmap.lanes[out_lane].edge_id == next_edge]
            candidates = on_route or [(tls, i) for _, tls, i in links]
            tls, index = max(candidates, key=lambda c: _PERMISSIVENESS[signal_state(states[c[0]][c[1]])])
            a, b = self.roadmap.stop_line_segment(lane_id)
            out.append(StopLineCrossingCandidate(a, b, tls, index, signal_state(states[tls][index])))
        return tuple(out)


_PERMISSIVENESS = {"off": 3, "green": 2, "yellow": 1, "red": 0}
