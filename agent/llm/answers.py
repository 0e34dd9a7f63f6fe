"""What may come next in an answer, token by token: the rules the lean decoder follows (and drafts are checked by).

A rule set walks states: an int >= CHAIN while the answer goes on, a finish string ('stop', 'eos', 'length') once it
has ended. `expect(state, out, context)` says what the next token is after the answer so far (`context`: what
`context(prompt)` read from the prompt): FORCED with its id, CHOOSE with its allowed set (None: the whole
vocabulary; (BANNED, ids): the whole vocabulary but those; a kind of PoseGrammar.allowed, or (kind, low, high)
where the chain narrows it), or DONE. `after(state, out)` is the state once `out` (the answer so far) has its last
token.
- ChainThenPoses: the chain freely until the trajectory marker (or EOS, or `max_chain_tokens`; its speed target's
  number from `grammar.allowed["target"]`, none of `grammar.chain_bans`), then the slots of
  agent.llm.constrained.PoseGrammar, whatever their kinds: forced tokens and numbers from `grammar.allowed[kind]`.
  `choose(kind, scores)` picks among an allowed set.
- FreeUntilText: free tokens until the text after the trajectory marker closes its list (or an EOS, or
  `max_new_tokens`), for tokenizers that spell numbers digit by digit.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch

CHAIN = -1  # the free part of the answer
FORCED, CHOOSE, DONE = "forced", "choose", "done"
BANNED = "banned"  # an allowed set (BANNED, ids): any token but these
FINISHES = ("stop", "eos", "length")


def trajectory_closed(text: str, marker: str) -> bool:
    """Whether the trajectory list after the marker is closed: a ']]' after the marker's last occurrence."""
    return marker in text and "]]" in text.rsplit(marker, 1)[1]


class ChainThenPoses:
    """A free chain, then the trajectory as PoseGrammar lays it out (the rules of ConstrainedDecoder)."""

    def __init__(self, grammar, eos_id: int, max_chain_tokens: int = 160):
        self.slots = list(grammar.slots())
        self.allowed: dict[str, torch.Tensor] = dict(grammar.allowed)
        self.narrow, self.within, self.choose = grammar.narrow, grammar.within, grammar.choose
        self.at_target, self.chain_bans = grammar.at_target, grammar.chain_bans
        self.context = grammar.ego_speed  # what the rules need to know of a prompt: the ego's speed (narrow)
        self.marker = list(grammar.marker)
        self.eos_id = eos_id
        self.max_chain_tokens = max_chain_tokens
        self.max_tokens = max_chain_tokens + len(self.slots)

    def first(self) -> int | str:
        return CHAIN if self.max_chain_tokens > 0 else "length"

    def expect(self, state: int | str, out: Sequence[int] = (), context=None) -> tuple[str, object]:
        if isinstance(state, str):
            return DONE, state
        if state == CHAIN:
            if self.at_target(out):
                return CHOOSE, "target"
            banned = self.chain_bans(out)
            return CHOOSE, (BANNED, banned) if banned else None
        kind, token = self.slots[state]
        return (FORCED, token) if kind == "token" else (CHOOSE, self.narrow(kind, state, out, context))

    def after(self, state: int | str, out: Sequence[int]) -> int | str:
        if state == CHAIN:
            if out[-1] == self.eos_id:
                return "eos"
            if list(out[-len(self.marker):]) == self.marker:
                return 0
            return "length" if len(out) >= self.max_chain_tokens else CHAIN
        return state + 1 if state + 1 < len(self.slots) else "stop"


class FreeUntilText:
    """Free tokens until the decoded answer's trajectory list is closed, an EOS id or `max_new_tokens` (the rules of
    the stopped free decoding, which checks the text after every token)."""

    def __init__(self, tokenizer, eos_ids: Sequence[int], marker: str, max_new_tokens: int = 600):
        self.tokenizer = tokenizer
        self.eos_ids = set(eos_ids)
        self.marker = marker
        self.allowed: dict[str, torch.Tensor] = {}
        self.max_tokens = max_new_tokens

    def first(self) -> int | str:
        return CHAIN if self.max_tokens > 0 else "length"

    def context(self, prompt: str) -> None:
        return None

    def expect(self, state: int | str, out: Sequence[int] = (), context=None) -> tuple[str, object]:
        return (DONE, state) if isinstance(state, str) else (CHOOSE, None)

    def after(self, state: int | str, out: Sequence[int]) -> int | str:
        if "]" in self.tokenizer.decode(out[-1:]) and trajectory_closed(
                self.tokenizer.decode(out, skip_special_tokens=True), self.marker):
            return "stop"
        if out[-1] in self.eos_ids:
            return "eos"
        return "length" if len(out) >= self.max_tokens else CHAIN
