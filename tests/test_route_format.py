"""The route-relative trajectory format: geometry round trips, the parser's checks, the chain/offset agreement, the
grammar, and the rules-ahead lines of prompts/compact-route.yaml."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agent import geometry
from agent.instruct.chain import chain_for_plan, label_chain
from agent.instruct.objects import select_objects
from agent.instruct.parse import lane_agreement, parse_output
from agent.instruct.render import render_input, render_output
from agent.instruct.route_frame import (ACCEL_RANGE, LATERAL_ACCEL, LIMIT_MARGIN, curve_speed_caps,
                                       feasible_progress, limits_of, poses_to_route, reference_along, reference_of,
                                       route_to_poses, smooth_steps)
from agent.instruct.rules_ahead import crossing_ahead, cyclists_beside, lane_facts, limit_change_ahead, \
    must_brake_for_limit
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.types import PLAN_STEP, PLAN_TIMES, Crossing, TrafficLight
from tests.synthetic_scenes import LANE_W, LIMIT, scene, vehicle

S = load_prompts(REPO_ROOT / "prompts" / "compact-route.yaml")


def _replace(sc, **kw):
    return dataclasses.replace(sc, **kw)


def _arc_scene(radius=40.0):
    """A left-curving lane starting at the ego (no neighbour lane)."""
    th = np.linspace(0.0, np.pi, 400)
    pts = np.stack([radius * np.sin(th), radius - radius * np.cos(th)], axis=1)
    base = scene(left=False)
    path = dataclasses.replace(base.paths[0], points=pts, s=geometry.arc_length(pts), speed_limit=np.full(400, 13.89),
                               width=np.full(400, LANE_W))
    return _replace(base, paths=(path,), lane_centerline=pts)


def test_poses_along_a_curve_round_trip_through_route_steps():
    sc = _arc_scene()
    ref = reference_of(sc)
    sd = np.stack([np.cumsum(np.full(16, 4.0)), np.linspace(0.0, 1.2, 16)], axis=1)
    poses = geometry.path_frame_to_poses(sd, ref.line, ref.s, ref.s_ego, ref.d_ego)
    steps = poses_to_route(poses, ref, decimals=1)
    assert np.allclose(steps[:, 0], 4.0) and np.allclose(steps[:, 1], sd[:, 1], atol=0.051)
    back = route_to_poses(steps, ref)
    assert np.abs(back[:, :2] - poses[:, :2]).max() < 0.1
    # the heading follows the curve (a quarter turn after about 63 m on a 40 m radius)
    assert abs(float(geometry.wrap_angle(back[15, 2] - 64.0 / 40.0))) < 0.1


def test_rounding_of_progress_does_not_add_up():
    ref = reference_along(np.array([[-10.0, 0.0], [300.0, 0.0]]))
    poses = np.stack([np.arange(1, 17) * 3.33, np.zeros(16), np.zeros(16)], axis=1)
    steps = poses_to_route(poses, ref, decimals=1)
    assert abs(steps[:, 0].sum() - 16 * 3.33) < 0.051


def test_a_lane_change_is_an_offset_toward_the_left_lane():
    sc = scene()
    ref = reference_of(sc)
    steps = np.stack([np.full(16, 5.0), np.clip(np.arange(16) * 0.4, 0.0, LANE_W)], axis=1)
    poses = route_to_poses(steps, ref)
    assert np.allclose(poses[-1, :2], [80.0, LANE_W], atol=1e-6)
    assert poses[3, 2] > 0.0 and abs(poses[-1, 2]) < 1e-9  # heading into the change, straight once across


def _answer(final_words: str, offsets, step: float = 5.0) -> str:
    rows = ",".join(f"[{step:.1f},{o:.1f}]" for o in offsets)
    return f"4. Final action: {final_words}\nTrajectory:\n[{rows}]"


def test_parser_reads_a_route_answer_along_the_scene_path():
    sc = scene()
    parsed = parse_output(_answer("keep speed and go straight", [0.0] * 16), S, sc)
    assert parsed.ok and parsed.agreement == "ok"
    assert parsed.route.shape == (16, 2) and np.allclose(parsed.poses[:, 0], np.arange(1, 17) * 5.0)


@pytest.mark.parametrize("rows, why", [
    ("[30.0,0.0]" + ",[5.0,0.0]" * 15, "progress of 30.0 m"),
    ("[-2.0,0.0]" + ",[5.0,0.0]" * 15, "backwards"),
    ("[5.0,0.0]" * 1 + ",[5.0,9.0]" * 15, "offset of 9.0 m"),
    ("[5.0,0.0,0.1]" + ",[5.0,0.0,0.1]" * 15, "expected 2"),
])
def test_parser_rejects_route_steps_no_car_drives(rows, why):
    parsed = parse_output(f"Trajectory:\n[{rows}]", S, scene())
    assert not parsed.ok and why in parsed.reason


def test_the_chain_and_the_offsets_must_agree():
    left = np.linspace(0.2, LANE_W, 16)
    ok = parse_output(_answer("keep speed and change lane to the left", left), S, scene())
    assert ok.ok and ok.agreement == "ok"
    said_left = parse_output(_answer("keep speed and change lane to the left", [0.0] * 16), S, scene())
    assert said_left.ok and "changes lane to the left" in said_left.agreement
    said_straight = parse_output(_answer("keep speed and go straight", left), S, scene())
    assert "keeps its lane" in said_straight.agreement
    said_right = parse_output(_answer("keep speed and change lane to the right", left), S, scene())
    assert "to the right" in said_right.agreement
    assert lane_agreement(None, np.zeros((16, 2)), S) == "ok"


def test_labelled_lane_change_agrees_with_its_written_offsets():
    sc = scene()
    steps = np.stack([np.full(16, 5.0), np.clip(np.arange(16) * 0.4, 0.0, LANE_W)], axis=1)
    future = route_to_poses(steps, reference_of(sc))
    chain = chain_for_plan(sc, future, S)
    assert chain.final == "keep_lane_change_left"
    text = render_output(chain, future, S, scene=sc)
    assert parse_output(text, S, sc).agreement == "ok"


def test_route_output_needs_the_scene():
    with pytest.raises(ValueError, match="pass the scene"):
        render_output(None, np.zeros((16, 3)), S)


def test_limit_change_ahead_and_braking_for_it():
    lower = scene(speed=13.0, limit=lambda xs: np.where(xs < 40.0, 13.89, 8.33))
    change = limit_change_ahead(lower, S.rules)
    assert change is not None and change.limit == pytest.approx(8.33) and 30.0 < change.distance < 40.0
    assert must_brake_for_limit(lower, S.rules)  # 13 -> 8.3 m/s at 1 m/s^2 takes 50 m: brake now
    farther = scene(speed=13.0, limit=lambda xs: np.where(xs < 60.0, 13.89, 8.33))
    assert not must_brake_for_limit(farther, S.rules)
    closer = scene(speed=13.0, limit=lambda xs: np.where(xs < 20.0, 13.89, 8.33))
    assert must_brake_for_limit(closer, S.rules)
    assert label_chain(closer, [], np.zeros((16, 3)), S).speed_limit == "lower_ahead"
    assert limit_change_ahead(scene(), S.rules) is None
    assert "Next limit: none within 80 m" in render_input(scene(), [], S)
    assert "Next limit: 8.3 m/s in" in render_input(closer, [], S)


def test_signal_timing_is_in_the_prompt_and_the_chain():
    sc = _replace(scene(), traffic_light=TrafficLight("tl", 0, "red", 20.0, switch_in=2.0, next_state="green"))
    assert "Traffic light: red, stop line 20.0 m ahead, green in 2.0 s" in render_input(sc, [], S)
    assert label_chain(sc, [], np.zeros((16, 3)), S).light == "red_ending"
    long_red = _replace(sc, traffic_light=TrafficLight("tl", 0, "red", 20.0, switch_in=40.0, next_state="green"))
    assert label_chain(long_red, [], np.zeros((16, 3)), S).light == "red"
    ending = _replace(sc, traffic_light=TrafficLight("tl", 0, "green", 20.0, switch_in=1.0, next_state="yellow"))
    assert label_chain(ending, [], np.zeros((16, 3)), S).light == "green_ending"
    unknown = _replace(sc, traffic_light=TrafficLight("tl", 0, "green", 20.0))
    assert "green in 60.0 s" in render_input(unknown, [], S)  # no switch known: the cap


def _with_crossing(sc, at=30.0):
    line = np.array([[at, -6.0], [at, 6.0]])
    path = dataclasses.replace(sc.paths[0], crossings=(Crossing(at + 50.0, 4.0, line),))  # path s starts 50 m back
    return _replace(sc, paths=(path,) + sc.paths[1:])


def test_pedestrians_at_a_crossing_ahead_are_counted():
    walker = vehicle("p", 30.5, 2.0, length=0.5, width=0.5, category="pedestrian")
    away = vehicle("q", 40.0, 9.0, length=0.5, width=0.5, category="pedestrian")
    sc = _with_crossing(scene(agents=[walker, away]), at=30.0)
    crossing = crossing_ahead(sc, S.rules)
    assert crossing.pedestrians == 1 and crossing.distance == pytest.approx(30.0 + 50.0 - 2.0 - 50.0 - 2.5)
    assert "Crossing: 25.5 m ahead, 1 pedestrians at it" in render_input(sc, select_objects(sc, S), S)
    assert crossing_ahead(_with_crossing(scene(agents=[away]), at=30.0), S.rules).pedestrians == 0
    assert crossing_ahead(scene(), S.rules) is None
    assert crossing_ahead(_with_crossing(scene(), at=-20.0), S.rules) is None  # passed


def test_cyclists_in_or_beside_the_lane_not_far_ones():
    beside = vehicle("b", 12.0, -2.4, vx=5.0, length=1.8, width=0.7, category="bicycle")
    in_lane = vehicle("c", -8.0, 0.3, vx=5.0, length=1.8, width=0.7, category="bicycle")
    far = vehicle("d", 15.0, -8.0, vx=5.0, length=1.8, width=0.7, category="bicycle")
    sc = scene(agents=[beside, in_lane, far])
    objects = select_objects(sc, S)
    near = cyclists_beside(sc, objects, S.rules)
    assert [c.object.agent.id for c in near] == ["c", "b"]
    assert near[0].along == pytest.approx(-8.0) and near[1].offset == pytest.approx(-2.4)
    line = [ln for ln in render_input(sc, objects, S).splitlines() if ln.startswith("Cyclists:")][0]
    assert line.startswith("Cyclists: bicycle") and "-8.0 m ahead 0.3 m left" in line
    assert "Cyclists: none" in render_input(scene(agents=[far]), select_objects(scene(agents=[far]), S), S)


def test_lane_line_says_width_offset_neighbours_and_dead_end():
    sc = scene(dead_end=True)
    facts = lane_facts(sc, S.rules)
    assert facts.width == LANE_W and facts.left == 1 and facts.right == 0 and facts.offset == 0.0
    assert facts.length == S.rules.limit_range  # 117.5 m to the dead end: beyond the range
    short = dataclasses.replace(sc.paths[0], points=sc.paths[0].points[:46], s=sc.paths[0].s[:46])  # ends at x = 40
    assert lane_facts(_replace(sc, paths=(short,)), S.rules).length == pytest.approx(40.0 - 2.5)
    assert "Lane: width 3.2 m, ego 0.0 m left, lanes left 0 right 0" in render_input(scene(left=False), [], S)
    assert "Lane boundaries" not in render_input(scene(), [], S)  # the empty template leaves its line out


def test_constrained_decoding_writes_sixteen_route_steps(tiny_compact_model):
    """An untrained model's trajectory in the route format always parses: 16 [progress, offset] in range."""
    torch = pytest.importorskip("torch")
    from agent.llm.constrained import ConstrainedDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    decoder = ConstrainedDecoder(lm, S, max_chain_tokens=50)
    assert sum(kind != "token" for kind, _ in decoder.grammar.slots()) == 32
    decoder.grammar.marker = lm.tokenizer(" speed", add_special_tokens=False)["input_ids"]  # reached at once
    bias = torch.zeros(len(lm.tokenizer))
    bias[decoder.grammar.marker[0]] = 1e4
    original = decoder._step
    decoder._step = lambda state: original(state) + bias
    gen = decoder.generate(S.prompt(S.instruction(), render_input(scene(), [], S)))
    parsed = parse_output(gen.text.replace(" speed", S.output["trajectory"], 1), S, scene())
    assert gen.finish == "stop" and parsed.ok, parsed.reason
    assert (parsed.route[:, 0] >= 0).all() and (np.abs(parsed.route[:, 1]) <= S.rules.max_offset).all()


