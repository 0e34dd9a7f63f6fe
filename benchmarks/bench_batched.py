"""Batched planning in closed loop: LLM plans per second over many concurrent episodes, with and without the service.

The same scenarios (a suite, or the first N of each type) run as `sumo-drive eval` runs them, once per variant, in
this order: the planning service with W workers (the LLM calls of all running episodes decoded together), then
every episode loading its own model with W workers, and with 2. The reference runs are made once and copied into
each variant's folder, so only the episodes are timed (their SUMO steps, scenes, shields and logs included). For
each variant: wall time, plans (planner calls) per second, the scores (the same in every variant, or the run says
which differ), and the largest resident memory of the batch and all its processes together, sampled every 0.5 s.

    python benchmarks/bench_batched.py --suite sumo14-random --per-type 1 --workers 8 --planner llm-raw
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.soak_batch import children, rss_mb  # noqa: E402
from eval.jobs.results import read_results  # noqa: E402
from eval.jobs.runner import Batch, run_batch  # noqa: E402
from eval.scenarios.suite import first_per_type, load_suite  # noqa: E402


def tree_rss_mb(pid: int) -> float:
    """Resident memory of a process and all its descendants."""
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += rss_mb(p) or 0.0
        todo += children(p)
    return total


class PeakMemory:
    """Samples the resident memory of this process tree in a thread; `peak_mb` is the largest total seen."""

    def __init__(self, every: float = 0.5):
        self.every, self.peak_mb, self.running = every, 0.0, True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while self.running:
            self.peak_mb = max(self.peak_mb, tree_rss_mb(os.getpid()))
            time.sleep(self.every)

    def stop(self) -> float:
        self.running = False
        self.thread.join()
        return self.peak_mb


def copy_references(source: Path, target: Path) -> None:
    shutil.copytree(source / "references", target / "references")
    lines = [line for line in (source / "results.jsonl").read_text().splitlines() if '"kind": "reference"' in line]
    (target / "results.jsonl").write_text("".join(line + "\n" for line in lines))


def run_variant(base: Batch, out: Path, refs: Path, workers: int, service: bool) -> dict:
    copy_references(refs, out)
    batch = Batch(base.suite, base.planners, base.modes, out, workers=workers, timeout=base.timeout,
                  model=base.model, adapter=base.adapter, planning_service=service)
    memory = PeakMemory()
    t0 = time.perf_counter()
    records = run_batch(batch)
    wall = time.perf_counter() - t0
    peak = memory.stop()
    episodes = [r for r in records if r["kind"] == "episode"]
    plans = sum((r.get("planner_stats") or {}).get("calls", 0) for r in episodes)
    report = out / "planning_service.json"
    return {"workers": workers, "planning_service": service, "episodes": len(episodes),
            "failed": sum(r["status"] != "ok" for r in episodes), "plans": plans, "wall_s": round(wall, 1),
            "plans_per_s": round(plans / wall, 2), "peak_rss_mb_all_processes": round(peak),
            "service": json.loads(report.read_text()) if report.is_file() else None,
            "scores": {r["key"]: r["scores"] for r in episodes}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="sumo14-random")
    ap.add_argument("--per-type", type=int, default=1, help="the first N scenarios of each type")
    ap.add_argument("--planner", default="llm-raw")
    ap.add_argument("--mode", default="nr", choices=("nr", "r"))
    ap.add_argument("--workers", type=int, default=8)
    ap.add_argument("--model", default=None)
    ap.add_argument("--adapter", default=None)
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per episode before it is killed")
    ap.add_argument("--out", type=Path, default=None, help="keep the run folders here (default: a temp dir)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    suite = first_per_type(load_suite(args.suite), args.per_type)
    root = args.out or Path(tempfile.mkdtemp(prefix="bench-batched-"))
    base = Batch(suite, (args.planner,), (args.mode,), root / "references", workers=2, timeout=args.timeout,
                 model=args.model, adapter=args.adapter)
    run_batch(Batch(suite, (), (args.mode,), base.out, workers=2))  # the reference runs only
    load_start = os.getloadavg()[0]
    variants = [run_variant(base, root / f"v{k}", base.out, workers, service)
                for k, (workers, service) in enumerate([(args.workers, True), (args.workers, False), (2, False)])]
    same = all(v["scores"] == variants[0]["scores"] for v in variants)
    differ = sorted({k for v in variants for k in v["scores"] if v["scores"][k] != variants[0]["scores"].get(k)})
    result = {"suite": suite.name, "scenarios": len(suite.scenarios), "planner": args.planner, "mode": args.mode,
              "scores_identical": same, "scores_differ": differ,
              "variants": [{k: v for k, v in var.items() if k != "scores"} for var in variants],
              "load_average_start_end": [round(load_start, 2), round(os.getloadavg()[0], 2)], "out": str(root)}
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
