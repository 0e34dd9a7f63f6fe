"""The summary printed after `sumo-drive run` and `attach`: a narrow table of the key figures that reads at 80
columns, every figure with --wide, and the same records as summary.csv / summary.json in the output folder."""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.measure import Measurement
from rich.table import Table

PIPE_WIDTH = 1000  # columns when the output is not a terminal: a table is as wide as its content, never wrapped
TTC_FLAG = "!"  # after a min TTC below the monitors' compliance bound
EPISODE_WIDTH = 14  # columns the narrow table keeps for "network route sSEED" (wrapped at spaces)
STATUS_WIDTH = 11  # 'interrupted'; 'route complete' wraps


def output_console() -> Console:
    """A console on stdout: the terminal's width, or wide enough never to wrap a line when piped."""
    return Console(width=None if sys.stdout.isatty() else PIPE_WIDTH)


def _fmt(value, spec: str = "") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return format(value, spec) if spec else str(value)


def progress_ratio(result, expert) -> float | None:
    """The planner's route progress relative to the expert's on the same seed (None without an expert run)."""
    if expert is None or expert.status == "error":
        return None
    reference = expert.metrics.get("route_progress", 0.0)
    return result.metrics.get("route_progress", 0.0) / reference if reference > 0 else None


def llm_share(stats: dict | None) -> str:
    """'7/10' LLM plans driven of all calls ('-' for planners without a language model)."""
    if not stats:
        return "-"
    return f"{stats.get('driven_llm', 0)}/{stats.get('calls', 0)}"


def summary_record(result, expert) -> dict[str, Any]:
    """Every figure of one episode's summary row, as plain values (for summary.csv and summary.json)."""
    m, t = result.metrics, result.timing
    ratio = progress_ratio(result, expert)
    stats = m.get("planner_stats") or {}
    return {"network": m.get("network"), "route": m.get("route"), "seed": m.get("seed"), "planner": m.get("planner"),
            "status": result.status, "reason": result.reason, "collisions": m.get("collisions"),
            "at_fault_collisions": m.get("at_fault_collisions"), "red_lights": m.get("red_light_crossings"),
            "yellow_lights": m.get("yellow_light_crossings"), "speeding_s": m.get("speeding_seconds"),
            "offroad_s": m.get("offroad_seconds"), "wrong_way_m_1s": m.get("wrong_way_max_1s"),
            "progress_m": m.get("route_progress"), "progress_vs_expert": ratio, "comfortable": m.get("comfortable"),
            "min_ttc_s": m.get("min_ttc"), "ttc_compliant": m.get("ttc_compliant"),
            "plan_ms_median": t.get("planner_ms_median"), "plan_ms_p95": t.get("planner_ms_p95"),
            "llm_plans_driven": stats.get("driven_llm"), "planner_calls": t.get("planner_calls")}


def write_summary(rows, out_dir: Path) -> None:
    """summary.csv and summary.json (one record per episode) in out_dir."""
    records = [summary_record(result, expert) for result, expert in rows]
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(records, indent=2) + "\n")
    with open(out_dir / "summary.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(records[0]) if records else [])
        writer.writeheader()
        writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in records)


def _ttc(m: dict) -> str:
    """min TTC, flagged when it is below the compliance bound."""
    text = _fmt(m.get("min_ttc"), ".2f")
    return f"[bold red]{text} {TTC_FLAG}[/]" if m.get("ttc_compliant") is False else text


def _planner_ms(t: dict, p95: bool) -> str:
    if t.get("planner_ms_median") is None:
        return "-"
    return f"{t['planner_ms_median']:.1f} / {t['planner_ms_p95']:.1f}" if p95 else f"{t['planner_ms_median']:.0f}"


def _status(result, wide: bool) -> str:
    """The status (narrow: words that may wrap, the reason of an error below the table)."""
    if result.status != "error":
        return result.status if wide else result.status.replace("_", " ")
    return f"[bold red]error[/]: {escape(result.reason)}" if wide else "[bold red]error[/]"


