"""Drawable road geometry of a SUMO network, read from its .net.xml with sumolib (no simulator), cached per file.

Everything is world coordinates (m) as polygons (lists of (N, 2) arrays) and segments, ready for matplotlib
collections: road lanes, sidewalks, bike lanes, junction areas, walking areas, zebra stripes of crossings, dashed
lane dividers, solid road edges and the stop lines of signalised lanes (keyed by lane id).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import shapely
import sumolib

from agent.config_files import ConfigError

STRIPE_PITCH = 1.0  # m between zebra stripes along a crossing
STRIPE_WIDTH = 0.5  # m


@dataclass(frozen=True)
class NetGeometry:
    """What the renderer draws of a network; `bounds` is (xmin, ymin, xmax, ymax)."""

    road: list[np.ndarray]
    sidewalk: list[np.ndarray]
    bike: list[np.ndarray]
    junctions: list[np.ndarray]
    walkingareas: list[np.ndarray]
    stripes: list[np.ndarray]  # zebra stripes of crossings (rectangles)
    dividers: list[np.ndarray]  # between lanes of one edge (drawn dashed)
    edges: list[np.ndarray]  # outer boundaries of the drivable part of an edge (drawn solid)
    stop_lines: dict[str, np.ndarray]  # signalised lane id -> (2, 2) segment across its end
    bounds: tuple[float, float, float, float]


def load_net_geometry(net_file: Path) -> NetGeometry:
    """The network's geometry; parsed once per file version (path and modification time) in this process."""
    path = Path(net_file).resolve()
    return _load(str(path), os.stat(path).st_mtime_ns)


@lru_cache(maxsize=8)
def _load(path: str, _mtime_ns: int) -> NetGeometry:
    try:
        net = sumolib.net.readNet(path, withInternal=True, withPedestrianConnections=True)
    except Exception as exc:  # sumolib raises whatever its SAX parser or its own checks raise
        raise ConfigError(f"{path}: cannot read the network ({type(exc).__name__}: {exc})") from None
    road, sidewalk, bike, walking, stripes, dividers, edge_lines = [], [], [], [], [], [], []
    stop_lines: dict[str, np.ndarray] = {}
    for edge in net.getEdges():
        function = edge.getFunction()
        if function == "walkingarea":
            walking += [np.asarray(lane.getShape(), float) for lane in edge.getLanes() if len(lane.getShape()) >= 3]
            continue
        if function == "crossing":
            for lane in edge.getLanes():
                stripes += _zebra(np.asarray(lane.getShape(), float), lane.getWidth())
            continue
        if function == "internal":
            continue
        drivable = []
        for lane in edge.getLanes():
            shape = np.asarray(lane.getShape(), float)
            polygon = _lane_polygon(shape, lane.getWidth())
            if polygon is None:
                continue
            allowed = lane.getPermissions()
            if allowed <= {"pedestrian", "wheelchair"}:
                sidewalk.append(polygon)
            elif allowed <= {"bicycle", "pedestrian", "wheelchair", "scooter"}:
                bike.append(polygon)
            else:
                road.append(polygon)
                drivable.append((shape, lane.getWidth()))
            if any(c.getTLSID() for c in lane.getOutgoing()):
                stop_lines[lane.getID()] = _across_end(shape, lane.getWidth())
        for k, (shape, width) in enumerate(drivable):
            right = _offset(shape, -width / 2)
            if k == 0 and right is not None:
                edge_lines.append(right)
            left = _offset(shape, width / 2)
            if left is not None:
                (edge_lines if k == len(drivable) - 1 else dividers).append(left)
    junctions = [np.asarray(node.getShape(), float) for node in net.getNodes() if len(node.getShape()) >= 3]
    xmin, ymin, xmax, ymax = (float(v) for v in net.getBoundary())
    return NetGeometry(road, sidewalk, bike, junctions, walking, stripes, dividers, edge_lines, stop_lines,
                       (xmin, ymin, xmax, ymax))


def _lane_polygon(shape: np.ndarray, width: float) -> np.ndarray | None:
    if len(shape) < 2:
        return None
    poly = shapely.LineString(shape).buffer(width / 2, cap_style="flat", join_style="mitre", mitre_limit=3.0)
    if poly.is_empty or poly.geom_type != "Polygon":
        return None
    return np.asarray(poly.exterior.coords)


def _offset(shape: np.ndarray, distance: float) -> np.ndarray | None:
    """The polyline `distance` m to the left (positive) or right (negative) of a lane centreline."""
    if len(shape) < 2:
        return None
    line = shapely.LineString(shape).offset_curve(distance, join_style="mitre", mitre_limit=3.0)
    if line.is_empty or line.geom_type != "LineString":
        return None
    return np.asarray(line.coords)


def _across_end(shape: np.ndarray, width: float) -> np.ndarray:
    """The segment across a lane's end (its stop line), from its right to its left side."""
    d = shape[-1] - shape[-2]
    d = d / (np.linalg.norm(d) or 1.0)
    n = np.array([-d[1], d[0]]) * width / 2
    return np.array([shape[-1] - n, shape[-1] + n])


def _zebra(shape: np.ndarray, width: float) -> list[np.ndarray]:
    """Rectangles across a crossing's walking line, every STRIPE_PITCH m, each spanning the crossing's width."""
    if len(shape) < 2:
        return []
    a, b = shape[0], shape[-1]
    length = float(np.linalg.norm(b - a))
    if length < STRIPE_PITCH:
        return []
    d = (b - a) / length
    n = np.array([-d[1], d[0]]) * width * 0.45
    half = d * STRIPE_WIDTH / 2
    centres = [a + d * s for s in np.arange(STRIPE_PITCH / 2, length, STRIPE_PITCH)]
    return [np.array([c - half - n, c + half - n, c + half + n, c - half + n]) for c in centres]
