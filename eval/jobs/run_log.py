"""A finished episode on disk (`sumo-drive run --out DIR`): its log rows, metrics, network and the expert's log.

`load_run(run_dir, scenario)` picks the episode (a run of several episodes holds one sub-folder each), reads
`log.jsonl` and `metrics.json` and finds the network file (the one the run logged, else its network's);
`find_expert` looks for the expert's log of the same network, route and seed next to it. Problems raise ConfigError with one line naming the file.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agent.config_files import ConfigError
from agent.sumocfg import net_file_of
from eval.scenarios.networks import resolve_scenario_network

TIME_TOLERANCE = 0.05  # s: half a simulation step


@dataclass(frozen=True)
class EpisodeRun:
    """One episode's log rows (dicts, see agent/episode_log.py), its metrics and its network file."""

    path: Path
    run_dir: Path  # the directory given (path itself, or its parent for a run of several episodes)
    rows: list[dict[str, Any]]
    metrics: dict[str, Any]
    net_file: Path

    @property
    def title(self) -> str:
        m = self.metrics
        return episode_title(m.get("network", "?"), m.get("route", "?"), m.get("planner", "?"), m.get("seed", "?"))

    def index_at(self, t: float) -> int:
        """The row of sim time t."""
        for i, row in enumerate(self.rows):
            if abs(row["t"] - t) <= TIME_TOLERANCE:
                return i
        raise ConfigError(f"{self.path / 'log.jsonl'}: no step at t={t:g} s "
                          f"(the log covers t={self.rows[0]['t']:g} to {self.rows[-1]['t']:g} s)")


def episode_title(network: str, route: str, planner: str, seed) -> str:
    return f"{network} · {route} · {planner} · seed {seed}"


def episode_dirs(run_dir: Path) -> list[Path]:
    """The episode folders in a run directory: itself, or its sub-folders that hold a log.jsonl."""
    if (run_dir / "log.jsonl").is_file():
        return [run_dir]
    return sorted(p.parent for p in run_dir.glob("*/log.jsonl"))


def load_run(run_dir: Path, scenario: str | None = None, net: str | None = None) -> EpisodeRun:
    """The episode in run_dir (or its sub-folder `scenario`); `net` (a name or .sumocfg) overrides the logged one."""
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: run directory not found")
    if scenario is not None:
        path = run_dir / scenario
        if not (path / "log.jsonl").is_file():
            known = ", ".join(p.name for p in episode_dirs(run_dir)) or "none"
            raise ConfigError(f"{path}: no log.jsonl for scenario '{scenario}' (episodes here: {known})")
    else:
        found = episode_dirs(run_dir)
        if not found:
            raise ConfigError(f"{run_dir}: no log.jsonl here or in its sub-folders")
        if len(found) > 1:
            raise ConfigError(f"{run_dir}: holds {len(found)} episodes; pick one with --scenario "
                              f"({', '.join(p.name for p in found[:5])}{', ...' if len(found) > 5 else ''})")
        path = found[0]
    rows = read_rows(path / "log.jsonl")
    metrics = read_json(path / "metrics.json")
    logged = metrics.get("net_file")
    if net is None and logged and Path(logged).is_file():  # the network file SUMO ran on (any scenario, attached)
        return EpisodeRun(path, run_dir, rows, metrics, Path(logged))
    spec = net or metrics.get("network")
    if not spec:
        raise ConfigError(f"{path / 'metrics.json'}: names no network; give one with --net")
    return EpisodeRun(path, run_dir, rows, metrics, net_file_of(resolve_scenario_network(str(spec)).sumocfg))


def read_rows(path: Path) -> list[dict[str, Any]]:
    rows = []
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                if line.strip():
                    row = json.loads(line)
                    if not isinstance(row, dict) or "t" not in row or "ego" not in row:
                        raise ConfigError(f"{path}:{n}: not a log row (needs 't' and 'ego')")
                    rows.append(row)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}:{n}: malformed JSON ({exc.msg})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    if not rows:
        raise ConfigError(f"{path}: the log is empty")
    return rows


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object file ({} when missing or not an object); malformed JSON is a ConfigError naming the file."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}:{exc.lineno}: malformed JSON ({exc.msg})") from None
    return data if isinstance(data, dict) else {}


def find_expert(run: EpisodeRun, search: Path | None = None) -> tuple[Path, list[dict[str, Any]]] | None:
    """The expert's episode folder and log rows for the same network, route and seed: in the run directory
    `search`, else in the run directories next to this episode's. None when there is none (or this is the expert)."""
    m = run.metrics
    key = (m.get("network"), m.get("route"), m.get("seed"))
    if search is not None:
        candidates = episode_dirs(search)
    elif m.get("planner") == "expert":
        return None
    else:
        root = run.run_dir.parent
        candidates = sorted({p.parent for pattern in ("*/log.jsonl", "*/*/log.jsonl") for p in root.glob(pattern)})
    for folder in candidates:
        other = read_json(folder / "metrics.json")
        if other.get("planner") == "expert" and (other.get("network"), other.get("route"), other.get("seed")) == key:
            return folder, read_rows(folder / "log.jsonl")
    if search is not None:
        raise ConfigError(f"{search}: no expert log for {key[0]} / {key[1]} / seed {key[2]}")
    return None
