"""`sumo-drive run`: drive closed-loop episodes and print a summary."""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from agent.config_files import ConfigError
from agent.networks import (AUTO_ROUTE, bundled_networks, check_route_edges, demand_depart, resolve_network,
                            resolve_route)
from agent.planners import PLANNER_NAMES
from sumo_drive.commands.common import (add_model_arguments, parse_seeds, planner_from_args, positive,
                                        stop_on_interrupt)


def add_drive_arguments(parser) -> None:
    """The planner, duration and output options that `run` and `attach` share."""
    parser.add_argument("--planner", default="rule", metavar="PLANNER",
                        help=f"{', '.join(PLANNER_NAMES)}: the rule planner, SUMO's own driver, 20 m/s straight "
                             "ahead (blind), the language model behind the safety shield, the same without it, or "
                             "the model's trajectory competing with the rule planner's proposals")
    add_model_arguments(parser)
    parser.add_argument("--duration", type=positive("--duration"), default=60.0, help="seconds of planner control")
    parser.add_argument("--warmup", type=positive("--warmup"), default=3.0,
                        help="seconds SUMO drives the ego first")
    parser.add_argument("--replan-period", type=positive("--replan-period"), default=0.5,
                        help="seconds between plans")
    parser.add_argument("--out", type=Path, default=None,
                        help="write log.jsonl, metrics.json, timing.json (one sub-folder per episode when several), "
                             "summary.csv and summary.json here; with run, SUMO's own log and outputs go to its "
                             "sumo/")
    parser.add_argument("--wide", action="store_true", help="print every figure of the summary, not the key ones")
    parser.add_argument("--quiet", action="store_true", help="print only the summary table (no progress bar)")


def add_parser(sub) -> None:
    run = sub.add_parser("run", help="drive one or more closed-loop episodes and print a summary")
    run.add_argument("--net", default="intersection",
                     help="bundled network name, 'all', or a path to any .sumocfg (default: intersection)")
    run.add_argument("--route", default=None,
                     help="ego route name, 'all', or 'auto' (pick one from the scenario's demand); default: the "
                          "network's first route, 'auto' for a scenario without named routes")
    run.add_argument("--ego", default=None, metavar="VEHICLE_ID",
                     help="take over this vehicle of the scenario's own demand when it departs; its route becomes "
                          "the ego's (instead of --route)")
    add_drive_arguments(run)
    run.add_argument("--seed", "--seeds", dest="seed", default="0", help="seed, range (0-2) or list (0,1,2)")
    run.add_argument("--gui", action="store_true", help="watch in sumo-gui (needs the optional 'sumo' extra)")
    run.add_argument("--vs-expert", action="store_true",
                     help="also drive the SUMO expert on each seed and report progress relative to it")
    run.add_argument("--render", type=Path, default=None,
                     help="draw each episode into FILE.gif or FILE.mp4 while it drives (off by default)")
    run.add_argument("--verbose", action="store_true",
                     help="show SUMO's own console text (otherwise it goes to OUT/sumo/sumo.log, or nowhere)")


def _episodes(args) -> list[tuple]:
    """(network, route or None for auto or --ego) pairs the arguments ask for, checked before SUMO starts."""
    networks = list(bundled_networks().values()) if args.net == "all" else [resolve_network(args.net)]
    if not networks:
        raise ConfigError("no bundled networks found")
    if args.ego is not None:
        if args.route is not None:
            raise ConfigError("--ego and --route both name the ego's route; give one")
        if len(networks) != 1:
            raise ConfigError("--ego names a vehicle of one scenario; give --net NAME or PATH.sumocfg, not 'all'")
        return [(networks[0], None)]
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
    for net, route in pairs:
        if route is not None:
            check_route_edges(net, route)
    return pairs


