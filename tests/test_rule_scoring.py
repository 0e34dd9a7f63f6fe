"""Rule planner, scoring: at-fault contacts, TTC, drivable area, red lights, comfort, progress and the ranking."""
import math

import numpy as np
import pytest
import shapely

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import AgentForecaster
from agent.planners.rule.proposals import Proposals
from agent.planners.rule.reference import build_references
from agent.planners.rule.rollout import Rollout
from agent.planners.rule.scoring import at_fault_overlaps, comfort, drivable_area, red_light, score_proposals
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import PLAN_POSES, PLAN_STEP

from tests.synthetic_scenes import EGO_L, EGO_W, scene, vehicle

CFG = RulePlannerConfig()
N_STEPS = int(round(CFG.horizon / CFG.dt))
T = np.arange(N_STEPS + 1) * CFG.dt
K5 = np.arange(1, PLAN_POSES + 1) * 5


def rollout(speeds, y=0.0) -> Rollout:
    """One row per constant speed (m/s): straight along +x at lateral offset y (or one offset per row)."""
    v = np.repeat(np.asarray(speeds, dtype=float)[:, None], N_STEPS + 1, axis=1)
    x = v * T
    yy = np.broadcast_to(np.asarray(y, dtype=float).reshape(-1, 1), x.shape).copy()
    zero = np.zeros_like(x)
    return Rollout(u=x, v=v, a=np.zeros((len(speeds), N_STEPS)), x=x, y=yy, yaw=zero, kappa=zero)


def with_area(s, area):
    return type(s)(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "drivable_area": area})


def overlaps(ego_speed, agent_x, agent_vx, in_lane=True, agent_y=0.0, ttc=False, probe=0.0):
    t = T[1:41]
    ex = ego_speed * t[None]
    ev = np.full_like(ex, ego_speed)
    ap = np.stack([agent_x + agent_vx * t, np.full_like(t, agent_y), np.zeros_like(t)], -1)[None]
    avel = np.stack([np.full_like(t, agent_vx), np.zeros_like(t)], -1)[None]
    lane = np.full(ex.shape, in_lane)
    return at_fault_overlaps(ex, np.zeros_like(ex), np.zeros_like(ex), ev, lane, ap, np.array([4.5]),
                             np.array([1.8]), EGO_L, EGO_W, t, probe, avel, CFG, ttc=ttc)[0]


def test_running_into_a_stopped_car_ahead_is_the_egos_fault():
    assert overlaps(10.0, 30.0, 0.0) == pytest.approx(2.6, abs=0.11)  # front bumpers meet after 26.25 m
    assert overlaps(10.0, 60.0, 0.0) == math.inf  # out of reach within 4 s


def test_a_faster_car_from_behind_is_not_the_egos_fault_unless_it_changes_lanes():
    assert overlaps(5.0, -10.0, 10.0) == math.inf
    assert overlaps(5.0, -10.0, 10.0, in_lane=False) < math.inf
    assert overlaps(0.0, -10.0, 10.0, in_lane=False) == math.inf  # never while the ego stands


def test_ttc_counts_contacts_with_agents_ahead():
    assert overlaps(10.0, 12.0, 6.0, ttc=True, probe=0.9) < math.inf
    assert overlaps(10.0, -12.0, 14.0, ttc=True, probe=0.9) == math.inf


def test_leaving_the_drivable_area_fails_from_when_it_happens():
    s = scene(speed=10.0, left=False)  # the area: the ego's lane, 1.6 m either side
    ok, t_off = drivable_area(s, rollout([10.0, 10.0], y=np.array([0.0, 3.0])), K5, K5 * CFG.dt, EGO_L, EGO_W, CFG)
    assert ok.tolist() == [1.0, 0.0] and t_off[0] == math.inf and t_off[1] == pytest.approx(0.5)
    far = with_area(s, shapely.box(-100.0, 50.0, 100.0, 60.0))  # the ego is off-road now: not judged
    assert drivable_area(far, rollout([10.0], y=3.0), K5, K5 * CFG.dt, EGO_L, EGO_W, CFG)[0].tolist() == [1.0]


def test_crossing_a_red_line_fails_stopping_before_it_passes():
    s = scene(speed=10.0, stops=[(40.0, "red")], left=False)
    refs = build_references(s, 10.0, CFG, StopLineDecisions(CFG))
    first = np.full(2, np.inf)
    ok = red_light(refs, rollout([10.0, 4.0]), EGO_L, N_STEPS, first, CFG)  # 80 m and 32 m in 8 s
    assert ok.tolist() == [0.0, 1.0]
    assert first[0] == pytest.approx(3.8, abs=1e-9) and first[1] == math.inf  # front bumper over at 37.5 m + 0.1


def test_comfort_fails_on_a_hard_brake_or_a_jerk():
    smooth = rollout([10.0])
    assert comfort(smooth, CFG).tolist() == [1.0]
    jerky = rollout([10.0])
    jerky.a[0, 20:] = -3.0  # -3 m/s^2 within one step: jerk 30 m/s^3
    assert comfort(jerky, CFG).tolist() == [0.0]
    hard = rollout([10.0])
    hard.a[0, :] = -5.0  # beyond nuPlan's -4.05 m/s^2
    assert comfort(hard, CFG).tolist() == [0.0]


def test_scores_multiply_and_rank_the_centreline_first():
    s = scene(speed=10.0, agents=[vehicle("stopped", 35.0, 0.0)], left=False)
    refs = build_references(s, 10.0, CFG, StopLineDecisions(CFG))
    fc = AgentForecaster(CFG).forecast(s, refs, np.arange(PLAN_POSES + 1) * PLAN_STEP)
    sim = rollout([10.0, 5.0, 5.0], y=np.array([0.0, 0.0, 0.3]))
    props = Proposals(line=np.zeros(3, int), path=np.zeros(3, int), off=np.array([0.0, 0.0, 0.5]),
                      frac=np.array([1.0, 0.5, 0.5]), blend=np.full(3, 20.0))
    sc = score_proposals(s, refs, fc, sim, props, EGO_L, EGO_W, N_STEPS, np.ones(1), CFG)
    assert sc["no_collision"].tolist() == [0.0, 1.0, 1.0] and sc["score"][0] == 0.0
    assert sc["progress"][1] == 1.0 and sc["first_fail"][0] < 5.0 and sc["first_fail"][1] == math.inf
    assert sc["rank"][1] > sc["rank"][2]  # equal scores: the offset pays offset_penalty
    assert sc["rank"].argmax() == 1
