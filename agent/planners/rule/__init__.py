"""The rule planner (a PDM-Closed analogue), one module per part; `RulePlanner` in planner.py composes them."""
from agent.planners.rule.planner import SCORE_KEYS, VRU_CATEGORIES, RulePlanner, RulePlannerConfig

__all__ = ["RulePlanner", "RulePlannerConfig", "SCORE_KEYS", "VRU_CATEGORIES"]
