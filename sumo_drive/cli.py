"""The `sumo-drive` command line."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agent.config_files import ConfigError
from agent.networks import AUTO_ROUTE, bundled_networks, resolve_network, resolve_route

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line and exits 2."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse's hook
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_USAGE)


def _fail(message: str) -> int:
    sys.stderr.write(f"sumo-drive: error: {message}\n")
    return EXIT_USAGE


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


def _positive(name: str):
    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} '{text}' is not a number") from None
        if not value > 0 or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"{name} must be a positive finite number, got {text}")
        return value
    return check


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sumo-drive", description="Drive a car closed-loop in SUMO with a planner that explains "
                                                    "itself, and measure how well it drives.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    sub.add_parser("nets", help="list bundled networks and their ego routes")
    run = sub.add_parser("run", help="drive one or more closed-loop episodes and print a summary")
    run.add_argument("--net", default="intersection",
                     help="bundled network name, 'all', or a path to any .sumocfg (default: intersection)")
    run.add_argument("--route", default=None,
                     help="ego route name, 'all', or 'auto' (pick one from the scenario's demand); default: first")
    run.add_argument("--planner", default="rule", help="rule | expert | constant (default: rule)")
    run.add_argument("--seed", "--seeds", dest="seed", default="0", help="seed, range (0-2) or list (0,1,2)")
    run.add_argument("--duration", type=_positive("--duration"), default=60.0, help="seconds of planner control")
    run.add_argument("--warmup", type=_positive("--warmup"), default=3.0, help="seconds SUMO drives the ego first")
    run.add_argument("--replan-period", type=_positive("--replan-period"), default=0.5, help="seconds between plans")
    run.add_argument("--out", type=Path, default=None, help="write log.jsonl, metrics.json, timing.json here")
    run.add_argument("--gui", action="store_true", help="watch in sumo-gui (needs the optional 'sumo' extra)")
    run.add_argument("--vs-expert", action="store_true",
                     help="also drive the SUMO expert on each seed and report progress relative to it")
    run.add_argument("--quiet", action="store_true", help="print only the summary table")
    return parser


def _cmd_nets() -> int:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="bundled networks")
    for col in ("network", "route", "edges", "depart (s)", "description"):
        table.add_column(col)
    for name, net in bundled_networks().items():
        for i, (rname, route) in enumerate(net.routes.items()):
            table.add_row(name if i == 0 else "", rname, str(len(route.edges)), f"{route.depart:g}",
                          route.description or (net.description if i == 0 else ""))
    Console().print(table)
    return 0


def _episodes(args) -> list[tuple]:
    """(network, route or None for auto) pairs the arguments ask for."""
    networks = list(bundled_networks().values()) if args.net == "all" else [resolve_network(args.net)]
    if not networks:
        raise ConfigError("no bundled networks found")
    pairs = []
    for net in networks:
        if args.route == "all":
            if not net.routes:
                raise ConfigError(f"network '{net.name}' has no named routes; use --route auto")
            pairs += [(net, r) for r in net.routes.values()]
        elif args.route == AUTO_ROUTE or (args.route is None and not net.routes):
            pairs.append((net, None))
        else:
            pairs.append((net, resolve_route(net, args.route)))
    return pairs


def _cmd_run(args) -> int:
    from agent.episode import Episode, EpisodeConfig, write_outputs
    from agent.planners import make_planner
    from sumo_drive.summary import print_summary

    seeds = parse_seeds(args.seed)
    try:
        make_planner(args.planner)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    pairs = _episodes(args)
    rows = []
    for net, route in pairs:
        for seed in seeds:
            config = EpisodeConfig(network=net, route=route, seed=seed, duration=args.duration, warmup=args.warmup,
                                   replan_period=args.replan_period, gui=args.gui)
            out_dir = None
            if args.out is not None:
                single = len(pairs) == 1 and len(seeds) == 1
                out_dir = args.out if single else args.out / f"{net.name}__{route.name if route else 'auto'}__s{seed}"
                out_dir.mkdir(parents=True, exist_ok=True)
            if not args.quiet:
                print(f"driving {net.name} / {route.name if route else 'auto'} / seed {seed} with {args.planner} ...",
                      file=sys.stderr)
            log = open(out_dir / "log.jsonl", "w") if out_dir else None
            try:
                result = Episode(config, make_planner(args.planner), log).run()
            finally:
                if log:
                    log.close()
            if out_dir:
                write_outputs(result, out_dir)
            expert = None
            if args.vs_expert:
                expert = Episode(config, make_planner("expert")).run()
            rows.append((result, expert))
    print_summary(rows)
    return 0 if all(r.status != "error" for r, _ in rows) else 1


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["run", *(argv or [])])
    try:
        if args.command == "nets":
            return _cmd_nets()
        return _cmd_run(args)
    except ConfigError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
