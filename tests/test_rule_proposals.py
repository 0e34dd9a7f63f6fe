"""Rule planner, proposals: lines per (path, offset), the lateral blend, the bicycle limit, continuing a blend."""
import numpy as np
import pytest

from agent import geometry
from agent.planners.kinematics import max_curvature
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.proposals import BlendMemory, blended_line, make_lines, make_proposals
from agent.planners.rule.reference import build_references
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.types import Pose, Scene

from tests.synthetic_scenes import EGO_L, LANE_W, scene
from tests.test_rule_planner import _turn_scene

CFG = RulePlannerConfig()


def refs_of(s: Scene):
    return build_references(s, s.ego.speed, CFG, StopLineDecisions(CFG))


def test_every_allowed_path_and_offset_at_every_speed_fraction():
    s = scene(speed=10.0)
    refs = refs_of(s)
    lines = make_lines(s, refs, [0, 1], 10.0, EGO_L, False, BlendMemory(CFG), CFG)
    assert [(ln.ref.index, ln.offset) for ln in lines] == [(j, o) for j in (0, 1) for o in CFG.lateral_offsets]
    props = make_proposals(lines, CFG)
    assert len(props) == 2 * len(CFG.lateral_offsets) * len(CFG.speed_fractions)
    assert props.name(0) == "path0_off-0.5_v0.2" and props.name(len(props) - 1) == "path1_off+0.5_v1.0"
    assert props.frac[:5].tolist() == list(CFG.speed_fractions) and (props.line[:5] == 0).all()


def test_a_lane_change_line_blends_from_the_ego_to_the_other_lane():
    s = scene(speed=10.0)
    refs = refs_of(s)
    blend = BlendMemory(CFG).blend_length(s, refs[1], 0.0, 10.0, False)
    assert blend == pytest.approx(CFG.lane_change_time * 10.0)  # a shift of 3.2 m
    ln = blended_line(refs[1], 0.0, blend, EGO_L, 10.0, CFG)
    assert np.allclose(ln.xy[0], [0.0, 0.0], atol=1e-9) and ln.yaw[0] == pytest.approx(0.0, abs=1e-9)
    u_end = int(np.ceil(blend))
    assert np.allclose(ln.xy[u_end:u_end + 20, 1], LANE_W) and np.abs(ln.yaw[u_end:]).max() < 1e-9
    assert (np.diff(ln.xy[:u_end + 1, 1]) >= -1e-12).all()  # monotone
    assert ln.g.min() >= 1.0 - 1e-12  # the line is longer than the path where it shifts


def test_blend_lengths_fresh_and_out_of_a_block():
    s = scene(speed=2.0)
    refs = refs_of(s)
    memory = BlendMemory(CFG)
    assert memory.blend_length(s, refs[0], 0.5, 2.0, False) == CFG.blend_min_distance
    assert memory.blend_length(s, refs[1], 0.0, 2.0, True) == CFG.blocked_blend_distance


def test_replanning_continues_the_blend_that_won():
    s = scene(speed=10.0)
    refs = refs_of(s)
    memory = BlendMemory(CFG)
    blend = memory.blend_length(s, refs[1], 0.0, 10.0, False)
    memory.remember(s, blended_line(refs[1], 0.0, blend, EGO_L, 10.0, CFG))
    assert memory.lanes == {"lane1"}
    later = Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "time": 0.5,
                     "ego_world": Pose(5.0, 0.0, 0.0)})  # 5 m on (the paths are the same ego-frame lines)
    rest = memory.blend_length(later, refs_of(later)[1], 0.0, 10.0, False)
    assert rest == pytest.approx(blend - 5.0, abs=1e-6)  # what is left of the blend that won
    assert memory.blend_length(later, refs_of(later)[1], 0.5, 10.0, False) == pytest.approx(blend)  # other offset
    too_late = Scene(**{**{f: getattr(later, f) for f in later.__dataclass_fields__}, "time": 2.0})
    assert memory.blend_length(too_late, refs_of(later)[1], 0.0, 10.0, False) == pytest.approx(blend)


def test_a_corner_sharper_than_the_bicycle_is_driven_as_the_bicycle_tracks_it():
    s, _ = _turn_scene(sharp=True)
    ref = refs_of(s)[0]
    ln = blended_line(ref, 0.0, 20.0, EGO_L, 8.0, CFG)
    kappa_max = max_curvature(geometry.wheelbase(EGO_L), CFG.max_steer)
    assert np.abs(ln.kappa).max() <= kappa_max * 1.05
    straight = blended_line(refs_of(scene(speed=8.0))[0], 0.0, 20.0, EGO_L, 8.0, CFG)
    assert np.abs(straight.kappa).max() < 1e-9  # a straight line is not re-tracked
