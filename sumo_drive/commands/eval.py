"""`sumo-drive eval`: run a scenario suite with planners in open-loop, non-reactive and reactive closed loop, and
report nuPlan-style scores; compare runs; regenerate the frozen suites."""
from __future__ import annotations

import argparse
import importlib.util
import os
from pathlib import Path

from agent.config_files import ConfigError
from agent.planners import LLM_PLANNERS, PLANNER_NAMES
from eval.jobs.runner import DEFAULT_TIMEOUT
from eval.scenarios.networks import GENERATED
from sumo_drive.commands.common import add_model_arguments, count, parse_seeds, positive

MODE_CHOICES = ("open", "nr", "r", "all")


def add_parser(sub) -> None:
    p = sub.add_parser("eval", help="evaluate planners on a scenario suite (OLS / NR-CLS / R-CLS)")
    p.add_argument("--suite", default="smoke",
                   help="suite name in eval/scenarios/suites/ or a .yaml path (default: smoke)")
    p.add_argument("--planner", default="rule",
                   help="planner(s), comma-separated: rule, expert, constant, llm, llm-raw, hybrid")
    add_model_arguments(p, shield_flag=False)
    p.add_argument("--mode", default="all", type=_modes,
                   help="open (open loop), nr (non-reactive), r (reactive), a list like nr,r, or all (default)")
    p.add_argument("--per-type", type=count("--per-type"), default=None,
                   help="only the first N scenarios of each type in the suite (a quicker, still stratified run)")
    p.add_argument("--types", default=None,
                   help="only the scenarios of these types, comma-separated (see the suite's types table)")
    p.add_argument("--workers", type=count("--workers"), default=1, help="parallel jobs (one simulation per process)")
    p.add_argument("--out", type=Path, default=None, help="run folder: results.jsonl, logs, reports")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="local process pool or Ray")
    p.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray on 127.0.0.1)")
    p.add_argument("--timeout", type=positive("--timeout"), default=DEFAULT_TIMEOUT,
                   help="seconds per job before it is killed (the real city scenario's runs take up to 16 min)")
    p.add_argument("--gifs", action="store_true", help="animate the worst scenarios of the report into GIFs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--compare", nargs="+", type=Path, metavar="RUN", help="print runs' tables side by side")
    p.add_argument("--build-suites", action="store_true",
                   help="regenerate eval/scenarios/suites/ (mining runs, rule-planner runs for sumo14-hard) "
                        "under --out")
    p.add_argument("--seeds", default="1000-1009",
                   help="seeds mined by --build-suites (default 1000-1009: sumo14-random's, which no dataset may "
                        "drive; smoke is rebuilt only when seed 0 is mined)")
    p.add_argument("--no-hard", action="store_true", help="with --build-suites: leave sumo14-hard.yaml as it is")
    p.add_argument("--build-unseen", action="store_true",
                   help="regenerate eval/scenarios/suites/unseen.yaml (held-out generated networks and the real "
                        "scenarios; mining runs under --out)")


def _modes(text: str) -> tuple[str, ...]:
    """'all' or a comma-separated list of open, nr, r."""
    names = ("open", "nr", "r") if text == "all" else tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names or ("",) if n not in MODE_CHOICES[:3]]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown mode '{bad[0]}' (choose from open, nr, r, all or a list)")
    return names


def _planners(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    for n in names or ("",):
        if n not in PLANNER_NAMES:
            raise ConfigError(f"unknown planner '{n}' (choose from {', '.join(PLANNER_NAMES)})")
    return names


def _writable(out: Path | None) -> Path:
    if out is None:
        raise ConfigError("--out is required: the run folder for results.jsonl, logs and reports")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out {out}: not writable ({exc.strerror or exc})") from None
    return out


class _Bar:
    """A rich progress bar with ETA, fed by the runner's progress callback."""

    def __init__(self, quiet: bool = False):
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                                   TimeRemainingColumn)
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), disable=quiet)
        self.task = None

    def __call__(self, advance: int, total: int, label: str) -> None:
        if self.task is None:
            self.task = self.progress.add_task(label, total=total)
        self.progress.update(self.task, advance=advance, description=label, total=total)

    def __enter__(self):
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.stop()


def main(args) -> int:
    from eval.reports.tables import compare_rows, print_table, write_figures, write_reports
    if args.compare:
        for d in args.compare:
            if not (d / "results.jsonl").is_file():
                raise ConfigError(f"--compare {d}: no results.jsonl there")
        print_table(compare_rows(args.compare), "comparison")
        return 0
    if args.backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ConfigError("--backend ray needs Ray: pip install 'sumo-drive[ray]'")
    if args.build_suites:
        from eval.scenarios.suite_builder import build_suites
        seeds = parse_seeds(args.seeds, "--seeds")
        out = _writable(args.out)
        with _Bar(args.quiet) as bar:
            suites = build_suites(out, seeds, args.workers, args.timeout, with_hard=not args.no_hard, progress=bar)
        for name, suite in suites.items():
            print(f"{name}: {len(suite.scenarios)} scenarios, {len(suite.types())} types")
        return 0
    if args.build_unseen:
        from eval.scenarios.unseen_suite import build_unseen
        out = _writable(args.out)
        with _Bar(args.quiet) as bar:
            suite = build_unseen(out, args.workers, args.timeout, progress=bar)
        print(f"{suite.name}: {len(suite.scenarios)} scenarios, {len(suite.types())} types")
        return 0
    from eval.jobs.runner import MODES, Batch, run_batch
    from eval.scenarios.suite import first_per_type, load_suite, of_types
    suite = load_suite(args.suite)
    if args.types is not None:
        suite = of_types(suite, [t.strip() for t in args.types.split(",") if t.strip()])
    if args.per_type is not None:
        suite = first_per_type(suite, args.per_type)
    planners = _planners(args.planner)
    if any(sc.network.startswith(GENERATED) for sc in suite.scenarios):
        from eval.netgen.tools import sumo_home
        sumo_home()  # generated networks are rebuilt from their seeds with the SUMO tools
    if any(p in LLM_PLANNERS for p in planners):
        from agent.llm.model import check_model_dir
        from agent.planners.llm import DEFAULT_MODEL
        check_model_dir(args.model or DEFAULT_MODEL)
    out = _writable(args.out)
    modes = tuple(m for m in MODES if m in args.mode)
    batch = Batch(suite, planners, modes, out, workers=args.workers, backend=args.backend, address=args.address,
                  timeout=args.timeout, model=args.model, adapter=args.adapter)
    with _Bar(args.quiet) as bar:
        records = run_batch(batch, bar)
    from eval.jobs.results import RESULTS_FILE, read_results
    everything = {r["key"]: r for r in read_results(out / RESULTS_FILE)}  # earlier batches in this run folder too
    everything.update({r["key"]: r for r in records})
    tables = write_reports(list(everything.values()), out)
    figures = write_figures(list(everything.values()), out, gifs=args.gifs)
    print_table(tables["report"], f"{suite.name}: planners x OLS / NR-CLS / R-CLS")
    print_table(tables["types"], f"{suite.name}: per scenario type")
    failed = [r for r in records if r["status"] != "ok"]
    for r in failed[:10]:
        print(f"failed: {r['key']}: {r['status']}: {r['reason']}")
    print(f"{len(records)} jobs, {len(failed)} failed; reports in {out}"
          + "".join(f", {page.relative_to(out)}" for page in figures))
    return 1 if failed else 0
