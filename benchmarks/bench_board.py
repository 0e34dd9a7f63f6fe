"""The evaluation board: build time and size of the site for some run folders, and how long its pages take to open
in headless Chromium (from disk, fresh profile).

    python benchmarks/bench_board.py RUN_DIR [RUN_DIR ...] [--out SITE] [--repeats 3] [--workers N]
                                     [--screenshot PNG [--screenshot-planner NAME]] [--scale-to N] [--pages-only]

Build: `sumo-drive board` in a fresh process (imports included), `--repeats` times, wall clock and CPU time (the
CPU time says what the build costs when other jobs share the cores). Pages: the overview, the
scenario table (its thumbnails in view drawn), the comparison, and the scenario page of the lowest-scoring
closed-loop episode (of --screenshot-planner, when given; its first frame drawn), each opened `--repeats` times; the time is from navigation to the page
being ready (wall clock, and the main thread's busy time, which other jobs on the machine disturb less).
`--screenshot` saves that scenario page, played to its first collision or red light if any. `--scale-to N` first
makes each eval run N episodes long by repeating its episodes under new start times (linked, not copied), to
measure a board larger than the runs at hand.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from eval.board.site import read_data  # noqa: E402
from tests.browser import Browser, chromium  # noqa: E402

READY = {"index.html": "document.querySelectorAll('#failure-counts tbody tr').length",
         "scenarios.html": "document.querySelectorAll('canvas.thumb[data-drawn]').length",
         "compare.html": "document.querySelectorAll('#table tbody tr').length || !!document.querySelector('.problem')",
         "scenario.html": "window.boardPlayer !== undefined"}


def build(run_dirs: list[str], out: Path, workers: int) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of one `sumo-drive board` in a fresh process."""
    t0, cpu0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "sumo_drive.cli", "board", *run_dirs, "--out", str(out), "--quiet",
                    "--workers", str(workers)], check=True, stdout=subprocess.DEVNULL)
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter() - t0, cpu.ru_utime - cpu0.ru_utime + cpu.ru_stime - cpu0.ru_stime


def scaled_run(run: Path, n: int, out: Path) -> Path:
    """An eval run folder of n episode records: the run's own, repeated with their scenario's start time shifted
    by 1000 s per repetition; episode folders and references are symbolic links to the run's."""
    from eval.jobs.results import RESULTS_FILE, read_results
    from eval.jobs.runner import episode_dir
    records = read_results(run / RESULTS_FILE)
    episodes = [r for r in records if r.get("kind") == "episode"]
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    (out / "references").symlink_to((run / "references").resolve())
    scaled = [r for r in records if r.get("kind") != "episode"]
    for k in range(n):
        rec = dict(episodes[k % len(episodes)])
        network, route, seed, start = rec["scenario_id"].rsplit("/", 3)
        rec["scenario_id"] = f"{network}/{route}/{seed}/t{float(start[1:]) + 1000 * (k // len(episodes)):.1f}"
        rec["key"] = f"episode|{rec['scenario_id']}|{rec['planner']}|{rec['mode']}"
        source = episode_dir(run, rec["planner"], rec["mode"], episodes[k % len(episodes)]["scenario_id"])
        target = episode_dir(out, rec["planner"], rec["mode"], rec["scenario_id"])
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_dir():
            target.symlink_to(source.resolve())
        scaled.append(rec)
    (out / RESULTS_FILE).write_text("".join(json.dumps(r) + "\n" for r in scaled))
    return out


def site_size(out: Path) -> tuple[int, int, int]:
    """(bytes, files, largest file's bytes)."""
    sizes = [p.stat().st_size for p in out.rglob("*") if p.is_file()]
    return sum(sizes), len(sizes), max(sizes)


