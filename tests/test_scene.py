"""Scene extraction on a real SUMO run: what the planner sees is in the ego frame and typed as documented."""
import numpy as np
import pytest

from agent import geometry
from agent.episode import Episode, EpisodeConfig, SceneRecorder
from agent.networks import resolve_network, resolve_route
from agent.planners.simple import ExpertPlanner
from agent.types import CATEGORIES


@pytest.fixture(scope="module")
def scenes():
    net = resolve_network("intersection")
    recorder = SceneRecorder()
    Episode(EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=25.0), ExpertPlanner(),
            (recorder,)).run()
    return recorder.scenes


def test_a_scene_every_half_second(scenes):
    assert len(scenes) == 50
    assert np.allclose(np.diff([s.time for s in scenes]), 0.5)


def test_next_signal_has_a_state_and_a_distance(scenes):
    lights = [s.traffic_light for s in scenes if s.traffic_light is not None]
    assert lights, "the route crosses a signal"
    assert all(tl.state in ("red", "yellow", "green", "off") for tl in lights)
    assert all(isinstance(tl.distance, float) and tl.distance >= 0 for tl in lights)
    distances = [tl.distance for tl in lights]
    assert distances[0] > distances[-1]  # approaching it


def test_route_paths_start_at_the_ego_and_point_forward(scenes):
    for s in scenes:
        path = s.paths[0]
        assert np.linalg.norm(path.points[0]) < 1.0  # the ego's projection onto its lane
        assert path.points[min(10, len(path.points) - 1), 0] > 0  # ahead is +x
        assert (path.speed_limit > 0).all() and path.lane_offset == 0


def test_agents_are_typed_and_near(scenes):
    agents = [a for s in scenes for a in s.agents]
    assert agents
    assert {a.category for a in agents} <= set(CATEGORIES)
    assert "pedestrian" in {a.category for a in agents}  # crossings on every arm
    assert all(np.hypot(a.x, a.y) <= 60.0 for a in agents)


def test_history_is_behind_the_ego(scenes):
    s = scenes[10]
    assert len(s.ego.history) == 4 and s.ego.speed > 1.0
    assert all(p.x < 0 for p in s.ego.history)


def test_signal_switch_times_match_what_the_signal_then_does():
    from agent.sim import STEP_LENGTH, Simulation, signal_state

    net = resolve_network("intersection")
    with Simulation(net.sumocfg, seed=0) as sim:
        tls = sorted(sim.all_signal_states())[0]
        links = len(sim.signal_states([tls])[tls])
        predicted = {}  # link -> (predicted switch time, predicted next state)
        checked = 0
        for _ in range(900):  # 90 s: more than one cycle
            now, states = sim.time, sim.signal_states([tls])[tls]
            for link in range(links):
                state = signal_state(states[link])
                if link in predicted and state != predicted[link][2]:
                    # the switch governs the step that starts at the predicted time; it reads back after that step
                    assert now - STEP_LENGTH == pytest.approx(predicted[link][0], abs=1e-6)
                    assert state == predicted[link][1]
                    checked += 1
                    predicted.pop(link)
                if link not in predicted:
                    wait, nxt = sim.signal_switch(tls, link)
                    if np.isfinite(wait):
                        predicted[link] = (now + wait, nxt, state)
            sim.step()
    assert checked > links  # every link switched at least once, when predicted


def test_route_paths_carry_the_crossings_over_them(scenes):
    with_crossing = [s for s in scenes if s.paths[0].crossings]
    assert with_crossing, "the route crosses the junction's pedestrian crossings"
    for s in with_crossing:
        for c in s.paths[0].crossings:
            assert 0.0 < c.width < 10.0 and -s.ego.length < c.s <= s.paths[0].length
            # the crossing's line passes through the path at that arc length
            at = geometry.interpolate_along(s.paths[0].points, s.paths[0].s, np.array([c.s]))[0, :2]
            assert geometry.project_to_polyline(at[None], c.line)[1][0] == pytest.approx(0.0, abs=0.5)
