"""The summary table printed after `sumo-drive run`."""
from __future__ import annotations

import sys

from rich.console import Console
from rich.table import Table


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


def print_summary(rows, console: Console | None = None) -> None:
    """One row per episode: safety events, rule violations, progress, comfort and planner latency."""
    console = console or Console(width=None if sys.stdout.isatty() else 200)
    show_expert = any(expert is not None for _, expert in rows)
    show_llm = any("planner_stats" in result.metrics for result, _ in rows)
    table = Table(title="sumo-drive episodes", show_lines=False)
    columns = ["network", "route", "seed", "planner", "status", "collisions\n(at fault)", "red\nlights",
               "yellow", "speeding\n(s)", "off-road\n(s)", "wrong way\n(m/1s)", "progress\n(m)"]
    columns += ["vs expert"] if show_expert else []
    columns += ["comfort", "min TTC\n(s)", "plan ms\nmed / p95"]
    columns += ["LLM plan\ndriven"] if show_llm else []
    for col in columns:
        table.add_column(col, justify="right" if col not in ("network", "route", "planner", "status") else "left")
    for result, expert in rows:
        m, t = result.metrics, result.timing
        ratio = progress_ratio(result, expert)
        cells = [m.get("network", ""), m.get("route", ""), str(m.get("seed", "")), m.get("planner", ""),
                 result.status if result.status != "error" else f"error: {result.reason}",
                 f"{m.get('collisions', 0)} ({m.get('at_fault_collisions', 0)})",
                 _fmt(m.get("red_light_crossings", 0)), _fmt(m.get("yellow_light_crossings", 0)),
                 _fmt(m.get("speeding_seconds", 0.0), ".1f"), _fmt(m.get("offroad_seconds", 0.0), ".1f"),
                 _fmt(m.get("wrong_way_max_1s", 0.0), ".1f"), _fmt(m.get("route_progress", 0.0), ".0f")]
        cells += [_fmt(None if ratio is None else 100 * ratio, ".0f") + ("%" if ratio is not None else "")] \
            if show_expert else []
        planner_ms = "-" if t.get("planner_ms_median") is None else \
            f"{t['planner_ms_median']:.1f} / {t['planner_ms_p95']:.1f}"
        cells += [_fmt(m.get("comfortable")), _fmt(m.get("min_ttc"), ".2f"), planner_ms]
        cells += [llm_share(m.get("planner_stats"))] if show_llm else []
        table.add_row(*cells)
    console.print(table)