def test_the_shield_knows_a_chain_that_disagrees_with_its_offsets(tiny_compact_model):
    pytest.importorskip("torch")
    from agent.llm.generate import Generation
    from agent.planners.llm import LLMPlanner

    class Answer:
        def __init__(self, text):
            self.text = text

        def generate(self, prompt, draft=""):
            return Generation(self.text, 100, 50, 0.01, "stop")

    planner = LLMPlanner(tiny_compact_model, prompts=S.path, mode="shield")
    sc = scene(speed=10.0)
    planner.decoder = Answer(_answer("keep speed and change lane to the left", [0.0] * 16))
    plan = planner.plan(sc)
    assert plan.meta["driven"] == "rule" and plan.meta["llm_reason"].startswith("chain disagrees with trajectory")
    planner.decoder = Answer(_answer("keep speed and go straight", [0.0] * 16))
    plan = planner.plan(sc)
    assert plan.meta["driven"] == "llm" and np.allclose(plan.poses[:, 0], np.arange(1, 17) * 5.0)


def test_the_rule_planner_drives_by_the_limits_the_chain_labels_with():
    from agent.planners.rule import RulePlanner

    config = RulePlanner(prompts=S).config
    assert config.speed_limit_fraction == S.rules.speed_limit_fraction == 0.98
    assert config.limit_decel == S.rules.limit_decel


