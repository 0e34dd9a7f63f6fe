"""Greedy decoding of a chain followed by a grammar-constrained trajectory, for tokenizers with one token per number.

The chain is generated freely until the output's trajectory marker (e.g. `Trajectory:`). From there the text can
only be `[[p,p,y],[p,p,y],...]]` with PLAN_POSES groups (`[[g,o],...]]` in the route format): the brackets and
commas are forced (and fed to the model together with the number before them, one forward pass per number), and
each number is the best-scoring token among the numbers of the right precision and range (positions at
`trajectory_position` decimals, steps within `rules.max_step` / sqrt(2), yaws at `trajectory_yaw` decimals within
`rules.max_yaw_step` (steps) or pi (poses); route progress within 0 ... `rules.max_step`, offsets within
`rules.max_offset`; with a speed target in the chain, each progress step within the target's window,
agent.instruct.speed_target; the last offset where the chain's lane decision puts it, agent.instruct.parse.lane_window).
The chain's speed target itself is one of the non-negative numbers at the speed's precision, chosen as the prompts
file's `target_choice` says (the likeliest, or the median of the model's distribution over them); its collisions
line lists at most `objects.max_count` objects. So every answer has exactly PLAN_POSES well-formed poses, in 48
forward passes (32 in the route format) instead of about 100.
"""
from __future__ import annotations

import bisect
import copy
import math
import time
from dataclasses import dataclass

import torch
from transformers import DynamicCache

from agent.instruct.parse import lane_window, parse_chain, template_regex
from agent.instruct.settings import PromptSettings
from agent.instruct.speed_target import WINDOW_SLACK, progress_window
from agent.llm.generate import Generation, encode, prefix_cache
from agent.llm.model import LanguageModel
from agent.llm.numeric_tokenizer import decimals, is_number
from agent.types import PLAN_POSES

OPEN, SEP, NEXT, CLOSE = "[[", ",", "],[", "]]"
CHAIN_CACHE = 256  # chains whose final action and target the grammar keeps read
FORCED = (OPEN, SEP, NEXT, CLOSE, "\n")  # the tokens the grammar writes itself


