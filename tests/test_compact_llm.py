"""The compact model route: steps format, number tokenizer, model initialisation, constrained decoding."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agent import geometry
from agent.instruct.parse import parse_output
from agent.instruct.render import render_output
from agent.instruct.settings import REPO_ROOT, load_prompts

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from agent.llm import numeric_tokenizer as nt  # noqa: E402

COMPACT = load_prompts(REPO_ROOT / "prompts" / "compact.yaml")
SAMPLES = Path(__file__).parent / "fixtures" / "compact_samples.jsonl"


def curve(speed=10.0, rate=0.15, n=16) -> np.ndarray:
    t = 0.5 * np.arange(1, n + 1)
    yaw = rate * t
    r = speed / rate
    return np.stack([r * np.sin(yaw), r * (1 - np.cos(yaw)), yaw], axis=1)


def test_steps_round_trip_does_not_accumulate_rounding():
    poses = curve()
    text = render_output(None, poses, COMPACT)
    steps_text = text.split("\n", 1)[1]
    assert steps_text.count("[") == 17  # one outer list, 16 steps
    back = parse_output(text, COMPACT)
    assert back.ok, back.reason
    # 1-decimal steps: each pose within the rounding of its own step, not 16 of them
    assert np.abs(back.poses[:, :2] - poses[:, :2]).max() < 0.1
    assert np.abs(back.poses[:, 2] - poses[:, 2]).max() < 0.01


def test_constant_motion_repeats_one_step():
    text = render_output(None, curve(rate=1e-9), COMPACT).split("\n", 1)[1]
    rows = json.loads(text)
    assert all(row == rows[0] for row in rows) and rows[0] == [5.0, 0.0, 0.0]


def test_steps_to_poses_inverts_poses_to_steps():
    poses = curve(speed=7.0, rate=-0.3)
    assert np.allclose(geometry.steps_to_poses(geometry.poses_to_steps(poses)), poses, atol=1e-9)


def test_a_huge_step_is_rejected_not_integrated():
    text = render_output(None, curve(), COMPACT).replace("[5.0,", "[1e308,", 1)
    assert not parse_output(text.replace("[[5.0", "[[1e308"), COMPACT).ok


def test_number_tokenizer_round_trips_and_gives_each_number_one_token():
    texts = [json.loads(line) for line in SAMPLES.read_text().splitlines()]
    full = [COMPACT.prompt(r["instruction"], r["input"], r["output"]) for r in texts]
    vocab = nt.build_vocabulary(full, [nt.number_grid(200.0, 1), nt.number_grid(3.2, 2)])
    tok = nt.make_tokenizer(vocab)
    ids = tok(full[0])["input_ids"]
    assert ids[0] == tok.bos_token_id
    assert tok.decode(ids, skip_special_tokens=True) == full[0]
    pieces = [tok.convert_ids_to_tokens(i) for i in tok("Ego: speed -12.3, acceleration 0.05")["input_ids"][1:]]
    assert pieces == ["Ego", ":", " speed", " ", "-12.3", ",", " acceleration", " ", "0.05"]
    assert tok("999.9")["input_ids"][1] == tok.unk_token_id  # outside the grid and unseen
    assert "-0.0" in vocab and "-200.0" in vocab and "3.20" in vocab


def test_number_embeddings_start_ordered_by_value(tiny_compact_model):
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    emb = lm.model.get_input_embeddings().weight.detach()
    vocab = lm.tokenizer.get_vocab()

    def cos(a, b):
        return float(torch.nn.functional.cosine_similarity(emb[vocab[a]], emb[vocab[b]], dim=0))

    assert cos("10.0", "10.1") > cos("10.0", "14.0") > cos("10.0", "-80.0")


def test_constrained_decoding_always_gives_sixteen_poses(tiny_compact_model):
    """An untrained model writes nonsense chains, but the trajectory always parses."""
    from agent.llm.constrained import ConstrainedDecoder
    from agent.llm.model import load_model

    lm = load_model(tiny_compact_model, dtype="fp32")
    row = json.loads(SAMPLES.read_text().splitlines()[0])
    prompt = COMPACT.prompt(row["instruction"], row["input"])
    prefix = COMPACT.prompt(row["instruction"], "\x00").split("\x00", 1)[0]
    decoder = ConstrainedDecoder(lm, COMPACT, prefix=prefix, max_chain_tokens=200)
    decoder.grammar.marker = lm.tokenizer(" speed", add_special_tokens=False)["input_ids"]  # reached at once
    bias = torch.zeros(len(lm.tokenizer))
    bias[decoder.grammar.marker[0]] = 1e4  # force the marker so the trajectory part runs
    original = decoder._step
    decoder._step = lambda state: original(state) + bias
    gen = decoder.generate(prompt)
    text = gen.text.replace(" speed", COMPACT.output["trajectory"], 1)
    result = parse_output(text, COMPACT)
    assert gen.finish == "stop"
    assert result.ok, result.reason
    assert result.poses.shape == (16, 3)


def test_constrained_decoding_needs_whole_decimal_numbers_as_tokens():
    from agent.llm.constrained import PoseGrammar
    forced = ["[[", ",", "],[", "]]", "\n"]
    digits_only = nt.make_tokenizer(list(nt.SPECIALS) + forced + list("0123456789"))  # as SmolLM2 splits numbers
    assert not PoseGrammar.supports(digits_only)
    assert PoseGrammar.supports(nt.make_tokenizer(list(nt.SPECIALS) + forced + ["0.5", "1.25"]))
    assert not PoseGrammar.supports(nt.make_tokenizer(list(nt.SPECIALS) + forced[:-1] + ["0.5"]))
