"""`sumo-drive board`: build the evaluation board (a static web site) from run folders, and optionally serve it."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sumo_drive.commands.common import count

DEFAULT_PORT = 8000


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port '{text}' is not an integer") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"--port must be in 0..65535, got {text}")
    return value


def add_parser(sub) -> None:
    p = sub.add_parser("board", help="build a web page of runs: every run, scenario and planner decision")
    p.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="folders written by 'sumo-drive eval --out' or 'sumo-drive run --out'")
    p.add_argument("--out", type=Path, required=True, help="the site's folder (new, empty, or an earlier board)")
    p.add_argument("--serve", action="store_true", help="then serve it on 127.0.0.1 until interrupted")
    p.add_argument("--port", type=_port, default=DEFAULT_PORT,
                   help=f"with --serve: the port (default {DEFAULT_PORT}; 0 picks a free one)")
    p.add_argument("--workers", type=count("--workers"), default=1,
                   help="processes that read and encode the episodes (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args) -> int:
    from eval.board.site import build_site
    summary = _build(args, build_site)
    print(f"board of {summary.runs} run(s), {summary.episodes} episodes ({summary.replays} replays) in {summary.path}: "
          f"{summary.bytes / 1e6:.1f} MB, built in {summary.seconds:.1f} s; open {summary.path / 'index.html'}")
    if not args.serve:
        return 0
    from eval.board.serve import make_server
    server = make_server(args.out, args.port)
    host, port = server.server_address[:2]
    print(f"serving http://{host}:{port}/ (Ctrl-C stops)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def _build(args, build_site):
    if args.quiet or not sys.stderr.isatty():
        return build_site(args.run_dirs, args.out, workers=args.workers)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
    with Progress(TextColumn("board"), BarColumn(), MofNCompleteColumn(), console=Console(stderr=True),
                  transient=True) as bar:
        task = bar.add_task("episodes", total=None)
        return build_site(args.run_dirs, args.out, lambda done, total: bar.update(task, completed=done, total=total),
                          args.workers)
