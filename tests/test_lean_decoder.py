"""The lean decoder gives the answers of the one-pass-per-token decoders, token for token, alone or in a batch."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from agent.instruct.settings import REPO_ROOT, load_prompts  # noqa: E402
from agent.llm.answers import ChainThenPoses, FreeUntilText  # noqa: E402
from agent.llm.constrained import ConstrainedDecoder, PoseGrammar  # noqa: E402
from agent.llm.drafts import NgramDrafts  # noqa: E402
from agent.llm.generate import Generator  # noqa: E402
from agent.llm.lean import LeanLlama  # noqa: E402
from agent.llm.lean_decoder import LeanDecoder, lean_decoder  # noqa: E402
from agent.llm.model import load_model  # noqa: E402
from agent.planners.llm import DEFAULT_MODEL, StoppedGenerator, instruction_prefix  # noqa: E402

FIXTURES = Path(__file__).parent / "fixtures"
COMPACT = load_prompts(REPO_ROOT / "prompts" / "compact.yaml")


def _prompts(settings, *names: str) -> list[str]:
    rows = [json.loads(line) for name in names for line in (FIXTURES / name).read_text().splitlines()]
    return [settings.prompt(r["instruction"], r["input"]) for r in rows]


def _answer(gen):
    return gen.text, gen.generated_tokens, gen.prompt_tokens, gen.finish


@pytest.fixture(scope="module")
def bundled():
    lm = load_model(DEFAULT_MODEL, dtype="fp32")
    settings = load_prompts(DEFAULT_MODEL / "prompts.yaml")
    return lm, settings, _prompts(settings, "leader_samples.jsonl", "red_standstill_sample.jsonl")


def test_the_bundled_model_answers_the_fixture_prompts_token_for_token_as_before(bundled):
    lm, settings, prompts = bundled
    prefix = instruction_prefix(settings)
    before = [ConstrainedDecoder(lm, settings, prefix).generate(p) for p in prompts]
    assert all(g.finish == "stop" for g in before)
    lean = lean_decoder(lm, settings, prefix)
    previous = ""
    for prompt, old in zip(prompts, before):
        new = lean.generate(prompt, previous)  # drafted from the answer before, as the planner does
        assert _answer(new) == _answer(old)
        previous = new.text
    assert lean.stats.accepted > 0  # the drafts were used, not only proposed
    assert lean.stats.steps < sum(g.generated_tokens for g in before) / 2
    batch = lean_decoder(lm, settings, prefix, slots=2).generate_batch(prompts, [""] + [g.text for g in before[:-1]])
    assert [_answer(g) for g in batch] == [_answer(g) for g in before]


def test_a_wrong_draft_changes_nothing_but_the_number_of_passes(bundled):
    lm, settings, prompts = bundled
    decoder = lean_decoder(lm, settings, instruction_prefix(settings))
    plain = decoder.generate(prompts[0])
    wrong = decoder.generate(prompts[0], "Trajectory:\n[[9.9,-3.0,0.50],[9.9,-3.0,0.50]] 4. Final action: turn left")
    assert _answer(wrong) == _answer(plain)
    assert _answer(lean_decoder(lm, settings, instruction_prefix(settings), draft_tokens=0).generate(prompts[0])) \
        == _answer(plain)


@pytest.fixture
def one_thread():
    """The planner's setting for small models (with more threads the products split the rows among them)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_a_rows_numbers_do_not_depend_on_the_rows_beside_it(bundled, one_thread):
    lm, settings, prompts = bundled
    ids = [lm.tokenizer(p)["input_ids"] for p in prompts[:3]]
    lean = LeanLlama(lm.model, slots=3)
    alone = lean.forward([(0, 0, ids[0][:40])])
    lean.forward([(0, 40, ids[0][40:41])])
    one = lean.logits(lean.forward([(0, 41, ids[0][41:42])]))
    together = lean.forward([(1, 0, ids[1][:30]), (0, 0, ids[0][:40]), (2, 0, ids[2][:7])])
    assert torch.equal(together[30:70], alone)
    lean.forward([(2, 7, ids[2][7:9]), (0, 40, ids[0][40:41])])
    beside = lean.logits(lean.forward([(1, 30, ids[1][30:35]), (0, 41, ids[0][41:42])]))
    assert torch.equal(beside[5], one[0])


def test_on_a_tiny_compact_model_chain_and_trajectory_match_the_reference(tiny_compact_model):
    lm = load_model(tiny_compact_model, dtype="fp32")
    prompts = _prompts(COMPACT, "compact_samples.jsonl")
    prefix = instruction_prefix(COMPACT)
    reference = ConstrainedDecoder(lm, COMPACT, prefix, max_chain_tokens=40)
    chain = reference.generate(prompts[0])
    assert chain.finish == "length"  # an untrained model never writes the marker by itself
    # make the untrained model's fifth token the marker, so that both decoders go on into the trajectory
    marker = lm.tokenizer(chain.text, add_special_tokens=False)["input_ids"][4:5]
    reference.grammar.marker = marker
    grammar = PoseGrammar(lm.tokenizer, COMPACT)
    grammar.marker = marker
    lean = LeanDecoder(lm, ChainThenPoses(grammar, lm.tokenizer.eos_token_id, 40), prefix, slots=3)
    before = [reference.generate(p) for p in prompts]
    assert {g.finish for g in before} == {"stop"} and all(g.text.count("],[") == 15 for g in before)
    assert [_answer(lean.generate(p)) for p in prompts] == [_answer(g) for g in before]
    assert [_answer(g) for g in lean.generate_batch(prompts, [g.text for g in before])] == [_answer(g) for g in before]