class PoseGrammar:
    """The token ids the trajectory may use, from the tokenizer's vocabulary and the prompts file."""

    def __init__(self, tokenizer, settings: PromptSettings):
        vocab = tokenizer.get_vocab()
        missing = [p for p in FORCED if p not in vocab]
        if missing:
            raise ValueError(f"the tokenizer has no token {missing[0]!r}: constrained decoding needs one token "
                             f"per number and bracket group")
        self.open, self.sep, self.next, self.close = (vocab[p] for p in (OPEN, SEP, NEXT, CLOSE))
        self.newline = vocab["\n"]
        p, r = settings.precision, settings.rules
        yaw_max = r.max_yaw_step if settings.trajectory_format == "steps" else math.pi
        numbers = [(piece, i) for piece, i in vocab.items() if is_number(piece)]
        # both coordinates within max_step / sqrt(2): no step the parser would reject as a jump
        reach = r.max_step / math.sqrt(2) if settings.trajectory_format == "steps" else 10 * r.max_step
        self.route = settings.trajectory_format == "route"

        def ids(places: int, low: float, high: float) -> torch.Tensor:
            return torch.tensor(sorted(i for piece, i in numbers if decimals(piece) == places
                                       and low - 1e-9 <= float(piece) <= high + 1e-9), dtype=torch.long)

        d = p.trajectory_position
        if self.route:  # slot kind -> the number tokens it may take
            self.allowed = {"progress": ids(d, 0.0, r.max_step), "offset": ids(d, -r.max_offset, r.max_offset)}
        else:
            self.allowed = {"position": ids(d, -reach, reach), "yaw": ids(p.trajectory_yaw, -yaw_max, yaw_max)}
        self.targets = self.route and settings.has_target  # the chain's speed target bounds the progress
        self.target_lead: list[int] = []  # the chain's tokens just before the target's number
        if self.targets:
            self.allowed["target"] = torch.tensor(sorted(i for piece, i in numbers if decimals(piece) == p.speed
                                                         and not piece.startswith("-")), dtype=torch.long)
            lead = settings.output["target"].split("{speed}")[0]
            self.target_lead = tokenizer(lead, add_special_tokens=False)["input_ids"]
        if not all(len(v) for v in self.allowed.values()):
            raise ValueError("the tokenizer has no number tokens at the trajectory's or the target's precision")
        pieces = {i: piece for piece, i in numbers}
        self.values = {kind: torch.tensor([float(pieces[i]) for i in ids.tolist()])
                       for kind, ids in self.allowed.items()}
        self.settings = settings
        lead = settings.output["collisions"].split("{objects}")[0].rstrip()
        self._collisions_lead = tokenizer(lead, add_special_tokens=False)["input_ids"]
        self._separator = tokenizer(settings.output["collision_separator"], add_special_tokens=False)["input_ids"][0]
        self._max_objects = settings.objects.max_count
        self._target_order = torch.argsort(self.values["target"]) if self.targets else None  # by speed
        self._chains: dict[tuple[int, ...], tuple] = {}
        self._tokenizer = tokenizer
        self._step_of = {slot: step for step, slot in enumerate(
            k for k, (kind, _) in enumerate(self.slots()) if kind == "progress")}  # a progress slot -> its plan step
        self._last_offset = max((k for k, (kind, _) in enumerate(self.slots()) if kind == "offset"), default=-1)
        self._ego_line = template_regex(settings.input["ego"]) if "{speed}" in settings.input["ego"] else None
        self._sorted = {kind: sorted(v.tolist()) for kind, v in self.values.items()}
        marker = tokenizer(settings.output["trajectory"], add_special_tokens=False)["input_ids"]
        self.marker = list(marker)

    def ego_speed(self, prompt: str) -> float | None:
        """The ego's speed (m/s) as the prompt's Ego line gives it (the start of the target's ramp), else None."""
        if not self.targets or self._ego_line is None:
            return None
        for line in prompt.splitlines():
            hit = self._ego_line.fullmatch(line.strip())
            if hit:
                try:
                    return float(hit.group("speed"))
                except ValueError:
                    return None
        return None

    def narrow(self, kind: str, state: int, out, speed: float | None = None) -> str | tuple[str, float, float]:
        """The allowed set of number slot `state` after the answer `out` (whose last `state` tokens fill the slots
        before it) for an ego at `speed` (ego_speed): `kind`, or (kind, low, high) where the chain bounds the
        number: a progress step by its speed target (agent.instruct.speed_target), the last offset by its lane
        decision (agent.instruct.parse.lane_window); where no number lies in the bounds, the nearest one."""
        if kind == "progress" and self.targets:
            final, target = self._chain_of(out, state)
            window = progress_window(final, target, speed, self._step_of[state], self.settings)
        elif kind == "offset" and state == self._last_offset:
            window = lane_window(self._chain_of(out, state)[0], self.settings)
        else:
            return kind
        if window is None:
            return kind
        low, high = round(window[0], 6), round(window[1], 6)
        values = self._sorted[kind]
        k = bisect.bisect_left(values, low - WINDOW_SLACK)
        if k == len(values) or values[k] > high + WINDOW_SLACK:  # out of range or between two numbers: the nearest one
            low = high = min(values, key=lambda v: abs(v - 0.5 * (low + high)))
        return kind, low, high

    def chain_bans(self, out) -> frozenset[int]:
        """The tokens the chain may not write next after `out`: the collision separator once its collisions line
        lists as many objects as an input shows (objects.max_count; a small model may otherwise repeat one object
        until the chain runs out of tokens)."""
        start = len(out)
        while start and out[start - 1] != self.newline:
            start -= 1
        line = list(out[start:])
        if line[:len(self._collisions_lead)] != self._collisions_lead or \
                line.count(self._separator) < self._max_objects - 1:
            return frozenset()
        return frozenset((self._separator,))

    def at_target(self, out) -> bool:
        """Whether the chain so far (`out`) ends just before its speed target's number."""
        n = len(self.target_lead)
        return self.targets and len(out) >= n and list(out[len(out) - n:]) == self.target_lead

    def choose(self, kind: str, scores: torch.Tensor) -> torch.Tensor:
        """The index into `allowed[kind]` of each row of scores over it (the last dimension; -inf where a narrowed
        set leaves a number out): the best-scoring number, or for the speed target under `target_choice: median`
        the smallest speed at which the model's probability, summed from 0 up, reaches one half."""
        if kind != "target" or self.settings.target_choice == "likeliest":
            return scores.argmax(dim=-1)
        order = self._target_order.to(scores.device)
        mass = torch.softmax(scores.float(), dim=-1)[..., order].cumsum(dim=-1)
        return order[(mass < 0.5).sum(dim=-1).clamp(max=len(order) - 1)]

    def _chain_of(self, out, state: int) -> tuple[str | None, float | None]:
        """The final action and speed target of the chain before the trajectory slot `state` (None where unread)."""
        chain = tuple(out[:len(out) - state])
        if chain not in self._chains:
            if len(self._chains) > CHAIN_CACHE:
                self._chains.clear()
            found = parse_chain(self._tokenizer.decode(list(chain), skip_special_tokens=True), self.settings)
            self._chains[chain] = (None, None) if found is None else (found.final, found.target_speed)
        return self._chains[chain]

    def within(self, what: str | tuple[str, float, float]) -> torch.Tensor:
        """A boolean mask over `allowed[kind]`: the numbers an allowed set (from narrow) takes."""
        if isinstance(what, str):
            return torch.ones(len(self.allowed[what]), dtype=torch.bool)
        kind, low, high = what
        values = self.values[kind]
        return (values >= low - WINDOW_SLACK) & (values <= high + WINDOW_SLACK)

    @staticmethod
    def supports(tokenizer) -> bool:
        """Whether the tokenizer has the forced tokens and whole decimal numbers as tokens (a tokenizer that
        splits numbers into digits, such as SmolLM2's, does not)."""
        vocab = tokenizer.get_vocab()
        return all(p in vocab for p in FORCED) and any("." in p and is_number(p) for p in vocab)

    def slots(self):
        """('token', id) for forced tokens and (kind, None) for numbers, in order; a number's token is one of
        `allowed[kind]`."""
        numbers = ("progress", "offset") if self.route else ("position", "position", "yaw")
        yield "token", self.newline
        for k in range(PLAN_POSES):
            yield "token", self.open if k == 0 else self.next
            for j, kind in enumerate(numbers):
                if j:
                    yield "token", self.sep
                yield kind, None
        yield "token", self.close