def _written(progress: np.ndarray) -> np.ndarray:
    """Cumulative progress at PLAN_TIMES as the labeller writes it: 0.1 m steps, rounding fed back."""
    steps = poses_to_route(np.stack([progress, np.zeros_like(progress), np.zeros_like(progress)], axis=1),
                           reference_along(STRAIGHT), decimals=1)
    return steps


STRAIGHT = np.array([[-10.0, 0.0], [400.0, 0.0]])


def test_smoothing_takes_the_rounding_sawtooth_out_of_a_cruise():
    steps = _written(27.73 * PLAN_TIMES)
    assert np.ptp(steps[:, 0]) == pytest.approx(0.1)  # the written steps alternate 13.8 / 13.9 m
    smooth = smooth_steps(steps, reference_along(STRAIGHT), 27.73)
    assert np.ptp(smooth[1:, 0]) < 0.06  # nearly constant speed
    assert np.abs(np.cumsum(smooth[:, 0]) - 27.73 * PLAN_TIMES).max() < 0.06


def test_smoothing_keeps_a_stop_and_never_goes_backwards():
    stop = np.where(PLAN_TIMES < 3.5, 14 * PLAN_TIMES - 2 * PLAN_TIMES ** 2, 24.5)
    smooth = smooth_steps(_written(stop), reference_along(STRAIGHT), 14.0, -4.0)  # already braking
    assert (smooth[:, 0] >= 0).all()
    assert np.abs(np.cumsum(smooth[:, 0]) - stop).max() < 0.25
    assert np.cumsum(smooth[:, 0])[-1] == pytest.approx(24.5, abs=0.1)


