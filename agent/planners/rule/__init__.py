"""The rule planner (a PDM-Closed analogue), one module per part; `RulePlanner` in planner.py composes them."""
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import VRU_CATEGORIES
from agent.planners.rule.planner import RulePlanner
from agent.planners.rule.scoring import SCORE_KEYS

__all__ = ["RulePlanner", "RulePlannerConfig", "SCORE_KEYS", "VRU_CATEGORIES"]
