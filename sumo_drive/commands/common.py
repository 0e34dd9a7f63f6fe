"""Helpers shared by the sub-commands: one-line errors and argument types."""
from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
from contextlib import contextmanager

from agent.config_files import ConfigError

EXIT_FAILURE = 1
EXIT_USAGE = 2


class HelpFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, unless its text already speaks of one or there is none to show."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if not action.option_strings or "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line, `sumo-drive: error: ...`, and exits 2."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:
        message = re.sub(r"^argument (\S+?): (?=\1\b)", "", message)  # 'argument --x: --x must ...' names it once
        message = re.sub(r"^argument (\S+?): ", r"\1: ", message)
        sys.stderr.write(f"sumo-drive: error: {message}\n")
        sys.exit(EXIT_USAGE)


def parse_seeds(text: str, option: str = "--seed") -> list[int]:
    """'3' -> [3]; '0-2' -> [0, 1, 2]; '0,4,7' -> [0, 4, 7]."""
    seeds: list[int] = []
    for part in text.split(","):
        try:
            lo, hi = (int(v) for v in part.split("-", 1)) if "-" in part.strip()[1:] else (int(part), int(part))
        except ValueError:
            raise ConfigError(f"{option} '{text}': expected an integer, a range like 0-2 or a list like 0,1,2") \
                from None
        if hi < lo:
            raise ConfigError(f"{option} '{text}': the range {lo}-{hi} runs backwards (write {hi}-{lo})")
        seeds += list(range(lo, hi + 1))
    if not seeds or any(s < 0 for s in seeds):
        raise ConfigError(f"{option} '{text}': seeds must be non-negative integers")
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


@contextmanager
def stop_on_interrupt():
    """While active, the first Ctrl-C only asks the running episode to stop (it ends after its step, disconnects
    cleanly and keeps what it measured); a second one interrupts at once. Yields the question 'was it pressed?'."""
    pressed = threading.Event()

    def handler(signum, frame):
        if pressed.is_set():
            raise KeyboardInterrupt
        pressed.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield pressed.is_set
    finally:
        signal.signal(signal.SIGINT, previous)