def open_time(browser: Browser, url: str, ready: str, neutral: str) -> tuple[float, float]:
    """(wall seconds, seconds of work on the page's main thread) from navigation to `ready`; the page before is
    `neutral`, of the same site, so that both are in one renderer process whose busy time is counted."""
    task = lambda: next(m["value"] for m in browser.send("Performance.getMetrics")["metrics"]  # noqa: E731
                        if m["name"] == "TaskDuration")
    browser.goto(neutral)
    t0, busy0 = time.perf_counter(), task()
    browser.goto(url)
    browser.wait_for(ready, timeout=30)
    return time.perf_counter() - t0, task() - busy0


def worst_episode(index: dict, planner: str | None = None) -> dict:
    """The lowest-scoring closed-loop episode with a replay (of `planner`, when given)."""
    shown = [e for e in index["entries"] if e["replay"] and (planner is None or e["planner"] == planner)]
    closed = [e for e in shown if e["mode"] != "open" and e["score"] is not None]
    return min(closed or shown, key=lambda e: (e["score"] or 0, e["id"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", nargs="+")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench-board"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--screenshot", type=Path, default=None)
    parser.add_argument("--screenshot-planner", default=None, help="the screenshot's episode is of this planner")
    parser.add_argument("--scale-to", type=int, default=None)
    parser.add_argument("--pages-only", action="store_true", help="time the pages of the site already in --out")
    args = parser.parse_args()
    if args.scale_to:
        args.run_dirs = [str(scaled_run(Path(d), args.scale_to, Path(f"/tmp/bench-board-run{k}")))
                         if (Path(d) / "results.jsonl").is_file() else d for k, d in enumerate(args.run_dirs)]
    env_note = f"load average {os.getloadavg()[0]:.1f}"
    builds = [build(args.run_dirs, args.out, args.workers) for _ in range(0 if args.pages_only else args.repeats)]
    total, files, largest = site_size(args.out)
    index = read_data(args.out / "data" / "index.js")[2]
    replays = sum(e["replay"] for e in index["entries"])
    if builds:
        print(f"build (fresh process): median {statistics.median(b[0] for b in builds):.1f} s wall "
              f"({', '.join(f'{b[0]:.1f}' for b in builds)}), {statistics.median(b[1] for b in builds):.1f} s CPU; "
              f"{env_note}")
    print(f"site: {total / 1e6:.1f} MB in {files} files, {len(index['entries'])} episodes ({replays} replays), "
          f"{total / max(1, replays) / 1e3:.0f} kB per replay, largest file {largest / 1e3:.0f} kB")
    executable = chromium()
    if executable is None:
        print("no chromium: page times skipped")
        return
    worst = worst_episode(index, args.screenshot_planner)
    pages = {"index.html": "index.html", "scenarios.html": "scenarios.html", "compare.html": "compare.html",
             "scenario.html": f"scenario.html?id={worst['id']}"}
    browser = Browser(executable)
    browser.send("Performance.enable")
    try:
        for name, page in pages.items():
            site = f"file://{args.out.resolve()}"
            times = [open_time(browser, f"{site}/{page}", READY[name], f"{site}/assets/favicon.svg")
                     for _ in range(args.repeats)]
            errors = browser.errors()
            print(f"{name}: median {statistics.median(t[0] for t in times):.2f} s wall "
                  f"({', '.join(f'{t[0]:.2f}' for t in times)}), main thread busy "
                  f"{statistics.median(t[1] for t in times):.2f} s" + (f"; console errors: {errors}" if errors else ""))
        if args.screenshot:
            browser.goto(f"file://{args.out.resolve()}/{pages['scenario.html']}")
            browser.wait_for(READY["scenario.html"])
            browser.evaluate("(() => { const ev = window.boardPlayer.replays[0].episode.events.find(e => "
                             "Board.style().alert_kinds.includes(e.kind)); const p = window.boardPlayer; "
                             "p.seek(ev ? ev.t - p.replays[0].episode.steps[0].t : p.duration / 2); })()")
            time.sleep(0.3)
            browser.screenshot(args.screenshot)
            print(f"screenshot of {worst['scenario']} ({worst['planner']}, {worst['mode']}): {args.screenshot}")
    finally:
        browser.close()


if __name__ == "__main__":
    main()
