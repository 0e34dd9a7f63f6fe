"""Rule planner, emergency brake and plan writer: braking along path 0, the plan's metadata and chain."""
import numpy as np
import pytest

from agent.instruct.settings import load_prompts
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.emergency import emergency_poses
from agent.planners.rule.proposals import BlendMemory, make_lines, make_proposals
from agent.planners.rule.reference import build_references
from agent.planners.rule.scoring import SCORE_KEYS
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.planners.rule.writer import plan_meta, write_plan
from agent.types import PLAN_POSES, PLAN_TIMES

from tests.synthetic_scenes import EGO_L, scene

CFG = RulePlannerConfig()


def lines_of(s, allowed=(0,)):
    refs = build_references(s, s.ego.speed, CFG, StopLineDecisions(CFG))
    return refs, make_lines(s, refs, list(allowed), s.ego.speed, EGO_L, False, BlendMemory(CFG), CFG)


def test_emergency_brake_stops_along_path_zero_at_full_deceleration():
    s = scene(speed=12.0)
    _, lines = lines_of(s, allowed=(1, 0))  # path 0's centreline line is not the first one
    poses = emergency_poses(lines, 12.0, CFG)
    stop = 12.0 ** 2 / (2 * CFG.emergency_decel)
    assert poses.shape == (PLAN_POSES, 3) and np.abs(poses[:, 1:]).max() < 1e-9  # in its lane, straight
    assert poses[0, 0] == pytest.approx(12.0 * 0.5 - 0.5 * CFG.emergency_decel * 0.25)
    assert poses[-1, 0] == pytest.approx(stop) and np.allclose(poses[4:, 0], stop)  # stopped after 2 s
    assert (emergency_poses(lines, 0.0, CFG) == 0.0).all()


def scores_for(n, first_fail=np.inf):
    sc = {key: np.full(n, 1.0) for key in SCORE_KEYS}
    sc.update(score=np.linspace(0.5, 0.9, n), rank=np.linspace(0.5, 0.9, n), first_fail=np.full(n, first_fail))
    return sc


def test_meta_names_the_winner_and_its_scores():
    s = scene(speed=10.0)
    refs, lines = lines_of(s)
    props = make_proposals(lines, CFG)
    best = len(props) - 1
    meta = plan_meta(props, scores_for(len(props)), best, refs, False, False, None)
    assert meta["proposal"] == meta["best_proposal"] == "path0_off+0.5_v1.0"
    assert meta["n_proposals"] == len(props) and meta["score"] == pytest.approx(0.9)
    assert meta["target_speed"] == pytest.approx(refs[0].vprof[refs[0].i0]) and not meta["lane_change"]
    assert meta["first_infraction_time"] is None and "candidate" not in meta
    assert all(isinstance(meta[k], float) for k in SCORE_KEYS)


def test_meta_of_an_emergency_brake_and_of_a_candidate():
    s = scene(speed=10.0)
    refs, lines = lines_of(s, allowed=(0, 1))
    props = make_proposals(lines, CFG)
    best = len(props) - 1  # on path 1
    cand = scores_for(1, first_fail=1.5)
    cand["rank"][:] = 2.0
    meta = plan_meta(props, scores_for(len(props), first_fail=1.0), best, refs, True, False, cand)
    assert meta["proposal"] == "emergency_brake" and meta["best_proposal"] == "path1_off+0.5_v1.0"
    assert meta["path_index"] == 0 and meta["target_speed"] == 0.0 and not meta["lane_change"]
    assert meta["first_infraction_time"] == 1.0
    assert meta["candidate"]["beats_best"] and meta["candidate"]["first_infraction_time"] == 1.5


def test_the_written_plan_explains_its_poses():
    s = scene(speed=10.0)
    poses = np.zeros((PLAN_POSES, 3))
    poses[:, 0] = 10.0 * PLAN_TIMES
    prompts = load_prompts()
    plan = write_plan(s, poses, {"proposal": "x"}, prompts)
    assert plan.meta == {"proposal": "x"} and plan.poses.dtype == float
    stopping = write_plan(s, np.zeros((PLAN_POSES, 3)), {}, prompts)
    assert plan.chain and stopping.chain and plan.chain != stopping.chain
