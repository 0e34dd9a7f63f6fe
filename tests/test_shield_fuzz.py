"""Whatever the model writes, the shielded LLM planner returns a drivable plan: nonsense is never driven.

The model is stubbed with a decoder that returns a given text; every answer below is one no car should follow, so
the rule planner's plan is driven and the reason is logged in Plan.meta["llm_reason"].
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings as hsettings, strategies as st

from agent.instruct.parse import parse_output
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.llm.generate import Generation
from agent.types import PLAN_POSES
from tests.synthetic_scenes import scene

pytest.importorskip("torch")
pytest.importorskip("transformers")

from agent.planners.llm import LLMPlanner, kinematic_violation  # noqa: E402

FUZZ = hsettings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SPEED = 13.9
SCENE = scene(speed=SPEED)
MARKER = "Trajectory:"
PROMPT_FILES = ("instructdriver.yaml", "compact.yaml")


class Answer:
    """A decoder that answers every prompt with the same text."""

    def __init__(self, text: str):
        self.text = text

    def generate(self, prompt: str, draft: str = "") -> Generation:
        return Generation(self.text, 100, 50, 0.01, "stop")


@pytest.fixture(scope="module")
def planner(tiny_compact_model):
    return LLMPlanner(tiny_compact_model, mode="shield")


@pytest.fixture(scope="module")
def valid_text(planner) -> str:
    """A complete answer in the model's format (compact: steps) that the shield drives."""
    row = json.loads((REPO_ROOT / "tests" / "fixtures" / "compact_samples.jsonl").read_text().splitlines()[0])
    text = row["output"]
    assert _plan(planner, text).meta["driven"] == "llm"
    return text


def _plan(planner, text):
    planner.decoder = Answer(text)
    return planner.plan(SCENE)


def _steps_text(steps) -> str:
    return MARKER + "\n[" + ",".join("[" + ",".join(str(v) for v in s) + "]" for s in steps) + "]"


def assert_rule_driven(planner, text: str, reason_starts: str | None = None):
    plan = _plan(planner, text)
    assert plan.poses.shape == (PLAN_POSES, 3) and np.isfinite(plan.poses).all()
    assert plan.meta["driven"] == "rule", plan.meta["llm_reason"]
    reason = plan.meta["llm_reason"]
    assert isinstance(reason, str) and reason and reason != "ok"
    if reason_starts is not None:
        assert reason.startswith(reason_starts), reason
    return plan


def test_empty_text(planner):
    assert_rule_driven(planner, "", "unparsable: no 'Trajectory:'")


@FUZZ
@given(data=st.data())
def test_truncated_output(planner, valid_text, data):
    last_pose_closed = valid_text.rindex("]]")  # the 16th pose is complete only from here on
    cut = data.draw(st.integers(0, last_pose_closed - 1), label="cut")
    assert_rule_driven(planner, valid_text[:cut], "unparsable:")


