"""Writes the board: the static pages (static/) and the data they draw, as JavaScript files so that the site also
opens from disk (a page loaded from file:// may not fetch JSON, but it may load scripts).

    SITE/index.html, scenarios.html, scenario.html, compare.html, assets/...
    SITE/data/index.js              every run's tables and failure counts, one summary row per episode
    SITE/data/maps/NETWORK.js       one map per network
    SITE/data/experts/ID.js         one track per expert (reference) log, shared by the episodes compared with it
    SITE/data/episodes/ID.js        one replay per episode, with its metrics, timing and scores
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from itertools import repeat
from pathlib import Path
from typing import Any

from agent.config_files import ConfigError
from eval.board.map_data import encode_map, map_key
from eval.board.overview import CHECKS, event_counts, failed_checks, failure_counts, run_tables, score
from eval.board.replay_data import CATEGORIES, STATES, encode_episode, encode_track, thumbnail_path
from eval.board.runs import Entry, Run, network_file, read_runs
from eval.jobs.run_log import read_json, read_rows
from eval.rendering import frames

STATIC = Path(__file__).resolve().parent / "static"
INDEX = Path("data") / "index.js"
# the look of eval/rendering/frames.py's frames, so that the browser draws what `sumo-drive render` draws
STYLE = {"ego": frames.EGO_COLOR, "plan": frames.PLAN_COLOR, "expert": frames.EXPERT_COLOR,
         "categories": frames.CATEGORY_COLORS, "categories_order": CATEGORIES, "signals": frames.SIGNAL_COLORS,
         "states": STATES, "ground": frames.GROUND, "road": frames.ROAD, "sidewalk": frames.SIDEWALK,
         "bike": frames.BIKE, "marking": frames.MARKING, "alert": frames.ALERT, "warn": frames.WARN,
         "ink": frames.INK, "muted": frames.MUTED, "alert_kinds": sorted(frames.ALERT_KINDS),
         "ego_size": [frames.EGO_LENGTH, frames.EGO_WIDTH], "view": frames.VIEW, "look_ahead": frames.LOOK_AHEAD,
         "ped_radius": frames.PEDESTRIAN_RADIUS, "expert_horizon": frames.PLAN_HORIZON}


@dataclass(frozen=True)
class SiteSummary:
    """What a build wrote."""

    path: Path
    runs: int
    episodes: int
    replays: int
    bytes: int
    seconds: float


def write_data(path: Path, kind: str, key: str, data: Any) -> int:
    """data/KIND/KEY.js: a script handing `data` to the page's Board.put; returns the bytes written."""
    text = f"Board.put({json.dumps(kind)},{json.dumps(key)},{json.dumps(data, separators=(',', ':'))});\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return len(text.encode())


def read_data(path: Path) -> tuple[str, str, Any]:
    """(kind, key, data) of a file written by write_data."""
    text, decoder = path.read_text(encoding="utf-8"), json.JSONDecoder()
    kind, end = decoder.raw_decode(text, len("Board.put("))
    key, end = decoder.raw_decode(text, end + 1)
    return kind, key, decoder.raw_decode(text, end + 1)[0]


def _prepare(out: Path) -> None:
    """An empty or new folder, or an earlier board (whose data and pages are replaced); anything else is refused."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / INDEX).is_file():
        raise ConfigError(f"--out {out}: a folder that holds something other than a board; give a new or empty one")
    try:
        out.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(out / "data", ignore_errors=True)
        shutil.copytree(STATIC, out, dirs_exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write ({exc.strerror or exc})") from None


def _write_map(out: Path, network: str) -> tuple[str | None, int]:
    """(map key, bytes written) of a network; no key when its file cannot be found or read."""
    try:
        net_file = network_file(network)
        key = map_key(network, net_file)
        return key, write_data(out / "data" / "maps" / f"{key}.js", "map", key, encode_map(net_file))
    except ConfigError:
        return None, 0


def _write_expert(out: Path, folder: Path) -> tuple[str | None, int]:
    """(track key, bytes written) of an expert's log; no key when it cannot be read (its episodes go without)."""
    key = hashlib.sha1(str(folder.resolve()).encode()).hexdigest()[:12]
    try:
        track = encode_track(read_rows(folder / "log.jsonl"))
    except ConfigError:
        return None, 0
    return key, write_data(out / "data" / "experts" / f"{key}.js", "expert", key, track)