def main(args) -> int:
    from agent.episode import EpisodeConfig

    seeds = parse_seeds(args.seed)
    pairs = _episodes(args)
    if args.render is not None:
        from eval.rendering.animate import ANIMATION_FORMATS, check_output
        check_output(args.render)
        if args.render.suffix.lower() not in ANIMATION_FORMATS:
            raise ConfigError(f"--render {args.render}: expected {' or '.join(ANIMATION_FORMATS)}")
    depart = demand_depart(pairs[0][0], args.ego) if args.ego is not None else None
    planner = planner_from_args(args)
    configs = [EpisodeConfig(network=net, route=route, seed=seed, duration=args.duration, warmup=args.warmup,
                             replan_period=args.replan_period, gui=args.gui, ego_vehicle=args.ego, ego_depart=depart)
               for net, route in pairs for seed in seeds]
    return report(*drive(configs, planner, args), args)


def episode_tag(config) -> str:
    """network__route__sSEED: the name of an episode's sub-folder and animation."""
    route = config.ego_vehicle or (config.route.name if config.route else "auto")
    return f"{config.network.name}__{route}__s{config.seed}"


def drive(configs: list, planner, args) -> tuple[list, bool]:
    """Drive each episode (with the expert beside it under --vs-expert) and write what --out and --render ask for.
    Ctrl-C ends the running episode cleanly, keeps what it measured and skips the rest. Returns the (result,
    expert) rows and whether Ctrl-C was pressed."""
    from agent.episode import Episode
    from agent.planners import make_planner
    from sumo_drive.progress import DriveProgress

    rows = []
    single = len(configs) == 1
    with stop_on_interrupt() as interrupted, DriveProgress(enabled=not args.quiet) as progress:
        for config in configs:
            out_dir = None
            if args.out is not None:
                out_dir = args.out if single else args.out / episode_tag(config)
                out_dir.mkdir(parents=True, exist_ok=True)
                config = replace(config, sumo_output=out_dir / "sumo")
            config = replace(config, verbose=getattr(args, "verbose", False))
            result = _drive_one(config, planner, args, out_dir, single, progress, interrupted)
            expert = None
            if getattr(args, "vs_expert", False) and result.status != "interrupted":
                expert = Episode(replace(config, sumo_output=None), make_planner("expert"),
                                 should_stop=interrupted).run()
            rows.append((result, expert))
            if interrupted():
                break
        return rows, interrupted()


def report(rows: list, interrupted: bool, args) -> int:
    """Print the summary (and write summary.csv / summary.json under --out); the exit status: 130 after Ctrl-C,
    1 when an episode ended in an error, else 0."""
    from sumo_drive.summary import print_summary, write_summary

    print_summary(rows, wide=args.wide)
    if args.out is not None:
        write_summary(rows, args.out)
    if interrupted:
        return 130
    return 0 if all(r.status != "error" for r, _ in rows) else 1


def _drive_one(config, planner, args, out_dir: Path | None, single: bool, progress, interrupted):
    from agent.episode import Episode, write_outputs
    from agent.episode_log import JsonlEpisodeLog
    from eval.jobs.run_log import episode_title

    title = episode_title(config.network.name, config.ego_vehicle or (config.route.name if config.route else "auto"),
                          planner.name, config.seed)
    if not args.quiet and not sys.stderr.isatty():
        print(f"driving {title} ...", file=sys.stderr)
    log = open(out_dir / "log.jsonl", "w") if out_dir else None
    live = None
    if getattr(args, "render", None) is not None:
        from agent.sumocfg import net_file_of
        from eval.rendering.animate import LiveRender
        path = args.render if single else args.render.with_name(f"{args.render.stem}__{episode_tag(config)}"
                                                                f"{args.render.suffix}")
        live = LiveRender(path, net_file_of(config.network.sumocfg), title)
    try:
        observers = tuple(o for o in (JsonlEpisodeLog(log) if log else None, live) if o is not None)
        episode = Episode(config, planner, observers, should_stop=interrupted)
        progress.track(episode, title)
        result = episode.run()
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
    return result
