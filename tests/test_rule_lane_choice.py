"""Rule planner, lane choice: which paths proposals may use, blocks and overtakes, the lane-change commitment."""
import numpy as np
import pytest

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import AgentForecaster, project_agents
from agent.planners.rule.lane_choice import LaneChoice
from agent.planners.rule.reference import build_references
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import PLAN_POSES, PLAN_STEP

from tests.synthetic_scenes import EGO_L, EGO_W, scene, vehicle

CFG = RulePlannerConfig()
TIMES = np.arange(PLAN_POSES + 1) * PLAN_STEP


def choose(choice: LaneChoice, s):
    refs = build_references(s, s.ego.speed, CFG, StopLineDecisions(CFG))
    fc = AgentForecaster(CFG).forecast(s, refs, TIMES)
    proj = [project_agents(r, fc, TIMES, EGO_L, EGO_W, 80, CFG) for r in refs]
    return choice.allowed_paths(s, refs, proj, EGO_L)


def test_only_the_own_lane_without_a_reason():
    allowed, factor, overtake = choose(LaneChoice(CFG), scene(speed=10.0))
    assert allowed == [0] and factor.tolist() == [1.0, 1.0] and not overtake
    assert choose(LaneChoice(CFG), scene(speed=10.0, left=False))[0] == [0]


def test_a_dead_end_opens_the_other_lane_and_scores_itself_lower():
    allowed, factor, overtake = choose(LaneChoice(CFG), scene(speed=10.0, dead_end=True))
    assert allowed == [0, 1] and factor.tolist() == [CFG.dead_end_factor, 1.0] and not overtake


def test_a_slow_leader_opens_the_other_lane_at_a_discount():
    allowed, factor, _ = choose(LaneChoice(CFG), scene(speed=10.0, agents=[vehicle("slow", 25.0, 0.0, vx=5.0)]))
    assert allowed == [0, 1] and factor[1] == CFG.discretionary_factor
    near_limit = choose(LaneChoice(CFG), scene(speed=13.0, agents=[vehicle("lead", 25.0, 0.0, vx=13.0)]))
    assert near_limit[0] == [0]


def test_a_parked_car_is_overtaken_after_blocked_time():
    choice = LaneChoice(CFG)
    parked = [vehicle("parked", 20.0, 0.0)]
    allowed, _, overtake = choose(choice, scene(speed=2.0, agents=parked, t=0.0))
    assert choice.blocked_since == 0.0 and not overtake
    allowed, _, overtake = choose(choice, scene(speed=2.0, agents=parked, t=CFG.blocked_time))
    assert allowed == [0, 1] and overtake and choice.overtaking


def test_a_queue_at_a_red_light_is_no_block():
    choice = LaneChoice(CFG)
    queue = [vehicle("q1", 12.0, 0.0), vehicle("q2", 19.0, 0.0)]
    for t in (0.0, 5.0):
        allowed, _, overtake = choose(choice, scene(speed=0.0, agents=queue, stops=[(40.0, "red")], t=t))
    assert allowed == [0] and not overtake and choice.blocked_since is None


def test_a_won_lane_change_is_committed_for_a_while():
    choice = LaneChoice(CFG)
    choice.won(1.0, 0)
    assert not choice.committed(1.0)
    choice.won(1.0, 1)
    assert choice.committed(1.0 + CFG.lane_change_commit - 0.1) and not choice.committed(1.0 + CFG.lane_change_commit)
    assert choose(choice, scene(speed=10.0, t=2.0))[0] == [0, 1]


def test_the_commit_bonus_goes_to_passing_proposals_on_the_target_lanes():
    s = scene(speed=10.0)
    refs = build_references(s, 10.0, CFG, StopLineDecisions(CFG))
    rank = LaneChoice(CFG).commit_bonus(np.zeros(3), np.array([0.5, 0.5, 0.0]), refs, np.array([0, 1, 1]),
                                        {"lane1"})
    assert rank.tolist() == pytest.approx([0.0, CFG.lane_change_commit_bonus, 0.0])
