"""Tables from batch records: planners x OLS / NR-CLS / R-CLS per suite (the paper's Table 1), the same per
scenario type, and side-by-side comparisons of runs. Scores are 100 x the mean over scenarios; a failed, crashed
or timed-out episode scores 0; `(TL)` columns include the red-light multiplier."""
from __future__ import annotations

import csv
import sys
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from eval.jobs.results import RESULTS_FILE, read_results
from eval.jobs.runner import episode_dir

COLUMNS = (("OLS", "open", "ols"), ("NR-CLS", "nr", "cls"), ("R-CLS", "r", "cls"),
           ("NR-CLS (TL)", "nr", "cls_tl"), ("R-CLS (TL)", "r", "cls_tl"))


def episode_value(rec: dict[str, Any], field: str) -> float | None:
    """A record's score (0 when the episode failed; None when the planner has no value for it, e.g. no plans)."""
    scores = rec.get("scores")
    if rec.get("status") != "ok" or scores is None:
        return 0.0
    value = scores.get(field)
    return None if value is None else float(value)


def miss_gated_share(records: list[dict]) -> float | None:
    """Percent of open-loop episodes that OLS scores 0 because a horizon's miss rate is above the bound (None when
    no episode was scored): an OLS near 0 with a high share is the miss-rate gate, not the displacement errors."""
    gates = [r["scores"]["miss_rate_ok"] for r in records
             if r.get("status") == "ok" and (r.get("scores") or {}).get("miss_rate_ok") is not None]
    return 100.0 * sum(not ok for ok in gates) / len(gates) if gates else None


def _mean(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return 100.0 * sum(vals) / len(vals) if vals else None


def table_rows(records: list[dict], by_type: bool = False) -> list[dict[str, Any]]:
    """One row per (suite, planner[, type]) with each column's score, the episode count and the failures."""
    groups: dict[tuple, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for rec in records:
        if rec.get("kind") != "episode":
            continue
        key = (rec["suite"], rec["planner"]) + ((rec["type"],) if by_type else ())
        groups[key][rec["mode"]].append(rec)
    rows = []
    for key in sorted(groups):
        by_mode = groups[key]
        row: dict[str, Any] = {"suite": key[0], "planner": key[1]}
        if by_type:
            row["type"] = key[2]
        for label, mode, field in COLUMNS:
            row[label] = _mean([episode_value(r, field) for r in by_mode.get(mode, [])])
        row["OLS miss-gated %"] = miss_gated_share(by_mode.get("open", []))
        stats = [r["planner_stats"] for mode in ("nr", "r") for r in by_mode.get(mode, []) if r.get("planner_stats")]
        calls = sum(s.get("calls", 0) for s in stats)
        row["LLM driven %"] = 100.0 * sum(s.get("driven_llm", 0) for s in stats) / calls if calls else None
        row["episodes"] = sum(len(v) for v in by_mode.values())
        row["failed"] = sum(r.get("status") != "ok" for v in by_mode.values() for r in v)
        rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def markdown(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "(no episodes)\n"
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with path.open("w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: ("" if v is None else (round(v, 4) if isinstance(v, float) else v)) for k, v in r.items()}
                        for r in rows)


def write_reports(records: list[dict], out: Path) -> dict[str, list[dict]]:
    """report.{csv,md} (per suite and planner) and types.{csv,md} (per scenario type) in out."""
    tables = {"report": table_rows(records), "types": table_rows(records, by_type=True)}
    for name, rows in tables.items():
        write_csv(rows, out / f"{name}.csv")
        (out / f"{name}.md").write_text(markdown(rows))
    return tables


def figure_rows(records: list[dict], out: Path, mode: str) -> list[dict[str, Any]]:
    """Closed-loop results of one mode as eval.reports.figures rows (CLS in 0..100, the episode folder for
    thumbnails, every planner call's latency from its timing.json, the model's rejected plans by reason)."""
    rows = []
    for rec in records:
        if rec.get("kind") != "episode" or rec.get("mode") != mode or rec.get("status") != "ok":
            continue
        run_dir = episode_dir(out, rec["planner"], mode, rec["scenario_id"])
        timing_file = run_dir / "timing.json"
        timing = json.loads(timing_file.read_text()) if timing_file.is_file() else {}
        latency = timing.get("planner_ms")
        if latency is None:  # a run from before per-call latencies were kept: its median stands for it
            latency = [timing["planner_ms_median"]] if timing.get("planner_ms_median") is not None else []
        stats = rec.get("planner_stats") or {}
        rejected = {k.removeprefix("rejected_"): n for k, n in stats.items() if k.startswith("rejected_")}
        rows.append({"scenario_id": rec["scenario_id"], "type": rec["type"], "planner": rec["planner"],
                     "scores": {"CLS": 100.0 * rec["scores"]["cls"]}, "latency_ms": latency, "fallbacks": rejected,
                     "run_dir": str(run_dir) if (run_dir / "log.jsonl").is_file() else None})
    return rows


def write_figures(records: list[dict], out: Path, gifs: bool = False, n_worst: int = 5) -> list[Path]:
    """out/figures-<mode>/report.md (score bars, latency, worst scenarios with thumbnails) per closed-loop mode;
    with `gifs`, the worst scenarios are also animated (episode.gif in their folders) and linked."""
    from eval.reports.figures import worst_scenarios, write_report
    pages = []
    for mode, name in (("r", "R-CLS"), ("nr", "NR-CLS")):
        rows = figure_rows(records, out, mode)
        if not rows:
            continue
        if gifs:
            from eval.jobs.run_log import load_run
            from eval.rendering.animate import render_episode
            for row in worst_scenarios(rows, "CLS", n_worst):
                if row["run_dir"]:
                    row["gif"] = str(Path(row["run_dir"]) / "episode.gif")
                    render_episode(load_run(Path(row["run_dir"])), Path(row["gif"]), every=4)
        pages.append(write_report(rows, out / f"figures-{mode}", n_worst=n_worst, title=f"Evaluation report: {name}"))
    return pages


def print_table(rows: list[dict[str, Any]], title: str, console=None) -> None:
    from rich.console import Console
    from rich.table import Table
    console = console or Console(width=None if sys.stdout.isatty() else 200)
    table = Table(title=title)
    if not rows:
        console.print(f"{title}: no episodes")
        return
    for c in rows[0]:
        table.add_column(c, justify="left" if c in ("suite", "planner", "type") else "right")
    for r in rows:
        table.add_row(*(_cell(v) for v in r.values()))
    console.print(table)


def compare_rows(run_dirs: list[Path]) -> list[dict[str, Any]]:
    """Side by side: one row per (suite, planner), each score column once per run (named by the run's folder)."""
    per_run = {d: {(r["suite"], r["planner"]): r for r in table_rows(read_results(d / RESULTS_FILE))}
               for d in run_dirs}
    keys = sorted({k for rows in per_run.values() for k in rows})
    names = {d: d.name if [e.name for e in run_dirs].count(d.name) == 1 else str(d) for d in run_dirs}
    out = []
    for suite, planner in keys:
        row: dict[str, Any] = {"suite": suite, "planner": planner}
        for label, _, _ in COLUMNS[:3]:
            for d in run_dirs:
                row[f"{label} {names[d]}"] = per_run[d].get((suite, planner), {}).get(label)
        out.append(row)
    return out