@pytest.mark.parametrize("kind", ["letters", "marker then letters", "many poses", "open brackets", "nested"])
def test_ten_megabytes_of_text(planner, valid_text, kind):
    size = 10_000_000
    text = {"letters": "a" * size,
            "marker then letters": valid_text.split(MARKER)[0] + MARKER + "x" * size,
            "many poses": MARKER + "[" + "[1.0,0.0,0.00]," * (size // 15) + "]",
            "open brackets": (MARKER + "[") * (size // 12),
            "nested": MARKER + "[" * (size // 2) + "]" * (size // 2)}[kind]
    assert len(text) >= size * 0.99
    assert_rule_driven(planner, text, "unparsable:")


BAD_NUMBERS = ["nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity", "1e308", "-1e308", "1e309", "1.0e400"]


@FUZZ
@given(bad=st.sampled_from(BAD_NUMBERS), pose=st.integers(0, PLAN_POSES - 1), value=st.integers(0, 2))
def test_nan_inf_and_huge_numbers(planner, bad, pose, value):
    steps = [["6.9", "0.0", "0.00"] for _ in range(PLAN_POSES)]
    steps[pose][value] = bad
    assert_rule_driven(planner, _steps_text(steps), "unparsable:")


@pytest.mark.parametrize("count", [1, 15, 17, 32])
def test_wrong_pose_count(planner, count):
    assert_rule_driven(planner, _steps_text([[6.9, 0.0, 0.0]] * count), f"unparsable: expected 16 poses, got {count}")
    assert_rule_driven(planner, _steps_text([[6.9, 0.0, 0.0]] * count)[:-1], "unparsable: expected 16 poses")


@pytest.mark.parametrize("name, step, reason", [
    ("30 m in 0.5 s", [30.0, 0.0, 0.0], "unparsable: jump of 30.0 m"),
    ("sideways 26 m", [0.0, 26.0, 0.0], "unparsable: jump of 26.0 m"),
    ("2 rad turn", [6.9, 0.0, 2.0], "unparsable: turn of 2.00 rad"),
    ("backwards 30 m", [-30.0, 0.0, 0.0], "unparsable: jump of 30.0 m"),
])
def test_jumps_the_parser_rejects(planner, name, step, reason):
    steps = [[6.9, 0.0, 0.0]] * PLAN_POSES
    steps = steps[:5] + [step] + steps[6:]
    assert_rule_driven(planner, _steps_text(steps), reason)


@pytest.mark.parametrize("name, steps", [
    ("0 to 40 m/s in 0.5 s", [[20.0, 0.0, 0.0]] * PLAN_POSES),
    ("full reverse", [[-6.9, 0.0, 0.0]] * PLAN_POSES),
    ("1.4 rad per step", [[6.9, 0.0, 1.4]] * PLAN_POSES),
    ("zig-zag", [[6.9, 0.0, 1.4 * (-1) ** k] for k in range(PLAN_POSES)]),
])
def test_motion_no_car_can_make_is_not_driven(planner, name, steps):
    assert_rule_driven(planner, _steps_text(steps))


@pytest.mark.parametrize("name, steps", [
    ("stop dead from 13.9 m/s", [[0.0, 0.0, 0.0]] * PLAN_POSES),
    ("out 12 m and back each step", [[12.0 * (-1) ** k, 0.0, 0.0] for k in range(PLAN_POSES)]),
])
def test_standstill_plans_from_speed_are_not_driven(planner, name, steps):
    assert_rule_driven(planner, _steps_text(steps))


marker_texts = st.builds(lambda a, b: a + MARKER + b, st.text(), st.text())


@FUZZ
@given(text=st.one_of(st.text(), marker_texts))
def test_random_unicode_text(planner, text):
    assert_rule_driven(planner, text)


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _format(values: list[float], fmt) -> str:
    groups = [values[i:i + 3] for i in range(0, len(values), 3)]
    return MARKER + "\n[" + ",".join("[" + ",".join(fmt(v) for v in g) + "]" for g in groups) + "]"


plausible = st.lists(st.tuples(st.floats(-1.0, 12.0), st.floats(-1.0, 1.0), st.floats(-0.3, 0.3)),
                     min_size=PLAN_POSES, max_size=PLAN_POSES).map(lambda steps: [v for s in steps for v in s])


@FUZZ
@given(values=st.one_of(st.lists(floats, min_size=0, max_size=60), plausible), fmt=st.sampled_from([repr, str, "{:.1f}".format,
                                                                            "{:.2e}".format]))
def test_random_floats_formatted_as_a_trajectory(planner, values, fmt):
    text = _format(values, fmt)
    plan = _plan(planner, text)
    assert plan.poses.shape == (PLAN_POSES, 3) and np.isfinite(plan.poses).all()
    assert (plan.meta["driven"] == "llm") == (plan.meta["llm_reason"] == "ok")
    event(f"driven by {plan.meta['driven']}")
    if len(values) != 3 * PLAN_POSES or not all(math.isfinite(v) for v in values):
        assert plan.meta["driven"] == "rule" and plan.meta["llm_reason"].startswith("unparsable:")
    if plan.meta["driven"] == "llm":  # only a parsed trajectory within the limits and the rules
        parsed = parse_output(text, planner.settings)
        assert parsed.ok and np.allclose(plan.poses, parsed.poses)
        assert kinematic_violation(parsed.poses, SPEED, 0.0, planner.limits) is None


@FUZZ
@given(values=st.lists(floats, min_size=3 * PLAN_POSES, max_size=3 * PLAN_POSES).filter(
    lambda v: any(not math.isfinite(x) or abs(x) > 25.0 for x in v)))
def test_random_wild_floats_are_never_driven(planner, values):
    assert_rule_driven(planner, _format(values, repr), "unparsable:")


# ---------------------------------------------------------------- the parser alone, for both prompt files
fragments = st.sampled_from([MARKER, "[", "]", "[[", "]]", ",", "1.5", "-0.0", "7.25", "nan", "-inf", "1e308",
                             "1e-400", "+3", ".5", "5.", "\n", " ", "\t", "\x00", "é", "\u202e", "🚗", "１",
                             "1. Preliminary action: go straight", "4. Final action: keep in place"])
texts = st.one_of(st.text(), marker_texts, st.lists(fragments, max_size=100).map("".join),
                  st.lists(floats, max_size=60).map(lambda v: _format(v, repr)))


@pytest.mark.parametrize("prompts", PROMPT_FILES)
@FUZZ
@given(text=texts)
def test_parse_output_never_raises_and_ok_means_sixteen_finite_poses(prompts, text):
    settings = load_prompts(REPO_ROOT / "prompts" / prompts)
    result = parse_output(text, settings)
    assert isinstance(result.reason, str) and result.reason
    assert result.ok == (result.poses is not None) == (result.reason == "ok")
    if result.ok:
        assert result.poses.shape == (PLAN_POSES, 3) and np.isfinite(result.poses).all()
        r = settings.rules
        moves = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], result.poses[:, :2]]), axis=0), axis=1)
        assert moves.max() <= r.max_step


@pytest.mark.parametrize("prompts", PROMPT_FILES)
@pytest.mark.parametrize("value", [None, b"Trajectory: [[1,0,0]]", 42, ["Trajectory:"]])
def test_parse_output_reports_a_non_string(prompts, value):
    result = parse_output(value, load_prompts(REPO_ROOT / "prompts" / prompts))
    assert not result.ok and result.poses is None and result.reason.startswith("expected text")
