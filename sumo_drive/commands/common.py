"""Helpers shared by the sub-commands: one-line errors and argument types."""
from __future__ import annotations

import argparse
import sys

from agent.config_files import ConfigError

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line and exits 2."""

    def error(self, message: str) -> None:
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_USAGE)


def parse_seeds(text: str) -> list[int]:
    """'3' -> [3]; '0-2' -> [0, 1, 2]; '0,4,7' -> [0, 4, 7]."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                seeds += list(range(int(lo), int(hi) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise ConfigError(f"--seed '{text}': expected an integer, a range like 0-2 or a list like 0,1,2") from None
    if not seeds or any(s < 0 for s in seeds):
        raise ConfigError(f"--seed '{text}': seeds must be non-negative integers")
    return seeds


def positive(name: str):
    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} '{text}' is not a number") from None
        if not value > 0 or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"{name} must be a positive finite number, got {text}")
        return value
    return check


def count(name: str):
    """An argparse type for a whole number >= 1, with one-line errors naming the option."""
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} '{text}' is not an integer") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} must be at least 1, got {text}")
        return value
    return check


def add_model_arguments(parser, shield_flag: bool = True) -> None:
    """The options of the LLM planners (llm, llm-raw, hybrid)."""
    parser.add_argument("--model", default=None,
                        help="model directory of the LLM planners (default: the bundled models/sumo-drive-compact)")
    parser.add_argument("--adapter", default=None, help="LoRA adapter directory applied to --model")
    if not shield_flag:
        return
    parser.add_argument("--no-shield", action="store_true",
                        help="with --planner llm: drive the model's trajectory even where the shield would replace "
                             "it (the same as --planner llm-raw)")


def planner_name(args) -> str:
    return "llm-raw" if args.no_shield and args.planner == "llm" else args.planner


def planner_from_args(args):
    """The planner the arguments name (a bad name or model directory is a ConfigError)."""
    from agent.planners import make_planner

    try:
        return make_planner(planner_name(args), args.model, args.adapter)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
