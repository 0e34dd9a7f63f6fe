"""Static road geometry of a network: lanes, their links, signal-controlled links and the drivable area.

Built once per simulation by the simulator adapter from libsumo queries; pure data and shapely afterwards, so the
monitors and scene extraction can use it without a simulator.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.strtree import STRtree

from agent import geometry


@dataclass(frozen=True, slots=True)
class Lane:
    """One SUMO lane (normal or internal) in world coordinates."""

    id: str
    edge_id: str
    index: int
    shape: np.ndarray  # (N, 2) centreline
    width: float
    speed_limit: float
    internal: bool
    drivable: bool  # passenger cars may use it
    successors: tuple[str, ...]  # lanes reached by its links (for a normal lane: the via lane if any, else the target)
    crossing: bool = False  # a pedestrian crossing (an internal lane across a road)

    @property
    def length(self) -> float:
        return float(geometry.arc_length(self.shape)[-1])


@dataclass(frozen=True, slots=True)
class LaneSequence:
    """A chain of connected lanes and its concatenated centreline."""

    lane_ids: tuple[str, ...]
    points: np.ndarray  # (N, 2)
    s: np.ndarray  # (N,)
    lane_start_s: np.ndarray  # (len(lane_ids),) arc length where each lane starts
    dead_end: bool


class RoadMap:
    """Lanes by id, the drivable area and spatial look-ups."""

    def __init__(self, lanes: dict[str, Lane], junction_shapes: list[np.ndarray],
                 controlled_links: dict[tuple[str, str], tuple[str, int]]):
        """`controlled_links` maps (incoming normal lane, outgoing normal lane) -> (tls id, link index)."""
        self.lanes = lanes
        self.controlled_links = controlled_links
        self.signal_links: dict[str, list[tuple[str, str, int]]] = {}  # incoming lane -> (outgoing lane, tls, index)
        for (incoming, outgoing), (tls, index) in sorted(controlled_links.items()):
            self.signal_links.setdefault(incoming, []).append((outgoing, tls, index))
        self._lane_s: dict[str, np.ndarray] = {}  # arc lengths, filled on first use
        self.edge_lanes: dict[str, list[str]] = {}
        for lane in sorted(lanes.values(), key=lambda ln: ln.index):
            self.edge_lanes.setdefault(lane.edge_id, []).append(lane.id)
        drivable = [ln for ln in lanes.values() if ln.drivable and len(ln.shape) >= 2]
        self._drivable_ids = [ln.id for ln in drivable]
        polys = [self.lane_polygon(ln) for ln in drivable]
        junctions = [shapely.Polygon(s) for s in junction_shapes if len(s) >= 3]
        junctions = [j if j.is_valid else j.buffer(0) for j in junctions]
        self.drivable_area = shapely.union_all(polys + junctions)
        shapely.prepare(self.drivable_area)
        normal = [(ln.id, p) for ln, p in zip(drivable, polys) if not ln.internal]
        self._normal_ids = [i for i, _ in normal]
        self._normal_tree = STRtree([p for _, p in normal])
        self._normal_polys = [p for _, p in normal]
        self._crossing_ids = [ln.id for ln in lanes.values() if ln.crossing and len(ln.shape) >= 2]
        self._crossing_tree = STRtree([shapely.LineString(lanes[i].shape) for i in self._crossing_ids])
        self._crossings_cache: dict[tuple[str, ...], list[tuple[float, str]]] = {}

    @staticmethod
    def lane_polygon(lane: Lane):
        """The lane's surface: its centreline widened by half the lane width, flat ends."""
        return shapely.LineString(lane.shape).buffer(0.5 * lane.width, cap_style="flat", join_style="mitre",
                                                     mitre_limit=3.0)

    # ------------------------------------------------------------ look-ups
    def normal_lanes_at(self, x: float, y: float) -> list[str]:
        """Ids of the normal (non-junction) drivable lanes whose surface contains the point."""
        idx = self._normal_tree.query(shapely.Point(x, y), predicate="intersects")
        return [self._normal_ids[i] for i in idx]

    def normal_lanes_touching(self, corners: np.ndarray) -> list[str]:
        """Ids of normal drivable lanes that a box (4, 2) overlaps by more than a few centimetres."""
        box = shapely.Polygon(corners)
        idx = self._normal_tree.query(box, predicate="intersects")
        return [self._normal_ids[i] for i in idx if self._normal_polys[i].intersection(box).area > 0.05]

    def lane_heading_at(self, lane_id: str, x: float, y: float) -> float:
        """Heading (rad) of a lane's centreline at the point nearest (x, y)."""
        shape = self.lanes[lane_id].shape
        s_line = self._lane_s.get(lane_id)
        if s_line is None:
            s_line = self._lane_s[lane_id] = geometry.arc_length(shape)
        s, _ = geometry.project_to_polyline(np.array([[x, y]]), shape, s_line)
        return float(geometry.interpolate_along(shape, s_line, s)[0, 2])

    def drivable_successors(self, lane_id: str) -> list[str]:
        """The lanes a car can reach from `lane_id` (walking areas and crossings left out)."""
        return [s for s in self.lanes[lane_id].successors if s in self.lanes and self.lanes[s].drivable]

    def next_lane_on_route(self, lane_id: str, next_edge: str) -> str | None:
        """The lane (drivable internal lanes followed through) that continues `lane_id` onto `next_edge`, or None."""
        for succ in self.drivable_successors(lane_id):
            target, seen = succ, set()
            while self.lanes[target].internal and target not in seen:
                seen.add(target)
                nxt = self.drivable_successors(target)
                if not nxt:
                    break
                target = nxt[0]
            if self.lanes[target].edge_id == next_edge:
                return succ
        return None

    def lane_sequence(self, start_lane: str, route: list[str], route_index: int, min_length: float) -> LaneSequence:
        """Follow the route from `start_lane` (on route[route_index], or internal before route[route_index + 1])."""
        ids = [start_lane]
        length = self.lanes[start_lane].length
        k = route_index
        dead_end = False
        current = start_lane
        while length < min_length:
            lane = self.lanes[current]
            if lane.internal:
                nxt = self.drivable_successors(current)
                if not nxt:
                    break
                current = nxt[0]
            else:
                if k + 1 >= len(route):
                    break
                nxt = self.next_lane_on_route(current, route[k + 1])
                if nxt is None:
                    dead_end = True
                    break
                current = nxt
            if not self.lanes[current].internal:
                k += 1
            ids.append(current)
            length += self.lanes[current].length
        return self._concatenate(ids, dead_end)

    def _concatenate(self, ids: list[str], dead_end: bool) -> LaneSequence:
        parts, starts, total, last = [], [], 0.0, None
        for lane_id in ids:
            lane = self.lanes[lane_id]
            if last is not None:
                total += float(np.linalg.norm(lane.shape[0] - last))
            starts.append(total)
            total += lane.length
            parts.append(lane.shape)
            last = lane.shape[-1]
        points = np.concatenate(parts)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6])
        points = points[keep]
        return LaneSequence(tuple(ids), points, geometry.arc_length(points), np.array(starts), dead_end)

    def stop_lines_on(self, seq: LaneSequence) -> list[tuple[float, str, int]]:
        """(s at the stop line, tls id, link index) for each signal-controlled link along a lane sequence."""
        out = []
        normals = [(i, lid) for i, lid in enumerate(seq.lane_ids) if not self.lanes[lid].internal]
        for (i, a), (_, b) in zip(normals, normals[1:]):
            link = self.controlled_links.get((a, b))
            if link is not None:
                end_s = seq.lane_start_s[i] + self.lanes[a].length
                out.append((float(end_s), link[0], link[1]))
        return out

    def crossings_on(self, seq: LaneSequence) -> list[tuple[float, str]]:
        """(s where the sequence's centreline meets the crossing's, crossing lane id) for each pedestrian crossing
        over a lane sequence, in order along it."""
        if not self._crossing_ids or len(seq.points) < 2:
            return []
        cached = self._crossings_cache.get(seq.lane_ids)
        if cached is not None:
            return cached
        path = shapely.LineString(seq.points)
        out = []
        for i in self._crossing_tree.query(path, predicate="intersects"):
            lane_id = self._crossing_ids[i]
            hit = shapely.intersection(path, shapely.LineString(self.lanes[lane_id].shape))
            points = shapely.get_coordinates(hit)
            if len(points):
                s, _ = geometry.project_to_polyline(points[:1], seq.points, seq.s)
                out.append((float(s[0]), lane_id))
        self._crossings_cache[seq.lane_ids] = out = sorted(out)
        return out

    def stop_line_segment(self, lane_id: str) -> tuple[tuple[float, float], tuple[float, float]]:
        """The stop line of a normal lane: a segment across its end, as wide as the lane."""
        lane = self.lanes[lane_id]
        end = lane.shape[-1]
        heading = geometry.headings(lane.shape)[-2] if len(lane.shape) > 1 else 0.0
        nx, ny = -np.sin(heading) * 0.5 * lane.width, np.cos(heading) * 0.5 * lane.width
        return (float(end[0] + nx), float(end[1] + ny)), (float(end[0] - nx), float(end[1] - ny))
