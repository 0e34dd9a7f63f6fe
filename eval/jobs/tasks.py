"""What one worker process does for one job: drive a reference (expert) run, a scenario episode in a mode, a
mining run or a dataset episode, write its files and return a JSON-able result. `execute` never raises."""
from __future__ import annotations

import gzip
import io
import json
import os
import shutil
import time
import traceback
from pathlib import Path
from typing import Any

from agent.sim import STEP_LENGTH, BackgroundRecord, PersonRecord, VehicleRecord
from eval.scenarios.suite import SCENARIO_DURATION

MINING_WARMUP = 0.1  # s: a mining log starts right after the ego enters
REFERENCE_HISTORY = 3.0  # s a reference log starts before its earliest scenario (mining's first candidate time)
REFERENCE_MARGIN = 10.0  # s of reference beyond the last scenario's horizon + 8 s plan (open-loop futures)
MINING_DURATION = 900.0  # s: mining runs drive the whole route


def execute(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task; a failure becomes {'status': 'error', 'reason': ...}."""
    t0 = time.perf_counter()
    try:
        out = {"reference": run_reference, "episode": run_episode, "mine": run_mining,
               "dataset": run_dataset_episode}[task["kind"]](task)
    except Exception as exc:
        last = traceback.extract_tb(exc.__traceback__)[-1]
        out = {"status": "error", "reason": f"{type(exc).__name__}: {exc} ({Path(last.filename).name}:{last.lineno})"}
    return {**out, "wall_s": round(time.perf_counter() - t0, 3)}


ROUTE_FILE = "route.json"  # a reference run's ego route (what `auto` picked), for the scenario episodes


def _config(task: dict, reference_dir: Path | None = None, **kw):
    """The episode of a task; an `auto` route is the one its reference run picked when that is given."""
    from agent.episode import EpisodeConfig
    from agent.networks import AUTO_ROUTE, EgoRoute, resolve_route
    from eval.scenarios.networks import resolve_scenario_network
    net = resolve_scenario_network(task["network"])
    route = resolve_route(net, task["route"])
    if task["route"] == AUTO_ROUTE and reference_dir is not None:
        picked = json.loads((reference_dir / ROUTE_FILE).read_text())
        route = EgoRoute(picked["name"], tuple(picked["edges"]), float(picked["depart"]), picked["description"])
    return EpisodeConfig(network=net, route=route, seed=int(task["seed"]), **kw)


def _status(result) -> dict[str, Any]:
    return {"status": "error" if result.status == "error" else "ok", "episode_status": result.status,
            "reason": result.reason}


class _Staging:
    """A job's output folder, written under a temporary name and renamed into place when complete."""

    def __init__(self, final: str | Path):
        self.final = Path(final)
        self.tmp = self.final.with_name(f"{self.final.name}.tmp{os.getpid()}")
        shutil.rmtree(self.tmp, ignore_errors=True)
        self.tmp.mkdir(parents=True)

    def commit(self) -> None:
        shutil.rmtree(self.final, ignore_errors=True)
        os.replace(self.tmp, self.final)


def _write_episode(stage: _Staging, result, log_text: str) -> None:
    from agent.episode import write_outputs
    (stage.tmp / "log.jsonl").write_text(log_text)
    write_outputs(result, stage.tmp)


# ---------------------------------------------------------------- reference runs
BACKGROUND_FORMAT = 2  # 2: vehicles and persons; 1 (no "format" key): vehicles only


class BackgroundFormatError(ValueError):
    """A background file this version cannot replay."""


def write_background(path: Path, log: list[tuple[int, list[BackgroundRecord]]]) -> None:
    """Every step's background as gzipped JSONL: a header with the format, each vehicle's type, length and route
    and each person's type and length, then per step
    [step, [[id, x, y, yaw, speed], ...] of vehicles, [[id, x, y, yaw, speed, edge], ...] of persons]."""
    vehicles: dict[str, list] = {}
    persons: dict[str, list] = {}
    for _, records in log:
        for r in records:
            if isinstance(r, PersonRecord):
                persons.setdefault(r.id, [r.type_id, round(r.length, 3)])
            else:
                vehicles.setdefault(r.id, [r.type_id, round(r.length, 3), list(r.route)])

    def pose(r):
        return [r.id, round(r.x, 3), round(r.y, 3), round(r.yaw, 5), round(r.speed, 3)]

    with gzip.open(path, "wt") as f:
        f.write(json.dumps({"format": BACKGROUND_FORMAT, "vehicles": vehicles, "persons": persons}) + "\n")
        for step, records in log:
            f.write(json.dumps([step, [pose(r) for r in records if isinstance(r, VehicleRecord)],
                                [[*pose(r), r.edge] for r in records if isinstance(r, PersonRecord)]]) + "\n")


def read_background(path: Path, last_step: int | None = None) -> dict[int, list[BackgroundRecord]]:
    """step -> the recorded vehicles, then persons, up to `last_step` (all steps if None). An older file (vehicles
    only) is refused: a replay run drops the scenario's persons, so replaying it would leave the scenario without
    pedestrians."""
    with gzip.open(path, "rt") as f:
        header = json.loads(f.readline())
        if header.get("format") != BACKGROUND_FORMAT:
            raise BackgroundFormatError(
                f"{path}: background format {header.get('format', 1)}, this version replays format "
                f"{BACKGROUND_FORMAT} (vehicles and persons): rerun the reference (eval into a fresh --out folder)")
        vinfo, pinfo = header["vehicles"], header["persons"]
        out = {}
        for line in f:
            if last_step is not None and int(line[1:line.index(",")]) > last_step:
                break  # steps are written in order
            step, vehicles, persons = json.loads(line)
            out[step] = [VehicleRecord(v[0], vinfo[v[0]][0], v[1], v[2], v[3], v[4], vinfo[v[0]][1],
                                       tuple(vinfo[v[0]][2])) for v in vehicles]
            out[step] += [PersonRecord(p[0], pinfo[p[0]][0], p[1], p[2], p[3], p[4], pinfo[p[0]][1], p[5])
                          for p in persons]
    return out


def run_reference(task: dict) -> dict[str, Any]:
    """SUMO drives the ego on (network, route, seed), logged from `log_from` until `until` (sim s), with the
    background of every step from the beginning: what the scenarios of that triple are compared with or replay."""
    from agent.episode import Episode
    from agent.episode_log import JsonlEpisodeLog
    from agent.planners import make_planner
    start = float(task["log_from"])
    cfg = _config(task, start_time=start, duration=max(1.0, float(task["until"]) - start), record_background=True)
    stage = _Staging(task["dir"])
    buf = io.StringIO()
    episode = Episode(cfg, make_planner("expert"), (JsonlEpisodeLog(buf),))
    result = episode.run()
    _write_episode(stage, result, buf.getvalue())
    route = getattr(episode, "route", None)
    if route is not None:
        (stage.tmp / ROUTE_FILE).write_text(json.dumps({"name": route.name, "edges": list(route.edges),
                                                        "depart": route.depart, "description": route.description}))
    write_background(stage.tmp / "background.jsonl.gz", episode.background_log)
    stage.commit()
    return _status(result)


# ---------------------------------------------------------------- scenario episodes
class OpenLoopPlans:
    """Episode observer for open loop: SUMO keeps driving the ego; the planner is asked at every planning instant
    and its plans are logged (a planner that does not drive has nothing to log)."""

    def __init__(self, planner, log):
        self.planner = planner
        self.log = log

    def on_plan(self, scene, plan, origin) -> None:
        if self.planner.drives_ego:
            self.log.on_plan(scene, self.planner.plan(scene), origin)

    def on_step(self, frame, events) -> None:
        self.log.on_step(frame, events)


def read_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def run_episode(task: dict) -> dict[str, Any]:
    """One scenario in one mode: 'open' (SUMO drives, the planner's plans are logged), 'nr' (the planner drives,
    the reference's vehicles and persons are replayed; the expert replays its own log) or 'r' (the planner drives
    among SUMO's reactive traffic; the expert is SUMO's driver, as in the reference)."""
    from agent.episode import Episode
    from agent.episode_log import JsonlEpisodeLog
    from agent.planners import LLM_PLANNERS, make_planner
    from eval.jobs.planning_service import client_for
    from eval.scoring.scores import score_episode
    sc, mode, ref_dir = task["scenario"], task["mode"], Path(task["reference_dir"])
    ref_rows = read_rows(ref_dir / "log.jsonl")
    last_step = round((float(sc["start"]) + SCENARIO_DURATION) / STEP_LENGTH) + 1
    replay = read_background(ref_dir / "background.jsonl.gz", last_step) if mode == "nr" else None
    cfg = _config(sc, ref_dir, duration=SCENARIO_DURATION, start_time=float(sc["start"]), replay=replay)
    decoder = client_for(task) if task["planner"] in LLM_PLANNERS else None
    planner = make_planner(task["planner"], task.get("model"), task.get("adapter"), decoder)
    buf = io.StringIO()
    log = JsonlEpisodeLog(buf)
    if mode == "open":
        result = Episode(cfg, make_planner("expert"), (OpenLoopPlans(planner, log),)).run()
    else:
        result = Episode(cfg, planner, (log,)).run()
    stage = _Staging(task["dir"])
    _write_episode(stage, result, buf.getvalue())
    stage.commit()
    out = _status(result)
    if result.metrics.get("planner_stats"):
        out["planner_stats"] = result.metrics["planner_stats"]
    if result.status != "error":
        rows = read_rows(Path(task["dir"]) / "log.jsonl")
        out["scores"] = score_episode(mode, rows, result.metrics, ref_rows, float(sc["start"]), SCENARIO_DURATION)
    return out


# ---------------------------------------------------------------- dataset episodes
def run_dataset_episode(task: dict) -> dict[str, Any]:
    """One episode of the instruction dataset (eval.dataset.builder), its shard written by the worker."""
    from eval.dataset.builder import run_episode_task
    return run_episode_task(task)


# ---------------------------------------------------------------- mining
def run_mining(task: dict) -> dict[str, Any]:
    """SUMO drives the whole route; every candidate start frame of its log is tagged with scenario types."""
    from agent.episode import Episode
    from agent.episode_log import JsonlEpisodeLog
    from agent.planners import make_planner
    from eval.scenarios.mining import LaneSampler, roundabout_edges, tag_log
    cfg = _config(task, duration=MINING_DURATION, warmup=MINING_WARMUP)
    buf, lanes = io.StringIO(), LaneSampler()
    result = Episode(cfg, make_planner("expert"), (JsonlEpisodeLog(buf), lanes)).run()
    out = _status(result)
    if result.status != "error":
        rows = [json.loads(line) for line in buf.getvalue().splitlines()]
        out["candidates"] = tag_log(rows, lanes.samples, roundabout_edges(cfg.network.sumocfg))
    return out
