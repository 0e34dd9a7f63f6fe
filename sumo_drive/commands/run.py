"""`sumo-drive run`: drive closed-loop episodes and print a summary."""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from agent.config_files import ConfigError
from agent.networks import AUTO_ROUTE, bundled_networks, resolve_network, resolve_route
from sumo_drive.commands.common import add_model_arguments, parse_seeds, planner_from_args, positive


def add_parser(sub) -> None:
    run = sub.add_parser("run", help="drive one or more closed-loop episodes and print a summary")
    run.add_argument("--net", default="intersection",
                     help="bundled network name, 'all', or a path to any .sumocfg (default: intersection)")
    run.add_argument("--route", default=None,
                     help="ego route name, 'all', or 'auto' (pick one from the scenario's demand); default: first")
    run.add_argument("--planner", default="rule", help="rule | expert | constant | llm | hybrid (default: rule)")
    add_model_arguments(run)
    run.add_argument("--seed", "--seeds", dest="seed", default="0", help="seed, range (0-2) or list (0,1,2)")
    run.add_argument("--duration", type=positive("--duration"), default=60.0, help="seconds of planner control")
    run.add_argument("--warmup", type=positive("--warmup"), default=3.0, help="seconds SUMO drives the ego first")
    run.add_argument("--replan-period", type=positive("--replan-period"), default=0.5, help="seconds between plans")
    run.add_argument("--out", type=Path, default=None, help="write log.jsonl, metrics.json, timing.json here")
    run.add_argument("--gui", action="store_true", help="watch in sumo-gui (needs the optional 'sumo' extra)")
    run.add_argument("--vs-expert", action="store_true",
                     help="also drive the SUMO expert on each seed and report progress relative to it")
    run.add_argument("--render", type=Path, default=None,
                     help="draw each episode into FILE.gif or FILE.mp4 while it drives (off by default)")
    run.add_argument("--quiet", action="store_true", help="print only the summary table")
    run.add_argument("--verbose", action="store_true",
                     help="show SUMO's own console text (otherwise it goes to OUT/sumo/sumo.log, or nowhere)")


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


def main(args) -> int:
    from agent.episode import Episode, EpisodeConfig, write_outputs
    from agent.episode_log import JsonlEpisodeLog
    from agent.planners import make_planner
    from eval.net_geometry import net_file_of
    from eval.run_log import episode_title
    from sumo_drive.summary import print_summary

    seeds = parse_seeds(args.seed)
    pairs = _episodes(args)
    if args.render is not None:
        from eval.animate import ANIMATION_FORMATS, LiveRender, check_output
        check_output(args.render)
        if args.render.suffix.lower() not in ANIMATION_FORMATS:
            raise ConfigError(f"--render {args.render}: expected {' or '.join(ANIMATION_FORMATS)}")
    planner = planner_from_args(args)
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
                config = replace(config, sumo_output=out_dir / "sumo")
            config = replace(config, verbose=args.verbose)
            if not args.quiet:
                print(f"driving {net.name} / {route.name if route else 'auto'} / seed {seed} with {args.planner} ...",
                      file=sys.stderr)
            log = open(out_dir / "log.jsonl", "w") if out_dir else None
            live = None
            if args.render is not None:
                tag = f"{net.name}__{route.name if route else 'auto'}__s{seed}"
                path = args.render if len(pairs) == 1 and len(seeds) == 1 else \
                    args.render.with_name(f"{args.render.stem}__{tag}{args.render.suffix}")
                title = episode_title(net.name, route.name if route else "auto", args.planner, seed)
                live = LiveRender(path, net_file_of(net.sumocfg), title)
            try:
                observers = tuple(o for o in (JsonlEpisodeLog(log) if log else None, live) if o is not None)
                result = Episode(config, planner, observers).run()
            finally:
                if log:
                    log.close()
                if live:
                    live.close()
                    if not args.quiet:
                        print(f"rendered {live.frames} frames into {live.path} "
                              f"({1000 * live.seconds / max(live.frames, 1):.0f} ms per frame)", file=sys.stderr)
            if out_dir:
                write_outputs(result, out_dir)
            expert = None
            if args.vs_expert:
                expert = Episode(config, make_planner("expert")).run()
            rows.append((result, expert))
    print_summary(rows)
    return 0 if all(r.status != "error" for r, _ in rows) else 1
