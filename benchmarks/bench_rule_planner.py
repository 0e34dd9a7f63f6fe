"""Rule planner latency on real scenes: scenes recorded from expert episodes, then planned again and again.

    python benchmarks/bench_rule_planner.py [--seconds 60] [--repeats 3]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from agent.episode import Episode, EpisodeConfig, SceneRecorder
from agent.networks import bundled_networks
from agent.planners.rule import RulePlanner
from agent.planners.simple import ExpertPlanner


def record_drives(seconds: float) -> list[list]:
    """The scenes of one expert drive (first route, seed 0) per bundled network, one list per drive."""
    drives = []
    for net in bundled_networks().values():
        route = next(iter(net.routes.values()))
        recorder = SceneRecorder()
        Episode(EpisodeConfig(net, route, seed=0, duration=seconds), ExpertPlanner(), (recorder,)).run()
        drives.append(recorder.scenes)
    return drives


def record_scenes(seconds: float) -> list:
    return [scene for drive in record_drives(seconds) for scene in drive]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scenes = record_scenes(args.seconds)
    times = []
    for _ in range(args.repeats):
        planner = RulePlanner()
        for scene in scenes:
            t0 = time.perf_counter()
            planner.plan(scene)
            times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    agents = [len(s.agents) for s in scenes]
    print(f"{len(scenes)} scenes from {len(bundled_networks())} networks, {statistics.median(agents):.0f} agents "
          f"(max {max(agents)}) per scene, {args.repeats} passes")
    print(f"rule planner: median {np.median(ms):.2f} ms, p95 {np.percentile(ms, 95):.2f} ms, max {ms.max():.2f} ms")


if __name__ == "__main__":
    main()
