"""The chain's speed target: labelled from the future, read back, checked against the steps, held by the decoders."""
from __future__ import annotations

import numpy as np
import pytest

from agent.instruct.chain import chain_for_plan
from agent.instruct.parse import parse_output
from agent.instruct.render import render_input, render_output
from agent.instruct.route_frame import reference_of, route_to_poses
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.instruct.speed_target import progress_window, speed_agreement, target_index
from agent.types import PLAN_STEP, PLAN_TIMES
from tests.synthetic_scenes import scene

S = load_prompts(REPO_ROOT / "prompts" / "compact-route-target.yaml")
ROUTE = load_prompts(REPO_ROOT / "prompts" / "compact-route.yaml")
CHAIN = "4. Final action: decelerate and go straight\nSpeed in 3 s: 2.0 m/s\n"


def _braking(speed: float = 10.0, decel: float = 2.0) -> np.ndarray:
    """Route steps of a car braking from `speed` at `decel` down to a stop, in its lane."""
    t = np.concatenate([[0.0], PLAN_TIMES])
    s = np.where(t < speed / decel, speed * t - 0.5 * decel * t * t, speed ** 2 / (2 * decel))
    return np.stack([np.diff(s), np.zeros(len(PLAN_TIMES))], axis=1)


def _answer(chain: str, progress) -> str:
    rows = ",".join(f"[{p:.1f},0.0]" for p in progress)
    return f"{chain}Trajectory:\n[{rows}]"


def test_the_target_is_the_speed_over_the_step_that_ends_at_the_horizon():
    sc = scene(speed=10.0)
    future = route_to_poses(_braking(), reference_of(sc))
    chain = chain_for_plan(sc, future, S)
    assert target_index(S) == 5 and chain.final == "decelerate_straight"
    assert chain.target_speed == pytest.approx(10.0 - 2.0 * 2.75)  # the mean speed over 2.5-3 s
    text = render_output(chain, future, S, scene=sc)
    assert "\nSpeed in 3 s: 4.5 m/s\nTrajectory:" in text
    parsed = parse_output(text, S, sc)
    assert parsed.chain == chain and parsed.agreement == "ok"


def test_prompts_without_a_target_line_write_none():
    sc = scene(speed=10.0)
    chain = chain_for_plan(sc, route_to_poses(_braking(), reference_of(sc)), ROUTE)
    assert chain.target_speed is None
    assert "Speed in 3 s" not in render_output(chain, np.zeros((16, 3)), ROUTE, scene=sc)


def test_a_trajectory_that_ignores_the_target_disagrees_with_its_chain():
    cruise = parse_output(_answer(CHAIN, [5.0] * 16), S, scene())
    assert cruise.ok and "reaches 2 m/s but step 2 moves 5.0 m" in cruise.agreement
    braking = parse_output(_answer(CHAIN, [4.8, 4.2, 3.6, 2.8, 1.9, 1.0] + [1.0] * 10), S, scene())
    assert braking.agreement == "ok"
    overshoot = parse_output(_answer(CHAIN, [4.8, 4.2, 3.6, 2.8, 1.9, 0.6] + [1.0] * 10), S, scene())
    assert "step 6 moves 0.6 m" in overshoot.agreement
    still = "4. Final action: keep in place\nSpeed in 3 s: 0.0 m/s\n"
    assert parse_output(_answer(still, [0.0] * 16), S, scene()).agreement == "ok"
    assert "keeps in place but step 9" in parse_output(_answer(still, [0.0] * 8 + [0.5] * 8), S, scene()).agreement


