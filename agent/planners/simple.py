"""Planners that need no scoring: the SUMO expert and a deliberately bad constant-velocity planner."""
from __future__ import annotations

import numpy as np

from agent.types import PLAN_TIMES, Plan, Scene


class ExpertPlanner:
    """SUMO's own driver keeps the ego; plan() only reports that nothing is commanded."""

    name = "expert"
    drives_ego = False

    def plan(self, scene: Scene) -> Plan:
        return Plan(poses=np.zeros((len(PLAN_TIMES), 3)), meta={"planner": self.name})


class ConstantVelocityPlanner:
    """Straight ahead at a fixed speed, blind to everything: a planner that must make the monitors fire."""

    drives_ego = True

    def __init__(self, speed: float = 20.0):
        self.speed = speed
        self.name = f"constant{speed:g}"

    def plan(self, scene: Scene) -> Plan:
        poses = np.zeros((len(PLAN_TIMES), 3))
        poses[:, 0] = self.speed * PLAN_TIMES
        return Plan(poses=poses, meta={"planner": self.name})
