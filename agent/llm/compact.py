"""A compact Llama-architecture model configured and initialised by the project, to be trained fully on its data.

The tokenizer (agent.llm.numeric_tokenizer) gives every number one token. Number tokens start from an embedding
that encodes their value (sines and cosines of the value at geometric frequencies, plus a little noise so that
'0.0' and '0.00' differ); with tied input/output embeddings, values close to each other start with similar
embeddings and similar output scores. The directory written is an ordinary Hugging Face model directory
(config.json, model.safetensors, tokenizer.json) that agent.llm.model.load_model reads.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from agent.config_files import ConfigError
from agent.instruct.settings import PromptSettings
from agent.llm import numeric_tokenizer as nt
from agent.llm.train import read_split

POSITION_RANGE = 200.0  # m (and m/s): numbers written at position/speed/distance precision, -200 ... 200
YAW_RANGE = 3.2  # rad: numbers written at yaw precision
BUILD_INFO = "compact_model.json"


@dataclass(frozen=True)
class CompactShape:
    hidden: int = 256
    layers: int = 4
    heads: int = 4
    intermediate: int = 768
    context: int = 1024
    seed: int = 0


def number_grids(settings: PromptSettings) -> list[list[str]]:
    """The grids of numbers the prompts file can write, one per distinct precision."""
    p = settings.precision
    wide = {p.position, p.speed, p.accel, p.distance, p.trajectory_position}
    narrow = {p.yaw, p.trajectory_yaw} - wide
    return ([nt.number_grid(POSITION_RANGE, d) for d in sorted(wide)]
            + [nt.number_grid(YAW_RANGE, d) for d in sorted(narrow)])


def value_embedding(values: torch.Tensor, dim: int, scale: float) -> torch.Tensor:
    """(n,) values -> (n, dim) sines and cosines at frequencies from 1/(2 * POSITION_RANGE) to 20 per unit."""
    half = dim // 2
    freqs = torch.logspace(math.log10(1.0 / (2 * POSITION_RANGE)), math.log10(20.0), half)
    angles = values[:, None] * freqs[None, :] * 2 * math.pi
    out = torch.zeros(len(values), dim)
    out[:, 0:2 * half:2], out[:, 1:2 * half:2] = torch.sin(angles), torch.cos(angles)
    return out * scale


def build_compact_model(data: Path, settings: PromptSettings, out: Path, shape: CompactShape = CompactShape()) -> dict:
    """Write an untrained compact model for the dataset in `data` (its train split gives the vocabulary)."""
    from transformers import GenerationConfig, LlamaConfig, LlamaForCausalLM

    rows = read_split(Path(data) / "train.jsonl")
    if not rows:
        raise ConfigError(f"{data}/train.jsonl: no rows")
    texts = [settings.prompt(r["instruction"], r["input"], r["output"]) for r in rows]
    vocab = nt.build_vocabulary(texts, number_grids(settings))
    tokenizer = nt.make_tokenizer(vocab)
    longest = max(len(nt.pieces(t)) for t in texts) + 2
    if longest > shape.context:
        raise ConfigError(f"{data}: a sample has {longest} tokens, more than the context of {shape.context}")
    ids = {piece: i for i, piece in enumerate(vocab)}
    config = LlamaConfig(vocab_size=len(vocab), hidden_size=shape.hidden, intermediate_size=shape.intermediate,
                         num_hidden_layers=shape.layers, num_attention_heads=shape.heads,
                         num_key_value_heads=shape.heads, max_position_embeddings=shape.context,
                         tie_word_embeddings=True, bos_token_id=ids[nt.BOS], eos_token_id=ids[nt.EOS],
                         pad_token_id=ids[nt.PAD])
    torch.manual_seed(shape.seed)
    model = LlamaForCausalLM(config)
    numbers = nt.number_values(vocab)
    with torch.no_grad():
        emb = model.get_input_embeddings().weight
        index = torch.tensor(list(numbers))
        values = torch.tensor(list(numbers.values()), dtype=torch.float32)
        std = config.initializer_range
        emb[index] = value_embedding(values, shape.hidden, std * math.sqrt(2)) + 0.25 * std * torch.randn(
            len(index), shape.hidden)
    model.generation_config = GenerationConfig(bos_token_id=ids[nt.BOS], eos_token_id=ids[nt.EOS],
                                               pad_token_id=ids[nt.PAD])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out, safe_serialization=True)
    tokenizer.save_pretrained(out)
    info = {"shape": asdict(shape), "vocabulary": len(vocab), "number_tokens": len(numbers),
            "parameters": sum(p.numel() for p in model.parameters()), "longest_sample_tokens": longest,
            "prompts": str(settings.path), "data": str(data)}
    (out / BUILD_INFO).write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return info
