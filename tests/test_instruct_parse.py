"""Rendering and parsing: fixed precision, render -> parse round trips (hypothesis), garbage never crashes."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from agent.instruct.chain import Chain, CollisionNote
from agent.instruct.objects import select_objects
from agent.instruct.parse import parse_output
from agent.instruct.render import fmt, render_input, render_output, render_trajectory
from agent.instruct.settings import DIRECTIONS, FINAL_ACTIONS, load_prompts
from agent.types import PLAN_POSES, TrafficLight
from tests.synthetic_scenes import scene, vehicle

S = load_prompts()
V = S.vocabulary
POSES = np.stack([np.arange(1, 17) * 5.0, np.zeros(16), np.zeros(16)], axis=1)


def test_fmt_fixed_precision_no_negative_zero_no_exponent():
    assert fmt(1.25, 1) == "1.2" and fmt(-0.004, 2) == "0.00" and fmt(-0.0, 1) == "0.0"
    assert fmt(1e-7, 2) == "0.00" and fmt(123456.0, 1) == "123456.0" and fmt(float("nan"), 1) == "0.0"
    assert fmt(np.float64(-2.346), 2) == "-2.35" and fmt(7, 1) == "7.0"


def test_render_input_lines():
    sc = scene(speed=12.0, agents=[vehicle("a", 20.0, 0.0, vx=5.0), vehicle("far", 80.0, 0.0)])
    sc = sc.__class__(**{**{f: getattr(sc, f) for f in sc.__dataclass_fields__},
                         "traffic_light": TrafficLight("tl", 0, "red", 35.04)})
    text = render_input(sc, select_objects(sc, S), S)
    lines = text.splitlines()
    assert lines[0] == "Ego: box [[2.5,0.9],[-2.5,0.9],[-2.5,-0.9],[2.5,-0.9]], pose [0.0,0.0,0.00], " \
                       "velocity [12.0,0.0], acceleration 0.0"
    assert lines[1] == "Ego history poses: [[-24.0,0.0,0.00],[-18.0,0.0,0.00],[-12.0,0.0,0.00],[-6.0,0.0,0.00]]"
    assert "Traffic light: red, stop line 35.0 m ahead" in lines
    assert "Speed limit: 13.9 m/s" in lines
    assert lines[-2] == "Objects (1 nearest within 40 m):"
    assert lines[-1] == "- vehicle 1: box [[22.2,0.9],[17.8,0.9],[17.8,-0.9],[22.2,-0.9]], pose [20.0,0.0,0.00], " \
                        "velocity [5.0,0.0], in 1 s [25.0,0.0]"
    assert "np.float64" not in text


def test_render_input_without_objects_or_light():
    text = render_input(scene(), [], S)
    assert "Objects: none within 40 m" in text and "Traffic light: none within 100 m" in text


def test_parse_ok_and_each_reason():
    good = render_output(None, POSES, S)
    r = parse_output(good, S)
    assert r.ok and r.reason == "ok" and np.array_equal(r.poses, POSES) and r.chain is None
    assert parse_output("no trajectory here", S).reason == "no 'Trajectory:' in the output"
    assert parse_output("Trajectory:\n[[1.0,0.0,0.0]]", S).reason == f"expected {PLAN_POSES} poses, got 1"
    bad = good.replace("[10.00,", "[abc,", 1)
    assert parse_output(bad, S).reason == "non-number 'abc' in pose 2"
    assert parse_output(good.replace("[10.00,", "[nan,", 1), S).reason == "NaN or infinite value in pose 2"
    assert parse_output(good.replace("[10.00,", "[1e999,", 1), S).reason.startswith("NaN or infinite")
    assert parse_output(good.replace("[10.00,", "[__import__('os'),", 1), S).reason.startswith("non-number")
    assert parse_output(good.replace("[10.00,0.00,0.00]", "[10.00,0.00]", 1), S).reason.startswith("pose 2 has 2")
    jump = parse_output(good.replace("[10.00,", "[60.00,", 1), S)
    assert not jump.ok and jump.reason.startswith("jump of 55.0 m into pose 2")
    spin = parse_output(good.replace("[10.00,0.00,0.00]", "[10.00,0.00,3.00]", 1), S)
    assert spin.reason.startswith("turn of 3.00 rad into pose 2")
    assert parse_output(None, S).reason == "expected text, got NoneType"


def test_last_trajectory_marker_wins():
    text = "Trajectory: [[oops]]\n" + render_output(None, POSES, S)
    assert parse_output(text, S).ok


# ---------------------------------------------------------------- property tests
@st.composite
def trajectories(draw):
    """16 poses a car can drive: steps under 20 m, heading changes under 1 rad per 0.5 s."""
    steps = draw(st.lists(st.floats(0.0, 20.0), min_size=PLAN_POSES, max_size=PLAN_POSES))
    turns = draw(st.lists(st.floats(-1.0, 1.0), min_size=PLAN_POSES, max_size=PLAN_POSES))
    yaw = np.cumsum(turns)
    xy = np.cumsum(np.stack([np.cos(yaw), np.sin(yaw)], axis=1) * np.array(steps)[:, None], axis=0)
    poses = np.concatenate([xy, np.angle(np.exp(1j * yaw))[:, None]], axis=1)
    p = S.precision
    nds = (p.trajectory_position, p.trajectory_position, p.trajectory_yaw)
    return np.array([[float(f"{v:.{nd}f}") for v, nd in zip(row, nds)] for row in poses])  # at the precision


notes = st.builds(CollisionNote, index=st.integers(1, 99), category=st.sampled_from(sorted(V["category"])),
                  where=st.sampled_from(V["where"]), distance=st.floats(0.0, 2.99).map(lambda d: round(d, 1) + 0.0),
                  level=st.sampled_from(sorted(V["level"])))
chains = st.builds(Chain, preliminary=st.sampled_from(sorted(V["preliminary"])),
                   collisions=st.lists(notes, max_size=8).map(tuple), light=st.sampled_from(sorted(V["light"])),
                   speed_limit=st.sampled_from(sorted(V["speed_limit"])), lane=st.sampled_from(sorted(V["lane"])),
                   final=st.sampled_from(FINAL_ACTIONS))
step_sets = st.sets(st.integers(1, 4)).map(lambda s: tuple(sorted(s)))


@hsettings(max_examples=200, deadline=None)
@given(chains, trajectories(), step_sets)
def test_render_parse_round_trip(chain, poses, steps):
    result = parse_output(render_output(chain, poses, S, steps), S)
    assert result.ok, result.reason
    assert np.array_equal(result.poses, poses)
    expected = Chain(preliminary=chain.preliminary if 1 in steps else None,
                     collisions=chain.collisions if 2 in steps else None,
                     light=chain.light if 3 in steps else None, speed_limit=chain.speed_limit if 3 in steps else None,
                     lane=chain.lane if 3 in steps else None, final=chain.final if 4 in steps else None)
    assert result.chain == (expected if steps else None)


def test_trajectory_text_is_what_render_writes():
    assert render_trajectory(POSES[:2], S) == "[[5.00,0.00,0.00],[10.00,0.00,0.00]]"


fragments = st.sampled_from(["Trajectory:", "[", "]", "[[", "]]", ",", "1.5", "-0.0", "nan", "inf", "1e308", "e5",
                             "\n", " ", "2. Collision considerations: ", "vehicle 1 at front, 1.0 m (caution)", ";",
                             "4. Final action: ", "keep in place", "(", "{", "\x00", "é", "１"])


@hsettings(max_examples=300, deadline=None)
@given(st.one_of(st.text(), st.lists(fragments, max_size=80).map("".join)))
def test_garbage_never_raises(text):
    result = parse_output(text, S)
    assert isinstance(result.reason, str) and result.ok == (result.poses is not None)
    if result.ok:
        assert result.poses.shape == (PLAN_POSES, 3) and np.isfinite(result.poses).all()


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_every_final_action_has_distinct_words(direction):
    phrases = [S.final_phrase(a) for a in FINAL_ACTIONS]
    assert len(set(phrases)) == len(FINAL_ACTIONS)
    assert any(V["direction"][direction] in p for p in phrases)
