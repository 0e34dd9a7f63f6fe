"""Proposals: one line per (allowed path, lateral offset), each driven at every IDM target speed fraction.

A line is its path's centreline shifted by a quintic lateral blend: from the ego's current offset, heading and
curvature relative to the path to the proposal's offset, over max(blend_min_distance, blend_time x speed)
(lane_change_time for a shift of more than lane_change_shift, blocked_blend_distance at least when pulling out of a
block), so a proposal on another path is a lane change. Replanning continues the blend that won last time
(BlendMemory) instead of restarting it. Where the ego's heading is far off the path's, or the blended line is
sharper than a kinematic bicycle can drive, the line is the path such a bicycle drives when it tracks the blend
(a pure-pursuit stand-in for PDM's LQR tracker).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.planners import kinematics as kin
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.reference import Reference
from agent.types import Scene


@dataclass
class Line:
    """The reference line of one (path, offset), sampled on its path's grid from u = 0."""

    ref: Reference
    offset: float  # m from the path's centreline at the blend's end (left +)
    blend: float  # m of u over which the lateral blend runs
    xy: np.ndarray  # (G, 2) ego-frame points
    yaw: np.ndarray  # (G,) heading
    g: np.ndarray  # (G,) d(line arc length)/du
    kappa: np.ndarray  # (G,) curvature


@dataclass
class Proposals:
    """One row per proposal: its line (index into the lines), path, offset, speed fraction, blend length."""

    line: np.ndarray
    path: np.ndarray
    off: np.ndarray
    frac: np.ndarray
    blend: np.ndarray

    def __len__(self) -> int:
        return len(self.line)

    def name(self, i: int) -> str:
        """A proposal's name in the plan's metadata, e.g. 'path0_off+0.0_v0.8'."""
        return f"path{int(self.path[i])}_off{self.off[i]:+.1f}_v{self.frac[i]:.1f}"


class BlendMemory:
    """Where the lateral blend of the last winning proposal ends (world frame), to continue it when replanning."""

    def __init__(self, config: RulePlannerConfig):
        self.config = config
        self.last: dict | None = None  # time, offset, lanes, end

    @property
    def lanes(self) -> set[str] | None:
        """The lanes of the remembered blend's path, or None."""
        return None if self.last is None else self.last["lanes"]

    def remember(self, scene: Scene, line: Line) -> None:
        end = np.array([line.ref.line.sample(line.ref.line.xy[:, 0], line.blend),
                        line.ref.line.sample(line.ref.line.xy[:, 1], line.blend)])
        world = geometry.from_frame(end, (scene.ego_world.x, scene.ego_world.y, scene.ego_world.yaw))
        self.last = {"time": scene.time, "offset": line.offset, "lanes": set(line.ref.path.lane_ids),
                     "end": (float(world[0]), float(world[1]))}

    def blend_length(self, scene: Scene, ref: Reference, off: float, v0: float, overtaking: bool) -> float:
        """Blend length of a (path, offset): the rest of the blend that won last time if this is the same target
        (so that replanning continues one lateral manoeuvre instead of restarting it), else a fresh one."""
        cfg = self.config
        mem = self.last
        if mem is not None and 0.0 <= scene.time - mem["time"] <= cfg.blend_memory_time and off == mem["offset"] \
                and mem["lanes"] & set(ref.path.lane_ids):
            end = geometry.to_frame(np.asarray(mem["end"])[None], (scene.ego_world.x, scene.ego_world.y,
                                                                   scene.ego_world.yaw))
            u_end, lat = ref.line.project(end)
            if abs(float(lat[0])) < cfg.blend_memory_lateral and float(u_end[0]) > cfg.blend_min_remaining:
                return float(u_end[0])
        shift = abs(ref.lat0 - off)
        t_blend = cfg.lane_change_time if shift > cfg.lane_change_shift else cfg.blend_time
        if overtaking and ref.index != 0:  # pulling out from behind a stopped vehicle: a tighter blend
            return max(cfg.blocked_blend_distance, t_blend * v0)
        return max(cfg.blend_min_distance, t_blend * v0)


