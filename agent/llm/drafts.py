"""Draft tokens for speculative decoding: text the answer is likely to repeat, and trajectories that go on as they go.

NgramDrafts (the chain): the reference is the prompt and the previous answer of the same episode (a plan 0.5 s later
mostly repeats the last one), followed by the answer so far. The draft is what followed the latest earlier
occurrence of the answer's last MAX_NGRAM tokens (then fewer) in that sequence.
PoseDrafts (the trajectory of a grammar with one token per number): each number is the previous answer's number one
pose later (the plan 0.5 s on) for the first two poses and while the answer has kept to that plan in the number's
field, else it continues its field's change from the two poses before (a steady change of speed or heading); the
grammar's brackets and commas go between them.
A draft never changes the answer: the decoder keeps only the tokens the model itself would choose.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

from agent.llm.numeric_tokenizer import decimals
from agent.types import PLAN_POSES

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


class PoseDrafts:
    """Drafts for the trajectory slots of ChainThenPoses rules (agent.llm.answers), from the number tokens' values."""

    def __init__(self, tokenizer, rules):
        self.slots = rules.slots
        self.marker = list(rules.marker)
        self.fields = sum(kind != "token" for kind, _ in self.slots) // PLAN_POSES
        pieces = {i: piece for piece, i in tokenizer.get_vocab().items()}
        self.value: dict[int, float] = {}
        self.scale: dict[str, int] = {}
        self.token: dict[str, dict[int, int]] = {}  # kind -> round(value * scale) -> token id
        for kind, ids in rules.allowed.items():
            ids = ids.tolist()
            self.scale[kind] = 10 ** max(decimals(pieces[i]) for i in ids)
            table = self.token[kind] = {}
            for i in sorted(ids, key=lambda i: pieces[i].startswith("-")):  # "0.0" before "-0.0"
                self.value[i] = float(pieces[i])
                table.setdefault(round(self.value[i] * self.scale[kind]), i)

    def numbers(self, answer: Sequence[int]) -> list[float]:
        """The trajectory numbers of an answer's tokens: the number tokens after its last trajectory marker (none
        without a marker)."""
        n = len(self.marker)
        for start in range(len(answer) - n, -1, -1):
            if list(answer[start:start + n]) == self.marker:
                return [self.value[t] for t in answer[start + n:] if t in self.value]
        return []

    def propose(self, out: Sequence[int], state: int, previous: Sequence[float], k: int) -> list[int]:
        """Up to k tokens from slot `state` on, after the answer `out` (whose last `state` tokens fill the slots
        before it); `previous` are the previous answer's trajectory numbers. Stops at a number it cannot draft."""
        written = out[len(out) - state:] if state else []
        values = [self.value[t] for (kind, _), t in zip(self.slots, written) if kind != "token"]
        draft: list[int] = []
        for kind, token in self.slots[state:state + k]:
            if kind != "token":
                value = self._next(values, previous)
                token = None if value is None else self.token[kind].get(round(value * self.scale[kind]))
                if token is None:
                    break
                values.append(self.value[token])
            draft.append(token)
        return draft

    def _next(self, values: list[float], previous: Sequence[float]) -> float | None:
        n, f = len(values), self.fields
        if n + f < len(previous) and (n < 2 * f or values[n - f] == previous[n]):
            return previous[n + f]  # the answer keeps to the previous plan, 0.5 s on
        if n >= 2 * f:
            return 2 * values[n - f] - values[n - 2 * f]
        return values[n - f] if n >= f else None
