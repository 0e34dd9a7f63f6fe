"""Figures and the Markdown page of an evaluation report, from plain result rows.

A result row is a dict for one scenario driven by one planner (filter rows by mode before calling):

    {"scenario_id": "intersection__north_left__s3__t140",  # unique within a planner
     "type": "starting_left_turn",                        # scenario type
     "planner": "rule",
     "scores": {"CLS": 91.2, "progress": 88.0, ...},       # 0..100, any names
     "latency_ms": [9.1, 12.4, ...],                      # one entry per planner call
     "fallbacks": {"unparsable": 2, "collision": 1},      # shield fallback reason -> count (optional)
     "run_dir": "runs/NAME/...",                          # optional: an episode folder, for a thumbnail
     "gif": "runs/NAME/.../episode.gif"}                  # optional: linked from the thumbnail

API (each figure function writes one PNG and returns its path):

    score_bars(rows, path, score="CLS")        mean score per scenario type and planner (grouped bars, plus "all")
    latency_histogram(rows, path)              planner-call latency per planner (log-spaced bins, p50 / p95)
    fallback_reasons(rows, path)               shield fallbacks per reason and planner; None when there are none
    worst_scenarios(rows, score="CLS", n=5)    the n rows with the lowest score (ties: scenario id)
    write_report(rows, out_dir, score="CLS")   report.md with all of the above and thumbnails of the worst
                                               scenarios (from `run_dir`, at their first collision or red light),
                                               each linked to its `gif` when given; returns the report's path
"""
from __future__ import annotations

import os
from collections import defaultdict
from pathlib import Path
from typing import Any, Iterable

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

PALETTE = ("#1c7ed6", "#e8590c", "#37b24d", "#ae3ec9", "#f59f00", "#0ca678", "#e03131", "#495057")
THUMBNAIL_DPI = 80.0  # 1024 x 576 pixels: the panel text stays readable

Row = dict[str, Any]


def _planners(rows: Iterable[Row]) -> list[str]:
    return sorted({r["planner"] for r in rows})


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=100, bbox_inches="tight", facecolor="white")
    return Path(path)


