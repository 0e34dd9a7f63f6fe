"""Ego routes of a generated network: fastest passenger-car routes from a fringe edge into the network to a fringe
edge out of it, at least MIN_ROUTE m long with a first edge of at least MIN_FIRST_EDGE m (what the bundled networks'
routes satisfy), the ones with turns and other starts preferred."""
from __future__ import annotations

import random
from dataclasses import dataclass

MIN_ROUTE = 600.0  # m
MIN_FIRST_EDGE = 100.0  # m before the first junction
MAX_ROUTES = 3


@dataclass(frozen=True)
class Route:
    edges: tuple[str, ...]
    length: float  # m, along the edges (junction interiors left out)
    turns: int  # left or right turns at junctions


def _drivable(edge) -> bool:
    return edge.allows("passenger") and not edge.isSpecial()


def _fringe_starts(net) -> list:
    """Drivable edges out of a dead end (a node without connections: the network's entries)."""
    return [e for e in net.getEdges() if _drivable(e) and e.getFromNode().getType() == "dead_end"
            and e.getLength() >= MIN_FIRST_EDGE]


def _fringe_ends(net) -> list:
    return [e for e in net.getEdges() if _drivable(e) and e.getToNode().getType() == "dead_end"]


def _turns(edges: list) -> int:
    n = 0
    for a, b in zip(edges, edges[1:]):
        dirs = {c.getDirection() for c in a.getConnections(b)}
        n += bool(dirs & {"l", "r", "L", "R"})
    return n


def candidate_routes(net) -> list[Route]:
    """Every fringe-to-fringe fastest passenger route of at least MIN_ROUTE m, sorted by (start, end)."""
    routes = []
    for start in sorted(_fringe_starts(net), key=lambda e: e.getID()):
        for end in sorted(_fringe_ends(net), key=lambda e: e.getID()):
            if end.getToNode() == start.getFromNode():
                continue
            path, _ = net.getShortestPath(start, end, vClass="passenger")
            if not path:
                continue
            length = sum(e.getLength() for e in path)
            if length >= MIN_ROUTE:
                routes.append(Route(tuple(e.getID() for e in path), round(length, 1), _turns(path)))
    return routes


def pick_routes(routes: list[Route], rng: random.Random, n: int = MAX_ROUTES) -> list[Route]:
    """Up to n routes: one with a turn where there is one, the others from other start edges where possible."""
    pool = list(routes)
    rng.shuffle(pool)
    picked = [r for r in pool if r.turns][:1]
    for r in pool:
        if len(picked) < n and r.edges[0] not in {p.edges[0] for p in picked}:
            picked.append(r)
    for r in pool:
        if len(picked) < n and r not in picked:
            picked.append(r)
    return picked
