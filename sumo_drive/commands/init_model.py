"""`sumo-drive init-model`: configure an untrained compact Llama model (one token per number) for a dataset."""
from __future__ import annotations

import sys
from pathlib import Path

from agent.config_files import ConfigError
from sumo_drive.commands.common import count


def add_parser(sub) -> None:
    p = sub.add_parser("init-model", help="configure an untrained compact model and its tokenizer for a dataset "
                                          "(then: sumo-drive train --full --base OUT ...)")
    p.add_argument("--data", type=Path, required=True, help="dataset folder (its train.jsonl gives the vocabulary)")
    p.add_argument("--out", type=Path, required=True, help="model directory to write")
    p.add_argument("--prompts", type=Path, default=None, help="the prompts file the dataset was made with")
    p.add_argument("--hidden", type=count("--hidden"), default=256, help="hidden size (default: 256)")
    p.add_argument("--layers", type=count("--layers"), default=4, help="transformer layers (default: 4)")
    p.add_argument("--heads", type=count("--heads"), default=4, help="attention heads (default: 4)")
    p.add_argument("--intermediate", type=count("--intermediate"), default=768, help="MLP width (default: 768)")
    p.add_argument("--context", type=count("--context"), default=1024, help="context length (default: 1024)")
    p.add_argument("--seed", type=int, default=0, help="initialisation seed (default: 0)")


def main(args) -> int:
    from agent.instruct.settings import load_prompts
    from agent.llm.compact import CompactShape, build_compact_model

    if args.hidden % args.heads:
        raise ConfigError(f"--hidden {args.hidden} is not a multiple of --heads {args.heads}")
    if args.out.exists() and any(args.out.iterdir()):
        raise ConfigError(f"{args.out}: not empty (choose another --out)")
    shape = CompactShape(args.hidden, args.layers, args.heads, args.intermediate, args.context, args.seed)
    info = build_compact_model(args.data, load_prompts(args.prompts), args.out, shape)
    print(f"wrote {args.out}: {info['parameters']:,} parameters, vocabulary {info['vocabulary']:,} "
          f"({info['number_tokens']:,} numbers), longest sample {info['longest_sample_tokens']} tokens",
          file=sys.stderr)
    return 0
