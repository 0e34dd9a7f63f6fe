"""Agent forecast: every road user's poses and velocities over the horizon, and their projection onto each path.

Agents driving along a route path follow it: constant velocity in its Frenet frame, lateral drift capped at
cut_in_max_shift (cut-ins). Oncoming vehicles alongside a path do the same without lateral drift (they keep their
lane; constant velocity would swing them into the ego's lane on every slight angle). The others drive at a constant
turn rate, estimated from their headings in successive scenes (AgentForecaster keeps them), or straight on.
`project_agents` puts the forecast into one path's coordinates at the roll-out's steps, where the IDM looks for
leaders; `agents_at` interpolates it to any times, where the scoring checks for contacts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.planners import kinematics as kin
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.reference import Reference
from agent.types import PLAN_POSES, PLAN_STEP, Scene

VRU_CATEGORIES = ("pedestrian", "bicycle")


@dataclass
class Forecast:
    """The agents of a scene (A of them) forecast at T times, in the ego frame."""

    n: int
    poses: np.ndarray  # (A, T, 3) box-centre poses
    vel: np.ndarray  # (A, T, 2) velocities
    length: np.ndarray  # (A,)
    width: np.ndarray  # (A,)
    vru: np.ndarray  # (A,) pedestrian or bicycle
    speed: np.ndarray  # (A,) speed now


@dataclass
class PathAgents:
    """The agents near one path (indices `idx` into the Forecast), in its coordinates at every roll-out step."""

    idx: np.ndarray  # (N,) agents near the path
    uk: np.ndarray  # (N, K + 1) arc length u of the centre
    latk: np.ndarray  # (N, K + 1) lateral offset of the centre
    extk: np.ndarray  # (N, K + 1) half extent along the path
    halfk: np.ndarray  # (N, K + 1) half extent across the path
    vk: np.ndarray  # (N, K + 1) speed along the path (>= 0)
    vru: np.ndarray  # (N,)
    speed: np.ndarray  # (N,) speed now
    isolated: np.ndarray  # (N,) stopped vehicles that are not queueing (see isolated_stops)

    @classmethod
    def none(cls, n_steps: int) -> PathAgents:
        per_step, per_agent = np.zeros((0, n_steps + 1)), np.zeros(0)
        return cls(np.zeros(0, np.intp), per_step, per_step, per_step, per_step, per_step, per_agent.astype(bool),
                   per_agent, per_agent.astype(bool))


class AgentForecaster:
    """Forecasts a scene's agents; remembers their headings to estimate yaw rates (one episode)."""

    def __init__(self, config: RulePlannerConfig):
        self.config = config
        self.yaw_memory: dict[str, tuple[float, float, float]] = {}  # id -> (time, world yaw, yaw rate)

    def forecast(self, scene: Scene, refs: list[Reference], times: np.ndarray) -> Forecast:
        """Forecast poses and velocities at `times` (see the module docstring)."""
        cfg = self.config
        agents = scene.agents
        n = len(agents)
        if n == 0:
            return Forecast(n, np.zeros((0, len(times), 3)), np.zeros((0, len(times), 2)), np.zeros(0), np.zeros(0),
                            np.zeros(0, bool), np.zeros(0))
        x = np.array([a.x for a in agents])
        y = np.array([a.y for a in agents])
        yaw = np.array([a.yaw for a in agents])
        vx = np.array([a.vx for a in agents])
        vy = np.array([a.vy for a in agents])
        lengths = np.array([max(a.length, 0.1) for a in agents])
        widths = np.array([max(a.width, 0.1) for a in agents])
        vru = np.array([a.category in VRU_CATEGORIES for a in agents])
        speed = np.hypot(vx, vy)

        # where every agent is relative to every route path now
        pts = np.stack([x, y], axis=1)
        on_path = []  # per path: (u, lat, heading there, heading difference)
        aligned = np.zeros(n, bool)  # driving along or against a route path nearby: lane-keeping, no turn rate
        for ref in refs:
            u, lat = ref.line.project(pts)
            h = ref.line.sample(ref.line.heading, u)
            dpsi = geometry.wrap_angle(yaw - h)
            on_path.append((u, lat, h, dpsi))
            inside = (u > ref.line.u[0] + 1) & (u < ref.line.u[-1] - 1) & (np.abs(lat) < cfg.aligned_distance)
            aligned |= inside & (np.minimum(np.abs(dpsi), math.pi - np.abs(dpsi)) < cfg.aligned_angle)

        yaw_rate = np.zeros(n)
        if cfg.track_yaw_rates:
            yaw_rate = self._yaw_rates(scene, yaw, speed, aligned)
        poses = kin.ctrv_forecast(x, y, yaw, vx, vy, yaw_rate, times)

        best_lat = np.full(n, np.inf)
        followed = np.zeros(n, bool)
        for ref, (u, lat, h, dpsi) in zip(refs, on_path):
            ok = (u > ref.line.u[0] + 1) & (u < ref.line.u[-1] - 1)
            hw = 0.5 * ref.line.sample(ref.width, u)
            on = ok & (np.abs(lat) < hw) & (np.abs(dpsi) < 0.6) & (speed > 0.5) & ~vru & (np.abs(lat) < best_lat)
            oncoming = ok & (np.abs(lat) < cfg.aligned_distance) & (np.abs(dpsi) > math.pi - cfg.aligned_angle) & \
                (speed > 0.5) & ~vru & ~followed & (np.abs(lat) < best_lat)
            on |= oncoming
            if not on.any():
                continue
            best_lat = np.where(on, np.abs(lat), best_lat)
            followed |= on & ~oncoming
            c, s = np.cos(h), np.sin(h)
            v_s = vx * c + vy * s
            v_l = np.where(oncoming, 0.0, -vx * s + vy * c)
            uu = u[:, None] + v_s[:, None] * times[None]
            ll = lat[:, None] + np.clip(v_l[:, None] * times[None], -cfg.cut_in_max_shift, cfg.cut_in_max_shift)
            cxy = np.stack([ref.line.sample(ref.line.xy[:, 0], uu), ref.line.sample(ref.line.xy[:, 1], uu)], -1)
            hh = ref.line.sample(ref.line.heading, uu)
            fx = cxy[..., 0] - np.sin(hh) * ll
            fy = cxy[..., 1] + np.cos(hh) * ll
            fyaw = hh + dpsi[:, None]
            poses[on] = np.stack([fx, fy, fyaw], axis=-1)[on]
        vel = np.gradient(poses[..., :2], times, axis=1)
        return Forecast(n, poses, vel, lengths, widths, vru, speed)

    def _yaw_rates(self, scene: Scene, yaw: np.ndarray, speed: np.ndarray, aligned: np.ndarray) -> np.ndarray:
        """Each agent's yaw rate from its world heading now and in the last scene (within 1 s), smoothed and capped;
        0 for slow and lane-keeping agents. Replaces the memory with this scene's agents."""
        cfg = self.config
        yaw_rate = np.zeros(len(scene.agents))
        world_yaw = scene.ego_world.yaw + yaw
        seen = {}
        for i, a in enumerate(scene.agents):
            prev = self.yaw_memory.get(a.id)
            w = 0.0
            if prev is not None and 0.0 < scene.time - prev[0] <= 1.0:
                raw = float(geometry.wrap_angle(world_yaw[i] - prev[1])) / (scene.time - prev[0])
                w = 0.5 * prev[2] + 0.5 * raw
                w = float(np.clip(w, -cfg.max_agent_yaw_rate, cfg.max_agent_yaw_rate))
            seen[a.id] = (scene.time, float(world_yaw[i]), w)
            yaw_rate[i] = w if speed[i] > 1.0 and not aligned[i] else 0.0
        self.yaw_memory = seen
        return yaw_rate


