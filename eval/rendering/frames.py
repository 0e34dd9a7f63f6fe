"""Top-down frames of an episode: the network, every road user, the ego's history, plan and chain, at one step.

`FrameRenderer(geometry, title).draw(rows, i, expert)` returns the frame of log row i as an RGB array (H, W, 3).
Rows are the dicts of `log.jsonl` (agent/episode_log.py); `expert` optionally holds the expert's rows of the same
seed, whose next PLAN_HORIZON seconds are drawn for comparison. The camera follows the ego (north up); the map is
on the left with a scale bar, the side panel on the right holds speed / limit, the signal ahead, the meta action,
the events so far and the InstructChain text, and a legend. One renderer reuses its figure (the network is drawn
once), so drawing many frames of one episode is cheap.
"""
from __future__ import annotations

import math
import textwrap
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon, Rectangle  # noqa: E402

from agent.instruct.parse import parse_chain  # noqa: E402
from agent.instruct.settings import load_prompts  # noqa: E402
from eval.rendering.net_geometry import NetGeometry  # noqa: E402

EGO_COLOR = "#1c7ed6"
CATEGORY_COLORS = {"vehicle": "#ced4da", "truck": "#b197fc", "bus": "#ffc078", "bicycle": "#63e6be",
                   "pedestrian": "#f06595"}
SIGNAL_COLORS = {"red": "#e03131", "yellow": "#fcc419", "green": "#37b24d", "off": "#868e96"}
PLAN_COLOR = "#4dabf7"
EXPERT_COLOR = "#e8590c"
GROUND, ROAD, SIDEWALK, BIKE, MARKING = "#e9ecef", "#495057", "#ced4da", "#8c6d62", "#f8f9fa"
ALERT, WARN, INK, MUTED = "#c92a2a", "#e67700", "#212529", "#868e96"
ALERT_KINDS = {"collision", "red_light"}

EGO_LENGTH, EGO_WIDTH = 5.0, 1.8  # m: SUMO's default passenger car, which the ego's type copies
VIEW = 60.0  # m across the map
LOOK_AHEAD = 0.25  # of VIEW: the camera centre sits ahead of the ego
PEDESTRIAN_RADIUS = 0.45  # m: the smallest disc a pedestrian is drawn as
PLAN_HORIZON = 8.0  # s of the expert's future drawn
FIG_SIZE = (12.8, 7.2)  # inches; the map is the left square
EVENT_FLASH = 1.0  # s an event stays on the map banner
CHAIN_WIDTH = 64  # characters per chain line
EVENT_WIDTH = 70  # characters of an event line in the panel
DRIVEN_WIDTH = 56  # characters of the Driven row


def box(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """The four corners of an oriented box around its centre."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2, width / 2
    return np.array([[x + c * dx - s * dy, y + s * dx + c * dy] for dx, dy in
                     ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))])


def disc(x: float, y: float, radius: float, n: int = 14) -> np.ndarray:
    """A circle as a polygon (pedestrians are drawn as discs: their boxes are too small to read)."""
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.stack([x + radius * np.cos(a), y + radius * np.sin(a)], axis=1)


def _nose(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """A triangle in the front of a box that shows which way it faces."""
    c, s = math.cos(yaw), math.sin(yaw)
    pts = ((length * 0.45, 0.0), (length * 0.15, width * 0.3), (length * 0.15, -width * 0.3))
    return np.array([[x + c * dx - s * dy, y + s * dx + c * dy] for dx, dy in pts])


def event_text(event: dict[str, Any]) -> str:
    """One line for a logged event."""
    kind = event.get("kind", "?")
    if kind == "collision":
        fault = ", at fault" if event.get("at_fault") else ""
        return f"collision with {event.get('other_id')} ({event.get('category')}, {event.get('collision_type')}{fault})"
    if kind in ("red_light", "yellow_light"):
        return f"{kind.split('_')[0]} light crossed at {event.get('ego_speed', 0.0):.1f} m/s ({event.get('tls_id')})"
    if kind == "speeding":
        return f"speeding: {event.get('speed', 0.0):.1f} m/s over {event.get('speed_limit', 0.0):.1f} m/s"
    if kind == "offroad":
        return f"off the road by {event.get('distance', 0.0):.1f} m"
    if kind == "wrong_way":
        return "driving against traffic"
    if kind == "low_ttc":
        return f"time to collision {event.get('ttc', 0.0):.2f} s ({event.get('other_id')})"
    return kind.replace("_", " ")


def meta_action(plan_row: dict[str, Any]) -> str | None:
    """The meta action of a logged plan: its chain's final action (in the words of the project's prompts), else
    what the planner's metadata calls it."""
    chain = parse_chain(plan_row.get("chain") or "", load_prompts())
    if chain is not None and chain.final is not None:
        return load_prompts().final_phrase(chain.final)
    meta = plan_row.get("plan_meta", {})
    return meta.get("meta_action") or meta.get("proposal")


