"""An instruction change with words the compact tokenizer lacks: LoRA grows the vocabulary and the adapter keeps it."""
from __future__ import annotations

import json
import shutil

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("peft")

from agent.instruct.settings import load_prompts  # noqa: E402
from agent.llm.compact import value_embedding  # noqa: E402
from agent.llm.model import load_model  # noqa: E402
from agent.llm.train import TrainSettings, train  # noqa: E402
from agent.llm.vocabulary import unknown_pieces  # noqa: E402
from tests.conftest import REPO  # noqa: E402

OLD, NEW = "speed limit (100%)", "speed limit (70%)"


def _cautious_data(folder):
    """The fixture samples with the instruction changed to 70 % of the limit."""
    folder.mkdir()
    rows = (REPO / "tests" / "fixtures" / "compact_samples.jsonl").read_text().splitlines()
    changed = [r.replace(OLD, NEW) for r in rows]
    assert changed != rows
    for split in ("train", "validation"):
        (folder / f"{split}.jsonl").write_text("\n".join(changed) + "\n")
    return folder


def _prompt_of(row):
    return load_prompts(REPO / "prompts" / "compact.yaml").prompt(row["instruction"], row["input"])


def test_unknown_pieces_of_a_word_level_tokenizer_only(tiny_compact_model, tiny_base):
    compact = load_model(tiny_compact_model, dtype="fp32").tokenizer
    assert unknown_pieces(compact, [f"3. Traffic light, {OLD}, lane lines."]) == []
    assert unknown_pieces(compact, [f"3. Traffic light, {NEW}, lane lines."]) == ["70"]
    bpe = load_model(tiny_base, dtype="fp32").tokenizer  # byte-level BPE: nothing is ever unknown
    assert unknown_pieces(bpe, [f"{NEW} zebra"]) == []


def test_lora_adapter_grows_the_vocabulary_and_loads_with_it(tiny_compact_model, tmp_path):
    data = _cautious_data(tmp_path / "data")
    out = tmp_path / "adapter"
    settings = TrainSettings(rank=4, lr=1e-2, min_lr=1e-3, epochs=2, warmup_epochs=0.5, grad_accum=1,
                             precision="fp32")
    result = train(data, tiny_compact_model, out, _prompt_of, settings)
    assert result.added_tokens == ["70"]
    assert json.loads((out / "training.json").read_text())["added_tokens"] == ["70"]

    base = load_model(tiny_compact_model, dtype="fp32")
    adapted = load_model(tiny_compact_model, out, dtype="fp32")
    assert "70" not in base.tokenizer.get_vocab()
    new_id = adapted.tokenizer.get_vocab()["70"]
    sentence = f"3. Traffic light, {NEW}, lane lines."
    assert base.tokenizer.unk_token_id in base.tokenizer(sentence)["input_ids"]
    assert new_id == len(base.tokenizer) and adapted.tokenizer.unk_token_id not in adapted.tokenizer(sentence)["input_ids"]
    assert adapted.base_id == base.base_id

    # the new row was trained (it no longer equals its sinusoid start) and the old rows were not touched
    emb = adapted.model.get_input_embeddings()
    ids = torch.tensor([new_id, 10])
    with torch.no_grad():
        rows = emb(ids)
    start = value_embedding(torch.tensor([70.0]), rows.shape[1], base.model.config.initializer_range * 2 ** 0.5)[0]
    assert not torch.allclose(rows[0], start, atol=1e-6)
    assert torch.equal(rows[1], base.model.get_input_embeddings().weight[10])

    # two loads of base + adapter give the same logits (the added rows come from the adapter, not from chance)
    again = load_model(tiny_compact_model, out, dtype="fp32")
    batch = adapted.tokenizer(sentence, return_tensors="pt")
    merged = load_model(tiny_compact_model, out, dtype="fp32", merge=True)  # as the planner loads it
    with torch.no_grad():
        logits = adapted.model(**batch).logits
        assert torch.equal(logits, again.model(**batch).logits)
        assert torch.allclose(merged.model(**batch).logits, logits, atol=1e-4)
    assert type(merged.model).__name__ == "LlamaForCausalLM"


def test_an_adapter_without_added_tokens_keeps_the_base_tokenizer(tiny_compact_model, tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    for split in ("train", "validation"):
        shutil.copy(REPO / "tests" / "fixtures" / "compact_samples.jsonl", data / f"{split}.jsonl")
    out = tmp_path / "adapter"
    train(data, tiny_compact_model, out, _prompt_of, TrainSettings(rank=4, epochs=1, grad_accum=1, precision="fp32"))
    assert not (out / "tokenizer.json").exists()
    assert len(load_model(tiny_compact_model, out, dtype="fp32").tokenizer) == len(
        load_model(tiny_compact_model, dtype="fp32").tokenizer)
