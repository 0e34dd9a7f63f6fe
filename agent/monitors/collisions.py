"""Contacts with other road users: oriented-box collisions with nuPlan's at-fault classification, and time to
collision under constant-velocity projection."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from agent import geometry
from agent.monitors.base import STOPPED_SPEED, ego_corners, near_neighbors
from agent.roadmap import RoadMap
from agent.types import Event, StepFrame

VRU_CATEGORIES = frozenset({"pedestrian", "bicycle"})
COLLISION_TYPES = ("stopped_ego", "stopped_other", "active_front", "active_rear", "active_lateral")


class CollisionMonitor:
    """Oriented-box overlap of the ego against every neighbour, every step (SUMO misses side-swipes and pedestrians).

    One 'collision' event per contact: a pair that stays in contact is reported once and re-arms after it separates
    (after `rearm_time` s apart; 0 = the first step apart). Classification (nuPlan), in this order:
    ego speed < 0.05 m/s -> 'stopped_ego' (not at fault); other speed < 0.05 -> 'stopped_other' (at fault);
    the ego's front bumper segment touches the other box -> 'active_front' (at fault); its rear bumper segment touches
    -> 'active_rear' (not at fault); else 'active_lateral', at fault only while the ego box touches more than one
    normal lane (`RoadMap.normal_lanes_touching`; 0 lanes, i.e. inside a junction, counts as not at fault).

    SUMO's reported pairs (`frame.sumo_collisions`, collider/victim in either order) that involve the ego are matched
    by the other's id: `sumo_reported` in the event says whether SUMO listed the pair at first contact;
    `sumo_confirmed_collisions` counts our contacts SUMO listed at any step of the contact; pairs SUMO lists while our
    box test sees no contact count as `sumo_only_collisions` (once per spell) and give a 'sumo_only_collision' event,
    never a collision. `ego_id` is the ego's SUMO id in those pairs.
    """

    name = "collision"

    def __init__(self, roadmap: RoadMap, ego_id: str = "ego", rearm_time: float = 0.0):
        self.roadmap = roadmap
        self.ego_id = ego_id
        self.rearm_time = rearm_time
        self._contact: dict[str, bool] = {}  # other id in contact -> SUMO has listed this contact
        self._apart: dict[str, tuple[float, bool]] = {}  # other id -> (time it separated, SUMO listed it)
        self._confirmed = 0  # finished contacts SUMO listed
        self._sumo_only: set[str] = set()
        self.collisions = 0
        self.at_fault = 0
        self.at_fault_vru = 0
        self.sumo_only = 0
        self.by_type = dict.fromkeys(COLLISION_TYPES, 0)

    def _overlapping(self, frame: StepFrame, ego_c: np.ndarray) -> dict[str, int]:
        nb = frame.neighbors
        if len(nb) == 0:
            return {}
        cand = near_neighbors(frame, 0.0)
        if cand.size == 0:
            return {}
        corners = geometry.box_corners(nb.x[cand], nb.y[cand], nb.yaw[cand], nb.length[cand], nb.width[cand])
        hit = geometry.boxes_overlap(ego_c[None], corners)
        return {nb.ids[i]: int(i) for i in cand[hit]}

    def classify(self, frame: StepFrame, ego_c: np.ndarray, other_c: np.ndarray,
                 other_speed: float) -> tuple[str, bool]:
        """nuPlan collision type and whether the ego is at fault, for an ego box touching `other_c` (4, 2)."""
        if frame.ego_speed < STOPPED_SPEED:
            return "stopped_ego", False
        if other_speed < STOPPED_SPEED:
            return "stopped_other", True
        front, rear = geometry.bumper_lines(ego_c)
        if bool(geometry.segment_hits_box(front, other_c)):
            return "active_front", True
        if bool(geometry.segment_hits_box(rear, other_c)):
            return "active_rear", False
        return "active_lateral", len(self.roadmap.normal_lanes_touching(ego_c)) > 1

    def update(self, frame: StepFrame) -> list[Event]:
        ego_id = self.ego_id
        sumo_ids = set()
        for a, b in frame.sumo_collisions:
            if a == ego_id:
                sumo_ids.add(b)
            elif b == ego_id:
                sumo_ids.add(a)
        ego_c = ego_corners(frame)
        now = self._overlapping(frame, ego_c)
        events: list[Event] = []
        nb = frame.neighbors
        for oid, i in now.items():
            if oid in self._contact:
                self._contact[oid] |= oid in sumo_ids
                continue
            apart = self._apart.pop(oid, None)
            if apart is not None:
                if frame.time - apart[0] < self.rearm_time:  # flicker: the same contact goes on
                    self._contact[oid] = apart[1] or oid in sumo_ids
                    continue
                self._confirmed += apart[1]
            other_c = geometry.box_corners(nb.x[i], nb.y[i], nb.yaw[i], nb.length[i], nb.width[i])
            other_speed = float(nb.speed[i])
            kind, at_fault = self.classify(frame, ego_c, other_c, other_speed)
            category = nb.categories[i]
            self.collisions += 1
            self.by_type[kind] += 1
            if at_fault:
                self.at_fault += 1
                if category in VRU_CATEGORIES:
                    self.at_fault_vru += 1
            self._contact[oid] = oid in sumo_ids
            events.append(Event(frame.time, "collision", {
                "other_id": oid, "category": category, "ego_speed": float(frame.ego_speed),
                "other_speed": other_speed, "collision_type": kind, "at_fault": bool(at_fault),
                "sumo_reported": oid in sumo_ids}))
        for oid in [o for o in self._contact if o not in now]:
            self._apart[oid] = (frame.time, self._contact.pop(oid))
        if self._apart:
            for oid in [o for o, (t, _) in self._apart.items() if frame.time - t >= self.rearm_time]:
                self._confirmed += self._apart.pop(oid)[1]
        sumo_only = sumo_ids - now.keys()
        for oid in sorted(sumo_only - self._sumo_only):
            self.sumo_only += 1
            events.append(Event(frame.time, "sumo_only_collision", {"other_id": oid}))
        self._sumo_only = sumo_only
        return events

    def summary(self) -> dict[str, Any]:
        out = {
            "collisions": int(self.collisions),
            "at_fault_collisions": int(self.at_fault),
            "at_fault_collisions_vru": int(self.at_fault_vru),
            "sumo_only_collisions": int(self.sumo_only),
            "sumo_confirmed_collisions": int(self._confirmed + sum(self._contact.values())
                                             + sum(f for _, f in self._apart.values())),
            "no_at_fault_collisions": self.at_fault == 0,
        }
        out.update({f"collisions_{k}": int(v) for k, v in self.by_type.items()})
        return out


class TTCMonitor:
    """Time to collision under constant-velocity projection (nuPlan's TTC, sampled every `step` s up to `horizon`).

    While the ego moves (speed >= 0.05 m/s), the ego and every neighbour are projected along their headings at their
    current speeds to t = step, 2 step, ..., horizon. For each neighbour the first projected time its box overlaps the
    ego's counts when the neighbour is ahead (its centre has positive x in the ego frame now) or that first contact
    touches the ego's front bumper segment. Neighbours already overlapping the ego now are collisions, not TTC, and
    are skipped. The step's TTC is the earliest such time (inf if none). min_ttc: the smallest over the episode (None
    when never finite); ttc_compliant: min_ttc >= threshold or None. 'low_ttc' event when the TTC drops below the
    threshold (entry).
    """

    name = "ttc"

    def __init__(self, horizon: float = 3.0, step: float = 0.3, threshold: float = 0.95):
        self.horizon = horizon
        self.step = step
        self.threshold = threshold
        n = int(math.floor(horizon / step + 1e-9))
        self.times = np.arange(0, n + 1) * step  # t = 0 (now) first
        self.min_ttc = math.inf
        self.low_steps = 0
        self._low = False
        self.last_ttc = math.inf

    def ttc(self, frame: StepFrame) -> tuple[float, str | None]:
        """(TTC in s, the neighbour's id) at a frame; (inf, None) when no projected collision."""
        nb = frame.neighbors
        v = float(frame.ego_speed)
        if v < STOPPED_SPEED or len(nb) == 0:
            return math.inf, None
        e = frame.ego
        cand = near_neighbors(frame, (v + np.abs(nb.speed)) * self.horizon)
        if cand.size == 0:
            return math.inf, None
        t = self.times
        c, s = math.cos(e.yaw), math.sin(e.yaw)
        nyaw, nsp = nb.yaw[cand], np.asarray(nb.speed[cand], float)
        nlen, nwid = nb.length[cand], nb.width[cand]
        rel_vx, rel_vy = nsp * np.cos(nyaw) - v * c, nsp * np.sin(nyaw) - v * s  # (K,)
        rx = (nb.x[cand] - e.x)[None] + rel_vx[None] * t[:, None]  # (T, K) centre offsets over time
        ry = (nb.y[cand] - e.y)[None] + rel_vy[None] * t[:, None]
        r_sum = 0.5 * math.hypot(frame.ego_length, frame.ego_width) + 0.5 * np.hypot(nlen, nwid)
        close = rx * rx + ry * ry <= (r_sum * r_sum)[None]  # boxes can only touch where the circles do
        ti, ki = np.nonzero(close)  # row-major: ascending time
        if ti.size == 0 or not (ti > 0).any():
            return math.inf, None
        # oriented-box test on the close (time, neighbour) pairs only
        ex, ey = e.x + v * c * t[ti], e.y + v * s * t[ti]
        ego_c = geometry.box_corners(ex, ey, e.yaw, frame.ego_length, frame.ego_width)  # (P, 4, 2)
        nb_c = geometry.box_corners(ex + rx[ti, ki], ey + ry[ti, ki], nyaw[ki], nlen[ki], nwid[ki])
        hit = geometry.boxes_overlap(ego_c, nb_c)
        now_hit = np.zeros(cand.size, bool)
        now_hit[ki[(ti == 0) & hit]] = True  # already in contact: a collision, not a TTC
        valid = hit & (ti > 0) & ~now_hit[ki]
        if not valid.any():
            return math.inf, None
        p = np.flatnonzero(valid)
        _, first = np.unique(ki[p], return_index=True)  # each neighbour's first contact (pairs in time order)
        p = p[first]
        k = ki[p]
        ahead = ((nb.x[cand][k] - e.x) * c + (nb.y[cand][k] - e.y) * s) > 0.0
        front_hit = geometry.segment_hits_box(geometry.bumper_lines(ego_c[p])[0], nb_c[p])
        ok = ahead | front_hit
        if not ok.any():
            return math.inf, None
        j = p[ok][np.argmin(ti[p[ok]])]
        return float(t[ti[j]]), nb.ids[int(cand[ki[j]])]

    def update(self, frame: StepFrame) -> list[Event]:
        ttc, other = self.ttc(frame)
        self.last_ttc = ttc
        self.min_ttc = min(self.min_ttc, ttc)
        low = ttc < self.threshold
        events: list[Event] = []
        if low:
            self.low_steps += 1
            if not self._low:
                events.append(Event(frame.time, "low_ttc", {"ttc": ttc, "other_id": other}))
        self._low = low
        return events

    def summary(self) -> dict[str, Any]:
        finite = math.isfinite(self.min_ttc)
        return {"min_ttc": float(self.min_ttc) if finite else None,
                "ttc_compliant": (not finite) or self.min_ttc >= self.threshold,
                "low_ttc_steps": int(self.low_steps)}