def make_lines(scene: Scene, refs: list[Reference], allowed: list[int], v0: float, length: float,
               overtaking: bool, memory: BlendMemory, config: RulePlannerConfig) -> list[Line]:
    """The lines of the allowed paths, every lateral offset of each, in that order."""
    targets = [(refs[j], float(off)) for j in allowed for off in config.lateral_offsets]
    blends = [memory.blend_length(scene, ref, off, v0, overtaking) for ref, off in targets]
    return [blended_line(ref, off, blend, length, v0, config) for (ref, off), blend in zip(targets, blends)]


def make_proposals(lines: list[Line], config: RulePlannerConfig) -> Proposals:
    """Every line at every speed fraction (line-major)."""
    fracs = np.asarray(config.speed_fractions, dtype=float)
    p_line = np.repeat(np.arange(len(lines)), len(fracs))
    return Proposals(line=p_line, path=np.array([lines[i].ref.index for i in p_line]),
                     off=np.array([lines[i].offset for i in p_line]), frac=np.tile(fracs, len(lines)),
                     blend=np.array([lines[i].blend for i in p_line]))


def blended_line(ref: Reference, off: float, blend: float, length: float, v0: float,
                 config: RulePlannerConfig) -> Line:
    """Reference line of one (path, offset): the path centreline shifted by the quintic lateral blend, or the path of
    a curvature-limited bicycle tracking it from the ego's pose (see the module docstring)."""
    cfg = config
    i0 = ref.i0
    u = ref.line.u[i0:]
    c = ref.line.xy[i0:]
    h = ref.line.heading[i0:]
    kap = ref.kappa[i0:]
    kappa_max = kin.max_curvature(geometry.wheelbase(length), cfg.max_steer)
    heading_error = abs(float(geometry.wrap_angle(-h[0])))
    track = heading_error > cfg.max_blend_heading_error
    if track:  # the target: the plain offset blend; the tracker deals with the heading
        d, dd = kin.quintic_offset(u, blend, ref.lat0, 0.0, off, 0.0, derivative=True)
    else:
        d, dd = lateral(ref, off, blend, u)
    n = np.stack([-np.sin(h), np.cos(h)], axis=1)
    xy = c + d[:, None] * n
    one = np.maximum(1.0 - kap * d, 0.05)
    yaw = h + np.arctan2(dd, one)
    g = np.sqrt(dd ** 2 + one ** 2)  # d(line arc length)/du
    k_line = np.gradient(yaw, u) / g
    if track or np.abs(k_line).max() > kappa_max:
        lookahead = max(cfg.tracker_min_lookahead, cfg.tracker_lookahead_time * v0)
        xy, yaw = kin.track_line(xy, float(u[1] - u[0]), kappa_max, lookahead, start=(0.0, 0.0, 0.0))
        step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        g = np.concatenate([step, step[-1:]]) / (u[1] - u[0])
        k_line = np.gradient(yaw, u) / np.maximum(g, 1e-3)
    return Line(ref, off, blend, xy, yaw, np.maximum(g, 1e-3), k_line)


def lateral(ref: Reference, off, blend: float, u):
    """Lateral offset d(u) of a proposal from its path centreline and d'(u)."""
    return kin.quintic_offset(np.asarray(u, dtype=float), blend, ref.lat0, ref.slope0, off, ref.curv0,
                              derivative=True)


def lateral_many(refs: list[Reference], props: Proposals, u: np.ndarray) -> np.ndarray:
    """Lateral offset d(u) of every proposal from its path at u (P, ...)."""
    shape = (-1,) + (1,) * (u.ndim - 1)
    lat0 = np.array([refs[j].lat0 for j in props.path]).reshape(shape)
    slope = np.array([refs[j].slope0 for j in props.path]).reshape(shape)
    curv = np.array([refs[j].curv0 for j in props.path]).reshape(shape)
    return kin.quintic_offset(u, props.blend.reshape(shape), lat0, slope, props.off.reshape(shape), curv)
