"""An episode's log rows as the compact replay the browser draws (static/assets/replay.js reads it).

Lengths are whole centimetres, angles whole milliradians, speeds cm/s and times centiseconds; series are flat
integer lists stored as differences from the value one record (`stride` numbers) earlier, so that a smooth motion
costs a few characters a step. Road users, stop lines and texts are written once in tables and referred to by index:

    t [cs] (stride 1), ego [x, y, yaw] (3), v [cm/s] (1), limit [cm/s, -1 for none] (1), progress [cm] (1)
    agents   {"id": [...], "cat": [index into CATEGORIES], "len": [cm], "wid": [cm]}
    tracks   [[agent, first step, x, y, yaw, speed, x, y, yaw, speed, ...] (4)]: a road user's consecutive steps
    lines    [[tls, link, ax, ay, bx, by], ...]     signals: per step [line, index into STATES, ...]
    texts    [chain or model text, ...]
    replans  [[step, [x, y, yaw] x 16 (3, the first pose relative to the ego's at that step), chain, meta], ...]
             meta: the plan's metadata as values in the order of `meta_keys`
    events   [[step, kind, one-line text, details], ...]
"""
from __future__ import annotations

from typing import Any

from eval.rendering.frames import event_text

CATEGORIES = ("vehicle", "truck", "bus", "bicycle", "pedestrian")
STATES = ("red", "yellow", "green", "off")
TEXT_META = ("llm_chain",)  # plan_meta strings moved into the text table


def cm(value: float) -> int:
    return round(100.0 * value)


def mrad(value: float) -> int:
    return round(1000.0 * value)


def _meta(meta: dict[str, Any], text_index, keys: dict[str, int]) -> list[Any]:
    """A plan's metadata as values in the order of the episode's key table (null where a plan lacks a key)."""
    values: dict[int, Any] = {}
    for key, value in meta.items():
        if key in TEXT_META and isinstance(value, str):
            value = text_index(value)
        elif isinstance(value, float):
            value = round(value, 4)
        values[keys.setdefault(key, len(keys))] = value
    return [values.get(k) for k in range(max(values, default=-1) + 1)]


def delta(values: list[int], stride: int = 1) -> list[int]:
    """Each value minus the one `stride` places earlier (the first `stride` values as they are)."""
    return values[:stride] + [values[k] - values[k - stride] for k in range(stride, len(values))]


def encode_episode(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The replay of one episode's log rows (eval/jobs/run_log.read_rows)."""
    agent_index: dict[str, int] = {}
    agents: dict[str, list] = {"id": [], "cat": [], "len": [], "wid": []}
    open_tracks: dict[int, list[int]] = {}  # agent -> its track, while it was in view on the previous step
    tracks: list[list[int]] = []
    line_index: dict[tuple, int] = {}
    texts: dict[str, int] = {}
    meta_keys: dict[str, int] = {}

    def text(value: str) -> int:
        return texts.setdefault(value, len(texts))

    t, ego, v, limit, progress, signals, replans, events = [], [], [], [], [], [], [], []
    for i, row in enumerate(rows):
        t.append(int(round(100.0 * row["t"])))
        x, y, yaw = row["ego"]
        ego += [cm(x), cm(y), mrad(yaw)]
        v.append(cm(row.get("v", 0.0)))
        limit.append(-1 if row.get("limit") is None else cm(row["limit"]))
        progress.append(cm(row.get("progress", 0.0)))
        seen = {}
        for a_id, category, ax, ay, ayaw, length, width, speed in row.get("agents", ()):
            k = agent_index.get(a_id)
            if k is None:
                k = agent_index[a_id] = len(agent_index)
                agents["id"].append(a_id)
                agents["cat"].append(CATEGORIES.index(category) if category in CATEGORIES else 0)
                agents["len"].append(cm(length))
                agents["wid"].append(cm(width))
            track = open_tracks.get(k)
            if track is None:
                track = [k, i]
                tracks.append(track)
            track += [round(100.0 * ax), round(100.0 * ay), round(1000.0 * ayaw), round(100.0 * speed)]
            seen[k] = track
        open_tracks = seen
        step_signals = []
        for tls, link, state, ax, ay, bx, by in row.get("signals", ()):
            key = (str(tls), int(link), cm(ax), cm(ay), cm(bx), cm(by))
            step_signals += [line_index.setdefault(key, len(line_index)),
                             STATES.index(state) if state in STATES else STATES.index("off")]
        signals.append(step_signals)
        if "plan" in row:
            poses = [ego[-3], ego[-2], ego[-1]] + [v for p in row["plan"] for v in (cm(p[0]), cm(p[1]), mrad(p[2]))]
            replans.append([i, delta(poses, 3)[3:], text(row.get("chain", "")),
                            _meta(row.get("plan_meta", {}), text, meta_keys)])
        for event in row.get("events", ()):
            details = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in event.items() if k != "kind"}
            events.append([i, event.get("kind", "?"), event_text(event), details])
    return {"t": delta(t), "ego": delta(ego, 3), "v": delta(v), "limit": delta(limit), "progress": delta(progress),
            "agents": agents, "tracks": [track[:2] + delta(track[2:], 4) for track in tracks],
            "lines": [list(key) for key in line_index], "signals": signals, "texts": list(texts),
            "meta_keys": list(meta_keys), "replans": replans, "events": events}


def encode_track(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ego's track of a log (the expert's): times and poses, as in an episode's replay."""
    return {"t": delta([int(round(100.0 * r["t"])) for r in rows]),
            "ego": delta([v for r in rows for v in (cm(r["ego"][0]), cm(r["ego"][1]), mrad(r["ego"][2]))], 3)}


def thumbnail_path(rows: list[dict[str, Any]], points: int = 24) -> list[int]:
    """About `points` ego positions (dm) spread over the episode, first and last included: the table's thumbnail."""
    step = max(1, (len(rows) - 1) // max(1, points - 1))
    picked = rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else [])
    return [int(round(10.0 * v)) for r in picked for v in r["ego"][:2]]
