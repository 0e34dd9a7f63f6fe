"""The rule planner's and the monitors' recorded behaviour: plans, chains and plan metadata on fixed scenes, and the
metrics and events of fixed closed-loop episodes, kept in tests/fixtures/rule_planner_golden.json.gz.

What is recorded:
- the scenes of the rule planner benchmark (one expert drive per bundled network, `DRIVE_SECONDS` each), planned in
  order by one planner like the benchmark does, then again by a fresh planner that scores a fixed candidate
  trajectory per scene (the `candidate=` path of the LLM planners); the expert drives' metrics and events;
- synthetic scenes and synthetic closed-loop drives from tests/test_rule_planner.py (no SUMO);
- closed-loop SUMO episodes with fixed seeds: the rule planner, the rule planner scoring and sometimes driving a
  candidate (as the hybrid planner does), and the constant-velocity planner (which makes the monitors fire).

    python -m tests.rule_planner_golden --write        # record the fixture (after an intended change)
    python -m tests.rule_planner_golden --out FILE     # record into FILE (what tests/test_rule_identity.py runs)
"""
from __future__ import annotations

import argparse
import gzip
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "rule_planner_golden.json.gz"
DRIVE_SECONDS = 20.0
FLOAT_TOLERANCE = 1e-12
MACHINE_KEYS = ("net_file",)  # metrics that name a path on this machine, not behaviour
# (network, route, seed, planner, seconds)
EPISODES = (
    ("intersection", "north_left", 0, "rule", 15.0),
    ("arterial", "eastbound", 3, "rule", 15.0),
    ("highway", "onramp_merge", 1, "rule", 15.0),
    ("roundabout", "north_exit3", 2, "rule", 15.0),
    ("grid", "zigzag", 0, "rule", 15.0),
    ("intersection", "north_straight", 1, "candidate", 15.0),
    ("highway", "mainline", 2, "candidate", 15.0),
    ("intersection", "north_straight", 0, "constant", 20.0),
)


