"""Planners and the registry that the CLI and batch jobs build them from."""
from __future__ import annotations

from agent.planners.base import Planner

PLANNER_NAMES = ("rule", "expert", "constant", "llm", "llm-raw", "hybrid")
LLM_PLANNERS = {"llm": "shield", "llm-raw": "raw", "hybrid": "hybrid"}


def make_planner(name: str, model=None, adapter=None, decoder=None) -> Planner:
    """A planner by name: 'rule' (the fallback), 'expert' (SUMO drives), 'constant' (20 m/s straight, blind),
    'llm' (the language model in `model`, default the bundled one, behind the safety shield), 'llm-raw' (the same
    without the shield) or 'hybrid' (the LLM's trajectory competes with the rule planner's proposals). An LLM
    planner given a `decoder` (a planning service's client) loads no model itself."""
    if name == "rule":
        from agent.planners.rule import RulePlanner
        return RulePlanner()
    if name == "expert":
        from agent.planners.simple import ExpertPlanner
        return ExpertPlanner()
    if name == "constant":
        from agent.planners.simple import ConstantVelocityPlanner
        return ConstantVelocityPlanner()
    if name in LLM_PLANNERS:
        from agent.planners.llm import LLMPlanner
        return LLMPlanner(model, adapter, LLM_PLANNERS[name], decoder=decoder)
    raise ValueError(f"unknown planner '{name}' (choose from {', '.join(PLANNER_NAMES)})")
