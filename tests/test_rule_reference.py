"""Rule planner, reference paths: the grid line, the ego's start relative to it, limits, speed profile, obstacles."""
import math

import numpy as np
import pytest

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.reference import (GRID_BACK, build_references, clean_limits, fallback_path,
                                           static_obstacle_u)
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import Scene, TrafficLight

from tests.synthetic_scenes import EGO_L, LANE_W, LIMIT, path, scene

CFG = RulePlannerConfig()


def refs(s: Scene, cfg=CFG):
    return build_references(s, s.ego.speed, cfg, StopLineDecisions(cfg))


def with_(s: Scene, **fields) -> Scene:
    return Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, **fields})


def test_grid_starts_behind_the_ego_and_reaches_past_the_horizon():
    r = refs(scene(speed=10.0))
    assert len(r) == 2 and [x.index for x in r] == [0, 1]
    ref = r[0]
    assert ref.line.u[0] == -GRID_BACK and ref.line.u[ref.i0] == 0.0
    assert ref.line.u[-1] >= LIMIT * CFG.horizon + 10.0
    assert np.allclose(ref.line.xy[ref.i0], [0.0, 0.0], atol=1e-9)
    assert ref.end_u == pytest.approx(300.0)


def test_ego_offset_and_heading_relative_to_the_path():
    r = refs(scene(speed=10.0))
    assert r[0].lat0 == pytest.approx(0.0, abs=1e-9) and r[1].lat0 == pytest.approx(-LANE_W)  # the left lane
    s = scene(speed=10.0)
    tilted = path(0.0)
    tilted = type(tilted)(**{**{f: getattr(tilted, f) for f in tilted.__dataclass_fields__},
                             "points": tilted.points @ np.array([[math.cos(0.1), math.sin(0.1)],
                                                                 [-math.sin(0.1), math.cos(0.1)]])})
    ref = refs(with_(s, paths=(tilted,)))[0]
    assert ref.slope0 == pytest.approx(math.tan(-0.1), rel=1e-6)  # the path points 0.1 rad left of the ego


def test_box_limit_and_speed_profile_slow_down_before_a_lower_limit():
    lim = lambda x: np.where(x < 60.0, LIMIT, 8.0)  # noqa: E731
    ref = refs(scene(speed=13.0, limit=lim))[0]
    u = ref.line.u
    assert ref.limit[(u > 0) & (u < 55.0)].min() == LIMIT
    assert ref.limit[(u > 57.5) & (u < 60.0)].max() == 8.0  # the box's front half already in the slower zone
    assert ref.vprof[u >= 60.0].max() <= 8.0
    assert ref.vprof[ref.i0] > ref.vprof[u == 50.0][0] > 8.0  # braking at limit_decel towards it
    assert ref.vprof[ref.i0] <= LIMIT - CFG.limit_margin


def test_speed_profile_follows_the_limit_fraction():
    ref = refs(scene(speed=10.0), RulePlannerConfig(speed_limit_fraction=0.5))[0]
    assert ref.vprof[ref.i0] == pytest.approx(0.5 * LIMIT - CFG.limit_margin)


def test_static_obstacle_is_the_nearest_stop_dead_end_or_route_end():
    shift = CFG.idm_s0 - CFG.stop_margin
    endless = with_(scene(speed=10.0), route_remaining=math.inf)
    assert refs(endless)[0].static_u == math.inf
    assert refs(with_(endless, paths=(path(0.0, stops=[(40.0, "red")]),)))[0].static_u == pytest.approx(40.0 + shift)
    assert refs(with_(endless, paths=(path(0.0, 120.0, dead_end=True),)))[0].static_u == pytest.approx(120.0 + shift)
    # the path (300 m) ends before the route's end, or less than 5 m beyond it: the ego stops at its end
    assert refs(with_(endless, route_remaining=1000.0))[0].static_u == pytest.approx(300.0 + shift)
    assert refs(with_(endless, route_remaining=296.0))[0].static_u == pytest.approx(300.0 + shift)
    assert static_obstacle_u(path(0.0), [], 300.0, with_(endless, route_remaining=200.0), CFG) == math.inf


def test_stop_segment_spans_the_lane_across_the_path():
    ref = refs(scene(speed=10.0))[0]
    a, b, centre, tangent = ref.stop_segment(40.0)
    assert np.allclose(centre, [40.0, 0.0]) and np.allclose(tangent, [1.0, 0.0])
    assert np.allclose([a, b], [[40.0, 0.5 * LANE_W], [40.0, -0.5 * LANE_W]])


def test_missing_limits_and_paths_fall_back():
    s = scene(speed=10.0)
    assert list(clean_limits(np.array([np.nan, 0.0, 5.0]), s, CFG)) == [LIMIT, LIMIT, 5.0]
    tl = TrafficLight(tls_id="tl", link_index=0, state="red", distance=30.0)
    fb = fallback_path(with_(s, lane_centerline=None, traffic_light=tl), CFG)
    assert fb.points[0, 0] < 0.0 < fb.points[-1, 0] and not fb.dead_end
    assert len(fb.stop_lines) == 1 and fb.stop_lines[0].s - 10.0 == pytest.approx(30.0 + 0.5 * EGO_L)
    r = refs(with_(s, paths=()))
    assert len(r) == 1 and r[0].width[r[0].i0] == CFG.default_lane_width
