"""Scene extraction on a real SUMO run: what the planner sees is in the ego frame and typed as documented."""
import numpy as np
import pytest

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
