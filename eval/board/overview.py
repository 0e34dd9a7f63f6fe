"""What the overview and the scenario table show: per run the score tables of eval/reports/tables.py, per episode its
score and the closed-loop checks it fails, and per (run, planner, mode) how many scenarios fail each check.

A check fails where its factor in the closed-loop score (eval/scoring/scores.py) is below 1, so the board counts exactly
what the scores punish. Open-loop episodes fail none: SUMO drove, the planner only planned."""
from __future__ import annotations

from collections import Counter
from typing import Any

from eval.board.runs import Entry, Run
from eval.reports.tables import table_rows

# check -> (label, the closed-loop score part whose value below 1 fails it)
CHECKS = {"collision": ("at-fault collision", "no_at_fault_collisions"), "red_light": ("red light", "traffic_light"),
          "offroad": ("off-road", "drivable_area"), "wrong_way": ("wrong way", "driving_direction"),
          "progress": ("progress", "making_progress"), "comfort": ("comfort", "w_comfort"),
          "ttc": ("TTC", "w_ttc")}
SCORE_FIELD = {"open": "ols", "nr": "cls", "r": "cls", "run": "cls"}


def failed_checks(entry: Entry) -> list[str]:
    """The checks a closed-loop episode fails (none for open loop, or without scores)."""
    parts = entry.scores or {}
    if entry.mode == "open" or "no_at_fault_collisions" not in parts:
        return []
    return [check for check, (_, part) in CHECKS.items() if part in parts and float(parts[part]) < 1.0]


def score(entry: Entry, field: str | None = None) -> float | None:
    """100 x the episode's OLS (open loop) or CLS; 0 for a failed job, None when it has no such score."""
    field = field or SCORE_FIELD[entry.mode]
    if entry.status != "ok":
        return 0.0
    value = (entry.scores or {}).get(field)
    return None if value is None else round(100.0 * float(value), 2)


def failure_counts(runs: list[Run]) -> list[dict[str, Any]]:
    """One row per (run, planner, closed-loop mode): episodes, failed jobs and the scenarios failing each check."""
    rows: dict[tuple, dict[str, Any]] = {}
    for run in runs:
        for e in run.entries:
            if e.mode == "open":
                continue
            row = rows.setdefault((run.label, e.planner, e.mode), {"run": run.label, "planner": e.planner,
                                                                   "mode": e.mode, "episodes": 0, "errors": 0,
                                                                   **{check: 0 for check in CHECKS}})
            row["episodes"] += 1
            row["errors"] += e.status != "ok"
            for check in failed_checks(e):
                row[check] += 1
    return list(rows.values())


def run_tables(run: Run) -> dict[str, list[dict[str, Any]]]:
    """The run's planners x OLS / NR-CLS / R-CLS table and its per-type table (eval/reports/tables.py's rows)."""
    return {"report": table_rows(run.records), "types": table_rows(run.records, by_type=True)}


def event_counts(replay: dict[str, Any] | None) -> dict[str, int]:
    """Steps with each event kind in an encoded replay."""
    if not replay:
        return {}
    return dict(Counter(event[1] for event in replay["events"]))