def agents_at(fc: Forecast, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Agents' forecast poses (A, T, 3) and velocities (A, T, 2) at times t, linear between the 0.5 s samples."""
    f = np.clip(t / PLAN_STEP, 0.0, PLAN_POSES - 1e-9)
    j = f.astype(np.intp)
    w = (f - j)[None, :, None]
    poses = fc.poses.copy()
    poses[..., 2] = np.unwrap(poses[..., 2], axis=1)
    p = poses[:, j] * (1 - w) + poses[:, j + 1] * w
    v = fc.vel[:, j] * (1 - w) + fc.vel[:, j + 1] * w
    return p, v


def project_agents(ref: Reference, fc: Forecast, times5: np.ndarray, length: float, width: float, n_steps: int,
                   config: RulePlannerConfig) -> PathAgents:
    """The agents that come close to `ref` ahead of the ego's rear, in its coordinates, interpolated from the
    forecast's 0.5 s samples `times5` to the roll-out's n_steps + 1 steps."""
    if fc.n == 0:
        return PathAgents.none(n_steps)
    poses = fc.poses
    u, lat = ref.line.project(poses[..., :2])  # (A, T)
    h = ref.line.sample(ref.line.heading, u)
    dpsi = poses[..., 2] - h
    cs, sn = np.abs(np.cos(dpsi)), np.abs(np.sin(dpsi))
    hl, hw = 0.5 * fc.length[:, None], 0.5 * fc.width[:, None]
    ext = cs * hl + sn * hw
    half_lat = sn * hl + cs * hw
    # relevant: close to the path at some time, ahead of the ego's rear, within the grid
    inside = (u > ref.line.u[0] + 1) & (u < ref.line.u[-1] - 1)
    near = inside & (np.abs(lat) < half_lat + 0.5 * width + abs(ref.lat0) + 4.0) & (u + ext > -0.5 * length)
    idx = np.nonzero(near.any(axis=1))[0]
    if len(idx) == 0:
        return PathAgents.none(n_steps)
    # linear interpolation from the 0.5 s samples to the IDM steps
    t_k = np.arange(n_steps + 1) * config.dt
    j = np.clip(np.searchsorted(times5, t_k, side="right") - 1, 0, len(times5) - 2)
    w = (t_k - times5[j]) / (times5[j + 1] - times5[j])

    def interp(a):
        a = a[idx]
        return a[:, j] * (1 - w) + a[:, j + 1] * w

    uk = interp(u)
    v_along = np.gradient(u, times5, axis=1)
    return PathAgents(idx=idx, uk=uk, latk=interp(lat), extk=interp(ext), halfk=interp(half_lat),
                      vk=np.maximum(interp(v_along), 0.0), vru=fc.vru[idx], speed=fc.speed[idx],
                      isolated=isolated_stops(ref, u[idx, 0], lat[idx, 0], ext[idx, 0], fc.speed[idx], fc.vru[idx],
                                              config))


def isolated_stops(ref: Reference, u, lat, ext, speed, vru, config: RulePlannerConfig) -> np.ndarray:
    """Stopped vehicles on this path that are not queueing: no stopped vehicle just ahead of them in their lane
    and no light ahead the planner stops for (parked or broken-down cars: the ego keeps room to pull out)."""
    cfg = config
    stopped = (speed < cfg.blocked_speed) & ~vru
    if not stopped.any():
        return stopped
    front, rear = u + ext, u - ext
    same_lane = np.abs(lat[:, None] - lat[None, :]) < 2.0
    ahead = (rear[None, :] > front[:, None] - 0.5) & (rear[None, :] < front[:, None] + cfg.queue_gap)
    queue = (same_lane & ahead & stopped[None, :] & ~np.eye(len(u), dtype=bool)).any(axis=1)
    line = np.zeros(len(u), bool)
    for u_line, _ in ref.stops:
        line |= (u_line > u - 1.0) & (u_line < u + cfg.blocked_signal_distance)
    return stopped & ~queue & ~line
