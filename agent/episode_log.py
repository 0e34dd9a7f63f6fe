"""The per-step episode log (JSONL): what the ego did, what it planned and what it saw, one line per 0.1 s step.

Row fields: `t` (s), `ego` [x, y, yaw] box centre, `v` commanded speed, `progress` (m), `limit` (m/s),
`agents` [[id, category, x, y, yaw, length, width, speed], ...] within the context radius, `signals`
[[tls, link, state, ax, ay, bx, by], ...] for the stop lines near the ego and the next signal's on the route (at
any distance), `events` when a monitor fired; at each
planning instant also `plan` (16 world poses), `chain` and `plan_meta`. Everything is in world coordinates, so a
log can be scored and drawn without the simulator.
"""
from __future__ import annotations

import json
import math
from typing import Any, TextIO

from agent import geometry
from agent.types import Event, Plan, Scene, StepFrame, StopLineCrossingCandidate


def _r(v: float, nd: int = 3) -> float:
    return round(float(v), nd)


def _signals(frame: StepFrame) -> list[StopLineCrossingCandidate]:
    """The stop lines near the ego, and the next signal's on the route when it is not one of them."""
    lines = list(frame.stop_lines)
    ahead = frame.signal_ahead
    if ahead is not None and all((s.tls_id, s.link_index, s.a) != (ahead.tls_id, ahead.link_index, ahead.a)
                                 for s in lines):
        lines.append(ahead)
    return lines


class JsonlEpisodeLog:
    """An episode observer that writes one JSON line per step to a text file."""

    def __init__(self, out: TextIO):
        self.out = out
        self._pending: dict[str, Any] | None = None

    def on_plan(self, scene: Scene, plan: Plan | None, origin: tuple[float, float, float]) -> None:
        if plan is None:
            return
        self._pending = {
            "plan": [[_r(v) for v in p] for p in geometry.poses_from_frame(plan.poses, origin)],
            "chain": plan.chain,
            "plan_meta": {k: v for k, v in plan.meta.items() if isinstance(v, (str, int, float, bool))},
        }

    def on_step(self, frame: StepFrame, events: list[Event]) -> None:
        nb = frame.neighbors
        row: dict[str, Any] = {
            "t": round(frame.time, 2), "ego": [_r(frame.ego.x), _r(frame.ego.y), _r(frame.ego.yaw)],
            "v": _r(frame.ego_speed), "progress": round(frame.route_progress, 2),
            "limit": None if math.isnan(frame.speed_limit) else _r(frame.speed_limit, 2),
            "agents": [[nb.ids[i], nb.categories[i], _r(nb.x[i], 2), _r(nb.y[i], 2), _r(nb.yaw[i]),
                        _r(nb.length[i], 2), _r(nb.width[i], 2), _r(nb.speed[i], 2)] for i in range(len(nb))],
            "signals": [[s.tls_id, s.link_index, s.state, _r(s.a[0], 2), _r(s.a[1], 2), _r(s.b[0], 2), _r(s.b[1], 2)]
                        for s in _signals(frame)],
        }
        if events:
            row["events"] = [{"kind": e.kind, **e.details} for e in events]
        if self._pending is not None:
            row.update(self._pending)
            self._pending = None
        self.out.write(json.dumps(row) + "\n")
