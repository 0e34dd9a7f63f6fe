"""The tiny test model (tests/tiny_models.py) loads like a real one."""
from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from agent.llm.model import load_model  # noqa: E402


def test_tiny_model_loads_with_bos_and_pad_equal_to_eos(tiny_base):
    lm = load_model(tiny_base, dtype="float32", device="cpu")
    ids = lm.tokenizer("plan the ego")["input_ids"]
    assert ids[0] == lm.tokenizer.bos_token_id
    assert lm.tokenizer.decode(ids, skip_special_tokens=True) == "plan the ego"
    assert lm.tokenizer.pad_token_id == lm.tokenizer.eos_token_id
    assert lm.dtype == torch.float32 and lm.device.type == "cpu" and not lm.model.training
