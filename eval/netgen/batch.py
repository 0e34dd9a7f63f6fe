"""Many generated networks: one seed per task on worker processes, resumable (a network already there is kept), a
failed seed reported without stopping the others; the summary table of the folder (summary.md, summary.json)."""
from __future__ import annotations

import json
import multiprocessing
from pathlib import Path
from typing import Callable

from eval.netgen.generator import NETWORK_FILE, check_seeds, generate, prepare_folder
from eval.netgen.summary import markdown_table, table_rows

SUMMARY_MD = "summary.md"
SUMMARY_JSON = "summary.json"


def _one(task: tuple[int, str, bool]) -> tuple[int, dict | None, str]:
    seed, out, held_out = task
    try:
        return seed, generate(seed, Path(out), held_out), ""
    except Exception as exc:  # one seed's failure is reported; the batch goes on
        return seed, None, f"{type(exc).__name__}: {exc}"


def generate_many(seeds: list[int], out: Path, held_out: bool = False, workers: int = 1,
                  progress: Callable[[int, dict | None, str], None] | None = None) -> dict[int, str]:
    """Generate every seed into `out`; the seeds that failed, with why."""
    check_seeds(seeds, held_out)
    prepare_folder(out, held_out)
    tasks = [(s, str(out), held_out) for s in seeds]
    failed = {}
    if workers <= 1:
        results = map(_one, tasks)
        pool = None
    else:
        pool = multiprocessing.get_context("spawn").Pool(workers)
        results = pool.imap_unordered(_one, tasks)
    try:
        for seed, record, error in results:
            if error:
                failed[seed] = error
            if progress:
                progress(seed, record, error)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return failed


def folder_records(out: Path) -> list[dict]:
    """The records (network.json) of every network in `out`, by name."""
    return [json.loads(p.read_text()) for p in sorted(out.glob(f"*/{NETWORK_FILE}"))]


def write_summary(out: Path) -> str:
    """summary.md and summary.json of everything in `out`; the markdown table."""
    records = folder_records(out)
    table = markdown_table(records)
    (out / SUMMARY_MD).write_text(f"# Generated networks in {out.name}/\n\n{len(records)} networks.\n\n{table}")
    (out / SUMMARY_JSON).write_text(json.dumps({"networks": len(records), "rows": table_rows(records)}, indent=2)
                                    + "\n")
    return table
