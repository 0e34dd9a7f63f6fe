"""Batch jobs: a suite x planners x modes, on the local process pool or on Ray, resumable.

First the reference runs (SUMO drives each network / route / seed of the suite once, recording the expert log and
the background), then one episode per scenario, planner and mode. Every finished job is appended to
`OUT/results.jsonl` at once (see eval/jobs/results.py); a rerun skips the jobs recorded there. A job that fails, crashes
or times out is recorded with its reason and the batch goes on; scenarios whose reference failed are recorded as
errors without running. With several workers, the LLM planners of all running episodes decode in one planning
service (eval.jobs.planning_service), which batches their calls.
"""
from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator

from eval.jobs.planning_service import REPORT_FILE
from eval.jobs.results import RESULTS_FILE, ResultsLog
from eval.jobs.tasks import REFERENCE_HISTORY, REFERENCE_MARGIN
from eval.scenarios.suite import SCENARIO_DURATION, Scenario, Suite

MODES = ("open", "nr", "r")
PLAN_HORIZON = 8.0  # s of expert future an open-loop plan is compared with
DEFAULT_TIMEOUT = 1800.0  # s per job: a reference run on the real city scenario takes up to 16 min on a loaded machine


@dataclass(frozen=True)
class Batch:
    suite: Suite
    planners: tuple[str, ...]
    modes: tuple[str, ...]
    out: Path
    workers: int = 1
    backend: str = "local"  # 'local' or 'ray'
    address: str | None = None
    timeout: float = DEFAULT_TIMEOUT
    model: str | None = None  # model and adapter directories of the LLM planners
    adapter: str | None = None
    planning_service: bool = True  # False: every episode loads its LLM itself (no batching across episodes)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "__", text)


def episode_dir(out: Path, planner: str, mode: str, scenario_id: str) -> Path:
    """The folder holding one scenario episode's log, metrics and timing."""
    return out / "episodes" / planner / mode / _slug(scenario_id)


def reference_tasks(batch: Batch) -> list[dict[str, Any]]:
    """One reference run per (network, route, seed) of the suite, logged from REFERENCE_HISTORY s before its
    earliest scenario (scenarios start at least that long after the ego enters) to past its latest one."""
    groups: dict[str, list[Scenario]] = defaultdict(list)
    for sc in batch.suite.scenarios:
        groups[sc.reference_id].append(sc)
    tasks = []
    for ref_id, scs in sorted(groups.items()):
        sc = max(scs, key=lambda s: s.start)
        until = round(sc.start + SCENARIO_DURATION + PLAN_HORIZON + REFERENCE_MARGIN)
        key = f"reference|{ref_id}|until{until}"
        tasks.append({"kind": "reference", "key": key, "reference": ref_id, "network": sc.network,
                      "route": sc.route, "seed": sc.seed, "until": until,
                      "log_from": min(s.start for s in scs) - REFERENCE_HISTORY,
                      "dir": str(batch.out / "references" / f"{_slug(ref_id)}__until{until}")})
    return tasks


def episode_tasks(batch: Batch, references: dict[str, dict]) -> list[dict[str, Any]]:
    tasks = []
    for planner in batch.planners:
        for mode in batch.modes:
            for sc in batch.suite.scenarios:
                ref = references[sc.reference_id]
                tasks.append({"kind": "episode", "key": f"episode|{sc.id}|{planner}|{mode}", "suite": batch.suite.name,
                              "scenario": asdict(sc), "scenario_id": sc.id, "type": sc.type, "planner": planner,
                              "mode": mode, "reference_key": ref["key"], "reference_dir": ref["dir"],
                              "model": batch.model, "adapter": batch.adapter,
                              "dir": str(episode_dir(batch.out, planner, mode, sc.id))})
    return tasks


def _record(task: dict, result: dict) -> dict[str, Any]:
    """The results line of a finished job: what it was, how it ended, its scores."""
    rec = {"key": task["key"], "kind": task["kind"], "status": result.get("status", "error"),
           "reason": result.get("reason", ""), "wall_s": result.get("wall_s")}
    if task["kind"] == "episode":
        rec.update({k: task[k] for k in ("suite", "scenario_id", "type", "planner", "mode")})
        rec["episode_status"] = result.get("episode_status")
        rec["scores"] = result.get("scores")
        if result.get("planner_stats"):
            rec["planner_stats"] = result["planner_stats"]
    else:
        rec["reference"] = task["reference"]
    return rec


def batches_planning(tasks: list[dict], batch: Batch) -> bool:
    """Whether the LLM planners of these tasks decode in one planning service (eval.jobs.planning_service): when
    several episodes run at once and one of them plans with an LLM."""
    from agent.planners import LLM_PLANNERS
    return (batch.planning_service and batch.workers > 1
            and any(t["kind"] == "episode" and t["planner"] in LLM_PLANNERS for t in tasks))


def run_tasks(tasks: list[dict], batch: Batch) -> Iterator[tuple[dict, dict]]:
    """(task, result) pairs from the chosen backend as each task finishes."""
    if not tasks:
        return
    planning = batches_planning(tasks, batch)
    if batch.backend == "ray":
        from eval.jobs.ray_backend import run_ray
        yield from run_ray(tasks, batch.workers, batch.timeout, batch.address,
                           (batch.model, batch.adapter) if planning else None)
        return
    from eval.jobs.planning_service import ServiceProcess
    from eval.jobs.pool import run_local
    service = ServiceProcess(batch.model, batch.adapter, slots=batch.workers) if planning else None
    try:
        yield from run_local(tasks, batch.workers, batch.timeout, prepare=service.attach if service else None)
    finally:
        if service is not None:
            service.stop()
            service.write_report(batch.out / REPORT_FILE)


def run_batch(batch: Batch, progress=None) -> list[dict[str, Any]]:
    """Run what is not yet recorded; returns every record of the batch's jobs (old and new).
    `progress(advance, total, label)` is called as jobs finish."""
    log = ResultsLog(batch.out / RESULTS_FILE)
    try:
        done = log.done()
        refs = reference_tasks(batch)
        todo = [t for t in refs if t["key"] not in done]
        episodes_all = episode_tasks(batch, {t["reference"]: t for t in refs})
        n_eps = sum(t["key"] not in done for t in episodes_all)
        total = len(todo) + n_eps
        if progress:
            progress(0, total, "reference runs")

        def finish(task: dict, result: dict, label: str) -> None:
            rec = _record(task, result)
            log.append(rec)
            done[rec["key"]] = rec
            if progress:
                progress(1, total, label)

        for task, result in run_tasks(todo, batch):
            finish(task, result, "reference runs")
        runnable = []
        for task in episodes_all:
            if task["key"] in done:
                continue
            ref = done.get(task["reference_key"])
            if ref is None or ref["status"] != "ok":
                why = ref["reason"] if ref else "not run"
                finish(task, {"status": "error", "reason": f"reference run failed: {why}"}, "episodes")
            else:
                runnable.append(task)
        for task, result in run_tasks(runnable, batch):
            finish(task, result, "episodes")
        out = [done[t["key"]] for t in refs if t["key"] in done]
        # a scenario shared with another suite keeps its result; it is reported under this suite and type
        out += [{**done[t["key"]], "suite": t["suite"], "type": t["type"]} for t in episodes_all if t["key"] in done]
        return out
    finally:
        log.close()


def episode_records(records: list[dict]) -> dict[tuple[str, str, str], list[dict]]:
    """Episode records grouped by (suite, planner, mode)."""
    out: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for rec in records:
        if rec.get("kind") == "episode":
            out[(rec["suite"], rec["planner"], rec["mode"])].append(rec)
    return out