def print_summary(rows, console: Console | None = None, wide: bool = False) -> None:
    """One row per episode: the key figures (collisions, red lights, off-road, progress, min TTC, planner
    latency), or with `wide` every figure (yellow lights, speeding, wrong way, comfort, p95 latency, ...)."""
    console = console or output_console()
    show_expert = any(expert is not None for _, expert in rows)
    show_llm = any("planner_stats" in result.metrics for result, _ in rows)
    table = _wide_table(rows, show_expert, show_llm) if wide else _narrow_table(rows, show_expert, show_llm)
    if wide:  # every column whole, wider than the terminal if need be (its lines wrap there; pipe to `less -S`)
        unbounded = console.options.update_width(PIPE_WIDTH)
        console.width = max(console.width, Measurement.get(console, unbounded, table).maximum)
    console.print(table)
    for result, _ in rows if not wide else ():
        if result.status == "error":
            m = result.metrics
            console.print(f"{m.get('network')} {m.get('route')} s{m.get('seed')}: error: {result.reason}",
                          markup=False, highlight=False)
    if any(result.metrics.get("ttc_compliant") is False for result, _ in rows):
        console.print(f"{TTC_FLAG} min TTC below the compliance bound", highlight=False)


def _narrow_table(rows, show_expert: bool, show_llm: bool) -> Table:
    planners = sorted({result.metrics.get("planner", "?") for result, _ in rows})
    table = Table(title=f"sumo-drive: {', '.join(planners)}, {len(rows)} episode{'s' * (len(rows) != 1)}",
                  caption="every figure: --wide", box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    table.add_column("episode", overflow="fold", min_width=EPISODE_WIDTH)
    table.add_column("status", overflow="fold", max_width=STATUS_WIDTH)
    for header in ("coll.\n(fault)", "red", "off-\nroad s", "prog.\nm" + (" (exp.)" if show_expert else ""),
                   "min\nTTC s", "plan\nms") + (("LLM\nplans",) if show_llm else ()):
        table.add_column(header, justify="right", no_wrap=True)
    for result, expert in rows:
        m, t = result.metrics, result.timing
        ratio = progress_ratio(result, expert)
        progress = _fmt(m.get("route_progress", 0.0), ".0f") + (f" ({100 * ratio:.0f}%)" if ratio is not None else "")
        cells = [escape(f"{m.get('network', '')} {m.get('route', '')} s{m.get('seed', '')}"), _status(result, False),
                 f"{m.get('collisions', 0)} ({m.get('at_fault_collisions', 0)})", _fmt(m.get("red_light_crossings", 0)),
                 _fmt(m.get("offroad_seconds", 0.0), ".1f"), progress, _ttc(m), _planner_ms(t, p95=False)]
        cells += [llm_share(m.get("planner_stats"))] if show_llm else []
        table.add_row(*cells)
    return table


def _wide_table(rows, show_expert: bool, show_llm: bool) -> Table:
    table = Table(title="sumo-drive episodes", show_lines=False)
    columns = ["network", "route", "seed", "planner", "status", "collisions\n(at fault)", "red\nlights",
               "yellow", "speeding\n(s)", "off-road\n(s)", "wrong way\n(m/1s)", "progress\n(m)"]
    columns += ["vs expert"] if show_expert else []
    columns += ["comfort", "min TTC\n(s)", "plan ms\nmed / p95"]
    columns += ["LLM plan\ndriven"] if show_llm else []
    for col in columns:
        table.add_column(col, no_wrap=True,
                         justify="right" if col not in ("network", "route", "planner", "status") else "left")
    for result, expert in rows:
        m, t = result.metrics, result.timing
        ratio = progress_ratio(result, expert)
        cells = [escape(str(m.get("network", ""))), escape(str(m.get("route", ""))), str(m.get("seed", "")),
                 m.get("planner", ""),
                 _status(result, True), f"{m.get('collisions', 0)} ({m.get('at_fault_collisions', 0)})",
                 _fmt(m.get("red_light_crossings", 0)), _fmt(m.get("yellow_light_crossings", 0)),
                 _fmt(m.get("speeding_seconds", 0.0), ".1f"), _fmt(m.get("offroad_seconds", 0.0), ".1f"),
                 _fmt(m.get("wrong_way_max_1s", 0.0), ".1f"), _fmt(m.get("route_progress", 0.0), ".0f")]
        cells += [_fmt(None if ratio is None else 100 * ratio, ".0f") + ("%" if ratio is not None else "")] \
            if show_expert else []
        cells += [_fmt(m.get("comfortable")), _ttc(m), _planner_ms(t, p95=True)]
        cells += [llm_share(m.get("planner_stats"))] if show_llm else []
        table.add_row(*cells)
    return table
