"""A decoder's answer to one prompt. No torch here: the planning service's clients unpickle it."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Generation:
    """One prompt's output. `latency_s` is the wall time of the call that produced it (the whole batch)."""

    text: str
    prompt_tokens: int
    generated_tokens: int
    latency_s: float
    finish: str  # "stop" (the caller's criterion), "eos" or "length"
