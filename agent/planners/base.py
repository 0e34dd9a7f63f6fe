"""The planner contract: a Scene in, a Plan out."""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from agent.types import Plan, Scene


@runtime_checkable
class Planner(Protocol):
    """Anything that turns a Scene into a Plan. `drives_ego` False means SUMO keeps driving the ego (expert)."""

    name: str
    drives_ego: bool

    def plan(self, scene: Scene) -> Plan:
        """Plan PLAN_POSES box-centre poses at PLAN_TIMES in the scene's ego frame."""
        ...
