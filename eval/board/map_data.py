"""A network's drawable geometry (eval/rendering/net_geometry.py) as the board's map: simplified polygons and lines
in whole decimetres, flat [x, y, x, y, ...] lists per shape, one map per network shared by every episode on it."""
from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from eval.rendering.net_geometry import load_net_geometry

SIMPLIFY = 0.1  # m: a drawn shape stays within this of the network's
LAYERS = {"road": ("road", "junctions"), "sidewalk": ("sidewalk", "walkingareas"), "bike": ("bike",),
          "stripes": ("stripes",), "dividers": ("dividers",), "edges": ("edges",)}
LINE_LAYERS = {"dividers", "edges"}


def map_key(network: str, net_file: Path) -> str:
    """A file-name-safe key: the network's name, with a hash of its file when it is given as a path."""
    name = re.sub(r"[^A-Za-z0-9_-]+", "_", Path(network).stem)
    if network.endswith(".sumocfg") or "/" in network:
        name += "-" + hashlib.sha1(str(net_file.resolve()).encode()).hexdigest()[:8]
    return name


def _flat(shape: np.ndarray, line: bool) -> list[int]:
    geometry = shapely.LineString(shape) if line else shapely.Polygon(shape)
    simple = shapely.simplify(geometry, SIMPLIFY, preserve_topology=True)
    coords = np.asarray(simple.coords if line else simple.exterior.coords, float)
    if len(coords) < 2:
        coords = shape
    return [int(round(10.0 * v)) for v in coords[:, :2].ravel()]


def encode_map(net_file: Path) -> dict[str, Any]:
    """The map of one network file: {layer: [[x, y, ...] per shape]} in dm, plus bounds (m)."""
    g = load_net_geometry(net_file)
    out: dict[str, Any] = {"bounds": [round(v, 1) for v in g.bounds]}
    for layer, fields in LAYERS.items():
        out[layer] = [_flat(np.asarray(s, float), layer in LINE_LAYERS) for f in fields for s in getattr(g, f)
                      if len(s) >= (2 if layer in LINE_LAYERS else 3)]
    out["stop_lines"] = [[int(round(10.0 * v)) for v in seg.ravel()] for seg in g.stop_lines.values()]
    return out