def test_on_a_tiny_bpe_model_free_decoding_matches_transformers_generate(tiny_base):
    """The digit-by-digit route (SmolLM2's tokenizer): grouped-query attention, stopped at a length or the text."""
    lm = load_model(tiny_base, dtype="float32", device="cpu")
    prefix = "Below is an instruction. ### Instruction: plan the ego's trajectory. ### Input:"
    prompts = [prefix + " speed 5.2 m/s, light red. ### Response:", prefix + " speed 1.0 m/s. ### Response:"]
    reference = StoppedGenerator(Generator(lm, prefix), "Trajectory:", max_new_tokens=30)
    before = [reference.generate(p) for p in prompts]
    rules = FreeUntilText(lm.tokenizer, [lm.tokenizer.eos_token_id], "Trajectory:", max_new_tokens=30)
    lean = LeanDecoder(lm, rules, prefix, slots=2)
    assert [_answer(lean.generate(p)) for p in prompts] == [_answer(g) for g in before]
    assert [_answer(g) for g in lean.generate_batch(prompts)] == [_answer(g) for g in before]


def test_free_rules_stop_once_the_trajectory_list_closes(tiny_base):
    tok = load_model(tiny_base, dtype="float32", device="cpu").tokenizer
    rules = FreeUntilText(tok, [tok.eos_token_id], "Trajectory:", max_new_tokens=100)
    ids = tok("1. go straight Trajectory: [[1.0, 0.0, 0.00]]", add_special_tokens=False)["input_ids"]
    states = [rules.after(-1, ids[:n]) for n in range(1, len(ids) + 1)]
    assert states[-1] == "stop" and set(states[:-1]) == {-1}
    assert rules.after(-1, tok("[[1.0]] no marker", add_special_tokens=False)["input_ids"]) == -1
    assert rules.after(-1, [tok.eos_token_id]) == "eos"


def test_drafts_continue_the_latest_earlier_occurrence():
    drafts = NgramDrafts([5, 6, 7, 8, 9, 5, 6, 1, 2])
    drafts.extend([5, 6])
    assert drafts.propose(3) == [1, 2, 5]  # "5 6" last came before "1 2"
    drafts.extend([7])
    assert drafts.propose(2) == [8, 9]  # the longest match, "5 6 7", wins over "6 7" or "7"
    assert NgramDrafts([1, 2, 3]).propose(4) == []  # "3" never came before


def _slot_tokens(tok, text: str) -> list[int]:
    return tok(text, add_special_tokens=False)["input_ids"]


def test_pose_drafts_continue_each_fields_change_and_start_from_the_previous_plan(bundled):
    lm, settings, _ = bundled
    tok = lm.tokenizer
    drafts = lean_decoder(lm, settings).poses
    written = _slot_tokens(tok, "\n[[6.9,0.0,0.00],[7.0,0.1,-0.01")
    draft = drafts.propose(written, len(written), [], k=12)
    assert tok.decode(draft) == "],[7.1,0.2,-0.02],[7.2,0.3,-0.03"  # a steady change goes on
    previous = [1.0, 0.0, 0.0, 2.0, 0.5, 0.01, 3.0, 1.0, 0.02]
    opening = _slot_tokens(tok, "\n[[")
    assert tok.decode(drafts.propose(opening, len(opening), previous, k=13)) == "2.0,0.5,0.01],[3.0,1.0,0.02],[4.0"
    assert drafts.propose(opening, len(opening), [], k=9) == []  # nothing to go on
    fast = _slot_tokens(tok, "\n[[15.0,0.0,0.00],[17.0,0.0,0.00")
    assert tok.decode(drafts.propose(fast, len(fast), [], k=12)) == "],["  # 19.0 m is beyond a step's reach


def test_pose_and_opening_drafts_save_passes_and_change_no_answer(bundled):
    lm, settings, prompts = bundled
    prefix = instruction_prefix(settings)
    with_poses, ngrams_only = lean_decoder(lm, settings, prefix), lean_decoder(lm, settings, prefix)
    ngrams_only.poses = None
    previous = ""  # both decoders give the same answers, so each drafts from the same previous answer
    for prompt in prompts:
        answer = _answer(with_poses.generate(prompt, previous))
        assert _answer(ngrams_only.generate(prompt, previous)) == answer
        previous = answer[0]
    assert with_poses.stats.steps < ngrams_only.stats.steps


def test_pose_drafts_follow_the_previous_plan_while_the_answer_keeps_to_it(bundled):
    lm, settings, _ = bundled
    drafts = lean_decoder(lm, settings).poses

    def tokens(values: list[float]) -> list[int]:
        out, it = [], iter(values)
        for kind, token in drafts.slots:
            if kind == "token":
                out.append(token)
                continue
            value = next(it, None)
            if value is None:
                return out
            out.append(drafts.token[kind][round(value * drafts.scale[kind])])
        return out

    def poses(forwards: list[float]) -> list[float]:
        return [x for f in forwards for x in (f, 0.0, 0.0)]

    previous = poses([1.0] * 4 + [2.0] * 12)  # steps of 1 m, then 2 m from the 5th on
    for answer, wanted in (([1.0, 1.0, 1.0], 2.0),  # kept to the previous plan 0.5 s on: its jump comes next
                           ([1.0, 1.0, 0.9], 0.8)):  # left it: the steady change goes on
        out = tokens(poses(answer))  # three poses: the draft starts at the fourth
        draft = drafts.propose(out, len(out), previous, 8)
        values = [drafts.value[t] for t in draft if t in drafts.value]
        assert values[0] == wanted, (answer, values)