def plain(value: Any) -> Any:
    """JSON-able plain Python values (numpy scalars and arrays converted, tuples as lists)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else repr(f)
    return value


def plan_record(plan) -> dict:
    return {"poses": plain(np.asarray(plan.poses, dtype=float)), "chain": plan.chain, "meta": plain(plan.meta)}


def candidate_for(scene, k: int) -> np.ndarray:
    """A fixed candidate trajectory per scene, cycling through four kinds: straight at the ego's speed, braking to a
    stop, standing still, straight at 20 m/s."""
    from agent.types import PLAN_TIMES

    t = PLAN_TIMES
    v = max(float(scene.ego.speed), 0.0)
    poses = np.zeros((len(t), 3))
    kind = k % 4
    if kind == 0:
        poses[:, 0] = v * t
    elif kind == 1:
        tt = np.minimum(t, v / 3.0)
        poses[:, 0] = v * tt - 1.5 * tt * tt
    elif kind == 3:
        poses[:, 0] = 20.0 * t
    return poses


class RecordingPlanner:
    """Wraps a planner; keeps every plan it returns."""

    def __init__(self, planner):
        self.planner = planner
        self.name = planner.name
        self.drives_ego = planner.drives_ego
        self.plans: list[dict] = []

    def plan(self, scene):
        plan = self.planner.plan(scene)
        self.plans.append(plan_record(plan))
        return plan


class CandidatePlanner:
    """The rule planner scoring a fixed candidate every cycle and driving it when it beats the best proposal and
    passes every multiplier (the hybrid planner's rule, without a language model)."""

    name = "rule-candidate"
    drives_ego = True

    def __init__(self):
        from agent.planners.rule import RulePlanner

        self.rule = RulePlanner()
        self.calls = 0

    def plan(self, scene):
        from agent.types import Plan

        candidate = candidate_for(scene, self.calls)
        self.calls += 1
        plan = self.rule.plan(scene, candidate=candidate)
        c = plan.meta["candidate"]
        if c["beats_best"] and c["no_collision"] and c["drivable_area"] and c["red_light"]:
            return Plan(poses=candidate, chain=plan.chain, meta={**plan.meta, "driven": "candidate"})
        return plan


def episode_record(result) -> dict:
    """An episode's outcome without what depends on where it ran (the network file's path)."""
    metrics = {k: v for k, v in result.metrics.items() if k not in MACHINE_KEYS}
    return {"status": result.status, "reason": result.reason, "metrics": plain(metrics),
            "events": [plain({"time": e.time, "kind": e.kind, "details": e.details}) for e in result.events]}


def record_scenes() -> dict:
    """The benchmark's recorded scenes, planned without and with a candidate; the expert drives' outcomes."""
    from agent.episode import Episode, EpisodeConfig, SceneRecorder
    from agent.networks import bundled_networks
    from agent.planners.rule import RulePlanner
    from agent.planners.simple import ExpertPlanner

    drives, expert = [], []
    for net in bundled_networks().values():  # what benchmarks/bench_rule_planner.py record_drives does
        route = next(iter(net.routes.values()))
        recorder = SceneRecorder()
        result = Episode(EpisodeConfig(net, route, seed=0, duration=DRIVE_SECONDS), ExpertPlanner(),
                         (recorder,)).run()
        drives.append(recorder.scenes)
        expert.append({"network": net.name, "route": route.name, **episode_record(result)})
    scenes = [scene for drive in drives for scene in drive]
    planner = RulePlanner()
    plans = [plan_record(planner.plan(scene)) for scene in scenes]
    planner = RulePlanner()
    with_candidate = [plan_record(planner.plan(scene, candidate=candidate_for(scene, k)))
                      for k, scene in enumerate(scenes)]
    return {"bench_plans": plans, "bench_candidate_plans": with_candidate, "expert_drives": expert}


def record_synthetic() -> dict:
    """Synthetic scenes (single plans) and closed-loop drives on the synthetic road of tests/test_rule_planner.py."""
    from agent.planners.rule import RulePlanner
    from agent.types import Scene
    from tests import test_rule_planner as t
    from tests.synthetic_scenes import LANE_W, path, scene, vehicle

    def with_paths(s, paths):
        return Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "paths": paths})

    scenes = [
        scene(speed=8.0),
        scene(speed=13.0, limit=lambda x: np.where(x < 60.0, t.LIMIT, 8.0)),
        scene(speed=10.0, agents=[vehicle("lead", 30.0, 0.0)]),
        scene(speed=10.0, stops=[(40.0, "red")]),
        scene(speed=13.0, stops=[(10.0, "yellow")]),
        scene(speed=10.0, stops=[(50.0, "yellow")]),
        scene(speed=10.0, agents=[vehicle("ped", 30.0, -4.0, vy=1.4, yaw=np.pi / 2, length=0.5, width=0.5,
                                          category="pedestrian")], left=False),
        scene(speed=10.0, dead_end=True),
        scene(speed=10.0, dead_end=True, agents=[vehicle("left", 0.0, LANE_W, vx=10.0)]),
        scene(speed=10.0, agents=[vehicle("slow", 25.0, 0.0, vx=5.0)]),
        scene(speed=12.0, agents=[vehicle("cut", 6.5, 1.4, vx=3.0, vy=-1.0)], left=False),
        scene(speed=10.0, agents=[vehicle("rear", -9.0, 0.0, vx=15.0)], left=False),
        with_paths(scene(speed=5.0), ()),
        t._busy_scene(),
        t._turn_scene()[0],
        t._turn_scene(sharp=True)[0],
    ]
    s = scene(speed=10.0, agents=[vehicle(f"r{i}", 10.0 * i - 20.0, -LANE_W, vx=9.0) for i in range(6)])
    scenes.append(with_paths(s, s.paths + (path(-LANE_W, 300.0, -1),)))
    for seed in range(12):  # the random scenes of test_random_scenes_give_valid_plans, fixed
        rng = np.random.default_rng(seed)
        agents = [vehicle(f"a{i}", float(rng.uniform(-30, 80)), float(rng.uniform(-2, 5)),
                          vx=float(rng.uniform(-3, 14)), vy=float(rng.normal(0, 1)),
                          category=str(rng.choice(["vehicle", "pedestrian", "bicycle"])))
                  for i in range(int(rng.integers(0, 9)))]
        scenes.append(scene(speed=float(rng.uniform(0, 16)), agents=agents, dead_end=bool(seed % 2),
                            stops=[(float(rng.uniform(5, 80)), ("red", "yellow", "green")[seed % 3])]))
    single = [plan_record(RulePlanner().plan(s)) for s in scenes]

    drives = {}
    worlds = {
        "red_then_green": (t.World(lanes=(0.0,), stops=[(40.0, lambda tt: "red" if tt < 10.0 else "green")]),
                           10.0, 18.0),
        "dead_end": (t.World(ends={0: 120.0}, dead_ends=[0]), 10.0, 10.0),
        "slower_leader": (t.World(lanes=(0.0,), agents=[vehicle("lead", 30.0, 0.0, vx=6.0)]), 12.0, 15.0),
        "parked_car": (t.World(agents=[vehicle("parked", 30.0, 0.0)]), 10.0, 22.0),
    }
    for name, (world, speed, seconds) in worlds.items():
        rec = RecordingPlanner(RulePlanner())
        log = world.run((0.0, 0.0, 0.0), speed, seconds, planner=rec)
        drives[name] = {"plans": rec.plans, "log": plain(log)}
    return {"synthetic_plans": single, "synthetic_drives": drives}


