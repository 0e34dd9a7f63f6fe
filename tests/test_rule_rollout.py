"""Rule planner, roll-out: the IDM along each proposal's line, its limits, leaders, stops, and a candidate's row."""
import numpy as np
import pytest

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import AgentForecaster, project_agents
from agent.planners.rule.proposals import BlendMemory, make_lines, make_proposals
from agent.planners.rule.reference import build_references
from agent.planners.rule.rollout import simulate, with_candidate
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import PLAN_POSES, PLAN_STEP, PLAN_TIMES

from tests.synthetic_scenes import EGO_L, EGO_W, LIMIT, scene, vehicle

CFG = RulePlannerConfig()
N_STEPS = int(round(CFG.horizon / CFG.dt))
TIMES = np.arange(PLAN_POSES + 1) * PLAN_STEP


def roll(s, a0=0.0):
    v0 = s.ego.speed
    refs = build_references(s, v0, CFG, StopLineDecisions(CFG))
    fc = AgentForecaster(CFG).forecast(s, refs, TIMES)
    proj = [project_agents(r, fc, TIMES, EGO_L, EGO_W, N_STEPS, CFG) for r in refs]
    lines = make_lines(s, refs, [0], v0, EGO_L, False, BlendMemory(CFG), CFG)
    props = make_proposals(lines, CFG)
    return refs, props, simulate(refs, lines, proj, props, v0, a0, EGO_L, EGO_W, N_STEPS, CFG)


def centre(props):
    """Rows of the centreline proposals (offset 0), one per speed fraction."""
    return np.nonzero(props.off == 0.0)[0]


def test_free_road_accelerates_smoothly_to_the_target_speed():
    refs, props, sim = roll(scene(speed=5.0, left=False))
    rows = centre(props)
    assert sim.u.shape == (len(props), N_STEPS + 1) and sim.a.shape == (len(props), N_STEPS)
    full = rows[-1]  # fraction 1.0
    assert (np.diff(sim.v[full]) >= 0).all() and 12.0 < sim.v[full, -1] <= refs[0].vprof[refs[0].i0]
    assert sim.v[rows[0], -1] == pytest.approx(0.2 * refs[0].vprof[refs[0].i0], abs=0.3)  # fraction 0.2 slows
    assert sim.a.max() <= CFG.idm_a_max + 1e-9 and sim.v.max() <= LIMIT
    assert np.abs(np.diff(sim.a, axis=1)).max() <= CFG.jerk_up * CFG.dt + 1e-9
    assert np.allclose(sim.x[full], sim.u[full]) and np.abs(sim.y[full]).max() < 1e-9


def test_stops_behind_a_stopped_leader_and_holds():
    lead = vehicle("lead", 30.0, 0.0)
    _, props, sim = roll(scene(speed=10.0, agents=[lead], left=False))
    full = centre(props)[-1]
    front = sim.x[full] + 0.5 * EGO_L
    rear_of_lead = 30.0 - 0.5 * lead.length
    assert front.max() < rear_of_lead - 0.5 * CFG.idm_s0_stopped_vehicle  # room to pull out (isolated car)
    assert sim.v[full, -20:].max() == 0.0 and sim.a.min() >= -CFG.max_decel - 1e-9


def test_stops_before_a_red_line_and_passes_a_green_one():
    _, props, red = roll(scene(speed=10.0, stops=[(40.0, "red")], left=False))
    full = centre(props)[-1]
    assert red.x[full].max() + 0.5 * EGO_L < 40.0 - CFG.stop_margin + 0.3 and red.v[full, -1] == 0.0
    _, _, green = roll(scene(speed=10.0, stops=[(40.0, "green")], left=False))
    assert green.x[full].max() > 60.0


def test_a_candidate_is_one_more_row_as_the_follower_drives_it():
    s = scene(speed=10.0, left=False)
    refs, props, sim = roll(s)
    poses = np.zeros((PLAN_POSES, 3))
    poses[:, 0] = 10.0 * PLAN_TIMES
    grown, more = with_candidate(sim, props, poses, refs[0], s.ego, EGO_W, N_STEPS, CFG)
    assert len(more) == len(props) + 1 and grown.u.shape[0] == len(props) + 1 and grown.lane_ok.shape == (1, 81)
    assert np.allclose(grown.u[-1], 10.0 * np.arange(N_STEPS + 1) * CFG.dt, atol=1e-6)
    assert np.allclose(grown.v[-1], 10.0) and grown.lane_ok.all()
    aside = poses.copy()
    aside[:, 1] = 3.0  # driven 3 m to the left: out of the lane
    assert not with_candidate(sim, props, aside, refs[0], s.ego, EGO_W, N_STEPS, CFG)[0].lane_ok.all()
    standing, _ = with_candidate(sim, props, np.zeros((PLAN_POSES, 3)), refs[0], s.ego, EGO_W, N_STEPS, CFG)
    assert (standing.x[-1] == 0.0).all() and (standing.v[-1] == 0.0).all()


def test_plan_poses_sample_the_rollout_every_half_second():
    _, props, sim = roll(scene(speed=10.0, left=False))
    poses = sim.plan_poses(centre(props)[-1], CFG)
    assert poses.shape == (PLAN_POSES, 3) and poses[0, 0] == sim.x[centre(props)[-1], 5]
