"""`sumo-drive render`: draw a logged episode as a top-down frame (.png) or an animation (.gif, .mp4)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agent.config_files import ConfigError
from sumo_drive.commands.common import count


def _time(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frame '{text}' is not a time in seconds") from None


def add_parser(sub) -> None:
    from eval.rendering.animate import DEFAULT_EVERY
    p = sub.add_parser("render", help="draw a logged episode: a frame (.png) or an animation (.gif, .mp4)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a directory written by 'sumo-drive run --out'")
    p.add_argument("--out", type=Path, required=True, help="FILE.png (one frame), FILE.gif or FILE.mp4")
    p.add_argument("--scenario", default=None, help="the episode's sub-folder when RUN_DIR holds several")
    p.add_argument("--frame", type=_time, default=None,
                   help="sim time (s) of the .png frame (default: the first collision or red light, else the first "
                        "event, else the last step)")
    p.add_argument("--every", type=count("--every"), default=DEFAULT_EVERY,
                   help=f"animate every N-th step (default: {DEFAULT_EVERY})")
    p.add_argument("--expert", type=Path, default=None,
                   help="run directory of the expert on the same seed (default: looked for next to RUN_DIR)")
    p.add_argument("--net", default=None, help="network name or .sumocfg, if not the one the run logged")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args) -> int:
    from eval.jobs.run_log import find_expert, load_run
    from eval.rendering.animate import check_output

    check_output(args.out)
    animation = args.out.suffix.lower() != ".png"
    if animation and args.frame is not None:
        raise ConfigError("--frame applies to a .png; an animation covers the whole episode")
    run = load_run(args.run_dir, args.scenario, args.net)
    found = find_expert(run, args.expert)
    expert = found[1] if found else None
    if found and not args.quiet:
        print(f"expert: {found[0]}", file=sys.stderr)
    if animation:
        frames = _animate(run, args, expert)
        if not args.quiet:
            print(f"wrote {args.out} ({frames} frames)", file=sys.stderr)
        return 0
    import imageio.v3 as iio

    from eval.rendering.frames import FrameRenderer
    from eval.rendering.net_geometry import load_net_geometry
    if args.frame is not None:
        i = run.index_at(args.frame)
    else:
        i = _first_event(run.rows)
    iio.imwrite(args.out, FrameRenderer(load_net_geometry(run.net_file), run.title).draw(run.rows, i, expert))
    if not args.quiet:
        print(f"wrote {args.out} (t={run.rows[i]['t']:g} s)", file=sys.stderr)
    return 0


def _first_event(rows: list[dict]) -> int:
    """The row of the first collision or red light, else of the first event, else the last row."""
    from eval.rendering.frames import ALERT_KINDS
    for kinds in (ALERT_KINDS, None):
        for k, row in enumerate(rows):
            if any(kinds is None or e.get("kind") in kinds for e in row.get("events", ())):
                return k
    return len(rows) - 1


def _animate(run, args, expert) -> int:
    from eval.rendering.animate import render_episode
    if args.quiet:
        return render_episode(run, args.out, args.every, expert)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
    columns = (TextColumn("rendering"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("frames", total=None)
        return render_episode(run, args.out, args.every, expert,
                              progress=lambda done, total: bar.update(task, completed=done, total=total))