def test_the_windows_follow_the_ramp_from_the_ego_speed_to_the_target():
    tol, width, dt = S.rules.target_tolerance, S.rules.ramp_tolerance, PLAN_STEP
    assert progress_window("decelerate_straight", 2.0, 10.0, 5, S) == pytest.approx((1.0 - tol, 1.0 + tol))
    ramp = dt * (10.0 + (2.0 - 10.0) * 2.5 / 5.5)  # the middle of step 3, on the way from 10 to 2 m/s at 2.75 s
    assert progress_window("decelerate_straight", 2.0, 10.0, 2, S) == pytest.approx((ramp - width, ramp + width))
    assert progress_window("decelerate_straight", 2.0, 10.0, 9, S) is None  # after the target's step: the model's
    assert progress_window("decelerate_straight", 2.0, None, 2, S) is None  # no speed known: no bound
    assert progress_window("keep_straight", None, 10.0, 5, S) is None  # no target read: no bound
    still = S.rules.keep_in_place_speed * dt
    assert progress_window("keep_in_place", None, 0.0, 0, S) == pytest.approx((0.0, still))
    assert progress_window("keep_in_place", None, 2.0, 0, S)[1] > 0.9  # rolling to a stop
    assert progress_window("keep_in_place", None, 2.0, 12, S) == pytest.approx((0.0, still))
    assert speed_agreement(None, None, 10.0, np.full(16, 9.0), S) == "ok"


def test_expert_plans_keep_to_the_windows_of_their_own_labels():
    """The 30 hand-checked expert frames across the bundled networks (lane changes, turns, stops): SUMO's driver
    mostly drives within the windows its own chain sets, which the decoders hold the model to (23 of 30 do; the
    others brake later than the ramp or change speed within a lane change)."""
    from tests.test_instruct_fixture import FIXTURE, frame_scene

    agree = 0
    for frame in FIXTURE["frames"]:
        sc, future = frame_scene(frame), np.array(frame["future"])
        chain = chain_for_plan(sc, future, S)
        agree += parse_output(render_output(chain, future, S, scene=sc), S, sc).agreement == "ok"
    assert agree >= 20, agree


def _forced_chain_rules(grammar, eos: int, chain_ids: list[int]):
    """ChainThenPoses whose chain is the given tokens (an untrained model writes no chain of its own)."""
    from agent.llm.answers import CHAIN, FORCED, ChainThenPoses

    class ForcedChain(ChainThenPoses):
        def expect(self, state, out=(), context=None):
            if state == CHAIN and len(out) < len(chain_ids):
                return FORCED, chain_ids[len(out)]
            return super().expect(state, out, context)

    return ForcedChain(grammar, eos, max_chain_tokens=len(chain_ids) + 1)


def test_both_decoders_hold_the_chains_target_and_agree_token_for_token(tiny_compact_model):
    pytest.importorskip("torch")
    from agent.llm.constrained import ConstrainedDecoder, PoseGrammar
    from agent.llm.lean_decoder import LeanDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    chain_ids = lm.tokenizer(CHAIN + S.output["trajectory"], add_special_tokens=False)["input_ids"]
    assert lm.tokenizer.decode(chain_ids) == CHAIN + "Trajectory:"  # every piece is a token
    prompt = S.prompt(S.instruction(), render_input(scene(speed=10.0), [], S))

    reference = ConstrainedDecoder(lm, S, max_chain_tokens=len(chain_ids) + 1)
    forced = iter(chain_ids)
    original = reference._step

    def step(state):
        scores = original(state)
        token = next(forced, None)
        if token is not None:
            scores[token] = 1e9
        return scores

    reference._step = step
    answer = reference.generate(prompt)
    parsed = parse_output(answer.text, S, scene())
    assert answer.finish == "stop" and parsed.ok and parsed.chain.target_speed == 2.0
    assert _keeps_to_target(parsed), parsed.route[:, 0]
    assert abs(parsed.route[5, 0] - 2.0 * PLAN_STEP) <= S.rules.target_tolerance + 1e-9

    grammar = PoseGrammar(lm.tokenizer, S)
    lean = LeanDecoder(lm, _forced_chain_rules(grammar, lm.tokenizer.eos_token_id, chain_ids))
    assert lean.generate(prompt).text == answer.text
    unconstrained = PoseGrammar(lm.tokenizer, S)
    unconstrained.targets = False  # the same model, its numbers unbounded: it does not keep to the chain
    free = LeanDecoder(lm, _forced_chain_rules(unconstrained, lm.tokenizer.eos_token_id, chain_ids))
    assert not _keeps_to_target(parse_output(free.generate(prompt).text, S, scene()))


def _keeps_to_target(parsed) -> bool:
    return speed_agreement(parsed.chain.final, parsed.chain.target_speed, 10.0, parsed.route[:, 0], S) == "ok"