@dataclass
class _State:
    cache: DynamicCache
    pending: list[int]


class ConstrainedDecoder:
    """Greedy chain + constrained trajectory for one model through transformers' forward pass, one pass per chosen
    token; `prefix` (the instruction) is cached once. The decoder of models the lean pass does not compute, and the
    reference the lean decoder's answers are checked against."""

    def __init__(self, lm: LanguageModel, settings: PromptSettings, prefix: str = "", max_chain_tokens: int = 160):
        self.lm = lm
        self.grammar = PoseGrammar(lm.tokenizer, settings)
        self.max_chain_tokens = max_chain_tokens
        self.eos = lm.tokenizer.eos_token_id
        self.prefix_ids = encode(lm, prefix) if prefix else []
        self.prefix_cache = prefix_cache(lm, self.prefix_ids) if self.prefix_ids else None

    def _step(self, state: _State) -> torch.Tensor:
        """Feed the pending tokens; the next-token scores."""
        ids = torch.tensor([state.pending], device=self.lm.device)
        out = self.lm.model(input_ids=ids, cache=state.cache, use_cache=True, logits_to_keep=1)
        state.pending = []
        return out.logits[0, -1].float()

    @torch.no_grad()
    def generate(self, prompt: str, draft: str = "") -> Generation:
        """The answer to one prompt (which must start with the cached prefix); `draft` is for decoders that
        speculate (this one does not)."""
        start = time.perf_counter()
        ids = encode(self.lm, prompt)
        p = len(self.prefix_ids)
        if ids[:p] != self.prefix_ids:
            raise ValueError("prompt does not start with the token ids of the cached prefix")
        if self.prefix_cache is not None:
            state = _State(copy.deepcopy(self.prefix_cache), ids[p:])
        else:
            state = _State(DynamicCache(config=self.lm.model.config), ids)
        out: list[int] = []
        speed = self.grammar.ego_speed(prompt)
        marker, n = self.grammar.marker, len(self.grammar.marker)
        finish = "length"
        while len(out) < self.max_chain_tokens:
            scores = self._step(state)
            if self.grammar.at_target(out):
                allowed = self.grammar.allowed["target"]
                token = int(allowed[self.grammar.choose("target", scores[allowed])])
            else:
                scores[list(self.grammar.chain_bans(out))] = float("-inf")
                token = int(scores.argmax())
            out.append(token)
            state.pending = [token]
            if token == self.eos:
                finish = "eos"
                break
            if out[-n:] == marker:
                finish = "stop"
                break
        if finish == "stop":
            for slot, (kind, token) in enumerate(self.grammar.slots()):
                if kind == "token":
                    state.pending.append(token)
                    out.append(token)
                    continue
                what = self.grammar.narrow(kind, slot, out, speed)
                allowed = self.grammar.allowed[kind][self.grammar.within(what)]
                scores = self._step(state)
                token = int(allowed[self.grammar.choose(kind, scores[allowed])])
                out.append(token)
                state.pending = [token]
        text = self.lm.tokenizer.decode(out, skip_special_tokens=True)
        return Generation(text, len(ids), len(out), time.perf_counter() - start, finish)