def _write_episode(out: Path, entry: Entry, map_id: str | None, expert: str | None) -> tuple[dict[str, Any], int]:
    """(the episode's row for the index, bytes written): its replay, unless its files cannot be read."""
    row = {"id": entry.id, "run": entry.run, "planner": entry.planner, "mode": entry.mode,
           "scenario": entry.scenario, "type": entry.type, "network": entry.network, "route": entry.route,
           "seed": entry.seed, "start": entry.start, "status": entry.status, "reason": entry.reason,
           "score": score(entry), "score_tl": score(entry, "cls_tl") if entry.mode != "open" else None,
           "fails": failed_checks(entry), "map": map_id, "replay": False, "events": {}, "thumb": [],
           "llm_driven": _llm_driven(entry.record.get("planner_stats"))}
    if entry.folder is None:
        return row, 0
    try:
        rows = read_rows(entry.folder / "log.jsonl")
        files = {name: read_json(entry.folder / f"{name}.json") for name in ("metrics", "timing")}
    except ConfigError as exc:  # an unreadable episode is shown without its replay; the board goes on
        row["problem"] = str(exc)
        return row, 0
    replay = encode_episode(rows)
    replay.update(files, id=entry.id, map=map_id, expert=expert, scores=entry.scores,
                  planner_stats=entry.record.get("planner_stats"))
    size = write_data(out / "data" / "episodes" / f"{entry.id}.js", "episode", entry.id, replay)
    row.update(replay=True, events=event_counts(replay), thumb=thumbnail_path(rows))
    return row, size


def _llm_driven(stats: dict | None) -> float | None:
    if not stats or not stats.get("calls"):
        return None
    return round(100.0 * stats.get("driven_llm", 0) / stats["calls"], 1)


def _run_summary(run: Run) -> dict[str, Any]:
    return {"label": run.label, "path": str(run.path), "kind": run.kind, "tables": run_tables(run),
            "planners": sorted({e.planner for e in run.entries}), "modes": sorted({e.mode for e in run.entries}),
            "episodes": len(run.entries)}


def build_site(run_dirs: list[Path], out: Path, progress=None, workers: int = 1) -> SiteSummary:
    """The board of the given run folders in `out`, the logs read and encoded by `workers` processes;
    `progress(done, total)` is called as episodes are written."""
    t0 = time.perf_counter()
    runs = read_runs(run_dirs)
    _prepare(out)
    entries = [e for run in runs for e in run.entries]
    maps = {network: _write_map(out, network) for network in sorted({e.network for e in entries})}
    expert_folders = sorted({e.expert for e in entries if e.expert is not None and e.folder is not None})
    with _pool(workers) as pool:
        experts = dict(zip(expert_folders, pool.map(_write_expert, repeat(out), expert_folders)))
        jobs = pool.map(_write_episode, repeat(out), entries, [maps[e.network][0] for e in entries],
                        [experts[e.expert][0] if e.expert in experts else None for e in entries], chunksize=4)
        done = []
        for row in jobs:
            done.append(row)
            if progress:
                progress(len(done), len(entries))
    rows = [row for row, _ in done]
    index = {"style": STYLE, "runs": [_run_summary(r) for r in runs], "failures": failure_counts(runs),
             "checks": {check: label for check, (label, _) in CHECKS.items()},
             "maps": sorted({key for key, _ in maps.values() if key}), "entries": rows}
    size = write_data(out / INDEX, "index", "index", index) + sum(n for _, n in [*maps.values(), *experts.values(),
                                                                                   *done])
    size += sum(p.stat().st_size for p in STATIC.rglob("*") if p.is_file())
    return SiteSummary(out, len(runs), len(rows), sum(r["replay"] for r in rows), size, time.perf_counter() - t0)


class _InProcess:
    """The pool interface, run in this process (one worker)."""

    def map(self, fn, *iterables, chunksize: int = 1):
        return map(fn, *iterables)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None


def _pool(workers: int):
    """Worker processes (spawned, as the batch runner's: nothing of this process is inherited), or this one."""
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) if workers > 1 \
        else _InProcess()
