"""Rule planner, agent forecast: path followers, oncoming traffic, turn rates, projection onto paths, queues."""
import numpy as np
import pytest

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import AgentForecaster, agents_at, isolated_stops, project_agents
from agent.planners.rule.reference import build_references
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import PLAN_POSES, PLAN_STEP, Pose, Scene

from tests.synthetic_scenes import EGO_L, EGO_W, LANE_W, scene, vehicle
from tests.test_rule_planner import _turn_scene

CFG = RulePlannerConfig()
TIMES = np.arange(PLAN_POSES + 1) * PLAN_STEP
N_STEPS = int(round(CFG.horizon / CFG.dt))


def forecast(s: Scene, forecaster=None):
    refs = build_references(s, s.ego.speed, CFG, StopLineDecisions(CFG))
    return refs, (forecaster or AgentForecaster(CFG)).forecast(s, refs, TIMES)


def with_(s: Scene, **fields) -> Scene:
    return Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, **fields})


def test_a_vehicle_in_a_lane_follows_the_curve_a_pedestrian_walks_straight():
    turn, _ = _turn_scene()
    s = with_(turn, agents=(vehicle("car", 10.0, 0.0, vx=8.0), vehicle("ped", 10.0, 4.0, vx=1.0,
                                                                         category="pedestrian")))
    _, fc = forecast(s)
    car, ped = fc.poses[0, -1], fc.poses[1, -1]  # after 8 s: 64 m along the lane, past the right turn
    assert car[0] < 50.0 and car[1] < -15.0 and car[2] == pytest.approx(-np.pi / 2, abs=0.1)
    assert np.allclose(ped, [18.0, 4.0, 0.0], atol=1e-9)
    assert np.allclose(fc.vel[1], [1.0, 0.0]) and fc.vru.tolist() == [False, True]


def test_a_cut_in_keeps_its_lateral_drift_up_to_the_cap():
    _, fc = forecast(scene(agents=[vehicle("cut", 20.0, LANE_W, vx=10.0, vy=-1.0)]))
    y = fc.poses[0, :, 1]
    assert y[2] == pytest.approx(LANE_W - 1.0, abs=0.05)  # 1 m/s towards the ego's lane
    assert y[-1] == pytest.approx(LANE_W - CFG.cut_in_max_shift, abs=0.05)


def test_an_oncoming_vehicle_keeps_its_lane():
    _, fc = forecast(scene(agents=[vehicle("oncoming", 60.0, -LANE_W, vx=-10.0, vy=0.3, yaw=np.pi - 0.03)]))
    assert np.abs(fc.poses[0, :, 1] + LANE_W).max() < 0.05  # no drift, no swing into the ego's lane
    assert fc.poses[0, -1, 0] == pytest.approx(-20.0, abs=0.5)


def test_a_turning_vehicle_off_the_paths_keeps_its_estimated_turn_rate():
    forecaster = AgentForecaster(CFG)
    heading = [0.0, 0.2]  # world yaw at t = 0 and 0.5: 0.4 rad/s, smoothed to 0.2
    for t, yaw in zip((0.0, 0.5), heading):
        s = with_(scene(agents=[vehicle("car", 20.0, 20.0, vx=8.0 * np.cos(yaw), vy=8.0 * np.sin(yaw), yaw=yaw)],
                        t=t), ego_world=Pose(0.0, 0.0, 0.0))
        _, fc = forecast(s, forecaster)
    assert forecaster.yaw_memory["car"][2] == pytest.approx(0.2)
    assert fc.poses[0, -1, 2] == pytest.approx(0.2 + 0.2 * 8.0, abs=1e-6)
    _, straight = forecast(s, AgentForecaster(RulePlannerConfig(track_yaw_rates=False)))
    assert straight.poses[0, -1, 2] == pytest.approx(0.2)


def test_agents_at_interpolates_between_samples():
    _, fc = forecast(scene(agents=[vehicle("car", 20.0, 0.0, vx=10.0)]))
    p, v = agents_at(fc, np.array([0.25, 1.1]))
    assert np.allclose(p[0, :, 0], [22.5, 31.0]) and np.allclose(v[0, :, 0], 10.0)


def test_projection_keeps_the_agents_near_the_path_ahead():
    s = scene(agents=[vehicle("ahead", 30.0, 0.0, vx=5.0), vehicle("far", 30.0, 30.0),
                      vehicle("behind", -20.0, 0.0, vx=5.0)], left=False)
    refs, fc = forecast(s)
    pr = project_agents(refs[0], fc, TIMES, EGO_L, EGO_W, N_STEPS, CFG)
    assert pr.idx.tolist() == [0, 2]  # "behind" (20 m back at 5 m/s) gets ahead of the ego's rear: kept
    assert pr.uk.shape == (2, N_STEPS + 1)
    assert pr.uk[0, 0] == pytest.approx(30.0) and pr.uk[0, 10] == pytest.approx(35.0)
    assert np.allclose(pr.vk[0], 5.0) and pr.extk[0, 0] == pytest.approx(2.25)
    none = project_agents(refs[0], forecast(scene(left=False))[1], TIMES, EGO_L, EGO_W, N_STEPS, CFG)
    assert len(none.idx) == 0


def test_a_stopped_vehicle_is_isolated_unless_it_queues():
    refs, _ = forecast(scene(left=False))
    u, lat, ext = np.array([30.0, 37.0]), np.zeros(2), np.full(2, 2.25)
    stopped = np.zeros(2)
    vru = np.zeros(2, bool)
    assert isolated_stops(refs[0], u[:1], lat[:1], ext[:1], stopped[:1], vru[:1], CFG).tolist() == [True]
    # a stopped car just ahead of it: a queue; the front one is isolated
    assert isolated_stops(refs[0], u, lat, ext, stopped, vru, CFG).tolist() == [False, True]
    assert isolated_stops(refs[0], u[:1], lat[:1], ext[:1], np.full(1, 5.0), vru[:1], CFG).tolist() == [False]
    red, _ = forecast(scene(left=False, stops=[(50.0, "red")]))  # waiting at a light ahead
    assert isolated_stops(red[0], u[:1], lat[:1], ext[:1], stopped[:1], vru[:1], CFG).tolist() == [False]
