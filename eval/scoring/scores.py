"""nuPlan-style scores as pure functions of episode records: the JSONL log rows (agent/episode_log.py) and the
monitors' summary (metrics.json). Nothing here runs a simulator.

Open loop (OLS), per scenario, from the planner's plans against the reference (expert) log at the same times:
ADE / FDE (threshold 8 m) and AHE / FHE (0.8 rad) at horizons 3, 5, 8 s, each averaged over the planning instants
and then over the horizons and scored max(0, 1 - error / threshold); a miss is a plan whose largest displacement
within the horizon exceeds 6 / 8 / 16 m; OLS = [every horizon's miss rate <= 0.3] x (ADE + FDE + 2 AHE + 2 FHE) / 6.
Instants whose reference future is shorter than a horizon are left out of that horizon.

Closed loop (CLS), per scenario: multipliers (no at-fault collision, drivable area, driving direction, making
progress: ego progress >= 0.2 of the expert's) x weighted mean of progress along the route relative to the expert
(5), TTC compliance (5), speed-limit compliance (4) and comfort (2). `cls` follows nuPlan exactly; `cls_tl` also
multiplies by RED_LIGHT_MULTIPLIER when the ego crossed a stop line on red (nuPlan has no traffic-light metric;
0.7 is LimSim++'s factor). Scores are in [0, 1]; reports show 100 x the mean over scenarios.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

LOG_STEP = 0.1  # s between log rows
PLAN_STEP = 0.5  # s between plan poses
HORIZONS = (3.0, 5.0, 8.0)  # s
MISS_THRESHOLDS = (6.0, 8.0, 16.0)  # m, per horizon
MAX_MISS_RATE = 0.3
DISPLACEMENT_THRESHOLD = 8.0  # m (ADE, FDE)
HEADING_THRESHOLD = 0.8  # rad (AHE, FHE)
OLS_WEIGHTS = {"ade": 1.0, "fde": 1.0, "ahe": 2.0, "fhe": 2.0}

CLS_WEIGHTS = {"progress": 5.0, "ttc": 5.0, "speed_limit": 4.0, "comfort": 2.0}
MIN_PROGRESS_RATIO = 0.2  # making-progress multiplier
PROGRESS_THRESHOLD = 2.0  # m: below this expert progress every ego progress ratio counts as 1
RED_LIGHT_MULTIPLIER = 0.7


def _step(t: float) -> int:
    return int(round(t / LOG_STEP))


def reference_track(ref_rows: list[dict]) -> dict[int, dict]:
    """Reference rows by step index (round(t / 0.1))."""
    return {_step(r["t"]): r for r in ref_rows}


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def open_loop(rows: list[dict], ref_rows: list[dict]) -> dict[str, Any]:
    """OLS and its parts for one scenario; {'ols': None} when the log holds no plan with a reference future."""
    ref = reference_track(ref_rows)
    per_h: dict[float, dict[str, list[float]]] = {h: {"ade": [], "fde": [], "ahe": [], "fhe": [], "miss": []}
                                                  for h in HORIZONS}
    for row in rows:
        if "plan" not in row:
            continue
        t0 = row["t"] - LOG_STEP  # the plan was made one step before the row that carries it
        plan = np.asarray(row["plan"], float)
        steps = [_step(t0 + (k + 1) * PLAN_STEP) for k in range(len(plan))]
        for h, miss_at in zip(HORIZONS, MISS_THRESHOLDS):
            n = int(round(h / PLAN_STEP))
            if n > len(plan) or any(s not in ref for s in steps[:n]):
                continue
            exp = np.array([ref[s]["ego"] for s in steps[:n]], float)
            d = np.hypot(*(plan[:n, :2] - exp[:, :2]).T)
            a = np.abs(_wrap(plan[:n, 2] - exp[:, 2]))
            acc = per_h[h]
            acc["ade"].append(float(d.mean()))
            acc["fde"].append(float(d[-1]))
            acc["ahe"].append(float(a.mean()))
            acc["fhe"].append(float(a[-1]))
            acc["miss"].append(float(d.max() > miss_at))
    used = [h for h in HORIZONS if per_h[h]["ade"]]
    if not used:
        return {"ols": None}
    out: dict[str, Any] = {}
    for k in ("ade", "fde", "ahe", "fhe"):
        out[k] = float(np.mean([np.mean(per_h[h][k]) for h in used]))
    for h in used:
        out[f"miss_rate_{h:g}s"] = float(np.mean(per_h[h]["miss"]))
        out[f"ade_{h:g}s"] = float(np.mean(per_h[h]["ade"]))
    miss_ok = all(np.mean(per_h[h]["miss"]) <= MAX_MISS_RATE for h in used)
    parts = {"ade": max(0.0, 1 - out["ade"] / DISPLACEMENT_THRESHOLD),
             "fde": max(0.0, 1 - out["fde"] / DISPLACEMENT_THRESHOLD),
             "ahe": max(0.0, 1 - out["ahe"] / HEADING_THRESHOLD),
             "fhe": max(0.0, 1 - out["fhe"] / HEADING_THRESHOLD)}
    weighted = sum(OLS_WEIGHTS[k] * parts[k] for k in parts) / sum(OLS_WEIGHTS.values())
    out["miss_rate_ok"] = miss_ok
    out["ols"] = float(miss_ok) * weighted
    return out


def expert_progress(ref_rows: list[dict], start: float, end: float) -> float:
    """Route progress (m) of the reference between two sim times (clipped to the log's span)."""
    ref = reference_track(ref_rows)
    if not ref:
        return 0.0
    lo, hi = min(ref), max(ref)
    a, b = ref[min(max(_step(start), lo), hi)], ref[min(max(_step(end), lo), hi)]
    return float(b["progress"] - a["progress"])


def progress_ratio(ego: float, expert: float) -> float:
    """nuPlan's ego progress along the expert route, as a ratio in [0, 1]."""
    if expert < PROGRESS_THRESHOLD:
        return 1.0
    return float(min(1.0, max(0.0, ego / expert)))


def closed_loop(metrics: dict[str, Any], ego_progress: float, reference_progress: float) -> dict[str, Any]:
    """CLS (nuPlan) and CLS with the red-light multiplier, with every part, from one episode's monitor summary."""
    ratio = progress_ratio(ego_progress, reference_progress)
    multipliers = {
        "no_at_fault_collisions": 0.0 if metrics.get("at_fault_collisions", 0) > 0 else 1.0,
        "drivable_area": 1.0 if metrics.get("drivable_area_compliant", True) else 0.0,
        "driving_direction": float(metrics.get("driving_direction_compliance", 1.0)),
        "making_progress": 1.0 if ratio >= MIN_PROGRESS_RATIO else 0.0,
    }
    weighted = {
        "progress": ratio,
        "ttc": 1.0 if metrics.get("ttc_compliant", True) else 0.0,
        "speed_limit": float(metrics.get("speed_limit_compliance", 1.0)),
        "comfort": 1.0 if metrics.get("comfortable", True) else 0.0,
    }
    cls = math.prod(multipliers.values()) * sum(CLS_WEIGHTS[k] * v for k, v in weighted.items()) \
        / sum(CLS_WEIGHTS.values())
    red = RED_LIGHT_MULTIPLIER if metrics.get("red_light_crossings", 0) > 0 else 1.0
    return {"cls": cls, "cls_tl": cls * red, "traffic_light": red, "ego_progress": ego_progress,
            "expert_progress": reference_progress, **multipliers, **{f"w_{k}": v for k, v in weighted.items()}}


def score_episode(mode: str, rows: list[dict], metrics: dict[str, Any], ref_rows: list[dict],
                  start: float, duration: float) -> dict[str, Any]:
    """The scores of one episode in a mode ('open' -> OLS, 'nr' / 'r' -> CLS)."""
    if mode == "open":
        return open_loop(rows, ref_rows)
    ego = float(rows[-1]["progress"]) if rows else 0.0
    return closed_loop(metrics, ego, expert_progress(ref_rows, start, start + duration))
