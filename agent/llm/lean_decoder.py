"""Greedy decoding on the lean forward pass: many prompts at once, forced tokens in bulk, speculative drafts.

Each prompt is a row with its own slot of the preallocated cache, which starts as a copy of the instruction
prefix's keys and values (computed once). A step feeds every row its decided but not yet cached tokens (the prompt
at first, then the last choice and the forced tokens after it) plus a draft (agent.llm.drafts: the previous answer's
opening, then n-grams in the chain and poses that go on as they go in a grammar's trajectory), in one forward pass
for all rows; then each row keeps the draft tokens the model's own greedy choice agrees with, and one more token of
its own. The rules of the answer (agent.llm.answers) say which tokens are forced and which are chosen
among which ids. Rows may join while others decode (the planning service adds requests as they arrive). The
answers are those of one-token-at-a-time greedy decoding under the same rules; a row's numbers do not depend on the
rows beside it (agent.llm.lean).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch

from agent.llm.answers import BANNED, CHAIN, CHOOSE, DONE, FORCED, ChainThenPoses, FreeUntilText
from agent.llm.drafts import NgramDrafts, PoseDrafts
from agent.llm.generate import Generation, encode, eos_ids
from agent.llm.lean import LeanLlama, head_rows

DRAFT_TOKENS = 48  # draft tokens per row and step (see BENCHMARKS.md: 12, 24, 32 and 64 slower)
PREFIX_SLOT = 0
NARROWED_CACHE = 4096  # narrowed allowed sets (and their masks) kept before the caches start again


@dataclass
class _Row:
    slot: int
    prompt_tokens: int
    length: int  # tokens in the row's cache
    pending: list[int]  # decided, not yet in the cache
    state: int | str
    drafts: NgramDrafts
    opening: list[int]  # the previous answer's tokens: the draft of the answer's first tokens
    previous: list[float]  # the previous answer's trajectory numbers (pose drafts)
    context: object = None  # what the rules read from the prompt
    out: list[int] = field(default_factory=list)
    started: float = 0.0


@dataclass(frozen=True)
class DecodeStats:
    """Counts over a decoder's life: forward passes, rows per pass, draft tokens proposed and kept."""

    steps: int = 0
    rows: int = 0
    drafted: int = 0
    accepted: int = 0

    @property
    def acceptance(self) -> float:
        return self.accepted / self.drafted if self.drafted else 0.0


