"""Small run folders written by hand for the board's tests: an `eval --out` layout (results.jsonl, episodes,
references) and a `run --out` folder, with logs of the ego driving south into the bundled intersection."""
from __future__ import annotations

import json
import math
from pathlib import Path

from eval.jobs.runner import episode_dir
from eval.scoring.scores import closed_loop

START = 100.0  # s
STEPS = 40  # 4 s of log
X, Y0, YAW = -4.8, 40.0, -math.pi / 2  # n_in's middle lane, heading south
STOP_LINE = [-6.4, 13.6, -3.2, 13.6]
SPEED = 5.0  # m/s
SCENARIOS = {"intersection/north_straight/s0/t100.0": "following_lane_with_lead",
             "intersection/north_straight/s1/t100.0": "starting_straight_traffic_light_intersection_traversal"}


def rows(collide: bool = False, speed: float = SPEED, chain: str = "1. Preliminary action: go straight") -> list[dict]:
    """The log of one episode; with `collide` a car is hit at step 30 (an at-fault collision event)."""
    out = []
    for i in range(STEPS):
        t, y = START + 0.1 * i, Y0 - speed * 0.1 * i
        row = {"t": round(t, 2), "ego": [X, round(y, 3), YAW], "v": speed, "progress": round(speed * 0.1 * i, 2),
               "limit": 13.89,
               "agents": [["car.0", "vehicle", -1.6, round(50.0 - 8.0 * 0.1 * i, 2), YAW, 4.5, 1.8, 8.0],
                          ["p.0", "pedestrian", -8.0, round(12.0 + 0.1 * i, 2), math.pi / 2, 0.5, 0.5, 1.0]],
               "signals": [["C", 2, "red" if i < 20 else "green", *STOP_LINE]]}
        if i % 5 == 0:
            row["plan"] = [[X, round(y - speed * 0.5 * k, 3), YAW] for k in range(1, 17)]
            row["chain"] = f"{chain} (step {i})"
            row["plan_meta"] = {"proposal": "path0", "score": 0.9, "driven": "llm" if i % 10 == 0 else "rule",
                                "llm_reason": "ok" if i % 10 == 0 else "collision: vehicle 1",
                                "llm_latency_ms": 480.0, "llm_chain": "1. Preliminary action: stop"}
        if collide and i == 30:
            row["events"] = [{"kind": "collision", "other_id": "car.0", "category": "vehicle",
                              "collision_type": "active_front", "at_fault": True}]
        out.append(row)
    return out


def metrics(planner: str, seed: int, collide: bool) -> dict:
    return {"network": "intersection", "route": "north_straight", "seed": seed, "planner": planner,
            "status": "completed", "reason": "drove 4 s", "at_fault_collisions": int(collide),
            "collisions": int(collide), "red_light_crossings": 0, "drivable_area_compliant": True,
            "driving_direction_compliance": 1.0, "ttc_compliant": not collide, "comfortable": True,
            "speed_limit_compliance": 1.0, "route_progress": SPEED * 0.1 * (STEPS - 1)}


def _write(folder: Path, log: list[dict], m: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    (folder / "metrics.json").write_text(json.dumps(m))
    (folder / "timing.json").write_text(json.dumps({"planner_ms_median": 12.5, "planner_ms_p95": 20.0}))


def eval_run(out: Path, planner: str = "rule", collide: tuple[str, ...] = (), slow: tuple[str, ...] = ()) -> Path:
    """An eval run of every scenario of SCENARIOS in open, nr and r; episodes of the scenario ids in `collide`
    hit a car in closed loop, those in `slow` drive at half speed (a lower progress score)."""
    records = []
    for seed, (scenario, kind) in enumerate(SCENARIOS.items()):
        ref = out / "references" / f"intersection__north_straight__s{seed}__until140"
        _write(ref, rows(), {**metrics("expert", seed, False), "planner": "expert"})
        records.append({"key": f"reference|intersection/north_straight/s{seed}|until140", "kind": "reference",
                        "status": "ok", "reason": "drove 40 s", "reference": f"intersection/north_straight/s{seed}"})
        for mode in ("open", "nr", "r"):
            hit = scenario in collide and mode != "open"
            speed = SPEED / 2 if scenario in slow else SPEED
            m = metrics(planner, seed, hit)
            log = rows(hit, speed)
            _write(episode_dir(out, planner, mode, scenario), log, m)
            scores = {"ols": 0.5} if mode == "open" else closed_loop(m, log[-1]["progress"], rows()[-1]["progress"])
            records.append({"key": f"episode|{scenario}|{planner}|{mode}", "kind": "episode", "status": "ok",
                            "reason": "drove 4 s", "suite": "test", "scenario_id": scenario, "type": kind,
                            "planner": planner, "mode": mode, "episode_status": "completed", "scores": scores,
                            "planner_stats": {"calls": 8, "driven_llm": 4, "driven_rule": 4}})
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return out


def drive_run(out: Path) -> Path:
    """A `run --out` folder of one episode (the rule planner, seed 0)."""
    _write(out, rows(), metrics("rule", 0, False))
    return out
