"""Run folders as board entries: every episode of an `eval --out` folder (from its results.jsonl) or of a
`run --out` folder (one episode, or one per sub-folder), with where its log and its expert's log live.

Nothing is driven or re-scored here except the closed-loop score of a `run --out` episode, which `eval.scoring.scores`
computes from its metrics (against the expert's progress when an expert log lies next to it)."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from agent.config_files import ConfigError
from agent.networks import resolve_network
from agent.sumocfg import net_file_of
from eval.jobs.results import RESULTS_FILE, read_results
from eval.jobs.run_log import episode_dirs, find_expert, load_run, read_json
from eval.jobs.runner import episode_dir

RUN_MODE = "run"  # the mode of a `run --out` episode: the planner drove among SUMO's reactive traffic
RUN_TYPE = "drive"  # its scenario type (a run has none)


@dataclass(frozen=True)
class Entry:
    """One episode on the board: what it was, how its job ended, its scores and its folders."""

    id: str  # stable and safe as a file name
    run: str  # the run's label
    planner: str
    mode: str  # open, nr, r, or RUN_MODE
    scenario: str  # the scenario id (eval) or network/route/seed (run)
    type: str
    network: str
    route: str
    seed: int | None
    start: float | None  # sim time the planner took over (s)
    status: str  # the job's: 'ok', or how it failed ('error', 'timeout', ...)
    reason: str
    scores: dict[str, Any] | None
    folder: Path | None  # the episode's folder; None when its job left none
    expert: Path | None  # the folder of the expert's log of the same network, route and seed
    record: dict[str, Any]  # its results.jsonl record ({} for a run folder)


@dataclass(frozen=True)
class Run:
    """One run folder given to the board."""

    label: str
    path: Path
    kind: str  # 'eval' or 'run'
    records: list[dict[str, Any]]  # results.jsonl records, the first of each job ([] for a run folder)
    entries: list[Entry]


def entry_id(run: str, planner: str, mode: str, scenario: str) -> str:
    return hashlib.sha1(f"{run}|{planner}|{mode}|{scenario}".encode()).hexdigest()[:12]


@lru_cache(maxsize=64)
def network_file(spec: str) -> Path:
    """The .net.xml of a network name or .sumocfg path (resolved once per process)."""
    return net_file_of(resolve_network(spec).sumocfg)


def read_runs(paths: list[Path]) -> list[Run]:
    """The runs in the given folders; a folder that is neither kind of run is a ConfigError naming it."""
    names = [p.resolve().name for p in paths]
    runs = []
    for path in paths:
        label = path.resolve().name if names.count(path.resolve().name) == 1 else str(path)
        if (path / RESULTS_FILE).is_file():
            runs.append(_eval_run(path, label))
        elif path.is_dir() and episode_dirs(path):
            runs.append(_drive_run(path, label))
        else:
            raise ConfigError(f"{path}: not a run folder (no {RESULTS_FILE} of 'sumo-drive eval --out', "
                              f"no log.jsonl of 'sumo-drive run --out')")
    return runs


def _reference_index(path: Path) -> dict[tuple, list[Path]]:
    """(network, route, seed) -> the reference folders of an eval run."""
    index: dict[tuple, list[Path]] = {}
    for folder in sorted((path / "references").glob("*/log.jsonl"), key=_until):
        m = read_json(folder.parent / "metrics.json")
        index.setdefault((m.get("network"), m.get("route"), m.get("seed")), []).append(folder.parent)
    return index


def _until(log: Path) -> float:
    """The end time in a reference folder's name (NAME__untilT), so that the longest reference sorts last."""
    try:
        return float(log.parent.name.rsplit("__until", 1)[1])
    except (IndexError, ValueError):
        return 0.0


def _eval_run(path: Path, label: str) -> Run:
    records = read_results(path / RESULTS_FILE)
    if not records:
        raise ConfigError(f"{path / RESULTS_FILE}: no records")
    references = _reference_index(path)
    entries = []
    first: dict[str, dict] = {}  # the first record of a key counts, as for the batch runner (eval/jobs/results.py)
    for rec in records:
        if rec.get("kind") == "episode":
            first.setdefault(rec["key"], rec)
    for rec in first.values():
        try:
            sc = _scenario_fields(rec["scenario_id"])
        except ConfigError as exc:
            raise ConfigError(f"{path / RESULTS_FILE}: {exc}") from None
        folder = episode_dir(path, rec["planner"], rec["mode"], rec["scenario_id"])
        found = references.get((sc["network"], sc["route"], sc["seed"]), [])
        entries.append(Entry(entry_id(label, rec["planner"], rec["mode"], rec["scenario_id"]), label, rec["planner"],
                             rec["mode"], rec["scenario_id"], rec.get("type", "?"), sc["network"], sc["route"],
                             sc["seed"], sc["start"], rec.get("status", "error"), rec.get("reason", ""),
                             rec.get("scores"), folder if (folder / "log.jsonl").is_file() else None,
                             found[-1] if found else None, rec))
    kept = [r for r in records if r.get("kind") != "episode"] + list(first.values())
    return Run(label, path, "eval", kept, sorted(entries, key=_order))


def _scenario_fields(scenario_id: str) -> dict[str, Any]:
    """network, route, seed and start of an id 'network/route/sSEED/tSTART' (a network path may hold slashes)."""
    parts = scenario_id.rsplit("/", 3)
    try:
        return {"network": parts[0], "route": parts[1], "seed": int(parts[2][1:]), "start": float(parts[3][1:])}
    except (IndexError, ValueError):
        raise ConfigError(f"scenario id '{scenario_id}': expected network/route/sSEED/tSTART") from None


def _drive_run(path: Path, label: str) -> Run:
    from eval.scoring.scores import closed_loop, expert_progress
    entries = []
    for folder in episode_dirs(path):
        m, status, expert, scores = {}, "ok", None, None
        try:
            m = read_json(folder / "metrics.json")
            run = load_run(path, None if folder == path else folder.name)
            found = find_expert(run)
        except ConfigError as exc:  # one unreadable episode is shown as such; the others still make the board
            status, reason = "error", str(exc)
        else:
            status, reason = ("error" if m.get("status") == "error" else "ok"), str(m.get("reason", ""))
            expert = found[0] if found else None
            reference = expert_progress(found[1], run.rows[0]["t"], run.rows[-1]["t"]) if found else 0.0
            scores = closed_loop(m, float(run.rows[-1].get("progress", 0.0)), reference)
            if not found:
                del scores["cls"], scores["cls_tl"]  # no expert: the progress part would mean nothing
        planner, network, route, seed = (str(m.get("planner", "?")), str(m.get("network", "?")),
                                         str(m.get("route", "?")), m.get("seed"))
        entries.append(Entry(entry_id(label, planner, RUN_MODE, folder.name), label, planner, RUN_MODE,
                             f"{network}/{route}/s{seed}", RUN_TYPE, network, route,
                             seed if isinstance(seed, int) else None, None, status, reason, scores,
                             folder if scores is not None else None, expert, {}))
    return Run(label, path, "run", [], sorted(entries, key=_order))


def _order(e: Entry) -> tuple:
    return e.planner, e.mode, e.type, e.scenario
