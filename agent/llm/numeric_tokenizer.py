"""A word-level tokenizer with one token per number, for the compact model the project trains from scratch.

Text splits into numbers (`-12.3`, `0.05`, `7`), words with their leading space (` lane`, ` front-left`),
the bracket groups `[[`, `]]`, `],[` and single other characters (newline and space included), so decoding is the
plain concatenation of the tokens and reproduces the text exactly. The vocabulary is every piece of the training
texts plus every number on the grids the prompts file writes (so an unseen value in range still has its token);
anything else reads as `<unk>`. Saved as a `tokenizer.json` that transformers loads with AutoTokenizer.
"""
from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable

PAD, BOS, EOS, UNK = "<pad>", "<s>", "</s>", "<unk>"
SPECIALS = (PAD, BOS, EOS, UNK)
PIECE = r"-?\d+\.\d+|-?\d+| ?[A-Za-z]+(?:-[A-Za-z]+)*|\[\[|\]\]|\],\[|\s|."
_PIECE = re.compile(PIECE)
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def pieces(text: str) -> list[str]:
    """The tokens of a text, as strings (the same split the saved tokenizer makes)."""
    return _PIECE.findall(text)


def is_number(piece: str) -> bool:
    return _NUMBER.fullmatch(piece) is not None


def decimals(piece: str) -> int:
    """Digits after the point of a number token ('0.05' -> 2, '7' -> 0)."""
    return len(piece.split(".", 1)[1]) if "." in piece else 0


def number_grid(limit: float, decimals: int) -> list[str]:
    """Every number from -limit to limit at `decimals` places as the renderer prints it ('-0.0' never appears,
    but is included: Python prints it for a negative zero)."""
    step = 10 ** decimals
    n = round(limit * step)
    grid = [f"{k / step:.{decimals}f}" for k in range(-n, n + 1)]
    return grid + [f"-{0:.{decimals}f}"]


def build_vocabulary(texts: Iterable[str], grids: Iterable[list[str]], min_count: int = 1) -> list[str]:
    """Specials, then the grid numbers, then the other pieces of `texts` seen at least `min_count` times."""
    counts = Counter(p for text in texts for p in pieces(text))
    vocab = list(SPECIALS)
    seen = set(vocab)
    for grid in grids:
        for piece in grid:
            if piece not in seen:
                seen.add(piece)
                vocab.append(piece)
    for piece, n in sorted(counts.items(), key=lambda item: (-item[1], item[0])):
        if n >= min_count and piece not in seen:
            seen.add(piece)
            vocab.append(piece)
    return vocab


def make_tokenizer(vocab: list[str]):
    """A transformers fast tokenizer over `vocab` (BOS added in front of every encoded text)."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers, processors
    from transformers import PreTrainedTokenizerFast

    ids = {piece: i for i, piece in enumerate(vocab)}
    core = Tokenizer(models.WordLevel(ids, unk_token=UNK))
    core.pre_tokenizer = pre_tokenizers.Split(Regex(PIECE), behavior="isolated")
    core.decoder = decoders.Fuse()
    core.post_processor = processors.TemplateProcessing(single=f"{BOS} $A", special_tokens=[(BOS, ids[BOS])])
    return PreTrainedTokenizerFast(tokenizer_object=core, bos_token=BOS, eos_token=EOS, pad_token=PAD,
                                   unk_token=UNK)


def number_values(vocab: list[str]) -> dict[int, float]:
    """Token id -> value for every number token."""
    return {i: float(piece) for i, piece in enumerate(vocab) if is_number(piece)}