class LeanDecoder:
    """Greedy answers of one model under `rules` (ChainThenPoses or FreeUntilText); `prefix` is cached once."""

    def __init__(self, lm, rules, prefix: str = "", draft_tokens: int = DRAFT_TOKENS, slots: int = 1):
        self.lm = lm
        self.rules = rules
        self.draft_tokens = draft_tokens
        self.lean = LeanLlama(lm.model, slots + 1)
        self.heads = {kind: (ids.tolist(), head_rows(self.lean, ids)) for kind, ids in rules.allowed.items()}
        self.allowed: dict[object, set[int]] = {kind: set(ids) for kind, (ids, _) in self.heads.items()}
        self.masks: dict[object, torch.Tensor] = {}  # a narrowed set -> the head's ids outside it
        self.poses = PoseDrafts(lm.tokenizer, rules) if isinstance(rules, ChainThenPoses) else None
        self.prefix_ids = encode(lm, prefix) if prefix else []
        self.rows: dict[int, _Row] = {}
        self.free = list(range(slots, 0, -1))
        self.stats = DecodeStats()
        if self.prefix_ids:
            self._ensure(1, len(self.prefix_ids))
            self.lean.forward([(PREFIX_SLOT, 0, self.prefix_ids)])

    # ------------------------------------------------------------ rows
    def _ensure(self, rows: int, tokens: int) -> None:
        if tokens > self.lean.max_positions:
            raise ValueError(f"a prompt and answer of {tokens} tokens do not fit the model's context of "
                             f"{self.lean.max_positions}")
        if rows > len(self.rows) + len(self.free):
            self.free = list(range(rows, len(self.rows) + len(self.free), -1)) + self.free
        self.lean.reserve(max(rows, len(self.rows) + len(self.free)) + 1, tokens)

    def add(self, prompt: str, draft: str = "") -> int:
        """Start decoding a prompt (which must begin with the cached prefix); `draft` is text the answer may repeat
        (the previous answer). Returns the row's id for step()."""
        ids = encode(self.lm, prompt)
        p = len(self.prefix_ids)
        if ids[:p] != self.prefix_ids:
            raise ValueError("prompt does not start with the token ids of the cached prefix")
        self._ensure(len(self.rows) + 1, len(ids) + self.rules.max_tokens + self.draft_tokens + 1)
        slot = self.free.pop()
        cached = min(p, len(ids) - 1)  # at least one prompt token is fed: its scores choose the first token
        if cached:
            self.lean.copy_slot(PREFIX_SLOT, slot, cached)
        previous = self.lm.tokenizer(draft, add_special_tokens=False)["input_ids"] if draft else []
        numbers = self.poses.numbers(previous) if self.poses else []
        self.rows[slot] = _Row(slot, len(ids), cached, ids[cached:], self.rules.first(), NgramDrafts(ids + previous),
                               previous, numbers, self.rules.context(prompt), started=time.perf_counter())
        return slot

    def drop_rows(self) -> None:
        """Forget every row in flight (after a failed step)."""
        self.free += list(self.rows)
        self.rows = {}

    @property
    def busy(self) -> bool:
        return bool(self.rows)

    def _draft(self, row: _Row) -> tuple[list[int], list[tuple[str, object]]]:
        """Draft tokens that fit the rules from the row's state, and what the rules expect before each of them and
        after the last."""
        draft, expects, state = [], [], row.state
        tail = list(row.out)
        if not self.draft_tokens:
            proposed = []
        elif not row.out:
            proposed = row.opening[:self.draft_tokens]
        elif self.poses and isinstance(state, int) and state != CHAIN:  # in the trajectory's slots
            proposed = self.poses.propose(row.out, state, row.previous, self.draft_tokens)
        else:
            proposed = row.drafts.propose(self.draft_tokens)
        for token in proposed:
            kind, what = self.rules.expect(state, tail, row.context)
            if kind == DONE or (kind == FORCED and token != what):
                break
            if kind == CHOOSE and what is not None and not self._admits(what, token):
                break
            expects.append((kind, what))
            draft.append(token)
            tail.append(token)
            state = self.rules.after(state, tail)
        expects.append(self.rules.expect(state, tail, row.context))
        return draft, expects

    # ------------------------------------------------------------ one step for every row
    def step(self) -> list[tuple[int, Generation]]:
        """One forward pass for all rows; returns the rows that finished, with their answers."""
        rows = list(self.rows.values())
        plans = [self._draft(row) for row in rows]
        segments = [(row.slot, row.length, row.pending + draft) for row, (draft, _) in zip(rows, plans)]
        hidden = self.lean.forward(segments)
        wanted: dict[object, list[tuple[int, int, int]]] = {}  # allowed set -> (row index, draft index, hidden row)
        offset = 0
        for r, (row, (draft, expects)) in enumerate(zip(rows, plans)):
            base = offset + len(row.pending) - 1
            for j, (kind, what) in enumerate(expects):
                if kind == CHOOSE:
                    wanted.setdefault(what, []).append((r, j, base + j))
            offset += len(row.pending) + len(draft)
        choices: dict[tuple[int, int], int] = {}
        for what, where in wanted.items():
            picked = self._choose(hidden[torch.tensor([h for _, _, h in where], device=hidden.device)], what)
            choices.update({(r, j): token for (r, j, _), token in zip(where, picked)})
        finished, kept = [], 0
        for r, (row, (draft, expects)) in enumerate(zip(rows, plans)):
            kept += self._advance(row, draft, expects, {j: t for (rr, j), t in choices.items() if rr == r})
            if isinstance(row.state, str):
                finished.append((row.slot, self._finish(row)))
        s = self.stats
        self.stats = DecodeStats(s.steps + 1, s.rows + len(rows), s.drafted + sum(len(d) for d, _ in plans),
                                 s.accepted + kept)
        return finished

    def _admits(self, what, token: int) -> bool:
        """Whether an allowed set (not None) takes the token."""
        if isinstance(what, tuple) and what[0] == BANNED:
            return token not in what[1]
        return token in self._allowed(what)

    def _allowed(self, what) -> set[int]:
        """The token ids of an allowed set: a kind, or (kind, low, high) narrowed by the rules."""
        if len(self.allowed) > NARROWED_CACHE:
            self.allowed = {kind: set(ids) for kind, (ids, _) in self.heads.items()}
            self.masks = {}
        if what not in self.allowed:
            ids = self.heads[what[0]][0]
            self.allowed[what] = {i for i, keep in zip(ids, self.rules.within(what).tolist()) if keep}
        return self.allowed[what]

    def _choose(self, hidden: torch.Tensor, what) -> list[int]:
        """The token of each hidden row among the allowed set `what` (None: any token, the likeliest; else as the
        rules choose)."""
        if what is None or (isinstance(what, tuple) and what[0] == BANNED):
            logits = self.lean.logits(hidden)
            if what is not None:
                logits[:, list(what[1])] = float("-inf")
            return logits.argmax(dim=-1).tolist()
        kind = what if isinstance(what, str) else what[0]
        ids, head = self.heads[kind]
        logits = self.lean.logits(hidden, head)
        if not isinstance(what, str):
            if what not in self.masks:
                self.masks[what] = ~self.rules.within(what).to(logits.device)
            logits = logits.masked_fill(self.masks[what], float("-inf"))
        return [ids[i] for i in self.rules.choose(kind, logits).tolist()]

    def _advance(self, row: _Row, draft: list[int], expects: list, choices: dict[int, int]) -> int:
        """Keep the agreed draft tokens and the model's next choice, then the forced tokens after it; returns how
        many draft tokens were kept."""
        row.length += len(row.pending)
        row.pending = []
        kept = 0
        for j, (kind, what) in enumerate(expects):
            if kind == DONE:
                break
            token = what if kind == FORCED else choices[j]
            self._append(row, token)
            if j < len(draft) and token == draft[j]:
                row.length += 1
                kept += 1
                continue
            row.pending.append(token)
            break
        while True:
            kind, what = self.rules.expect(row.state, row.out, row.context)
            if kind != FORCED:
                return kept
            self._append(row, what)
            row.pending.append(what)

    def _append(self, row: _Row, token: int) -> None:
        row.out.append(token)
        row.drafts.extend([token])
        row.state = self.rules.after(row.state, row.out)

    def _finish(self, row: _Row) -> Generation:
        del self.rows[row.slot]
        self.free.append(row.slot)
        text = self.lm.tokenizer.decode(row.out, skip_special_tokens=True)
        return Generation(text, row.prompt_tokens, len(row.out), time.perf_counter() - row.started, row.state)

    # ------------------------------------------------------------ whole answers
    def generate_batch(self, prompts: list[str], drafts: list[str] | None = None) -> list[Generation]:
        """The answers to several prompts, decoded together."""
        drafts = drafts or [""] * len(prompts)
        ids = [self.add(p, d) for p, d in zip(prompts, drafts)]
        done: dict[int, Generation] = {}
        while self.busy:
            done.update(self.step())
        return [done[i] for i in ids]

    def generate(self, prompt: str, draft: str = "") -> Generation:
        """The answer to one prompt."""
        return self.generate_batch([prompt], [draft])[0]


def lean_decoder(lm, settings, prefix: str = "", draft_tokens: int = DRAFT_TOKENS, slots: int = 1,
                 max_chain_tokens: int = 160, max_new_tokens: int = 600) -> LeanDecoder:
    """The lean decoder for a model: the grammar-constrained rules where its tokenizer has number and bracket
    tokens, else free decoding stopped at the end of the trajectory."""
    from agent.llm.constrained import PoseGrammar

    tok = lm.tokenizer
    if PoseGrammar.supports(tok):
        rules = ChainThenPoses(PoseGrammar(tok, settings), tok.eos_token_id, max_chain_tokens)
    else:
        rules = FreeUntilText(tok, eos_ids(lm), settings.output["trajectory"], max_new_tokens)
    return LeanDecoder(lm, rules, prefix, draft_tokens, slots)