def test_smoothing_moves_sideways_only_while_moving_on():
    steps = np.zeros((16, 2))
    steps[:, 1] = 0.5  # standing still, the answer wants the lane centre 0.5 m to the left
    assert np.allclose(smooth_steps(steps, reference_along(STRAIGHT), 0.0), 0.0)
    steps[:, 0] = 4.0  # moving at 8 m/s: it gets there
    smooth = smooth_steps(steps, reference_along(STRAIGHT), 8.0)
    assert smooth[0, 1] <= 0.25 * 4.0 + 1e-9 and smooth[-1, 1] == pytest.approx(0.5, abs=0.02)


def _speeds(progress: np.ndarray) -> np.ndarray:
    return np.diff(np.concatenate([[0.0], progress])) / PLAN_STEP


def test_a_drivable_profile_is_kept():
    stop = np.where(PLAN_TIMES < 3.5, 14 * PLAN_TIMES - 2 * PLAN_TIMES ** 2, 24.5)
    assert np.abs(feasible_progress(stop, 14.0, -4.0) - stop).max() < 0.25
    assert np.abs(feasible_progress(10.0 * PLAN_TIMES, 10.0) - 10.0 * PLAN_TIMES).max() < 1e-6


@pytest.mark.parametrize("written, speed", [(30.0 * PLAN_TIMES, 10.0),  # 10 to 30 m/s in half a second
                                            (np.zeros(16), 10.0),  # from 10 m/s to a standstill at once
                                            (np.where(PLAN_TIMES < 4, 2.0, 40.0) * PLAN_TIMES, 5.0)])