def score_bars(rows: list[Row], path: Path, score: str = "CLS") -> Path:
    """Grouped bars: the mean of `score` per scenario type (and over all types) for each planner."""
    planners = _planners(rows)
    types = sorted({r["type"] for r in rows}) + ["all"]
    means = defaultdict(list)
    for r in rows:
        if score in r.get("scores", {}):
            means[(r["type"], r["planner"])].append(float(r["scores"][score]))
            means[("all", r["planner"])].append(float(r["scores"][score]))
    fig = Figure(figsize=(max(6.0, 0.8 * len(types) + 2.0), 4.2))
    ax = fig.add_subplot()
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(types))
    for k, planner in enumerate(planners):
        values = [np.mean(means[(t, planner)]) if means[(t, planner)] else np.nan for t in types]
        bars = ax.bar(x + (k - (len(planners) - 1) / 2) * width, values, width, label=planner,
                      color=PALETTE[k % len(PALETTE)])
        ax.bar_label(bars, fmt="%.0f", fontsize=7, padding=1)
    ax.set_xticks(x, [t.replace("_", " ") for t in types], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(score)
    ax.set_ylim(0, 105)
    ax.set_title(f"{score} per scenario type")
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(fontsize=8, frameon=False, ncol=len(planners), loc="upper left", bbox_to_anchor=(0, -0.3))
    return _save(fig, path)


def latency_histogram(rows: list[Row], path: Path) -> Path:
    """Histogram of planner-call latency (ms) per planner, log-spaced bins; the legend gives p50 and p95."""
    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.add_subplot()
    samples = {p: np.array([v for r in rows if r["planner"] == p for v in r.get("latency_ms", ())], float)
               for p in _planners(rows)}
    everything = np.concatenate([s for s in samples.values() if s.size] or [np.array([1.0])])
    lo, hi = max(everything.min(), 1e-3), max(everything.max(), everything.min() * 10, 1e-2)
    bins = np.geomspace(lo, hi, 40)
    for k, (planner, s) in enumerate(samples.items()):
        if s.size:
            ax.hist(s, bins=bins, alpha=0.6, color=PALETTE[k % len(PALETTE)],
                    label=f"{planner}: p50 {np.percentile(s, 50):.1f} ms, p95 {np.percentile(s, 95):.1f} ms")
    ax.set_xscale("log")
    ax.set_xlabel("planner call latency (ms)")
    ax.set_ylabel("calls")
    ax.set_title("Planner latency")
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(fontsize=8, frameon=False)
    return _save(fig, path)


def fallback_reasons(rows: list[Row], path: Path) -> Path | None:
    """Horizontal bars: shield fallbacks per reason, one bar per planner that fell back. None when none did."""
    counts = defaultdict(int)
    for r in rows:
        for reason, n in (r.get("fallbacks") or {}).items():
            counts[(reason, r["planner"])] += int(n)
    if not any(counts.values()):
        return None
    reasons = sorted({k[0] for k in counts}, key=lambda reason: -sum(v for k, v in counts.items() if k[0] == reason))
    planners = sorted({k[1] for k, v in counts.items() if v})
    fig = Figure(figsize=(6.4, 0.45 * len(reasons) * len(planners) + 1.4))
    ax = fig.add_subplot()
    height = 0.8 / len(planners)
    y = np.arange(len(reasons))
    for k, planner in enumerate(planners):
        bars = ax.barh(y + k * height, [counts[(reason, planner)] for reason in reasons], height, label=planner,
                       color=PALETTE[k % len(PALETTE)])
        ax.bar_label(bars, fontsize=7, padding=2)
    ax.set_yticks(y + (len(planners) - 1) * height / 2, [reason.replace("_", " ") for reason in reasons], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("fallbacks")
    ax.set_title("Shield fallback reasons")
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(fontsize=8, frameon=False)
    return _save(fig, path)


def worst_scenarios(rows: list[Row], score: str = "CLS", n: int = 5) -> list[Row]:
    """The n rows with the lowest `score` (rows without it are left out)."""
    scored = [r for r in rows if score in r.get("scores", {})]
    return sorted(scored, key=lambda r: (float(r["scores"][score]), r["scenario_id"], r["planner"]))[:n]


def _thumbnail(row: Row, path: Path) -> Path | None:
    """A small frame of the row's episode at its first collision or red light (else its last step)."""
    if not row.get("run_dir"):
        return None
    import imageio.v3 as iio

    from eval.jobs.run_log import load_run
    from eval.rendering.frames import ALERT_KINDS, FrameRenderer
    from eval.rendering.net_geometry import load_net_geometry
    run = load_run(Path(row["run_dir"]))
    i = next((k for k, r in enumerate(run.rows) if any(e.get("kind") in ALERT_KINDS for e in r.get("events", ()))),
             len(run.rows) - 1)
    iio.imwrite(path, FrameRenderer(load_net_geometry(run.net_file), run.title, dpi=THUMBNAIL_DPI).draw(run.rows, i))
    return path


def write_report(rows: list[Row], out_dir: Path, score: str = "CLS", n_worst: int = 5,
                 title: str = "Evaluation report") -> Path:
    """out_dir/report.md with the figures (PNGs beside it) and the worst scenarios; returns report.md's path."""
    out_dir = Path(out_dir)
    (out_dir / "thumbnails").mkdir(parents=True, exist_ok=True)
    lines = [f"# {title}", "", f"{len(rows)} results, planners: {', '.join(_planners(rows))}.", ""]
    bars = score_bars(rows, out_dir / "scores.png", score)
    lines += [f"## {score} per scenario type", "", f"![{score} per type]({bars.name})", ""]
    lines += ["## Planner latency", "", f"![latency]({latency_histogram(rows, out_dir / 'latency.png').name})", ""]
    fallback = fallback_reasons(rows, out_dir / "fallbacks.png")
    lines += ["## Shield fallbacks", "", f"![fallbacks]({fallback.name})" if fallback else "No fallbacks.", ""]
    lines += [f"## Worst scenarios by {score}", "", f"| scenario | type | planner | {score} | frame |",
              "|---|---|---|---|---|"]
    for k, r in enumerate(worst_scenarios(rows, score, n_worst)):
        thumb = _thumbnail(r, out_dir / "thumbnails" / f"{k:02d}.png")
        cell = f"![{r['scenario_id']}]({os.path.relpath(thumb, out_dir)})" if thumb else ""
        if cell and r.get("gif"):
            cell = f"[{cell}]({os.path.relpath(r['gif'], out_dir)})"
        lines.append(f"| {r['scenario_id']} | {r['type']} | {r['planner']} | {float(r['scores'][score]):.1f} "
                     f"| {cell} |")
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
