"""`sumo-drive dataset`: expert episodes -> the InstructChain instruction dataset (Alpaca JSONL) with a summary."""
from __future__ import annotations

import argparse
import os
from collections import Counter
import sys
from pathlib import Path

from agent.config_files import ConfigError
from sumo_drive.commands.common import count, parse_seeds, positive


def _steps(text: str) -> tuple[int, ...]:
    try:
        steps = tuple(sorted({int(s) for s in text.split(",")}))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--steps '{text}': expected a list like 1,4") from None
    if not steps or not set(steps) <= {1, 2, 3, 4}:
        raise argparse.ArgumentTypeError(f"--steps '{text}': chain steps are 1, 2, 3 and 4")
    return steps


def _tags(text: str) -> tuple[str, ...]:
    from eval.dataset.builder import SCENARIO_TAGS

    tags = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    unknown = [t for t in tags if t not in SCENARIO_TAGS]
    if unknown or not tags:
        raise argparse.ArgumentTypeError(f"--keep-tags '{text}': unknown tag '{unknown[0] if unknown else text}' "
                                         f"(choose from {', '.join(SCENARIO_TAGS)})")
    return tags


def add_parser(sub) -> None:
    p = sub.add_parser("dataset", help="drive expert episodes and write the instruction dataset (JSONL)")
    p.add_argument("--nets", default="all",
                   help="bundled network names, 'all' (default) and folders of generated networks (sumo-drive "
                        "networks), comma-separated")
    p.add_argument("--seeds", default="0-199", help="seed range (0-199) or list; the seed picks the route")
    p.add_argument("--out", type=Path, default=Path("data"), help="output folder (default: data/)")
    p.add_argument("--prompts", type=Path, default=None,
                   help="prompts YAML the samples are written in (default: the driver's own, else "
                        "$SUMO_DRIVE_PROMPTS or prompts/instructdriver.yaml)")
    p.add_argument("--duration", type=positive("--duration"), default=30.0, help="seconds of expert driving")
    p.add_argument("--workers", type=count("--workers"), default=os.cpu_count() or 1, help="parallel episodes")
    p.add_argument("--driver", type=Path, default=None, metavar="MODEL_DIR",
                   help="on-policy data (DAgger): this model drives without the shield and the rule planner "
                        "labels every planning instant; the driver reads its own prompts")
    p.add_argument("--keep-tags", type=_tags, default=(), metavar="TAG,...",
                   help="mining: write only the frames tagged with one of these (e.g. vru_ahead); every frame "
                        "stays in the episode shards")
    p.add_argument("--recoveries", action="store_true",
                   help="SUMO's driver is held to a crawl or a stop for a few seconds, then let go: only the 8 s "
                        "after the release are written (moving off from low speed, which the expert rarely shows)")
    p.add_argument("--lapses", action="store_true",
                   help="the rule planner drives but now and then plans blind to the other road users (1.5-4 s, "
                        "from the seed) and labels every frame with its plan for the real scene: only the frames "
                        "around the lapses are written (closing fast on what is ahead and braking out of it)")
    p.add_argument("--no-chain", action="store_true", help="ablation: the response is the trajectory only")
    p.add_argument("--steps", type=_steps, default=(1, 2, 3, 4), help="ablation: chain steps kept, e.g. 1,4")
    p.add_argument("--previous-plan", action="store_true", help="ablation: the previous plan is part of the input")
    p.add_argument("--no-category-correction", action="store_true",
                   help="ablation: object categories as SUMO reports them (no correction from box size)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _networks(text: str):
    """Bundled names, 'all' (every bundled network) and folders of generated networks, comma-separated."""
    from agent.networks import bundled_networks
    from eval.netgen.training import training_networks

    bundled = bundled_networks()
    picked = []
    for entry in [n.strip() for n in text.split(",") if n.strip()] or [text]:
        if entry == "all":
            picked += bundled.values()
        elif entry in bundled:
            picked.append(bundled[entry])
        elif entry and (os.sep in entry or Path(entry).is_dir()):
            picked += training_networks(Path(entry))
        else:
            raise ConfigError(f"--nets '{text}': unknown network '{entry}' (choose from {', '.join(bundled)}, all, "
                              f"or a folder of generated networks)")
    twice = sorted(name for name, n in Counter(net.name for net in picked).items() if n > 1)
    if twice:
        raise ConfigError(f"--nets '{text}': network '{twice[0]}' is named twice")
    for net in picked:
        if not net.routes:
            raise ConfigError(f"network '{net.name}' has no named routes")
    return tuple(picked)


def _check_out(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out '{out}': cannot write there ({exc.strerror or exc})") from None


def main(args) -> int:
    from agent.instruct.settings import default_prompts_path, load_prompts
    from agent.llm.model import trained_prompts
    from eval.dataset.builder import DatasetJob, SampleOptions, build

    seeds = tuple(parse_seeds(args.seeds, "--seeds"))
    networks = _networks(args.nets)
    prompts = args.prompts
    if prompts is None:
        prompts = (args.driver and trained_prompts(args.driver)) or default_prompts_path()
    load_prompts(prompts)  # a malformed file stops here, in one line
    _check_out(args.out)
    if args.driver is not None:
        if not (args.driver / "model.safetensors").is_file():
            raise ConfigError(f"--driver '{args.driver}': no model.safetensors there")
        if args.previous_plan:
            raise ConfigError("--previous-plan needs the expert's own plans: it does not combine with --driver")
        if args.recoveries:
            raise ConfigError("--recoveries holds SUMO's driver back: it does not combine with --driver")
    if args.lapses and (args.driver is not None or args.recoveries or args.previous_plan):
        other = "--driver" if args.driver is not None else "--recoveries" if args.recoveries else "--previous-plan"
        raise ConfigError(f"--lapses has the rule planner drive: it does not combine with {other}")
    options = SampleOptions(chain=not args.no_chain, steps=args.steps, previous_plan=args.previous_plan,
                            category_correction=not args.no_category_correction)
    job = DatasetJob(networks=networks, seeds=seeds, out=args.out, prompts=prompts, options=options,
                     duration=args.duration, workers=args.workers, driver=args.driver,
                     keep_tags=args.keep_tags, recoveries=args.recoveries, lapses=args.lapses)
    if args.quiet:
        summary = build(job)
    else:
        summary = _build_with_progress(job, build)
    _print_summary(summary, args.out)
    failed = summary["episodes"].get("error", 0)
    return 0 if not failed else 1


def _build_with_progress(job, build) -> dict:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from eval.dataset.builder import shard_path

    columns = (TextColumn("episodes"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[samples]} samples"),
               TimeRemainingColumn())
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task("episodes", total=len(job.networks) * len(job.seeds), samples=0)
        done_before = sum(1 for net in job.networks for seed in job.seeds if shard_path(job.out, net, seed).is_file())
        bar.update(task, completed=done_before)
        counted = [0]

        def progress(result: dict) -> None:
            counted[0] += result["samples"]
            bar.update(task, advance=1, samples=counted[0])

        return build(job, progress)


def _print_summary(summary: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout)
    s = summary["samples"]
    left_out = (f"{summary['frames_without_kept_tags']} frames without a kept tag left out; "
                if summary["keep_tags"] else "")
    console.print(f"wrote {s['total']} samples to {out}/ (train {s['train']}, validation {s['validation']}, "
                  f"test {s['test']}); {summary['duplicates_dropped']} near-duplicate frames dropped; {left_out}"
                  f"episodes {summary['episodes']}; {summary['wall_seconds']} s"
                  + (f", {summary['samples_per_second']} samples/s" if summary["samples_per_second"] else ""))
    tokens = summary["tokens"]
    if tokens.get("tokenizer") is None:
        console.print(f"token counts skipped: {tokens['reason']}")
    elif tokens.get("samples"):
        console.print(f"prompt + response tokens ({tokens['tokenizer']}): median {tokens['median']:g}, "
                      f"p5 {tokens['p5']:g}, p95 {tokens['p95']:g}, max {tokens['max']} "
                      f"(instruction {tokens['instruction']}, response median {tokens['output_median']:g})")
    table = Table(title="final actions")
    table.add_column("action")
    table.add_column("samples", justify="right")
    table.add_column("share", justify="right")
    total = max(s["total"], 1)
    for action, n in summary["final_action_balance"].items():
        if n:
            table.add_row(action, str(n), f"{100 * n / total:.1f}%")
    console.print(table)
