"""Closed-loop overhead: steps/s of the full loop (rule planner, replanning every 0.5 s) vs bare libsumo stepping.

Both run in this process, one after the other, on the same scenario and seed; the run is repeated and the median
ratio reported. A third run drives the same episode again with the rule planner's plans handed back from memory: its
ratio is the ceiling that a free planner would reach (simulator, scene extraction, follower, monitors). A cProfile
pass then splits the loop's per-step cost into simulator, scene extraction, planner, follower and monitors.

    python benchmarks/bench_loop.py [--net intersection] [--route north_straight] [--seconds 60] [--repeats 3]

On a scenario of one's own, `--net PATH.sumocfg --route auto --depart 300` lets the ego (a route picked from the
scenario's demand) enter at 300 s, when the network is full, and measures from there.
"""
from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import statistics
import time

from agent.episode import Episode, EpisodeConfig, pick_auto_route
from agent.networks import EgoRoute, Network, resolve_network, resolve_route
from agent.planners import make_planner
from agent.sim import STEP_LENGTH, Simulation
from agent.types import Plan, Scene

# cProfile function names -> the part of the loop they belong to (cumulative time of the outermost match); a
# tuple of file names matches any of them
MONITOR_FILES = ("monitors/collisions.py", "monitors/road_rules.py", "monitors/motion.py")
PARTS = {
    "simulator step": ("sim.py", "step"),
    "simulator reads": ("sim.py", "read_neighbors"),
    "scene extraction": ("scene.py", "build"),
    "planner": ("rule/planner.py", "plan"),
    "follower": ("follower.py", "pose_at"),
    "monitors": (MONITOR_FILES, "update"),
    "stop-line candidates": ("scene.py", "stop_line_candidates"),
}


def bare_steps_per_second(config: EpisodeConfig) -> float:
    """libsumo stepping alone over the same stretch of the same scenario (SUMO drives the ego)."""
    sim = Simulation(config.network.sumocfg, config.seed)
    try:
        sim.add_ego(list(config.route.edges), config.route.depart)
        while not sim.ego_present():
            sim.step()
        for _ in range(int(round(config.warmup / STEP_LENGTH))):
            sim.step()
        n = int(round(config.duration / STEP_LENGTH))
        t0 = time.perf_counter()
        for _ in range(n):
            sim.step()
        return n / (time.perf_counter() - t0)
    finally:
        sim.close()


class ReplayPlanner:
    """Hands back the plans another planner made at the same instants: the same episode, with free plans."""

    drives_ego = True
    name = "replay"

    def __init__(self, plans: dict[int, Plan]):
        self.plans = plans

    def plan(self, scene: Scene) -> Plan:
        return self.plans[round(scene.time / STEP_LENGTH)]


def loop_steps_per_second(config: EpisodeConfig, planner=None) -> tuple[float, dict[int, Plan]]:
    """The full closed loop (default: the rule planner); the time of the driving steps only (start-up and warm-up
    excluded), and the plans by step."""
    episode = Episode(config, planner or make_planner("rule"))
    t_drive, plans = {}, {}

    class Clock:
        def on_plan(self, scene, plan, origin):
            t_drive.setdefault("start", time.perf_counter())
            plans[round(scene.time / STEP_LENGTH)] = plan

        def on_step(self, frame, events):
            t_drive["end"] = time.perf_counter()
            t_drive["steps"] = t_drive.get("steps", 0) + 1

    episode.observers = (Clock(),)
    episode.run()
    return t_drive["steps"] / (t_drive["end"] - t_drive["start"]), plans


def profile_parts(config: EpisodeConfig) -> dict[str, float]:
    """Seconds per driving step spent in each part of the loop (cumulative, from cProfile). Profiling starts at the
    first plan, so the steps SUMO drives the ego before the take-over are not charged to the driving steps."""
    profiler = cProfile.Profile()

    class StartAtFirstPlan:
        def on_plan(self, scene, plan, origin):
            if not getattr(self, "started", False):
                self.started = True
                profiler.enable()

        def on_step(self, frame, events):
            pass

    episode = Episode(config, make_planner("rule"))
    episode.observers = (StartAtFirstPlan(),)
    result = episode.run()
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    steps = max(result.metrics.get("steps", 1), 1)
    out = {}
    for part, (file, func) in PARTS.items():
        cum = sum(v[3] for (f, _, name), v in stats.items() if f.endswith(file) and name == func)
        out[part] = cum / steps
    return out


def route_departing(network: Network, route: EgoRoute | None, seed: int, depart: float | None) -> EgoRoute:
    """The route (for auto, the one an episode would pick from the scenario's demand), departing at
    `depart` when given."""
    if route is None:
        sim = Simulation(network.sumocfg, seed)
        try:
            route = pick_auto_route(sim, seed)
        finally:
            sim.close()
    return route if depart is None else dataclasses.replace(route, depart=depart)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--net", default="intersection")
    parser.add_argument("--route", default="north_straight")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--depart", type=float, default=None, help="sim time (s) at which the ego enters")
    args = parser.parse_args()
    net = resolve_network(args.net)
    route = route_departing(net, resolve_route(net, args.route), 0, args.depart)
    config = EpisodeConfig(net, route, seed=0, duration=args.seconds)
    bare, loop, free = [], [], []
    for _ in range(args.repeats):
        bare.append(bare_steps_per_second(config))
        steps_per_s, plans = loop_steps_per_second(config)
        loop.append(steps_per_s)
        free.append(loop_steps_per_second(config, ReplayPlanner(plans))[0])
    print(f"scenario: {args.net}/{args.route} seed 0, {args.seconds:g} s, {args.repeats} repeats")
    print(f"bare libsumo stepping:          {statistics.median(bare):8.0f} steps/s (median)")
    for name, runs in (("closed loop (rule)", loop), ("closed loop (free planner)", free)):
        ratios = [lp / b for lp, b in zip(runs, bare)]
        print(f"{name + ':':31s} {statistics.median(runs):8.0f} steps/s, ratio to bare "
              f"{statistics.median(ratios):.3f} (median; runs: " + ", ".join(f"{r:.3f}" for r in ratios) + ")")
    print("per-step cost by part (cProfile, cumulative; profiling inflates Python-heavy parts):")
    for part, sec in profile_parts(config).items():
        print(f"  {part:22s} {1e3 * sec:7.3f} ms")


if __name__ == "__main__":
    main()
