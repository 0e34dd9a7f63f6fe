"""One closed-loop episode with an LLM planner: the lean decoder vs the one before it, real-time factor and memory.

Each variant drives the same episode (network, route, seed, duration) in a fresh process, one after the other and
repeated: the planner's own decoder, then the same planner with the decoder that runs transformers' forward pass
once per chosen token (the decoder before the lean one). Per run: wall time of the episode over its simulated time
(below 1: faster than real time), CPU time of the process over the simulated time, the median plan latency, and
the process's peak resident memory.

    python benchmarks/bench_llm_episode.py --planner hybrid --seconds 30 --repeats 3
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def drive(planner_name: str, decoder: str, net: str, route: str, seed: int, seconds: float) -> dict:
    """Drive one episode in this process; what it cost."""
    from agent.episode import Episode, EpisodeConfig
    from agent.llm.constrained import ConstrainedDecoder
    from agent.networks import resolve_network, resolve_route
    from agent.planners import make_planner
    from agent.planners.llm import instruction_prefix

    network = resolve_network(net)
    planner = make_planner(planner_name)
    if decoder == "before":
        planner.decoder = ConstrainedDecoder(planner.lm, planner.settings, instruction_prefix(planner.settings))
    config = EpisodeConfig(network, resolve_route(network, route), seed=seed, duration=seconds)
    cpu, wall = time.process_time(), time.perf_counter()
    result = Episode(config, planner).run()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    sim = result.metrics["sim_seconds"]
    return {"decoder": decoder, "status": result.status, "sim_s": sim, "wall_s": round(wall, 2),
            "wall_over_sim": round(wall / sim, 3), "cpu_over_sim": round(cpu / sim, 3),
            "plan_ms_median": result.timing["planner_ms_median"], "plans": result.timing["planner_calls"],
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
            "progress_m": result.metrics.get("route_progress")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planner", default="hybrid", choices=("llm", "llm-raw", "hybrid"))
    ap.add_argument("--net", default="intersection")
    ap.add_argument("--route", default="north_straight")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    ctx = mp.get_context("spawn")
    runs = []
    load_start = os.getloadavg()[0]
    for _ in range(args.repeats):
        for decoder in ("lean", "before"):
            with ctx.Pool(1) as pool:
                runs.append(pool.apply(drive, (args.planner, decoder, args.net, args.route, args.seed, args.seconds)))
            print(json.dumps(runs[-1]), flush=True)
    summary = {}
    for decoder in ("lean", "before"):
        mine = [r for r in runs if r["decoder"] == decoder]
        summary[decoder] = {k: statistics.median(r[k] for r in mine)
                            for k in ("wall_over_sim", "cpu_over_sim", "plan_ms_median", "peak_rss_mb")}
    result = {"planner": args.planner, "episode": f"{args.net}/{args.route} seed {args.seed}, {args.seconds:g} s",
              "median": summary, "runs": runs,
              "load_average_start_end": [round(load_start, 2), round(os.getloadavg()[0], 2)]}
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