def record_episodes() -> list[dict]:
    """The fixed closed-loop SUMO episodes: outcome and every plan."""
    from agent.episode import Episode, EpisodeConfig
    from agent.networks import bundled_networks
    from agent.planners.rule import RulePlanner
    from agent.planners.simple import ConstantVelocityPlanner

    nets = bundled_networks()
    out = []
    for net_name, route_name, seed, kind, seconds in EPISODES:
        inner = {"rule": RulePlanner, "candidate": CandidatePlanner, "constant": ConstantVelocityPlanner}[kind]()
        planner = RecordingPlanner(inner)
        net = nets[net_name]
        result = Episode(EpisodeConfig(net, net.routes[route_name], seed=seed, duration=seconds), planner).run()
        out.append({"network": net_name, "route": route_name, "seed": seed, "planner": kind,
                    **episode_record(result), "plans": planner.plans})
    return out


def record() -> dict:
    """Everything above, as plain JSON-able data."""
    return {**record_scenes(), **record_synthetic(), "episodes": record_episodes()}


def write(data: dict, path: Path) -> None:
    with gzip.open(path, "wt", encoding="utf-8", compresslevel=9) as f:
        json.dump(data, f, separators=(",", ":"))


def read(path: Path) -> dict:
    with gzip.open(path, "rt", encoding="utf-8") as f:
        return json.load(f)


def differences(expected: Any, actual: Any, where: str = "", tolerance: float = FLOAT_TOLERANCE,
                limit: int = 20) -> list[str]:
    """Where two recordings differ: floats by more than `tolerance`, anything else at all (at most `limit`)."""
    out: list[str] = []

    def walk(e, a, at):
        if len(out) >= limit:
            return
        if isinstance(e, dict) and isinstance(a, dict):
            if e.keys() != a.keys():
                out.append(f"{at}: keys {sorted(e.keys() ^ a.keys())} differ")
            for k in e.keys() & a.keys():
                walk(e[k], a[k], f"{at}.{k}")
        elif isinstance(e, list) and isinstance(a, list):
            if len(e) != len(a):
                out.append(f"{at}: length {len(e)} != {len(a)}")
            for i, (x, y) in enumerate(zip(e, a)):
                walk(x, y, f"{at}[{i}]")
        elif isinstance(e, float) and isinstance(a, float) and not isinstance(e, bool):
            if abs(e - a) > tolerance:
                out.append(f"{at}: {e!r} != {a!r}")
        elif e != a or type(e) is not type(a):
            out.append(f"{at}: {e!r} != {a!r}")

    walk(expected, actual, where)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", action="store_true", help=f"record into {FIXTURE}")
    group.add_argument("--out", type=Path, help="record into this file")
    args = parser.parse_args()
    path = FIXTURE if args.write else args.out
    write(record(), path)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
