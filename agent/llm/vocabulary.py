"""Growing a word-level tokenizer, and its model's embeddings, by the pieces that new training texts use.

The compact model's tokenizer has one token per word or number it was built with and reads anything else as
`<unk>`: an instruction change such as "speed limit (70%)" would be invisible to it. Before a fine-tune (LoRA or
full) the unknown pieces of the training texts are appended to the vocabulary; a new number token starts from the
sines and cosines of its value (as the compact model's number tokens did), any other piece from the mean embedding.
Byte-level BPE tokenizers (SmolLM2) have no unknown pieces, so for them this is a no-op.
"""
from __future__ import annotations

import json
from collections.abc import Iterable

import torch

from agent.llm import numeric_tokenizer as nt


def _is_word_level(tokenizer) -> bool:
    backend = getattr(tokenizer, "backend_tokenizer", None)
    return backend is not None and json.loads(backend.to_str())["model"]["type"] == "WordLevel"


def unknown_pieces(tokenizer, texts: Iterable[str]) -> list[str]:
    """The pieces of `texts` that a word-level tokenizer reads as <unk>, in first-seen order ([] for others)."""
    if not _is_word_level(tokenizer):
        return []
    pre = tokenizer.backend_tokenizer.pre_tokenizer
    vocab = tokenizer.get_vocab()
    found: dict[str, None] = {}
    for text in texts:
        for piece, _ in pre.pre_tokenize_str(text):
            if piece not in vocab:
                found.setdefault(piece, None)
    return list(found)


def extend_tokenizer(tokenizer, new: list[str]):
    """A copy of the word-level `tokenizer` with the pieces `new` appended to its vocabulary."""
    from tokenizers import Tokenizer
    from transformers import PreTrainedTokenizerFast

    data = json.loads(tokenizer.backend_tokenizer.to_str())
    vocab = data["model"]["vocab"]
    for piece in new:
        vocab.setdefault(piece, len(vocab))
    core = Tokenizer.from_str(json.dumps(data))
    return PreTrainedTokenizerFast(tokenizer_object=core, **tokenizer.special_tokens_map)


def extend_embeddings(model, tokenizer, new: list[str]) -> list[int]:
    """Grow `model`'s embeddings (and a tied head) to the tokenizer's size and initialise the rows of `new`;
    returns their token ids."""
    from agent.llm.compact import value_embedding

    old = model.get_input_embeddings().weight
    mean = old.detach().mean(dim=0)
    scale = getattr(model.config, "initializer_range", 0.02) * 2 ** 0.5
    model.resize_token_embeddings(len(tokenizer), mean_resizing=False)
    ids = [tokenizer.convert_tokens_to_ids(piece) for piece in new]
    weight = model.get_input_embeddings().weight
    with torch.no_grad():
        for token_id, piece in zip(ids, new):
            if nt.is_number(piece):
                weight[token_id] = value_embedding(torch.tensor([float(piece)]), weight.shape[1], scale)[0]
            else:
                weight[token_id] = mean
    return ids
