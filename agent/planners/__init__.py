"""Planners and the registry that the CLI and batch jobs build them from."""
from __future__ import annotations

from agent.planners.base import Planner

PLANNER_NAMES = ("rule", "expert", "constant")


def make_planner(name: str) -> Planner:
    """A planner by name: 'rule' (the fallback), 'expert' (SUMO drives) or 'constant' (20 m/s straight, blind)."""
    if name == "rule":
        from agent.planners.rule import RulePlanner
        return RulePlanner()
    if name == "expert":
        from agent.planners.simple import ExpertPlanner
        return ExpertPlanner()
    if name == "constant":
        from agent.planners.simple import ConstantVelocityPlanner
        return ConstantVelocityPlanner()
    raise ValueError(f"unknown planner '{name}' (choose from {', '.join(PLANNER_NAMES)})")
