"""Draft tokens for speculative decoding, looked up in text the answer is likely to repeat.

The reference is the prompt and the previous answer of the same episode (a plan 0.5 s later mostly repeats the last
one), followed by the answer so far (a trajectory of steps repeats its last step while the motion stays the same).
The draft is what followed the latest earlier occurrence of the answer's last MAX_NGRAM tokens (then fewer) in that
sequence. A draft never changes the answer: the decoder keeps only the tokens the model itself would choose.
"""
from __future__ import annotations

from collections.abc import Iterable

MAX_NGRAM = 3


class NgramDrafts:
    """The reference and answer tokens, indexed by every n-gram (n <= MAX_NGRAM) with the position after it."""

    def __init__(self, reference: Iterable[int] = ()):
        self.tokens: list[int] = []
        self.index: dict[tuple[int, ...], int] = {}
        self.extend(reference)

    def extend(self, tokens: Iterable[int]) -> None:
        """Append tokens; each n-gram is indexed once a token follows it (the last one is looked up, not found)."""
        seq, index = self.tokens, self.index
        for token in tokens:
            end = len(seq)
            for n in range(1, min(MAX_NGRAM, end) + 1):
                index[tuple(seq[end - n:end])] = end
            seq.append(token)

    def propose(self, k: int) -> list[int]:
        """Up to k tokens that followed the longest n-gram the sequence ends with, at its latest earlier place."""
        seq = self.tokens
        for n in range(min(MAX_NGRAM, len(seq)), 0, -1):
            at = self.index.get(tuple(seq[-n:]))
            if at is not None:
                return seq[at:at + k]
        return []
