"""The `sumo-drive` command line: one module per sub-command under sumo_drive/commands/."""
from __future__ import annotations

import sys

from agent.config_files import ConfigError
from sumo_drive.commands import eval as eval_cmd
from sumo_drive.commands import attach, board, dataset, init_model, nets, render, run, train
from sumo_drive.commands.common import EXIT_USAGE, Parser

COMMANDS = {"run": run, "attach": attach, "nets": nets, "render": render, "eval": eval_cmd, "dataset": dataset,
            "init-model": init_model, "train": train, "board": board}


def build_parser() -> Parser:
    parser = Parser(prog="sumo-drive", description="Drive a car closed-loop in SUMO with a planner that explains "
                                                   "itself, and measure how well it drives.")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return COMMANDS[args.command].main(args)
    except ConfigError as exc:
        sys.stderr.write(f"sumo-drive: error: {exc}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
