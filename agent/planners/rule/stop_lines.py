"""Stop lines: which red and yellow signal lines the ego stops for, decided with a memory over successive calls.

A yellow line is a stop if the ego is farther from it than it needs to brake at yellow_decel, or if at its speed it
would reach the line only after the light turns red (the scene's signal timing); that decision is kept while the
light stays yellow, unless stopping would now take more than emergency_decel. A red line is a stop
unless the ego is already closer than it needs to brake at red_decel; a line once stopped for stays a stop while
the ego can still brake for it at emergency_decel. A green (or switched-off) light, or a line behind the front
bumper, clears the decision; a decision not renewed for stop_decision_memory s is forgotten.
"""
from __future__ import annotations

from agent.planners.rule.config import RulePlannerConfig
from agent.types import RoutePath, Scene, StopLine


class StopLineDecisions:
    """Stop-or-go decisions per (signal, link), kept between the calls of one episode."""

    def __init__(self, config: RulePlannerConfig):
        self.config = config
        self.memory: dict[tuple[str, int], tuple[str, float]] = {}  # (tls, link) -> (decision, scene time)

    def forget_old(self, time: float) -> None:
        """Drop the decisions last renewed more than stop_decision_memory s before `time`."""
        self.memory = {k: v for k, v in self.memory.items() if time - v[1] <= self.config.stop_decision_memory}

    def stops(self, path: RoutePath, s0: float, scene: Scene, v0: float) -> list[tuple[float, StopLine]]:
        """The lines of `path` the ego stops for, as (u of the line, line); `s0` is the ego's arc length on it."""
        cfg = self.config
        half_l = 0.5 * scene.ego.length
        stops = []
        for line in path.stop_lines:
            u_line = float(line.s - s0)
            d_front = u_line - half_l
            key = (line.tls_id, line.link_index)
            state = line.state
            if d_front < -0.5 or state not in ("red", "yellow"):
                if state in ("green", "off") or d_front < -0.5:
                    self.memory.pop(key, None)
                continue
            remembered = self.memory.get(key, (None, 0.0))[0]
            must_brake_hard = d_front < v0 * v0 / (2 * cfg.emergency_decel)
            if state == "yellow":
                if remembered is None:
                    remembered = "stop" if d_front > v0 * v0 / (2 * cfg.yellow_decel) else "go"
                if remembered == "go" and d_front > v0 * _time_to_red(scene, line):
                    remembered = "stop"  # the light turns red before the front bumper reaches the line
                decision = "stop" if remembered == "stop" and not must_brake_hard else "go"
            else:  # red
                if remembered == "stop":
                    decision = "go" if must_brake_hard else "stop"
                else:
                    decision = "stop" if d_front >= v0 * v0 / (2 * cfg.red_decel) else "go"
            self.memory[key] = (decision, scene.time)
            if decision == "stop":
                stops.append((u_line, line))
        return stops


def _time_to_red(scene: Scene, line: StopLine) -> float:
    """s until a yellow line turns red, from the scene's next signal when it is this line's (inf when unknown)."""
    tl = scene.traffic_light
    if tl is not None and (tl.tls_id, tl.link_index) == (line.tls_id, line.link_index) and tl.next_state == "red":
        return tl.switch_in
    return float("inf")
