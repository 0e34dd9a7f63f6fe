"""Which prompts file a model directory was trained with. No torch here: an episode that plans through the
planning service needs only this."""
from __future__ import annotations

from pathlib import Path

MODEL_PROMPTS = "prompts.yaml"  # the prompts file a model (or adapter) was trained with, kept in its directory


def trained_prompts(model: str | Path, adapter: str | Path | None = None) -> Path | None:
    """The prompts file the adapter, else the model, was trained with (None when neither directory has one)."""
    dirs = [Path(d) for d in (adapter, model) if d is not None]
    return next((d / MODEL_PROMPTS for d in dirs if (d / MODEL_PROMPTS).is_file()), None)
