"""Text generation: greedy by default (top-p 0.75 when sampling), caller-given stop, cached constant prefix, batches.

A `Generator` may hold a constant prompt prefix (the instruction): its key/value cache is computed once and
deep-copied into every call, after checking that each prompt's token ids start with exactly the prefix's ids.
A batch is laid out as [prefix | left padding | rest of the prompt]; position ids follow the attention mask, so a
padded row computes the same as the row alone.
"""
from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence

import torch
from transformers import DynamicCache, GenerationConfig, LogitsProcessor, LogitsProcessorList, StoppingCriteria

from agent.llm.generation import Generation  # noqa: F401 (the decoders' answer, imported from here too)
from agent.llm.model import LanguageModel

TOP_P = 0.75
Stop = str | Callable[[str], bool]
# (generated ids so far (batch, n), next-token scores (batch, vocab)) -> scores
LogitsHook = Callable[[torch.LongTensor, torch.FloatTensor], torch.FloatTensor]


class _StopWhen(StoppingCriteria):
    """Stops each row once the caller's criterion holds on its decoded new text; remembers where."""

    def __init__(self, stop: Stop, tokenizer, prompt_length: int):
        self.test = (lambda text: stop in text) if isinstance(stop, str) else stop
        self.tokenizer = tokenizer
        self.prompt_length = prompt_length
        self.stopped_at: dict[int, int] = {}

    def __call__(self, input_ids, scores, **kwargs) -> torch.BoolTensor:
        new = input_ids[:, self.prompt_length:]
        done = torch.zeros(len(new), dtype=torch.bool, device=input_ids.device)
        for row, ids in enumerate(new):
            if row in self.stopped_at:
                done[row] = True
            elif self.test(self.tokenizer.decode(ids, skip_special_tokens=True)):
                self.stopped_at[row] = len(ids)
                done[row] = True
        return done


class _Hook(LogitsProcessor):
    """Hands the caller's hook only the generated ids."""

    def __init__(self, hook: LogitsHook, prompt_length: int):
        self.hook = hook
        self.prompt_length = prompt_length

    def __call__(self, input_ids, scores):
        return self.hook(input_ids[:, self.prompt_length:], scores)


def encode(lm: LanguageModel, text: str) -> list[int]:
    """Token ids of a prompt as generation sees it (with the tokenizer's BOS)."""
    return lm.tokenizer(text, add_special_tokens=True)["input_ids"]


def eos_ids(lm: LanguageModel) -> list[int]:
    """The ids that end an answer: the tokenizer's EOS and those the model's generation config declares."""
    declared = lm.model.generation_config.eos_token_id
    declared = declared if isinstance(declared, list) else [declared]
    return sorted({lm.tokenizer.eos_token_id, *declared} - {None})


def prefix_cache(lm: LanguageModel, ids: list[int]) -> DynamicCache:
    """The key/value cache of a constant prompt prefix (deep-copy it per call: generation extends it)."""
    cache = DynamicCache(config=lm.model.config)
    with torch.no_grad():
        lm.model(input_ids=torch.tensor([ids], device=lm.device), cache=cache, use_cache=True)
    return cache


class Generator:
    """Generates continuations of prompts with one loaded model; `prefix` is the constant start of every prompt."""

    def __init__(self, lm: LanguageModel, prefix: str | None = None):
        self.lm = lm
        tok = lm.tokenizer
        self.pad_id = tok.pad_token_id if tok.pad_token_id is not None else tok.eos_token_id
        self.eos_ids = eos_ids(lm)
        self.prefix_ids: list[int] = []
        self.prefix_cache: DynamicCache | None = None
        if prefix:
            self.prefix_ids = encode(lm, prefix)
            self.prefix_cache = prefix_cache(lm, self.prefix_ids)

    def _encode(self, text: str) -> list[int]:
        return encode(self.lm, text)

    def generate(self, prompts: str | Sequence[str], *, max_new_tokens: int = 512, stop: Stop | None = None,
                 temperature: float = 0.0, top_p: float = TOP_P,
                 logits_hook: LogitsHook | None = None) -> list[Generation]:
        """One Generation per prompt: greedy when temperature is 0, else sampling at that temperature with top-p."""
        start = time.perf_counter()
        prompts = [prompts] if isinstance(prompts, str) else list(prompts)
        encoded = [self._encode(p) for p in prompts]
        p = len(self.prefix_ids)
        for ids in encoded:
            if ids[:p] != self.prefix_ids:
                raise ValueError("prompt does not start with the token ids of the cached prefix")
        width = max(len(ids) for ids in encoded) - p
        rows = [self.prefix_ids + [self.pad_id] * (width + p - len(ids)) + ids[p:] for ids in encoded]
        masks = [[1] * p + [0] * (width + p - len(ids)) + [1] * (len(ids) - p) for ids in encoded]
        device = self.lm.device
        input_ids = torch.tensor(rows, device=device)
        length = input_ids.shape[1]
        kwargs = {}
        if self.prefix_cache is not None:
            cache = copy.deepcopy(self.prefix_cache)
            if len(rows) > 1:
                cache.batch_repeat_interleave(len(rows))
            kwargs["cache"] = cache
        stopper = _StopWhen(stop, self.lm.tokenizer, length) if stop is not None else None
        config = GenerationConfig(max_new_tokens=max_new_tokens, do_sample=temperature > 0, num_beams=1,
                                  temperature=temperature if temperature > 0 else None,
                                  top_p=top_p if temperature > 0 else None, top_k=None,
                                  pad_token_id=self.pad_id, eos_token_id=self.eos_ids)
        with torch.no_grad():
            output = self.lm.model.generate(
                input_ids=input_ids, attention_mask=torch.tensor(masks, device=device), generation_config=config,
                stopping_criteria=[stopper] if stopper else None,
                logits_processor=LogitsProcessorList([_Hook(logits_hook, length)]) if logits_hook else None,
                **kwargs)
        new = output[:, length:].tolist()
        results = []
        latency = time.perf_counter() - start
        for row, (ids, prompt) in enumerate(zip(new, encoded)):
            n, finish = self._end(ids, row, stopper)
            text = self.lm.tokenizer.decode(ids[:n], skip_special_tokens=True)
            results.append(Generation(text, len(prompt), n, latency, finish))
        return results

    def _end(self, ids: list[int], row: int, stopper: _StopWhen | None) -> tuple[int, str]:
        """(tokens this row generated, why it ended); rows that end early are filled with padding."""
        if stopper is not None and row in stopper.stopped_at:
            return stopper.stopped_at[row], "stop"
        ends = [i for i, token in enumerate(ids) if token in self.eos_ids]
        if ends:
            return ends[0] + 1, "eos"
        return len(ids), "length"
