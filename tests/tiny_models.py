"""A tiny randomly initialised Llama and its byte-level BPE tokenizer, built and saved inside the tests."""
from __future__ import annotations

import json
from pathlib import Path

import torch
import transformers
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, processors, trainers

TEXTS = [
    "Below is an instruction. ### Instruction: plan the ego's trajectory. ### Input: speed 5.2 m/s, light red.",
    "### Response: 1. go straight 2. no object 3. stop at the line 4. decelerate Trajectory: [[1.0, 0.0, 0.00]]",
    "poses [2.5, -0.3, 0.01], [5.1, -0.6, 0.02] turn left turn right keep speed accelerate",
]


def tokenizer_dir(out: Path) -> Path:
    """A byte-level BPE tokenizer trained on TEXTS with BOS added, pad == eos (as SmolLM2)."""
    tok = Tokenizer(models.BPE())
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=300, special_tokens=["<s>", "</s>"],
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    tok.train_from_iterator(TEXTS, trainer)
    tok.post_processor = processors.TemplateProcessing(single="<s> $A", special_tokens=[("<s>", 0)])
    fast = transformers.PreTrainedTokenizerFast(tokenizer_object=tok, bos_token="<s>", eos_token="</s>",
                                                pad_token="</s>")
    fast.save_pretrained(out)
    return out


def model_dir(out: Path, seed: int = 0, **config) -> Path:
    """A saved tiny LlamaForCausalLM (hidden 32, 2 layers) with the tiny tokenizer.

    Weights drawn with std 0.2 instead of 0.02: with an lm_head that small, LoRA alone cannot move the logits.
    """
    tokenizer_dir(out)
    vocab = len(transformers.AutoTokenizer.from_pretrained(out))
    settings = dict(vocab_size=vocab, hidden_size=32, intermediate_size=64, num_hidden_layers=2,
                    num_attention_heads=4, num_key_value_heads=2, max_position_embeddings=256,
                    bos_token_id=0, eos_token_id=1, pad_token_id=1, tie_word_embeddings=False,
                    initializer_range=0.2)
    settings.update(config)
    torch.manual_seed(seed)
    transformers.LlamaForCausalLM(transformers.LlamaConfig(**settings)).save_pretrained(out)
    return out


def write_data(folder: Path, n_train: int = 6, n_validation: int = 2) -> Path:
    """train.jsonl / validation.jsonl / test.jsonl rows (instruction, input, output, meta) on the tiny vocabulary."""
    folder.mkdir(parents=True, exist_ok=True)
    for split, n in (("train", n_train), ("validation", n_validation), ("test", 1)):
        rows = [{"instruction": "plan the ego's trajectory.", "input": f"speed {i}.2 m/s, light red.",
                 "output": f"4. decelerate Trajectory: [[{i}.0, 0.0, 0.00]]", "meta": {"i": i}} for i in range(n)]
        (folder / f"{split}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return folder
