"""The LLM planner's decisions: shield, raw and hybrid, on synthetic scenes with a stubbed model answer."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agent.instruct.render import render_output
from agent.llm.generate import Generation
from agent.planners.rule import RulePlanner, RulePlannerConfig
from agent.types import PLAN_TIMES
from tests.synthetic_scenes import scene, vehicle

pytest.importorskip("torch")
pytest.importorskip("transformers")

from agent.planners.llm import (  # noqa: E402
    HYBRID_MARGIN, LLMPlanner, kinematic_violation, reason_kind, stop_poses)


FIXTURE = Path(__file__).parent / "fixtures" / "leader_samples.jsonl"  # the bundled model's prompt format


class Answer:
    """A decoder that answers every prompt with the same text."""

    def __init__(self, text: str):
        self.text = text

    def generate(self, prompt: str, draft: str = "") -> Generation:
        return Generation(self.text, 100, 50, 0.01, "stop")


def straight(speed: float, lateral: float = 0.0) -> np.ndarray:
    poses = np.zeros((len(PLAN_TIMES), 3))
    poses[:, 0] = speed * PLAN_TIMES
    poses[:, 1] = np.linspace(lateral / len(PLAN_TIMES), lateral, len(PLAN_TIMES))
    return poses


@pytest.fixture
def planner(tiny_compact_model):
    def make(poses_or_text, mode="shield"):
        p = LLMPlanner(tiny_compact_model, mode=mode)
        text = poses_or_text if isinstance(poses_or_text, str) else render_output(None, poses_or_text, p.settings)
        p.decoder = Answer(text)
        return p
    return make


def test_a_good_trajectory_is_driven(planner):
    p = planner(straight(10.0))
    plan = p.plan(scene(speed=10.0))
    assert plan.meta["driven"] == "llm" and plan.meta["llm_reason"] == "ok"
    assert np.allclose(plan.poses[:, 0], 10.0 * PLAN_TIMES, atol=0.1)
    assert p.stats() == {"calls": 1, "driven_llm": 1}


def test_unparsable_output_falls_back_to_the_rule_plan(planner):
    p = planner("1. Preliminary action: go straight\nTrajectory:\n[[1.0,0.0")
    sc = scene(speed=10.0)
    plan = p.plan(sc)
    assert plan.meta["driven"] == "rule" and plan.meta["llm_reason"].startswith("unparsable: expected 16 poses")
    assert np.allclose(plan.poses, RulePlanner(prompts=p.settings).plan(sc).poses)
    assert p.stats()["rejected_unparsable"] == 1


@pytest.mark.parametrize("case, reason", [
    ("collision", "predicted at-fault collision"),
    ("offroad", "leaves the drivable area"),
    ("red", "crosses a red stop line"),
    ("kinematics", "acceleration"),
])
def test_the_shield_replaces_an_unsafe_trajectory(planner, case, reason):
    sc = {"collision": scene(speed=10.0, agents=[vehicle("stopped", 25.0, 0.0)]),
          "offroad": scene(speed=10.0), "red": scene(speed=10.0, stops=[(30.0, "red")]),
          "kinematics": scene(speed=0.0)}[case]
    poses = straight(25.0 if case == "kinematics" else 10.0, lateral=12.0 if case == "offroad" else 0.0)
    p = planner(poses)
    plan = p.plan(sc)
    assert plan.meta["driven"] == "rule"
    assert plan.meta["llm_reason"].startswith(reason), plan.meta["llm_reason"]
    assert p.stats()["rejected_" + reason_kind(reason)] == 1  # counted by kind, not by value
    raw = planner(poses, mode="raw").plan(sc)
    assert raw.meta["driven"] == "llm" and np.allclose(raw.poses, plan.poses) is False


def test_raw_mode_brakes_on_an_unparsable_answer(planner):
    plan = planner("nonsense", mode="raw").plan(scene(speed=10.0))
    assert plan.meta["driven"] == "llm"
    assert np.allclose(plan.poses, stop_poses(10.0))
    assert plan.poses[-1, 0] == pytest.approx(10.0 ** 2 / (2 * 3.0))


def test_hybrid_drives_the_llm_unless_the_rule_plan_is_clearly_better(planner):
    slow_rule = RulePlanner(RulePlannerConfig(speed_fractions=(0.2,)))
    fast = planner(straight(13.0), mode="hybrid")
    fast.rule = slow_rule
    assert fast.plan(scene(speed=13.0)).meta["driven"] == "llm"  # more progress, nothing broken
    near = planner(straight(12.5), mode="hybrid").plan(scene(speed=13.0)).meta
    assert near["rule_score"] - HYBRID_MARGIN <= near["llm_score"] < near["rule_score"]
    assert near["driven"] == "llm"  # a little less progress: still the model's plan
    crawl = planner(straight(1.0), mode="hybrid").plan(scene(speed=10.0)).meta
    assert crawl["llm_score"] < crawl["rule_score"] - HYBRID_MARGIN
    assert crawl["driven"] == "rule"  # a legal but poor trajectory loses


def test_kinematic_limits():
    assert kinematic_violation(straight(10.0), 10.0, 0.0) is None
    assert kinematic_violation(stop_poses(10.0), 10.0, 0.0) is None
    assert kinematic_violation(straight(30.0), 0.0, 0.0).startswith("acceleration")
    turn = straight(10.0)
    turn[:, 2] = 2.0 * PLAN_TIMES  # 2 rad/s
    assert "yaw rate" in kinematic_violation(turn, 10.0, 0.0) or "lateral" in kinematic_violation(turn, 10.0, 0.0)


def test_the_bundled_model_answers_with_a_chain_and_a_trajectory():
    """On a real frame (a fixture sample of the expert dataset) the model writes the chain, then 16 steps."""
    from agent.instruct.parse import parse_output
    from agent.planners.llm import DEFAULT_MODEL

    p = LLMPlanner(DEFAULT_MODEL)
    row = json.loads(FIXTURE.read_text().splitlines()[0])
    gen = p.decoder.generate(p.settings.prompt(row["instruction"], row["input"]))
    assert gen.finish == "stop" and gen.prompt_tokens > 100
    got, expert = parse_output(gen.text, p.settings), parse_output(row["output"], p.settings)
    assert got.ok and got.chain.preliminary == "straight" and got.chain.light == "unknown"
    assert np.abs(got.poses[:, :2] - expert.poses[:, :2]).max() < 5.0  # cruising at 13.9 m/s, as the expert


def test_the_bundled_model_stays_stopped_at_a_red_light():
    """The first frame of a scenario that starts with the ego stopped 1 m before a red stop line (grid,
    west_left_north): the model's trajectory stays there (models that drove off here scored 0 in the scenario)."""
    from agent.instruct.parse import parse_output
    from agent.planners.llm import DEFAULT_MODEL

    p = LLMPlanner(DEFAULT_MODEL)
    row = json.loads((FIXTURE.parent / "red_standstill_sample.jsonl").read_text())
    got = parse_output(p.decoder.generate(p.settings.prompt(row["instruction"], row["input"])).text, p.settings)
    assert got.ok and got.chain.light == "red"
    assert np.abs(got.poses[:, :2]).max() < 0.5


def test_the_bundled_cautious_adapter_reads_its_instruction():
    """The LoRA adapter for "speed limit (70%)" loads onto the bundled model with its own prompts and tokenizer."""
    from agent.instruct.parse import parse_output
    from agent.planners.llm import DEFAULT_MODEL

    p = LLMPlanner(DEFAULT_MODEL, DEFAULT_MODEL.parent / "sumo-drive-compact-cautious")
    assert p.settings.rules.speed_limit_fraction == 0.7 and "speed limit (70%)" in p.instruction
    tok = p.lm.tokenizer
    assert tok.unk_token_id not in tok(p.instruction)["input_ids"]
    row = json.loads(FIXTURE.read_text().splitlines()[0])
    got = parse_output(p.decoder.generate(p.settings.prompt(p.instruction, row["input"])).text, p.settings)
    assert got.ok and got.chain is not None
