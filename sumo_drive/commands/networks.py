"""`sumo-drive networks`: generate seeded training networks (layouts, demand, ego routes) into a data folder."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from sumo_drive.commands.common import count, parse_seeds


def add_parser(sub) -> None:
    p = sub.add_parser("networks", help="generate seeded SUMO networks with demand and ego routes (training data)")
    p.add_argument("--out", type=Path, default=Path("data/nets"), help="output folder (default: data/nets)")
    p.add_argument("--seeds", default="0-199", help="seed range (0-199) or list; the seed picks the layout kind")
    p.add_argument("--workers", type=count("--workers"), default=os.cpu_count() or 1, help="parallel networks")
    p.add_argument("--held-out", action="store_true",
                   help="write the unseen suite's held-out seeds (from 900000 on) into a held-out folder, which "
                        "no dataset reads")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from eval.netgen.batch import generate_many, write_summary
    from eval.netgen.tools import sumo_home

    seeds = parse_seeds(args.seeds)
    sumo_home()  # the SUMO tools are installed, or one line says how to get them
    console = Console(file=sys.stdout)
    columns = (TextColumn("networks"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, transient=True, disable=args.quiet, console=console) as bar:
        task = bar.add_task("networks", total=len(seeds))

        def progress(seed: int, record: dict | None, error: str) -> None:
            bar.update(task, advance=1)
            if error:
                console.print(f"seed {seed}: {error}")

        failed = generate_many(seeds, args.out, args.held_out, args.workers, progress)
    table = write_summary(args.out)
    print(table, end="")
    console.print(f"{len(seeds) - len(failed)} of {len(seeds)} networks in {args.out}/ "
                  f"(table in {args.out / 'summary.md'})" + (f"; failed: {sorted(failed)}" if failed else ""))
    return 1 if failed else 0
