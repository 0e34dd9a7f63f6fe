"""Memory over a long batch: runs one `sumo-drive eval` and samples the resident memory of it and its workers.

    python benchmarks/soak_batch.py --out runs/soak -- --suite sumo14-random --planner rule --mode nr,r --workers 1

Everything after `--` goes to `sumo-drive eval` (with `--out`). Every `--every` seconds the RSS of the batch process
and of each live worker is read from /proc; the report gives the batch process at start and end, each worker's
RSS after its first and its last task (a worker serves up to 25 tasks), and the largest total, as JSON. The batch
process's "start" is its RSS when the first episode's result is written (before that it is still importing).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def episode_count(results: Path) -> int:
    """Episode lines in a results file (0 when there is none yet)."""
    if not results.is_file():
        return 0
    return sum('"kind": "episode"' in line for line in results.read_text().splitlines())


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--every", type=float, default=2.0)
    ap.add_argument("eval_args", nargs=argparse.REMAINDER)
    args = ap.parse_args()
    extra = [a for a in args.eval_args if a != "--"]
    cmd = [sys.executable, "-m", "sumo_drive.cli", "eval", "--out", str(args.out), "--quiet", *extra]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    results = args.out / "results.jsonl"
    before = episode_count(results)
    parent, workers, peak = [], {}, 0.0
    while proc.poll() is None:
        own = rss_mb(proc.pid)
        if own is not None and episode_count(results) > before:
            parent.append(own)
        total = own or 0.0
        for child in children(proc.pid):
            mb = rss_mb(child)
            if mb is None:
                continue
            total += mb
            workers.setdefault(child, []).append(mb)
        peak = max(peak, total)
        time.sleep(args.every)
    done = episode_count(results)
    long_lived = [v for v in workers.values() if len(v) >= 10]
    report = {
        "command": " ".join(cmd[2:]), "exit_code": proc.returncode, "wall_s": round(time.perf_counter() - start, 1),
        "episodes_in_results": done, "batch_rss_mb_start": parent[0] if parent else None,
        "batch_rss_mb_end": parent[-1] if parent else None, "batch_rss_mb_max": max(parent) if parent else None,
        "workers_seen": len(workers),
        "worker_rss_mb_first_last": [(round(v[1 if len(v) > 1 else 0], 1), round(v[-1], 1)) for v in long_lived],
        "peak_total_rss_mb": round(peak, 1),
    }
    print(json.dumps(report, indent=2))
    (args.out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
