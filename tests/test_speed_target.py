"""The chain's speed target: labelled from the future, read back, checked against the steps, held by the decoders
(as is its lane decision)."""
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


def _forced_reference(lm, settings, chain_ids: list[int], hole: int | None = None):
    """ConstrainedDecoder whose chain is the given tokens, but for the one at index `hole` (its own choice)."""
    from agent.llm.constrained import ConstrainedDecoder

    reference = ConstrainedDecoder(lm, settings, max_chain_tokens=len(chain_ids) + 1)
    original, fed = reference._step, []

    def step(state):
        scores = original(state)
        k = len(fed)
        fed.append(k)
        if k < len(chain_ids) and k != hole:
            scores[chain_ids[k]] = 1e9
        return scores

    reference._step = step
    return reference


def test_both_decoders_hold_the_chains_target_and_agree_token_for_token(tiny_compact_model):
    pytest.importorskip("torch")
    from agent.llm.constrained import PoseGrammar
    from agent.llm.lean_decoder import LeanDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    chain_ids = lm.tokenizer(CHAIN + S.output["trajectory"], add_special_tokens=False)["input_ids"]
    assert lm.tokenizer.decode(chain_ids) == CHAIN + "Trajectory:"  # every piece is a token
    prompt = S.prompt(S.instruction(), render_input(scene(speed=10.0), [], S))

    answer = _forced_reference(lm, S, chain_ids).generate(prompt)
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


def test_the_median_target_is_where_the_models_probability_reaches_one_half(tiny_compact_model):
    pytest.importorskip("torch")
    import dataclasses

    import torch

    from agent.llm.constrained import PoseGrammar
    from agent.llm.model import load_model

    tok = load_model(tiny_compact_model, dtype="fp32").tokenizer
    likeliest = PoseGrammar(tok, dataclasses.replace(S, target_choice="likeliest"))
    median = PoseGrammar(tok, dataclasses.replace(S, target_choice="median"))
    ids = likeliest.allowed["target"].tolist()
    assert all(not tok.decode([i]).startswith("-") for i in ids) and tok.convert_tokens_to_ids("5.0") in ids
    probability = {"0.0": 0.4, "5.0": 0.3, "6.0": 0.3}  # stopping is the likeliest, going on more likely in all
    scores = torch.full((len(ids),), -1e9)
    for piece, p in probability.items():
        scores[ids.index(tok.convert_tokens_to_ids(piece))] = float(np.log(p))
    assert tok.decode([ids[int(likeliest.choose("target", scores))]]) == "0.0"
    assert tok.decode([ids[int(median.choose("target", scores))]]) == "5.0"
    assert median.choose("progress", scores[:len(median.allowed["progress"])]) == \
        scores[:len(median.allowed["progress"])].argmax()  # the trajectory's numbers stay the likeliest


def test_both_decoders_choose_the_median_target_alike(tiny_compact_model):
    pytest.importorskip("torch")
    import dataclasses

    from agent.llm.answers import CHAIN as FREE_CHAIN
    from agent.llm.answers import FORCED, ChainThenPoses
    from agent.llm.constrained import PoseGrammar
    from agent.llm.lean_decoder import LeanDecoder
    from agent.llm.model import load_model

    settings = dataclasses.replace(S, target_choice="median")
    lm = load_model(tiny_compact_model, dtype="fp32")
    chain_ids = lm.tokenizer(CHAIN + S.output["trajectory"], add_special_tokens=False)["input_ids"]
    hole = chain_ids.index(lm.tokenizer.convert_tokens_to_ids("2.0"))  # the target: each decoder's own choice
    prompt = S.prompt(S.instruction(), render_input(scene(speed=10.0), [], S))
    answers = {choice: _forced_reference(lm, dataclasses.replace(S, target_choice=choice), chain_ids, hole)
               .generate(prompt).text for choice in ("likeliest", "median")}
    assert answers["likeliest"] != answers["median"]  # the untrained model's distribution is flat

    grammar = PoseGrammar(lm.tokenizer, settings)

    class ForcedChainWithHole(ChainThenPoses):
        def expect(self, state, out=(), context=None):
            if state == FREE_CHAIN and len(out) < len(chain_ids) and len(out) != hole:
                return FORCED, chain_ids[len(out)]
            return super().expect(state, out, context)

    lean = LeanDecoder(lm, ForcedChainWithHole(grammar, lm.tokenizer.eos_token_id, len(chain_ids) + 1))
    assert lean.generate(prompt).text == answers["median"]
    assert parse_output(answers["median"], S, scene()).ok