def driven_text(meta: dict[str, Any]) -> str:
    """Whose trajectory an LLM planner drove at a plan, and why not the model's."""
    if meta.get("driven") == "llm":
        return "the model's plan"
    reason = meta.get("llm_reason", "ok")
    return "the rule planner's plan (" + ("it scored higher" if reason == "ok" else reason) + ")"


class FrameRenderer:
    """Draws frames of one episode's log on a reused figure (`dpi` sets the pixel size: 100 gives 1280 x 720)."""

    def __init__(self, geometry: NetGeometry, title: str, dpi: float = 100.0, view: float = VIEW):
        self.title, self.view = title, view
        self.fig = Figure(figsize=FIG_SIZE, dpi=dpi, facecolor="white")
        self.canvas = FigureCanvasAgg(self.fig)
        map_w = FIG_SIZE[1] / FIG_SIZE[0]
        self.ax = self.fig.add_axes((0.0, 0.0, map_w, 1.0))
        self.panel = self.fig.add_axes((map_w, 0.0, 1.0 - map_w, 1.0))
        self.panel.set_axis_off()
        self.panel.axvline(0.0, color="#adb5bd", lw=1.0)
        self.panel.set_xlim(0, 1)
        self.panel.set_ylim(0, 1)
        self._m = FIG_SIZE[1] * 72.0 / view  # points per metre on the map
        self._draw_network(geometry)
        self._draw_scale_bar()
        self._draw_legend()
        self._dynamic: list = []

    # ------------------------------------------------------------ static layers
    def _draw_network(self, g: NetGeometry) -> None:
        ax = self.ax
        ax.set_facecolor(GROUND)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
        layers = ((g.sidewalk + g.walkingareas, SIDEWALK, 1), (g.bike, BIKE, 2), (g.road + g.junctions, ROAD, 3),
                  (g.stripes, MARKING, 4))
        for polys, color, z in layers:
            if polys:
                ax.add_collection(PolyCollection(polys, facecolors=color, edgecolors=color, linewidths=0.3, zorder=z))
        ax.add_collection(LineCollection(g.edges, colors=MARKING, linewidths=self._m * 0.15, zorder=4))
        ax.add_collection(LineCollection(g.dividers, colors=MARKING, linewidths=self._m * 0.12, zorder=4,
                                         linestyles=(0, (3.0 / 0.12, 6.0 / 0.12))))
        ax.add_collection(LineCollection(list(g.stop_lines.values()), colors=MARKING, linewidths=self._m * 0.4,
                                         zorder=4))

    def _draw_scale_bar(self) -> None:
        length = 10.0 if self.view <= 120 else 50.0
        x0, y0 = 0.04, 0.035
        frac = length / self.view
        self.ax.add_patch(Rectangle((x0 - 0.015, y0 - 0.02), frac + 0.03, 0.075, transform=self.ax.transAxes,
                                    facecolor="white", alpha=0.85, edgecolor="none", zorder=20))
        self.ax.plot([x0, x0 + frac], [y0, y0], transform=self.ax.transAxes, color=INK, lw=3, zorder=21,
                     solid_capstyle="butt")
        self.ax.text(x0 + frac / 2, y0 + 0.012, f"{length:.0f} m", transform=self.ax.transAxes, ha="center",
                     va="bottom", fontsize=10, color=INK, zorder=21)

    def _draw_legend(self) -> None:
        handles = [Patch(facecolor=EGO_COLOR, edgecolor=INK, label="ego")]
        handles += [Patch(facecolor=c, edgecolor=INK, label=k) for k, c in CATEGORY_COLORS.items()]
        handles += [Line2D([], [], color=EGO_COLOR, alpha=0.5, lw=3, label="ego history"),
                    Line2D([], [], color=PLAN_COLOR, lw=2.5, marker="o", ms=4, label="plan (8 s)"),
                    Line2D([], [], color=EXPERT_COLOR, lw=2, ls="--", label="expert (8 s)")]
        handles += [Line2D([], [], color=c, lw=4, label=f"stop line: {k}") for k, c in SIGNAL_COLORS.items()
                    if k != "off"]
        self.panel.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.03, 0.01), ncol=3, fontsize=9,
                          frameon=False, handlelength=1.6, columnspacing=1.0)

    # ------------------------------------------------------------ one frame
    def draw(self, rows: list[dict[str, Any]], i: int, expert: list[dict[str, Any]] | None = None) -> np.ndarray:
        """The frame of rows[i] as an RGB uint8 array."""
        for artist in self._dynamic:
            artist.remove()
        self._dynamic = []
        row = rows[i]
        x, y, yaw = row["ego"]
        plan_row = next((r for r in reversed(rows[:i + 1]) if "plan" in r), None)
        events = [(r["t"], e) for r in rows[:i + 1] for e in r.get("events", ())]
        self._camera(x, y, yaw)
        self._draw_signals(row)
        self._draw_history(rows, i)
        if expert is not None:
            self._draw_expert(expert, row["t"])
        if plan_row is not None:
            self._draw_plan(x, y, plan_row["plan"])
        hit = {e.get("other_id") for te, e in events if e.get("kind") == "collision" and row["t"] - te < EVENT_FLASH}
        self._draw_agents(row, x, y, yaw, hit)
        self._draw_banner(row["t"], events)
        self._draw_panel(rows, row, plan_row, events)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def _add(self, artist):
        self._dynamic.append(artist)
        return artist

    def _camera(self, x: float, y: float, yaw: float) -> None:
        cx, cy = x + math.cos(yaw) * self.view * LOOK_AHEAD, y + math.sin(yaw) * self.view * LOOK_AHEAD
        half = self.view / 2
        self.ax.set_xlim(cx - half, cx + half)
        self.ax.set_ylim(cy - half, cy + half)

    def _draw_signals(self, row: dict[str, Any]) -> None:
        for _tls, _link, state, ax_, ay, bx, by in row.get("signals", ()):
            self._add(self.ax.plot([ax_, bx], [ay, by], color=SIGNAL_COLORS.get(state, SIGNAL_COLORS["off"]),
                                   lw=self._m * 0.7, solid_capstyle="butt", zorder=5)[0])

    def _draw_history(self, rows: list[dict[str, Any]], i: int) -> None:
        trail = np.array([r["ego"][:2] for r in rows[:i + 1]])
        self._add(self.ax.plot(trail[:, 0], trail[:, 1], color=EGO_COLOR, alpha=0.45, lw=self._m * 0.5,
                               solid_capstyle="round", zorder=6)[0])

    def _draw_expert(self, expert: list[dict[str, Any]], t: float) -> None:
        future = [r for r in expert if t - 0.05 <= r["t"] <= t + PLAN_HORIZON]
        if not future:
            return
        path = np.array([r["ego"][:2] for r in future])
        self._add(self.ax.plot(path[:, 0], path[:, 1], color=EXPERT_COLOR, lw=self._m * 0.3, ls="--", zorder=7)[0])
        self._add(self.ax.add_patch(Polygon(box(*future[0]["ego"], EGO_LENGTH, EGO_WIDTH), closed=True, fill=False,
                                            edgecolor=EXPERT_COLOR, lw=1.5, ls="--", zorder=7)))

    def _draw_plan(self, x: float, y: float, plan: list[list[float]]) -> None:
        pts = np.array([[x, y]] + [p[:2] for p in plan])
        self._add(self.ax.plot(pts[:, 0], pts[:, 1], color=PLAN_COLOR, lw=self._m * 0.35, zorder=9.5,
                               solid_capstyle="round")[0])
        self._add(self.ax.scatter(pts[1:, 0], pts[1:, 1], s=(self._m * 0.55) ** 2, color=PLAN_COLOR,
                                  edgecolors="white", linewidths=0.8, zorder=9.5))

    def _draw_agents(self, row: dict[str, Any], x: float, y: float, yaw: float, hit: set) -> None:
        """Every road user as a box (pedestrians as discs), the ego on top; `hit` ids are outlined in red."""
        agents = row.get("agents", ())
        boxes = [disc(a[2], a[3], max(PEDESTRIAN_RADIUS, max(a[5], a[6]) / 2)) if a[1] == "pedestrian"
                 else box(a[2], a[3], a[4], a[5], a[6]) for a in agents]
        colors = [CATEGORY_COLORS.get(a[1], CATEGORY_COLORS["vehicle"]) for a in agents]
        if boxes:
            self._add(self.ax.add_collection(PolyCollection(boxes, facecolors=colors, edgecolors=INK,
                                                            linewidths=0.8, zorder=9)))
            noses = [_nose(a[2], a[3], a[4], a[5], a[6]) for a in agents if a[1] != "pedestrian" and a[5] >= 1.5]
            if noses:
                self._add(self.ax.add_collection(PolyCollection(noses, facecolors=INK, alpha=0.35,
                                                                edgecolors="none", zorder=9)))
        self._add(self.ax.add_patch(Polygon(box(x, y, yaw, EGO_LENGTH, EGO_WIDTH), closed=True, facecolor=EGO_COLOR,
                                            edgecolor="white", lw=1.5, zorder=10)))
        self._add(self.ax.add_patch(Polygon(_nose(x, y, yaw, EGO_LENGTH, EGO_WIDTH), closed=True,
                                            facecolor="white", alpha=0.8, edgecolor="none", zorder=10)))
        outlines = [b for a, b in zip(agents, boxes) if a[0] in hit]
        if outlines:
            self._add(self.ax.add_collection(PolyCollection(outlines, facecolors="none", edgecolors=ALERT,
                                                            linewidths=2.5, zorder=11)))

    def _draw_banner(self, t: float, events: list[tuple[float, dict]]) -> None:
        """The events of the last EVENT_FLASH seconds across the top of the map (the alarming ones first)."""
        recent = [e for te, e in events if t - te < EVENT_FLASH]
        if not recent:
            return
        alerts = [e for e in recent if e.get("kind") in ALERT_KINDS]
        lines = list(dict.fromkeys(event_text(e) for e in (alerts or recent)))[:2]
        self._add(self.ax.text(0.5, 0.975, "\n".join(lines), transform=self.ax.transAxes, ha="center", va="top",
                               fontsize=10.5, color="white", weight="bold", zorder=30,
                               bbox=dict(boxstyle="round,pad=0.4", facecolor=ALERT if alerts else WARN,
                                         edgecolor="none")))

    def _draw_panel(self, rows: list[dict[str, Any]], row: dict[str, Any], plan_row: dict[str, Any] | None,
                    events: list[tuple[float, dict]]) -> None:
        p = self.panel
        text = lambda x, y, s, **kw: self._add(p.text(x, y, s, transform=p.transAxes, va="top", **kw))  # noqa: E731
        left = 0.04
        text(left, 0.975, self.title, fontsize=13, weight="bold", color=INK)
        text(left, 0.93, f"t = {row['t']:.1f} s   ({row['t'] - rows[0]['t']:.1f} s driven, "
                         f"{row.get('progress', 0.0):.0f} m)", fontsize=11, color=MUTED)
        self._speed_bar(0.865, row.get("v", 0.0), row.get("limit"))
        y = 0.80
        signal = self._signal_ahead(row)
        if signal:
            state, dist = signal
            text(left, y, "Signal", fontsize=11, color=MUTED)
            text(0.22, y, f"{state.upper()}  ·  stop line {dist:.0f} m ahead" if dist >= 0 else state.upper(),
                 fontsize=11, weight="bold", color=SIGNAL_COLORS.get(state, INK))
            y -= 0.045
        meta = (plan_row or {}).get("plan_meta", {})
        action = meta_action(plan_row or {})
        if action:
            text(left, y, "Action", fontsize=11, color=MUTED)
            text(0.22, y, action, fontsize=11, color=INK, family="monospace")
            y -= 0.045
        if meta.get("driven"):
            text(left, y, "Driven", fontsize=11, color=MUTED)
            text(0.22, y, textwrap.shorten(driven_text(meta), DRIVEN_WIDTH, placeholder=" ..."), fontsize=11,
                 color=INK)
            y -= 0.045
        flags = [k.replace("_", " ") for k in ("emergency_brake",) if meta.get(k)]
        if flags:
            text(0.22, y, "  ·  ".join(flags).upper(), fontsize=11, weight="bold", color=ALERT)
            y -= 0.045
        y -= 0.01
        text(left, y, "Events", fontsize=11, weight="bold", color=INK)
        y -= 0.04
        if not events:
            text(left, y, "none so far", fontsize=10, color=MUTED)
            y -= 0.035
        for te, e in events[::-1][:4]:
            color = ALERT if e.get("kind") in ALERT_KINDS else WARN
            text(left, y, f"{te:.1f} s", fontsize=10, color=color)
            text(0.16, y, textwrap.shorten(event_text(e), EVENT_WIDTH, placeholder=" ..."), fontsize=10, color=color)
            y -= 0.035
        if len(events) > 4:
            text(left, y, f"... and {len(events) - 4} earlier", fontsize=10, color=MUTED)
            y -= 0.035
        y -= 0.015
        chain = (plan_row or {}).get("chain") or ""
        text(left, y, "InstructChain", fontsize=11, weight="bold", color=INK)
        y -= 0.04
        room = max(1, int((y - 0.2) / 0.03))
        lines = [w for para in chain.splitlines() for w in (textwrap.wrap(para, CHAIN_WIDTH) or [""])]
        if len(lines) > room:
            lines = lines[:room - 1] + ["..."]
        body = "\n".join(lines) if chain.strip() else "(this planner gives no chain)"
        text(left, y, body, fontsize=9.5, color=INK if chain.strip() else MUTED, family="monospace",
             linespacing=1.35)

    def _speed_bar(self, y: float, v: float, limit: float | None) -> None:
        p, left, width, height = self.panel, 0.22, 0.4, 0.022
        top = max(v, limit or 0.0, 1.0) * 1.2
        over = limit is not None and v > limit + 0.1
        self._add(p.text(0.04, y + 0.004, "Speed", fontsize=11, color=MUTED, va="center"))
        self._add(p.add_patch(Rectangle((left, y - height / 2), width, height, facecolor="#e9ecef",
                                        edgecolor="none")))
        self._add(p.add_patch(Rectangle((left, y - height / 2), width * v / top, height,
                                        facecolor=ALERT if over else EGO_COLOR, edgecolor="none")))
        label = f"{v:.1f} m/s"
        if limit is not None:
            lx = left + width * limit / top
            self._add(p.plot([lx, lx], [y - height, y + height], color=INK, lw=2)[0])
            label += f"  /  limit {limit:.1f}"
        self._add(p.text(left + width + 0.02, y + 0.004, label, fontsize=10, color=ALERT if over else INK,
                         va="center"))

    @staticmethod
    def _signal_ahead(row: dict[str, Any]) -> tuple[str, float] | None:
        """The state of the nearest logged stop line and its distance ahead of the ego's front bumper."""
        signals = row.get("signals") or ()
        if not signals:
            return None
        x, y, yaw = row["ego"]
        fx, fy = x + math.cos(yaw) * EGO_LENGTH / 2, y + math.sin(yaw) * EGO_LENGTH / 2
        ahead = [((s[3] + s[5]) / 2 - fx) * math.cos(yaw) + ((s[4] + s[6]) / 2 - fy) * math.sin(yaw)
                 for s in signals]
        k = min(range(len(signals)), key=lambda j: abs(ahead[j]))
        return signals[k][2], ahead[k]