def test_a_profile_no_car_drives_becomes_one_within_the_acceleration_range(written, speed):
    drivable = feasible_progress(written, speed)
    accel = np.diff(np.concatenate([[speed], _speeds(drivable)])) / PLAN_STEP
    assert (accel <= ACCEL_RANGE[1] + 0.05).all() and (accel >= ACCEL_RANGE[0] - 0.05).all()
    assert (np.diff(drivable) >= 0).all() and drivable[0] >= 0
    assert np.abs(drivable - written).max() > 1.0  # the written one was not drivable


def test_the_parser_drives_route_steps_from_the_ego_speed():
    parsed = parse_output(_answer("keep speed and go straight", [0.0] * 16, step=10.0), S, scene(speed=10.0))
    assert parsed.ok
    speeds = np.hypot(*np.diff(np.vstack([[0.0, 0.0], parsed.poses[:, :2]]), axis=0).T) / PLAN_STEP
    assert speeds[0] == pytest.approx(10.0 + 0.25 * ACCEL_RANGE[1], abs=0.3)  # not 20 m/s at once


def _turn(radius: float) -> np.ndarray:
    """30 m straight ahead, a quarter circle to the left, then straight on."""
    arc = np.linspace(0.0, np.pi / 2, 40)
    circle = np.stack([30.0 + radius * np.sin(arc), radius * (1 - np.cos(arc))], axis=1)
    return np.vstack([[[0.0, 0.0]], circle, [[30.0 + radius, radius + 50.0]]])


def test_a_curve_caps_the_speed_and_the_car_slows_before_it():
    ref = reference_along(_turn(10.0))
    written = np.tile([[7.0, 0.0]], (16, 1))  # 14 m/s into a 10 m radius: 19.6 m/s^2 sideways
    progress = np.cumsum(smooth_steps(written, ref, 14.0)[:, 0])
    speeds = _speeds(progress)
    in_curve = (progress > 32.0) & (progress < 30.0 + 10.0 * np.pi / 2 - 2.0)
    assert in_curve.any()
    assert (speeds[in_curve] ** 2 / 10.0 <= LATERAL_ACCEL * 1.3).all()
    assert speeds[2] < 12.0  # braking has begun before the curve
    assert (curve_speed_caps(reference_along(STRAIGHT), 14.0 * PLAN_TIMES) > 100.0).all()  # a straight caps nothing


def test_a_lower_limit_ahead_caps_the_speed_and_the_car_slows_before_it():
    ref = reference_along(STRAIGHT)  # the ego is 10 m from the line's start
    limits = (np.array([0.0, 50.0]), np.array([20.0, 10.0]))  # 20 m/s, then 10 m/s from 40 m ahead of the ego on
    written = np.tile([[7.0, 0.0]], (16, 1))  # 14 m/s throughout
    progress = np.cumsum(smooth_steps(written, ref, 14.0, limits=limits)[:, 0])
    speeds = _speeds(progress)
    past = progress > 40.0  # steps that end past the change
    assert past.any()
    assert (speeds[past] <= 10.0 - LIMIT_MARGIN + 0.05).all()
    assert speeds[~past].min() < 12.0  # braking has begun before the change


def test_a_plan_within_the_limit_is_left_as_it_is():
    ref = reference_along(STRAIGHT)
    written = np.tile([[7.0, 0.0]], (16, 1))
    free = smooth_steps(written, ref, 14.0)
    assert np.allclose(smooth_steps(written, ref, 14.0, limits=(np.zeros(1), np.array([20.0]))), free)
    assert np.allclose(smooth_steps(written, ref, 14.0, limits=(np.zeros(1), np.array([np.nan]))), free)


def test_the_parser_keeps_route_steps_within_the_lane_limit():
    sc = scene(speed=12.0)
    assert limits_of(sc) is not None
    parsed = parse_output(_answer("accelerate and go straight", [0.0] * 16, step=10.0), S, sc)  # 20 m/s written
    assert parsed.ok
    speeds = np.hypot(*np.diff(np.vstack([[0.0, 0.0], parsed.poses[:, :2]]), axis=0).T) / PLAN_STEP
    assert speeds.max() <= LIMIT - LIMIT_MARGIN + 0.05