def test_both_decoders_end_the_trajectory_where_the_chains_lane_decision_says(tiny_compact_model):
    pytest.importorskip("torch")
    from agent.instruct.parse import lane_agreement
    from agent.llm.constrained import PoseGrammar
    from agent.llm.lean_decoder import LeanDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    prompt = S.prompt(S.instruction(), render_input(scene(speed=10.0), [], S))
    ends = {}
    for action in ("keep speed and change lane to the left", "keep speed and change lane to the right",
                   "keep speed and go straight"):
        chain = f"4. Final action: {action}\nSpeed in 3 s: 10.0 m/s\n"
        chain_ids = lm.tokenizer(chain + S.output["trajectory"], add_special_tokens=False)["input_ids"]
        held, free = PoseGrammar(lm.tokenizer, S), PoseGrammar(lm.tokenizer, S)
        free._last_offset = -1  # the same model, its last offset unbounded
        texts = [LeanDecoder(lm, _forced_chain_rules(g, lm.tokenizer.eos_token_id, chain_ids)).generate(prompt).text
                 for g in (held, free)]
        assert _forced_reference(lm, S, chain_ids).generate(prompt).text == texts[0]
        answers = [parse_output(text, S, scene()) for text in texts]
        assert all(a.ok for a in answers) and answers[0].chain.final.startswith("keep_")
        assert lane_agreement(answers[0].chain, answers[0].route, S) == "ok", answers[0].route[-1]
        ends[action] = (answers[0].route[-1, 1], lane_agreement(answers[1].chain, answers[1].route, S))
    assert ends["keep speed and change lane to the left"][0] >= S.rules.lane_change_offset
    assert ends["keep speed and change lane to the right"][0] <= -S.rules.lane_change_offset
    assert abs(ends["keep speed and go straight"][0]) < S.rules.lane_change_offset
    assert any(agreement != "ok" for _, agreement in ends.values())  # unbounded, the end ignores the chain


def _keeps_to_target(parsed) -> bool:
    return speed_agreement(parsed.chain.final, parsed.chain.target_speed, 10.0, parsed.route[:, 0], S) == "ok"


def test_the_collisions_line_lists_at_most_as_many_objects_as_an_input_shows(tiny_compact_model):
    torch = pytest.importorskip("torch")
    from agent.llm.answers import BANNED, CHOOSE, ChainThenPoses
    from agent.llm.answers import CHAIN as FREE_CHAIN
    from agent.llm.constrained import PoseGrammar
    from agent.llm.lean_decoder import LeanDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    tok, most = lm.tokenizer, S.objects.max_count

    def ids(text):
        return tok(text, add_special_tokens=False)["input_ids"]

    def chain(objects: int) -> str:
        return "1. Preliminary action: go straight\n2. Collision considerations: " + \
            "; ".join(["vehicle 4 at front, 2.5 m (caution)"] * objects)

    separator = ids(";")[0]
    rules = ChainThenPoses(PoseGrammar(tok, S), tok.eos_token_id)
    assert rules.expect(FREE_CHAIN, ids(chain(most - 1))) == (CHOOSE, None)
    assert rules.expect(FREE_CHAIN, ids(chain(most))) == (CHOOSE, (BANNED, frozenset({separator})))
    assert rules.expect(FREE_CHAIN, ids(chain(most) + "\n3. Traffic light:")) == (CHOOSE, None)

    chain_ids = ids(chain(most))  # a model that would list one more object: the separator made its best token
    assert tok.decode(chain_ids) == chain(most)
    prompt = S.prompt(S.instruction(), render_input(scene(speed=10.0), [], S))
    boost = torch.zeros(len(tok))
    boost[separator] = 1e8
    reference = _forced_reference(lm, S, chain_ids)
    forced = reference._step
    reference._step = lambda state: forced(state) + boost
    texts = []
    for limit in (most, 99):
        grammar = PoseGrammar(tok, S)
        grammar._max_objects = limit  # 99: the same model without the bound
        lean = LeanDecoder(lm, _forced_chain_rules(grammar, tok.eos_token_id, chain_ids))
        scores = lean.lean.logits

        def boosted(hidden, head=None, scores=scores):
            out = scores(hidden, head)
            return out + boost[:out.shape[1]] if head is None else out

        lean.lean.logits = boosted
        texts.append(lean.generate(prompt).text)
    assert texts[0] == reference.generate(prompt).text and texts[0].startswith(chain(most))
    assert not texts[0].startswith(chain(most) + ";") and texts[1].startswith(chain(most) + ";")
