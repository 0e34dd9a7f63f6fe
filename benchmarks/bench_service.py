"""Throughput of the planning service's batching decoder (the model alone) with one decoder lane and with several.

`--clients` threads stand for concurrent episodes: each asks for the plans of its own share of the test split
(whole episodes in time order, cut into equal shares), drafting each from its previous answer (as the planner
does), and asks again as soon as it is answered. The lane counts of `--lanes` are measured in turn, `--repeats`
times each, on the same requests; every setting's answers must be those of the first (a row's numbers do not depend
on its lane). Reported per run: plans per second (wall), the process's CPU seconds, rows per forward pass and each
lane's seconds in its forward passes.

    python benchmarks/bench_service.py --model models/sumo-drive-route --data DATA --samples 160 --clients 8
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.bench_llm import episode_order  # noqa: E402


def client_requests(rows: list[dict], settings, clients: int) -> list[list[tuple[tuple, str]]]:
    """The samples (episode by episode, each in time order) cut into `clients` consecutive shares: each client's
    list of (episode, prompt)."""
    requests = [((r["meta"]["network"], r["meta"]["route"], r["meta"]["seed"]),
                 settings.prompt(r["instruction"], r["input"])) for r in rows]
    size = -(-len(requests) // clients)
    return [requests[k:k + size] for k in range(0, len(requests), size)]


def passes_and_rows(batching) -> tuple[int, int]:
    """Forward passes and rows decoded so far, summed over the lanes."""
    return (sum(d.stats.steps for d in batching.decoders), sum(d.stats.rows for d in batching.decoders))


def run(batching, shares: list[list[tuple[tuple, str]]]) -> tuple[dict, float, float]:
    """Every client's requests through `batching`; (answers by (client, index), wall s, process CPU s)."""
    answers: dict[tuple[int, int], str] = {}
    start = threading.Barrier(len(shares))

    def client(c: int) -> None:
        previous: dict[tuple, str] = {}
        start.wait()
        for i, (episode, prompt) in enumerate(shares[c]):
            text = batching.submit(prompt, previous.get(episode, "")).result().text
            previous[episode] = answers[(c, i)] = text

    threads = [threading.Thread(target=client, args=(c,)) for c in range(len(shares))]
    wall, cpu = time.perf_counter(), time.process_time()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return answers, time.perf_counter() - wall, time.process_time() - cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--data", type=Path, required=True, help="dataset folder with test.jsonl")
    ap.add_argument("--samples", type=int, default=160)
    ap.add_argument("--clients", type=int, default=8, help="concurrent requesters (episodes)")
    ap.add_argument("--lanes", default="1,2", help="lane counts to compare, comma-separated")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each lane count, alternated")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args()

    from agent.instruct.settings import load_prompts
    from agent.llm.model import trained_prompts
    from eval.jobs.planning_service import planning_batcher, usable_cores

    settings = load_prompts(trained_prompts(args.model, None))
    rows = [json.loads(line) for line in (args.data / "test.jsonl").read_text().splitlines() if line.strip()]
    shares = client_requests(episode_order(rows, args.samples), settings, args.clients)
    lane_counts = [int(x) for x in args.lanes.split(",")]
    batchers = {n: planning_batcher(str(args.model), None, slots=args.clients, lanes=n) for n in lane_counts}
    for batching in batchers.values():  # warm-up: caches sized, prefix computed
        run(batching, [s[:2] for s in shares])
    load_start = os.getloadavg()
    runs, reference = [], None
    for repeat in range(args.repeats):
        for n in lane_counts:
            batching = batchers[n]
            before, counts_before = batching.stats(), passes_and_rows(batching)
            answers, wall, cpu = run(batching, shares)
            after, counts_after = batching.stats(), passes_and_rows(batching)
            reference = reference or answers
            passes, rows_done = (a - b for a, b in zip(counts_after, counts_before))
            runs.append({"lanes": n, "repeat": repeat, "plans": len(answers), "wall_s": round(wall, 2),
                         "plans_per_s": round(len(answers) / wall, 2), "cpu_s": round(cpu, 2),
                         "rows_per_pass": round(rows_done / passes, 2),
                         "lane_decode_s": [round(a - b, 2) for a, b in
                                           zip(after["decode_seconds"], before["decode_seconds"])],
                         "identical": answers == reference})
            print(json.dumps(runs[-1]), flush=True)
    summary = {"model": str(args.model), "clients": args.clients, "samples": sum(map(len, shares)),
               "cores": usable_cores(),
               "load_before": load_start, "load_after": os.getloadavg(), "runs": runs}
    for n in lane_counts:
        rates = sorted(r["plans_per_s"] for r in runs if r["lanes"] == n)
        summary[f"median_plans_per_s_{n}_lanes"] = rates[len(rates) // 2]
    print(json.dumps({k: v for k, v in summary.items() if k != "runs"}, indent=1))
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1) + "\n")
    return 0 if all(r["identical"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
