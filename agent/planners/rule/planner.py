"""The rule planner: a PDM-Closed analogue (centreline proposals x IDM speeds, scored with the monitors' rules).

One call:
1. every RoutePath becomes a reference line on a 1 m grid in the ego frame (u = arc length from the ego's projection);
2. proposals = allowed paths x lateral offsets x IDM target speeds; the ego's current lateral offset, heading and
   curvature relative to the path blend into the proposal's offset with a quintic over
   max(blend_min_distance, blend_time x speed) (lane_change_time for a shift of more than a metre), so a proposal
   on another path is a lane change; lines sharper than a kinematic bicycle can drive are replaced by the path such
   a bicycle drives when it tracks them;
3. an IDM (0.1 s steps over 8 s, vectorised over proposals) drives each proposal along its line; leaders are the
   agents whose forecast lies in the ego's corridor ahead, stop lines it must stop for, dead ends and the route end;
4. each proposal is checked with agent/geometry.py (box overlap, off-road, stop-line crossing) and scored
   nuPlan-style: multipliers (at-fault collision, drivable area, red light) x weighted mean (progress 5, TTC 5,
   speed limit 4, comfort 2);
5. the best proposal wins; if every proposal fails a multiplier within `emergency_time`, the plan is a maximum
   brake along paths[0].

The planner keeps a little state between calls of one episode: stop/go decisions at yellow lights, how long the
ego has been blocked, a lane-change commitment, the end of the lateral blend being driven (so that replanning
continues one manoeuvre) and agents' yaw rates (from their headings in successive scenes). A scene time earlier than
the last one resets it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from agent import geometry
from agent.instruct.chain import chain_for_plan
from agent.instruct.render import render_chain
from agent.instruct.settings import PromptSettings, load_prompts
from agent.planners import kinematics as kin
from agent.planners.rule.config import RulePlannerConfig
from agent.types import PLAN_POSES, PLAN_STEP, Plan, RoutePath, Scene, StopLine

VRU_CATEGORIES = ("pedestrian", "bicycle")
SCORE_KEYS = ("no_collision", "drivable_area", "red_light", "progress", "ttc", "speed_limit", "comfort")


@dataclass
class _Ref:
    """One RoutePath prepared on a uniform grid (u = arc length from the ego's projection)."""

    index: int
    path: RoutePath
    line: kin.GridLine  # centreline, grid u from -back to u_hi
    kappa: np.ndarray
    width: np.ndarray
    limit: np.ndarray  # the lane limit (m/s) over the whole ego box centred at each grid point
    vprof: np.ndarray  # highest target speed: fraction x limit, curvature cap, slowing before lower limits
    lat0: float  # ego's lateral offset from the path (m, left +)
    slope0: float  # d(lateral)/du of the ego's heading relative to the path at u = 0
    curv0: float  # d2(lateral)/du2 of the ego's current curvature relative to the path's
    end_u: float  # u of the path's last point
    stops: list[tuple[float, StopLine]]  # (u of the line, line) the ego must stop for
    static_u: float  # u of the nearest stationary obstacle (inf if none)
    i0: int  # grid index of u = 0


@dataclass
class _Proposals:
    """One row per proposal: its line (index into the (path, offset) lines), path, offset, speed fraction, blend."""

    line: np.ndarray
    path: np.ndarray
    off: np.ndarray
    frac: np.ndarray
    blend: np.ndarray

    def __len__(self) -> int:
        return len(self.line)


class RulePlanner:
    """PDM-Closed-style rule planner. See the module docstring."""

    name = "rule"
    drives_ego = True

    def __init__(self, config: RulePlannerConfig | None = None, prompts: PromptSettings | None = None):
        self.prompts = prompts if prompts is not None else load_prompts()  # the chain's words and rules
        self.config = config or RulePlannerConfig(speed_limit_fraction=self.prompts.rules.speed_limit_fraction)
        self._stop_memory: dict[tuple[str, int], tuple[str, float]] = {}
        self._blocked_since: float | None = None
        self._lane_change_until = -math.inf
        self._agent_yaw: dict[str, tuple[float, float, float]] = {}  # id -> (time, world yaw, yaw rate)
        self._last_time = -math.inf
        self._blend_memory: dict | None = None
        self._overtaking = False

    # ================================================================ public
    def plan(self, scene: Scene, candidate: np.ndarray | None = None) -> Plan:
        """The best of the planner's own proposals. A `candidate` (PLAN_POSES ego-frame poses from another
        planner, driven by the follower) is rolled out and scored with the same rules as one more proposal (its
        progress counts in the normalisation); its scores, and whether it ranks above the winner, go to
        meta['candidate']. The returned poses are always the planner's own."""
        cfg = self.config
        if scene.time < self._last_time:  # a new episode with the same planner: forget the old one
            self.__init__(cfg, self.prompts)
        self._last_time = scene.time
        self._stop_memory = {k: v for k, v in self._stop_memory.items() if scene.time - v[1] <= 2.0}

        ego = scene.ego
        length, width = float(ego.length), float(ego.width)
        v0 = max(float(ego.speed), 0.0)
        n_steps = int(round(cfg.horizon / cfg.dt))
        du = 1.0

        paths = [p for p in scene.paths if len(p.points) >= 2] or [self._fallback_path(scene)]
        limits = [self._clean_limits(p.speed_limit, scene) for p in paths]
        vmax = max(float(lim.max()) for lim in limits) * cfg.speed_limit_fraction
        reach = max(v0, vmax) * cfg.horizon + 10.0  # no proposal gets farther than this
        u_hi = max(reach + 30.0, 60.0)

        refs = [self._prepare(k, p, lim, scene, v0, u_hi, du) for k, (p, lim) in enumerate(zip(paths, limits))]

        # ---- agents: forecasts at 0.5 s, projected on every path
        times5 = np.arange(PLAN_POSES + 1) * PLAN_STEP  # 0 ... 8 s
        fc = self._forecast_agents(scene, refs, times5)
        proj = [self._project_agents(ref, fc, times5, length, width, n_steps) for ref in refs]

        # ---- which paths may be used
        allowed, path_factor, overtaking = self._allowed_paths(scene, refs, proj, v0, length)
        self._overtaking = overtaking

        # ---- proposals
        lines = []  # (ref, offset, blend length)
        for j in allowed:
            for off in cfg.lateral_offsets:
                lines.append((refs[j], float(off), self._blend_length(scene, refs[j], float(off), v0)))
        line_geo = [self._blended_line(ref, off, blend, length, v0) for ref, off, blend in lines]
        fracs = np.asarray(cfg.speed_fractions, dtype=float)
        p_line = np.repeat(np.arange(len(lines)), len(fracs))
        props = _Proposals(line=p_line, path=np.array([lines[i][0].index for i in p_line]),
                           off=np.array([lines[i][1] for i in p_line]), frac=np.tile(fracs, len(lines)),
                           blend=np.array([lines[i][2] for i in p_line]))
        p_path, p_off, p_frac = props.path, props.off, props.frac

        a0 = float(ego.accel) if np.isfinite(ego.accel) else 0.0
        sim = self._simulate(refs, lines, line_geo, proj, props, v0, a0, length, width, n_steps, du)
        own = len(props)
        if candidate is not None:
            sim, props = self._with_candidate(sim, props, candidate, refs[0], scene.ego, width, n_steps)
        scores = self._score(scene, refs, fc, sim, props, length, width, n_steps, path_factor)
        cand_scores = None
        if candidate is not None:
            cand_scores = {k: v[own:] for k, v in scores.items()}
            scores = {k: v[:own] for k, v in scores.items()}
        if scene.time < self._lane_change_until and self._blend_memory is not None:
            # hysteresis: a lane change under way keeps going unless something fails (multipliers) or beats it
            same = np.array([bool(self._blend_memory["lanes"] & set(refs[j].path.lane_ids)) for j in p_path])
            scores["rank"] = scores["rank"] + cfg.lane_change_commit_bonus * (same & (scores["score"] > 0))

        best = int(scores["rank"].argmax())
        first_fail = scores["first_fail"]
        best_name = f"path{int(p_path[best])}_off{p_off[best]:+.1f}_v{p_frac[best]:.1f}"
        emergency = bool(first_fail[best] <= cfg.emergency_time + 1e-9)
        ref_b = refs[int(p_path[best])]
        if emergency:
            poses = self._emergency_poses(line_geo, lines, v0, du)
        else:
            k = np.arange(1, PLAN_POSES + 1) * int(round(PLAN_STEP / cfg.dt))
            poses = np.stack([sim["x"][best, k], sim["y"][best, k], geometry.wrap_angle(sim["yaw"][best, k])], axis=1)
            if p_path[best] != 0:
                self._lane_change_until = scene.time + cfg.lane_change_commit
            self._remember_blend(scene, lines[int(p_line[best])])

        meta = {
            "proposal": "emergency_brake" if emergency else best_name,
            "best_proposal": best_name,  # the winner; with the emergency brake, the proposal that failed last
            "score": float(scores["score"][best]),
            "target_speed": 0.0 if emergency else float(p_frac[best] * ref_b.vprof[ref_b.i0]),
            "emergency_brake": emergency,
            "n_proposals": int(len(p_line)),
            "path_index": 0 if emergency else int(p_path[best]),
            "lateral_offset": float(p_off[best]),
            "speed_fraction": float(p_frac[best]),
            "lane_change": bool(p_path[best] != 0) and not emergency,
            "overtaking": bool(overtaking),
            "first_infraction_time": float(first_fail[best]) if np.isfinite(first_fail[best]) else None,
        }
        for key in SCORE_KEYS:
            meta[key] = float(scores[key][best])
        if cand_scores is not None:
            fail = float(cand_scores["first_fail"][0])
            meta["candidate"] = {**{key: float(cand_scores[key][0]) for key in SCORE_KEYS + ("score",)},
                                 "first_infraction_time": fail if math.isfinite(fail) else None,
                                 "beats_best": bool(cand_scores["rank"][0] > scores["rank"][best])}
        poses = np.asarray(poses, dtype=float)
        chain = render_chain(chain_for_plan(scene, poses, self.prompts), self.prompts)
        return Plan(poses=poses, chain=chain, meta=meta)

    # ================================================================ reference lines
    def _clean_limits(self, lim: np.ndarray, scene: Scene) -> np.ndarray:
        default = scene.speed_limit if np.isfinite(scene.speed_limit) and scene.speed_limit > 0 else \
            self.config.default_speed_limit
        lim = np.asarray(lim, dtype=float)
        return np.where(np.isfinite(lim) & (lim > 0), lim, default)

    def _fallback_path(self, scene: Scene) -> RoutePath:
        """Without route paths: the current lane centreline (or a straight line), the approach limit, the signal."""
        cfg = self.config
        pts = np.asarray(scene.lane_centerline, dtype=float) if scene.lane_centerline is not None else np.zeros((0, 2))
        if len(pts) < 2 or geometry.arc_length(pts)[-1] < 1.0:
            pts = np.array([[-10.0, 0.0], [300.0, 0.0]])
        s = geometry.arc_length(pts)
        s_ego, _ = geometry.project_to_polyline(np.zeros((1, 2)), pts, s)
        stops = ()
        tl = scene.traffic_light
        if tl is not None and np.isfinite(tl.distance):
            stops = (StopLine(float(s_ego[0] + tl.distance + 0.5 * scene.ego.length), tl.tls_id, tl.link_index,
                              tl.state),)
        n = len(pts)
        lim = scene.speed_limit if np.isfinite(scene.speed_limit) and scene.speed_limit > 0 else cfg.default_speed_limit
        return RoutePath(points=pts, s=s, speed_limit=np.full(n, lim), width=np.full(n, cfg.default_lane_width),
                         lane_ids=(), lane_offset=0, dead_end=False, stop_lines=stops)

    def _prepare(self, index: int, path: RoutePath, lim: np.ndarray, scene: Scene, v0: float, u_hi: float,
                 du: float) -> _Ref:
        cfg = self.config
        pts = np.asarray(path.points, dtype=float)
        s_pts = np.asarray(path.s, dtype=float)
        # extend straight at both ends so that projections and long horizons stay defined
        t0 = pts[1] - pts[0]
        t0 = t0 / max(np.linalg.norm(t0), 1e-9)
        t1 = pts[-1] - pts[-2]
        t1 = t1 / max(np.linalg.norm(t1), 1e-9)
        back, fwd = 80.0, u_hi + 80.0
        ext_pts = np.vstack([pts[0] - back * t0, pts, pts[-1] + fwd * t1])
        ext_s = np.concatenate([[s_pts[0] - back], s_pts, [s_pts[-1] + fwd]])
        s0_arr, lat0_arr = geometry.project_to_polyline(np.zeros((1, 2)), ext_pts, ext_s)
        s0, lat0 = float(s0_arr[0]), float(lat0_arr[0])

        u = np.arange(-30.0, u_hi + du, du)
        s_grid = s0 + u
        xy = np.stack([np.interp(s_grid, ext_s, ext_pts[:, 0]), np.interp(s_grid, ext_s, ext_pts[:, 1])], axis=1)
        xy = kin.moving_average(xy, 5)
        d = np.gradient(xy, du, axis=0)
        heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        kappa = kin.moving_average(np.gradient(heading, du), 5)
        line = kin.GridLine(u, xy, heading)
        i0 = int(round(30.0 / du))

        # lane limit per grid point: the lower of the two points around it (never above the limit where you are)
        n = len(s_pts)
        idx = np.clip(np.searchsorted(s_pts, s_grid, side="right") - 1, 0, n - 2)
        limit = np.minimum(lim[idx], lim[idx + 1])
        # the whole box obeys every limit it overlaps (the lane reported for the ego is its front bumper's)
        half = int(math.ceil(0.5 * scene.ego.length / du))
        padded = np.concatenate([np.full(half, limit[0]), limit, np.full(half, limit[-1])])
        box_limit = padded[half:half + len(limit)].copy()
        for k in range(1, half + 1):
            box_limit = np.minimum(box_limit, np.minimum(padded[half - k:half - k + len(limit)],
                                                         padded[half + k:half + k + len(limit)]))
        wid = np.asarray(path.width, dtype=float)
        wid = np.where(np.isfinite(wid) & (wid > 0.5), wid, cfg.default_lane_width)
        width = np.interp(s_grid, s_pts, wid)
        cap = np.maximum(box_limit * cfg.speed_limit_fraction - cfg.limit_margin, 0.5)
        cap = np.minimum(cap, np.sqrt(cfg.max_lateral_accel / np.maximum(np.abs(kappa), 1e-6)))
        vprof = np.zeros_like(cap)
        vprof[i0:] = kin.speed_profile(cap[i0:], du, cfg.limit_decel)
        vprof[:i0] = vprof[i0]

        end_u = float(s_pts[-1] - s0)
        h0 = float(heading[i0])
        max_slope = math.tan(cfg.max_blend_heading_error)
        slope0 = float(np.clip(math.tan(geometry.wrap_angle(-h0)), -max_slope, max_slope))
        curv0 = 0.0
        if cfg.use_ego_yaw_rate and v0 > 2.0 and np.isfinite(scene.ego.yaw_rate):
            curv0 = float(np.clip(scene.ego.yaw_rate / v0 - kappa[i0], -cfg.max_blend_curvature,
                                  cfg.max_blend_curvature))
        stops, static_u = self._static_obstacles(path, s0, end_u, scene, v0)
        return _Ref(index, path, line, kappa, width, box_limit, vprof, lat0, slope0, curv0, end_u, stops, static_u, i0)

    def _static_obstacles(self, path: RoutePath, s0: float, end_u: float, scene: Scene, v0: float):
        """Stop lines to stop for (with the yellow/red decisions) and the nearest stationary obstacle's u."""
        cfg = self.config
        half_l = 0.5 * scene.ego.length
        stops = []
        for line in path.stop_lines:
            u_line = float(line.s - s0)
            d_front = u_line - half_l
            key = (line.tls_id, line.link_index)
            state = line.state
            if d_front < -0.5 or state not in ("red", "yellow"):
                if state in ("green", "off") or d_front < -0.5:
                    self._stop_memory.pop(key, None)
                continue
            remembered = self._stop_memory.get(key, (None, 0.0))[0]
            must_brake_hard = d_front < v0 * v0 / (2 * cfg.emergency_decel)
            if state == "yellow":
                if remembered is None:
                    remembered = "stop" if d_front > v0 * v0 / (2 * cfg.yellow_decel) else "go"
                decision = "stop" if remembered == "stop" and not must_brake_hard else "go"
            else:  # red
                if remembered == "stop":
                    decision = "go" if must_brake_hard else "stop"
                else:
                    decision = "stop" if d_front >= v0 * v0 / (2 * cfg.red_decel) else "go"
            self._stop_memory[key] = (decision, scene.time)
            if decision == "stop":
                stops.append((u_line, line))
        static_u = min([u for u, _ in stops], default=math.inf)
        route_end = np.isfinite(scene.route_remaining) and end_u <= scene.route_remaining + 5.0
        if path.dead_end or route_end:
            static_u = min(static_u, end_u)
        # IDM keeps s0 to an obstacle: shift it so that the front bumper ends `stop_margin` before it
        return stops, static_u - cfg.stop_margin + cfg.idm_s0

    def _blend_length(self, scene: Scene, ref: _Ref, off: float, v0: float) -> float:
        """Blend length of a (path, offset): the rest of the blend that won last time if this is the same target
        (so that replanning continues one lateral manoeuvre instead of restarting it), else a fresh one."""
        cfg = self.config
        mem = self._blend_memory
        if mem is not None and 0.0 <= scene.time - mem["time"] <= 1.0 and off == mem["offset"] \
                and mem["lanes"] & set(ref.path.lane_ids):
            end = geometry.to_frame(np.asarray(mem["end"])[None], (scene.ego_world.x, scene.ego_world.y,
                                                                   scene.ego_world.yaw))
            u_end, lat = ref.line.project(end)
            if abs(float(lat[0])) < 1.0 and float(u_end[0]) > cfg.blend_min_remaining:
                return float(u_end[0])
        shift = abs(ref.lat0 - off)
        t_blend = cfg.lane_change_time if shift > cfg.lane_change_shift else cfg.blend_time
        if self._overtaking and ref.index != 0:  # pulling out from behind a stopped vehicle: a tighter blend
            return max(cfg.blocked_blend_distance, t_blend * v0)
        return max(cfg.blend_min_distance, t_blend * v0)

    def _remember_blend(self, scene: Scene, line) -> None:
        ref, off, blend = line
        end = np.array([ref.line.sample(ref.line.xy[:, 0], blend), ref.line.sample(ref.line.xy[:, 1], blend)])
        world = geometry.from_frame(end, (scene.ego_world.x, scene.ego_world.y, scene.ego_world.yaw))
        self._blend_memory = {"time": scene.time, "offset": off, "lanes": set(ref.path.lane_ids),
                              "end": (float(world[0]), float(world[1]))}

    def _blended_line(self, ref: _Ref, off: float, blend: float, length: float, v0: float) -> dict:
        """Reference line of one (path, offset): the path centreline shifted by the quintic lateral blend.

        Where the ego's heading is far off the path's (e.g. it is still turning when the path already starts on the
        outgoing lane), or the line is sharper than a kinematic bicycle can drive, the line is instead the path of a
        curvature-limited bicycle tracking the blended line from the ego's pose (a pure-pursuit stand-in for
        PDM's LQR tracker).
        """
        cfg = self.config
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
            d, dd = self._lateral(ref, off, blend, u)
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
        return {"xy": xy, "yaw": yaw, "g": np.maximum(g, 1e-3), "kappa": k_line}

    def _lateral(self, ref: _Ref, off, blend: float, u):
        """Lateral offset d(u) of a proposal from its path centreline and d'(u)."""
        return kin.quintic_offset(np.asarray(u, dtype=float), blend, ref.lat0, ref.slope0, off, ref.curv0,
                                  derivative=True)

    # ================================================================ agents
    def _forecast_agents(self, scene: Scene, refs: list[_Ref], times: np.ndarray) -> dict:
        """Forecast poses (A, T, 3) at `times`; agents driving along a route path follow it (constant velocity in
        its Frenet frame, lateral drift capped), the others a constant turn rate (estimated) or constant velocity."""
        cfg = self.config
        agents = scene.agents
        n = len(agents)
        out = {"n": n}
        if n == 0:
            out.update(poses=np.zeros((0, len(times), 3)), length=np.zeros(0), width=np.zeros(0),
                       vru=np.zeros(0, bool), vel=np.zeros((0, len(times), 2)))
            return out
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
            world_yaw = scene.ego_world.yaw + yaw
            seen = {}
            for i, a in enumerate(agents):
                prev = self._agent_yaw.get(a.id)
                w = 0.0
                if prev is not None and 0.0 < scene.time - prev[0] <= 1.0:
                    raw = float(geometry.wrap_angle(world_yaw[i] - prev[1])) / (scene.time - prev[0])
                    w = 0.5 * prev[2] + 0.5 * raw
                    w = float(np.clip(w, -cfg.max_agent_yaw_rate, cfg.max_agent_yaw_rate))
                seen[a.id] = (scene.time, float(world_yaw[i]), w)
                yaw_rate[i] = w if speed[i] > 1.0 and not aligned[i] else 0.0
            self._agent_yaw = seen
        poses = kin.ctrv_forecast(x, y, yaw, vx, vy, yaw_rate, times)

        # path followers: constant velocity in the path's Frenet frame (lateral drift kept: cut-ins); oncoming
        # vehicles alongside a path: the same without lateral drift (they keep their lane; constant velocity would
        # swing them into the ego's lane on every slight angle)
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
        out.update(poses=poses, length=lengths, width=widths, vru=vru, vel=vel, speed=speed)
        return out

    def _project_agents(self, ref: _Ref, fc: dict, times5: np.ndarray, length: float, width: float,
                        n_steps: int) -> dict:
        """Agents' forecasts in one path's coordinates, interpolated to the IDM steps (A, K + 1)."""
        cfg = self.config
        n = fc["n"]
        if n == 0:
            return {"idx": np.zeros(0, np.intp)}
        poses = fc["poses"]
        u, lat = ref.line.project(poses[..., :2])  # (A, T)
        h = ref.line.sample(ref.line.heading, u)
        dpsi = poses[..., 2] - h
        cs, sn = np.abs(np.cos(dpsi)), np.abs(np.sin(dpsi))
        hl, hw = 0.5 * fc["length"][:, None], 0.5 * fc["width"][:, None]
        ext = cs * hl + sn * hw
        half_lat = sn * hl + cs * hw
        # relevant: close to the path at some time, ahead of the ego's rear, within the grid
        inside = (u > ref.line.u[0] + 1) & (u < ref.line.u[-1] - 1)
        near = inside & (np.abs(lat) < half_lat + 0.5 * width + abs(ref.lat0) + 4.0) & (u + ext > -0.5 * length)
        idx = np.nonzero(near.any(axis=1))[0]
        if len(idx) == 0:
            return {"idx": idx}
        # linear interpolation from the 0.5 s samples to the IDM steps
        t_k = np.arange(n_steps + 1) * cfg.dt
        j = np.clip(np.searchsorted(times5, t_k, side="right") - 1, 0, len(times5) - 2)
        w = (t_k - times5[j]) / (times5[j + 1] - times5[j])

        def interp(a):
            a = a[idx]
            return a[:, j] * (1 - w) + a[:, j + 1] * w

        uk = interp(u)
        v_along = np.gradient(u, times5, axis=1)
        return {
            "isolated": self._isolated_stops(ref, u[idx, 0], lat[idx, 0], ext[idx, 0], fc["speed"][idx],
                                             fc["vru"][idx]),
            "idx": idx,
            "uk": uk, "latk": interp(lat), "extk": interp(ext), "halfk": interp(half_lat),
            "vk": np.maximum(interp(v_along), 0.0),
            "vru": fc["vru"][idx],
            "speed": fc["speed"][idx],
        }

    def _isolated_stops(self, ref: _Ref, u, lat, ext, speed, vru) -> np.ndarray:
        """Stopped vehicles on this path that are not queueing: no stopped vehicle just ahead of them in their lane
        and no light ahead the planner stops for (parked or broken-down cars: the ego keeps room to pull out)."""
        stopped = (speed < self.config.blocked_speed) & ~vru
        if not stopped.any():
            return stopped
        cfg = self.config
        front, rear = u + ext, u - ext
        same_lane = np.abs(lat[:, None] - lat[None, :]) < 2.0
        ahead = (rear[None, :] > front[:, None] - 0.5) & (rear[None, :] < front[:, None] + cfg.queue_gap)
        queue = (same_lane & ahead & stopped[None, :] & ~np.eye(len(u), dtype=bool)).any(axis=1)
        line = np.zeros(len(u), bool)
        for u_line, _ in ref.stops:
            line |= (u_line > u - 1.0) & (u_line < u + cfg.blocked_signal_distance)
        return stopped & ~queue & ~line

    # ================================================================ lane choice
    def _allowed_paths(self, scene, refs, proj, v0, length):
        """Indices of the paths proposals may use, score factors per path, and whether an overtake is on."""
        cfg = self.config
        allowed = [0]
        factor = np.ones(len(refs))
        others = list(range(1, len(refs)))
        if not others:
            self._blocked_since = None
            return allowed, factor, False
        # a dead end needs a lane change: other paths allowed, the dead-end ones scored lower
        reach = [math.inf if not r.path.dead_end else r.end_u for r in refs]
        need = refs[0].path.dead_end and any(reach[j] > reach[0] + 1.0 for j in others)
        for j, r in enumerate(refs):
            if r.path.dead_end and any(reach[i] > reach[j] + 1.0 for i in range(len(refs))):
                factor[j] = cfg.dead_end_factor
        blocked = self._update_blocked(scene, refs[0], proj[0], length)
        committed = scene.time < self._lane_change_until
        overtake = (blocked and scene.time - self._blocked_since >= cfg.blocked_time) or \
            (committed and self._overtaking)
        if need or committed or overtake:
            allowed += others
        elif self._slow_leader(scene, refs[0], proj[0], length):
            allowed += others
            factor[others] *= cfg.discretionary_factor
        return allowed, factor, overtake

    def _slow_leader(self, scene, ref0: _Ref, pr: dict, length: float) -> bool:
        """A moving vehicle ahead in the ego's lane, within slow_leader_gap, below discretionary_fraction of the
        limit (a queue or not): other lanes may then be worth changing to. (A stopped one is _update_blocked's.)"""
        leader = self._leader(scene, ref0, pr, length)
        if leader is None:
            return False
        lead, gap = leader
        cfg = self.config
        return gap < cfg.slow_leader_gap and \
            cfg.blocked_speed <= float(pr["vk"][lead, 0]) < cfg.discretionary_fraction * scene.speed_limit

    def _leader(self, scene, ref0: _Ref, pr: dict, length: float) -> tuple[int, float] | None:
        """The nearest vehicle ahead in the ego's lane on path 0: (index into pr, bumper gap in m), or None."""
        if len(pr.get("idx", ())) == 0:
            return None
        u, lat = pr["uk"][:, 0], pr["latk"][:, 0]
        gap = u - pr["extk"][:, 0] - 0.5 * length
        in_lane = np.abs(lat - ref0.lat0) < 0.5 * scene.ego.width + pr["halfk"][:, 0] + self.config.corridor_margin
        ahead = in_lane & (gap > -0.5)
        if not ahead.any():
            return None
        lead = int(np.argmin(np.where(ahead, gap, np.inf)))
        return lead, float(gap[lead])

    def _update_blocked(self, scene, ref0: _Ref, pr: dict, length: float) -> bool:
        """Whether the ego is held up: a stopped vehicle that is not queueing is ahead (see _isolated_stops), or
        it follows a vehicle that moves far below the limit (a bicycle, a crawling truck) without a light ahead
        that the planner stops for anyway. Tracks since when."""
        cfg = self.config
        blocked = False
        leader = self._leader(scene, ref0, pr, length)
        if leader is not None:
            lead, gap = leader
            lead_speed = float(pr["vk"][lead, 0])
            if gap < cfg.slow_leader_gap:
                stopped_ahead = bool(pr["isolated"][lead] and not pr["vru"][lead])
                crawling = (cfg.blocked_speed <= lead_speed < cfg.slow_leader_fraction * scene.speed_limit
                            and not self._queue_ahead(ref0, pr, lead))
                blocked = stopped_ahead or crawling
        if blocked:
            if self._blocked_since is None:
                self._blocked_since = scene.time
        else:
            self._blocked_since = None
        return blocked

    def _queue_ahead(self, ref0: _Ref, pr: dict, lead: int) -> bool:
        """Whether the leader is slowing for a light the planner stops for (then the whole lane is slow)."""
        u = pr["uk"][lead, 0]
        return any(u - 1.0 < u_line < u + self.config.blocked_signal_distance for u_line, _ in ref0.stops)

    # ================================================================ IDM roll-out
    def _simulate(self, refs, lines, line_geo, proj, props: _Proposals, v0, a0, length, width, n_steps, du) -> dict:
        """IDM roll-out of every proposal along its line: u, v, a per 0.1 s step, and the poses."""
        cfg = self.config
        n_p = len(props)
        p_line, p_path, p_frac = props.line, props.path, props.frac
        dt = cfg.dt
        half_l = 0.5 * length
        g_len = len(line_geo[0]["g"])
        # per-proposal lookups on the line grid (starts at u = 0), one row of g_len per proposal, stacked so that
        # one fancy index per step reads all three: desired speed, next grid point's speed cap, d(arc)/du
        vprof = np.stack([refs[j].vprof[refs[j].i0:refs[j].i0 + g_len] for j in range(len(refs))])[p_path]
        g_all = np.stack([lg["g"] for lg in line_geo])[p_line]
        v_des_all = np.maximum(p_frac[:, None] * vprof, 0.1)
        vp_next_all = np.concatenate([vprof[:, 1:], vprof[:, -1:]], axis=1)
        table = np.stack([v_des_all, vp_next_all, g_all], axis=-1).reshape(-1, 3)
        row_off = np.arange(n_p) * g_len
        static_u = np.array([refs[j].static_u for j in p_path])

        # agents per proposal: (K + 1, P, A) arrays; outside the corridor the rear is inf (never a leader)
        agent = self._agent_tensors(refs, lines, proj, p_line, p_path, width, n_steps)
        if agent is not None:
            rear_in = np.where(agent["corr"], agent["rear"], np.inf)
            front_a, v_a = agent["front"], agent["v"]
            s0_a = agent["s0"]
            s0_uniform = bool((s0_a == cfg.idm_s0).all())

        s0 = cfg.idm_s0
        jerk_down, jerk_up = cfg.jerk_down * dt, cfg.jerk_up * dt
        hold_a = -cfg.hold_speed / cfg.hold_time
        u = np.zeros(n_p)
        v = np.full(n_p, v0)
        a_prev = np.full(n_p, float(np.clip(a0, -cfg.max_decel, cfg.idm_a_max)))
        UT = np.zeros((n_steps + 1, n_p))  # time-major while stepping (contiguous rows), transposed at the end
        VT = np.zeros((n_steps + 1, n_p))
        AT = np.zeros((n_steps, n_p))
        VT[0] = v
        ar = np.arange(n_p)
        v_lead = np.zeros(n_p)
        for k in range(n_steps):
            i = np.minimum((u / du).astype(np.intp), g_len - 2)
            vals = table[row_off + i]
            v_des, vp_next, g = vals[:, 0], vals[:, 1], vals[:, 2]
            front = u + half_l
            gap = static_u - front
            if agent is not None:
                col = front[:, None]
                ga = np.where(front_a[k] > col, rear_in[k] - col, np.inf)
                j = ga.argmin(axis=1)
                g_ag = ga[ar, j]
                closer = g_ag < gap
                gap = np.where(closer, g_ag, gap)
                v_lead = np.where(closer, v_a[k][ar, j], 0.0)
                if not s0_uniform:
                    s0 = np.where(closer & (v_lead < cfg.blocked_speed), s0_a[ar, j], cfg.idm_s0)
            a = kin.idm_accel(v, v_des, gap, v_lead, a_max=cfg.idm_a_max, b=cfg.idm_b, s0=s0,
                              t_headway=cfg.idm_headway, delta=cfg.idm_delta)
            a = np.minimum(np.maximum(a, np.maximum(a_prev - jerk_down, -cfg.max_decel)),
                           np.minimum(a_prev + jerk_up, cfg.idm_a_max))
            a = np.minimum(a, np.maximum((vp_next - v) / dt, -cfg.overspeed_decel))
            # standstill: crawling the last centimetres of an IDM approach is not worth it: stop and hold
            slow = v < cfg.hold_speed
            if slow.any():
                hold = slow & (gap - s0 < cfg.hold_gap) & (v_lead < cfg.hold_speed)
                a = np.where(hold, np.minimum(a, hold_a), a)
            v_new = v + a * dt
            dist = 0.5 * (v + v_new) * dt
            stop = v_new <= 0.0
            if stop.any():  # stopping within the step: the braking distance, not the mean speed's
                dist = np.where(stop, np.where(a < 0, v * v / (2 * np.maximum(-a, 1e-9)), 0.0), dist)
                v_new = np.maximum(v_new, 0.0)
                a_prev = np.where(stop, np.maximum(a, 0.0), a)
            else:
                a_prev = a
            AT[k] = (v_new - v) / dt
            u = u + dist / g
            v = v_new
            UT[k + 1] = u
            VT[k + 1] = v
        U, V, A = (np.ascontiguousarray(x.T) for x in (UT, VT, AT))
        # poses along each proposal's line
        i = np.minimum((U / du).astype(np.intp), g_len - 2)
        w = U / du - i
        xs = np.stack([lg["xy"][:, 0] for lg in line_geo])
        ys = np.stack([lg["xy"][:, 1] for lg in line_geo])
        yaws = np.stack([lg["yaw"] for lg in line_geo])
        ks = np.stack([lg["kappa"] for lg in line_geo])
        pl = p_line[:, None]

        def at(arr):
            return arr[pl, i] * (1 - w) + arr[pl, i + 1] * w

        return {"u": U, "v": V, "a": A, "x": at(xs), "y": at(ys), "yaw": at(yaws), "kappa": at(ks)}

    def _with_candidate(self, sim: dict, props: _Proposals, poses: np.ndarray, ref0: _Ref, ego, width: float,
                        n_steps: int) -> tuple[dict, _Proposals]:
        """sim and props with one more row: `poses` as the follower would drive them (its spline from the ego's
        speed and yaw rate), sampled every dt; progress and lane membership measured along paths[0]."""
        from agent.follower import is_standstill, plan_splines

        t = np.arange(n_steps + 1) * self.config.dt
        if is_standstill(poses):
            x = y = yaw = v = np.zeros_like(t)
        else:
            xy_s, yaw_s = plan_splines(np.vstack([[0.0, 0.0], poses[:, :2]]), np.concatenate([[0.0], poses[:, 2]]),
                                       float(ego.speed), float(ego.yaw_rate))
            (x, y), yaw = xy_s(t).T, yaw_s(t)
            v = np.hypot(*xy_s(t, 1).T)
        yaw_rate = np.gradient(yaw, t)
        u, lat = ref0.line.project(np.stack([x, y], axis=1))
        lane_w = self._sample_paths([ref0], "width", np.zeros(1, np.intp), u[None])[0]
        row = {"u": u, "v": v, "a": np.diff(v) / self.config.dt, "x": x, "y": y, "yaw": yaw,
               "kappa": np.where(v > 0.1, yaw_rate / np.maximum(v, 0.1), 0.0)}
        sim = {k: np.vstack([sim[k], row[k][None]]) for k in row}
        sim["lane_ok"] = (np.abs(lat) + 0.5 * width <= 0.5 * lane_w + 0.2)[None]
        props = _Proposals(*(np.append(getattr(props, f), value) for f, value in
                             (("line", 0), ("path", 0), ("off", 0.0), ("frac", 0.0), ("blend", 1.0))))
        return sim, props

    def _agent_tensors(self, refs, lines, proj, p_line, p_path, width, n_steps):
        """Leader candidates per step and proposal, (K + 1, P, A): rear/front u, speed along the path, in-corridor."""
        cfg = self.config
        counts = [len(proj[j].get("idx", ())) for j in range(len(refs))]
        n_a = max([counts[j] for j in set(p_path.tolist())], default=0)
        if n_a == 0:
            return None
        kk = n_steps + 1
        n_j = len(refs)
        U = np.full((kk, n_j, n_a), 1e9)
        LAT = np.zeros((kk, n_j, n_a))
        EXT = np.zeros((kk, n_j, n_a))
        HALF = np.zeros((kk, n_j, n_a))
        VV = np.zeros((kk, n_j, n_a))
        VALID = np.zeros((n_j, n_a), bool)
        VRU = np.zeros((n_j, n_a), bool)
        S0 = np.full((n_j, n_a), cfg.idm_s0)
        for j in set(p_path.tolist()):
            c = counts[j]
            if c == 0:
                continue
            pr = proj[j]
            U[:, j, :c], LAT[:, j, :c], EXT[:, j, :c], HALF[:, j, :c], VV[:, j, :c] = (
                pr[k].T for k in ("uk", "latk", "extk", "halfk", "vk"))
            VALID[j, :c] = True
            VRU[j, :c] = pr["vru"]
            S0[j, :c] = np.where(pr["isolated"], cfg.idm_s0_stopped_vehicle, cfg.idm_s0)
        # per line (path x offset): is the agent where the ego will be when it reaches the agent's u?
        l_path = np.array([ref.index for ref, _, _ in lines])
        lat0 = np.array([ref.lat0 for ref, _, _ in lines])[None, :, None]
        slope = np.array([ref.slope0 for ref, _, _ in lines])[None, :, None]
        blend = np.array([b for _, _, b in lines])[None, :, None]
        off = np.array([o for _, o, _ in lines])[None, :, None]
        curv = np.array([ref.curv0 for ref, _, _ in lines])[None, :, None]
        d = kin.quintic_offset(U[:, l_path], blend, lat0, slope, off, curv)
        thr = 0.5 * width + HALF[:, l_path] + cfg.corridor_margin
        corr = (np.abs(LAT[:, l_path] - d) < thr) & VALID[l_path][None]
        # agents about to enter the corridor count from now on (look-ahead window over future steps)
        csum = np.concatenate([np.zeros((1,) + corr.shape[1:], np.int32), np.cumsum(corr, axis=0, dtype=np.int32)])
        k_idx = np.arange(kk)
        ahead = np.zeros(corr.shape, bool)
        for n_look, mask in ((cfg.entry_lookahead_vru, VRU[l_path]), (cfg.entry_lookahead_vehicle, ~VRU[l_path])):
            hi = np.minimum(k_idx + int(round(n_look / cfg.dt)), kk - 1) + 1
            ahead |= ((csum[hi] - csum[:kk]) > 0) & mask[None]
        return {
            "rear": (U - EXT)[:, p_path],
            "front": (U + EXT)[:, p_path],
            "v": VV[:, p_path],
            "corr": ahead[:, p_line],
            "s0": S0[p_path],
        }

    @staticmethod
    def _lateral_many(refs, props: _Proposals, u):
        """Lateral offset d(u) of every proposal from its path at u (P, ...)."""
        shape = (-1,) + (1,) * (u.ndim - 1)
        lat0 = np.array([refs[j].lat0 for j in props.path]).reshape(shape)
        slope = np.array([refs[j].slope0 for j in props.path]).reshape(shape)
        curv = np.array([refs[j].curv0 for j in props.path]).reshape(shape)
        return kin.quintic_offset(u, props.blend.reshape(shape), lat0, slope, props.off.reshape(shape), curv)

    def _single_lane(self, refs, props: _Proposals, u, width) -> np.ndarray:
        """Whether the ego box lies within one lane of its proposal's path at u (P, T)."""
        d = self._lateral_many(refs, props, u)
        lane_w = self._sample_paths(refs, "width", props.path, u)
        return np.abs(d) + 0.5 * width <= 0.5 * lane_w + 0.2

    @staticmethod
    def _agents_at(fc: dict, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Agents' forecast poses (A, T, 3) and velocities (A, T, 2) at times t, linear between the 0.5 s samples."""
        f = np.clip(t / PLAN_STEP, 0.0, PLAN_POSES - 1e-9)
        j = f.astype(np.intp)
        w = (f - j)[None, :, None]
        poses = fc["poses"].copy()
        poses[..., 2] = np.unwrap(poses[..., 2], axis=1)
        p = poses[:, j] * (1 - w) + poses[:, j + 1] * w
        v = fc["vel"][:, j] * (1 - w) + fc["vel"][:, j + 1] * w
        return p, v

    @staticmethod
    def _sample_paths(refs, attr: str, p_path, u):
        """A per-grid-point array of each proposal's path (refs share one grid) at u (P, ...)."""
        table = np.stack([getattr(r, attr) for r in refs])
        i, w = refs[0].line.index(u)
        rows = p_path.reshape((-1,) + (1,) * (u.ndim - 1))
        return table[rows, i] * (1 - w) + table[rows, i + 1] * w

    # ================================================================ scoring
    def _score(self, scene, refs, fc, sim, props: _Proposals, length, width, n_steps, path_factor) -> dict:
        """Multipliers, weighted metrics, scores and the ranking of every proposal."""
        cfg = self.config
        n_p = len(props)
        p_path, p_off = props.path, props.off
        per = int(round(PLAN_STEP / cfg.dt))
        k5 = np.arange(1, PLAN_POSES + 1) * per  # 0.5 ... 8 s
        t5 = k5 * cfg.dt
        ex, ey, eyaw = sim["x"][:, k5], sim["y"][:, k5], sim["yaw"][:, k5]
        ev = sim["v"][:, k5]
        first_fail = np.full(n_p, np.inf)
        single = self._single_lane(refs, props, sim["u"], width)  # (P, K + 1); rows given by sim come last
        if "lane_ok" in sim:
            single[n_p - len(sim["lane_ok"]):] = sim["lane_ok"]

        # ---- collisions (every collision_step s) and TTC (every 0.5 s) with agents' forecasts, up to
        # collision_horizon; `single_lane`: is the ego inside one lane (the at-fault rule of lateral contacts)
        no_collision = np.ones(n_p)
        ttc_ok = np.ones(n_p)
        if fc["n"] > 0:
            al, aw = fc["length"], fc["width"]
            step = max(int(round(cfg.collision_step / cfg.dt)), 1)
            kc = np.arange(step, int(round(cfg.collision_horizon / cfg.dt)) + 1, step)
            tc = kc * cfg.dt
            ap, avel = self._agents_at(fc, tc)
            lane_c = single[:, kc]
            m2 = 2.0 * cfg.collision_margin  # a margin for the follower's tracking error
            coll_t = self._at_fault_overlaps(sim["x"][:, kc], sim["y"][:, kc], sim["yaw"][:, kc], sim["v"][:, kc],
                                             lane_c, ap, al, aw, length + m2, width + m2, tc, 0.0, avel)
            no_collision = np.where(np.isfinite(coll_t), 0.0, 1.0)
            first_fail = np.minimum(first_fail, coll_t)
            n_c = int(np.sum(t5 <= cfg.collision_horizon + 1e-9))
            ap5, avel5 = fc["poses"][:, 1:n_c + 1], fc["vel"][:, 1:n_c + 1]  # (A, Tc, .) at 0.5 ... horizon
            lane5 = single[:, k5[:n_c]]
            for probe in cfg.ttc_probes:
                if probe > cfg.ttc_threshold + 1e-9:
                    continue
                tt = self._at_fault_overlaps(ex[:, :n_c], ey[:, :n_c], eyaw[:, :n_c], ev[:, :n_c], lane5, ap5, al,
                                             aw, length, width, t5[:n_c], probe, avel5, ttc=True)
                ttc_ok = np.where(np.isfinite(tt), 0.0, ttc_ok)

        # ---- drivable area over the whole horizon
        drivable_ok = np.ones(n_p)
        area = scene.drivable_area
        if area is not None and not getattr(area, "is_empty", False):
            here = geometry.box_corners(0.0, 0.0, 0.0, length, width)
            if not bool(geometry.is_offroad(here, area)):
                corners = geometry.box_corners(ex, ey, eyaw, length, width)  # (P, T, 4, 2)
                flat = corners.reshape(-1, 2)
                inside = shapely.contains_xy(area, flat[:, 0], flat[:, 1])
                # the scene's area is clipped around the ego: corners beyond the check radius are not judged
                inside |= np.hypot(flat[:, 0], flat[:, 1]) > cfg.drivable_check_radius
                dist = np.zeros(len(flat))
                out = ~inside
                if out.any():
                    dist[out] = geometry.offroad_distance(flat[out][:, None, :], area)
                off = (dist.reshape(corners.shape[:-1]).max(-1) > geometry.OFFROAD_TOLERANCE)  # (P, T)
                t_off = np.where(off, t5[None, :], np.inf).min(axis=1)
                drivable_ok = np.where(np.isfinite(t_off), 0.0, 1.0)
                first_fail = np.minimum(first_fail, t_off)

        # ---- red-light crossing (front bumper over a red line the planner decided to stop for), 0.1 s resolution
        red_ok = np.ones(n_p)
        red_lines = [(ref, u_line) for ref in refs for u_line, sl in ref.stops if sl.state == "red"]
        if red_lines:
            fx = sim["x"] + 0.5 * length * np.cos(sim["yaw"])
            fy = sim["y"] + 0.5 * length * np.sin(sim["yaw"])
            t_all = np.arange(n_steps + 1) * cfg.dt
            for ref, u_line in red_lines:
                a, b, q, tan = self._stop_segment(ref, u_line)
                along = (fx - q[0]) * tan[0] + (fy - q[1]) * tan[1]
                cand = (along[:, :-1] < 0) & (along[:, 1:] >= 0)
                for p, k in zip(*np.nonzero(cand)):
                    if geometry.segments_intersect((fx[p, k], fy[p, k]), (fx[p, k + 1], fy[p, k + 1]), a, b):
                        red_ok[p] = 0.0
                        first_fail[p] = min(first_fail[p], t_all[k + 1])

        # ---- weighted metrics
        progress_m = sim["u"][:, -1]
        multipliers = no_collision * drivable_ok * red_ok
        ok = multipliers > 0
        best_progress = progress_m[ok].max() if ok.any() else progress_m.max()
        progress = np.ones(n_p) if best_progress < cfg.min_progress else \
            np.clip(progress_m / max(best_progress, 1e-9), 0.0, 1.0)

        lim = self._sample_paths(refs, "limit", p_path, sim["u"])
        overspeed = np.maximum(sim["v"] - lim, 0.0).mean(axis=1)
        speed_score = np.clip(1.0 - overspeed / cfg.overspeed_normaliser, 0.0, 1.0)

        comfort = self._comfort(sim)
        w_sum = cfg.weight_progress + cfg.weight_ttc + cfg.weight_speed_limit + cfg.weight_comfort
        weighted = (cfg.weight_progress * progress + cfg.weight_ttc * ttc_ok + cfg.weight_speed_limit * speed_score
                    + cfg.weight_comfort * comfort) / w_sum
        score = multipliers * weighted * path_factor[p_path]
        # prefer the centreline (an offset must buy more than offset_penalty), then the current path; if every
        # proposal fails, the one that fails latest
        tie = cfg.offset_penalty * np.abs(p_off) + 1e-4 * (p_path != 0)
        own = n_p - len(sim.get("lane_ok", ()))  # the planner's own proposals come first
        if (score[:own] > 0).any():  # else the own proposal that fails latest (a valid candidate ranks above)
            rank = score - tie
        else:
            rank = np.where(np.isfinite(first_fail), first_fail, 1e3) + 1e-3 * weighted - tie
        return {"score": score, "rank": rank, "first_fail": first_fail, "no_collision": no_collision,
                "drivable_area": drivable_ok, "red_light": red_ok, "progress": progress, "ttc": ttc_ok,
                "speed_limit": speed_score, "comfort": comfort}

    def _at_fault_overlaps(self, ex, ey, eyaw, ev, single_lane, ap, al, aw, length, width, t, probe, avel,
                           ttc: bool = False):
        """Earliest time (P,) at which the ego (projected `probe` s ahead at constant velocity, like the agents)
        overlaps an agent in a way that is the ego's fault; inf if never.

        With `ttc` the TTC monitor's rule instead: the contact counts when the agent's centre is ahead of the
        ego's (positive x in its frame) before the projection, or while the ego changes lanes.

        The at-fault rule of nuPlan, classified at the first overlap of each (proposal, agent) pair by where the
        agent's centre lies in the ego's box frame: never while the ego is stopped; always in front of the ego's
        front bumper, or ahead of its centre while the ego is faster (a cut-in it could brake for); beside or
        behind it (lateral / rear-end) only while the ego is not within one lane (changing lanes).
        """
        cfg = self.config
        n_p = ex.shape[0]
        ex0, ey0 = ex, ey
        ex = ex + probe * ev * np.cos(eyaw)
        ey = ey + probe * ev * np.sin(eyaw)
        ax = ap[..., 0] + probe * avel[..., 0]
        ay = ap[..., 1] + probe * avel[..., 1]
        dx = ax[None] - ex[:, None]  # (P, A, T)
        dy = ay[None] - ey[:, None]
        r_e = 0.5 * math.hypot(length, width)
        r_a = 0.5 * np.hypot(al, aw)
        near = dx * dx + dy * dy <= (r_e + r_a[None, :, None]) ** 2
        out = np.full(n_p, np.inf)
        if not near.any():
            return out
        pi, ai, ti = np.nonzero(near)
        ego_c = geometry.box_corners(ex[pi, ti], ey[pi, ti], eyaw[pi, ti], length, width)
        ag_c = geometry.box_corners(ax[ai, ti], ay[ai, ti], ap[ai, ti, 2], al[ai], aw[ai])
        hit = geometry.boxes_overlap(ego_c, ag_c)
        c, s = np.cos(eyaw[pi, ti]), np.sin(eyaw[pi, ti])
        rel_x = c * dx[pi, ai, ti] + s * dy[pi, ai, ti]
        front = rel_x > 0.5 * length
        # classify each (proposal, agent) contact by its first overlapping time only
        n_a = ap.shape[0]
        key = pi * n_a + ai
        first = np.full(n_p * n_a, np.iinfo(np.intp).max)
        np.minimum.at(first, key[hit], ti[hit])
        hit &= ti == first[key]
        moving = ev[pi, ti] >= cfg.stopped_speed
        # an agent ahead of the ego's centre that the ego is closing in on (a cut-in it could brake for)
        v_agent = c * avel[ai, ti, 0] + s * avel[ai, ti, 1]
        closing = (rel_x > 0.0) & (ev[pi, ti] > v_agent)
        if ttc:
            ahead = (c * (ap[ai, ti, 0] - ex0[pi, ti]) + s * (ap[ai, ti, 1] - ey0[pi, ti])) > 0.0
            fault = hit & moving & (ahead | ~single_lane[pi, ti])
        else:
            fault = hit & moving & (front | closing | ~single_lane[pi, ti])
        if fault.any():
            np.minimum.at(out, pi[fault], t[ti[fault]])
        return out

    def _comfort(self, sim) -> np.ndarray:
        """nuPlan comfort (1 if every bound holds over the horizon), from the 0.1 s roll-out."""
        cfg = self.config
        dt = cfg.dt
        a_lon = sim["a"]  # (P, K)
        v = 0.5 * (sim["v"][:, 1:] + sim["v"][:, :-1])
        kap = 0.5 * (sim["kappa"][:, 1:] + sim["kappa"][:, :-1])
        yaw_rate = v * kap
        a_lat = v * yaw_rate
        # derivatives over 0.3 s (the devkit filters its signals before differentiating)
        span = 3

        def deriv(x):
            return (x[:, span:] - x[:, :-span]) / (span * dt)

        lon_jerk = deriv(a_lon)
        jerk = deriv(np.hypot(a_lon, a_lat))
        yaw_acc = deriv(yaw_rate)
        lo, hi = cfg.comfort_lon_accel
        ok = ((a_lon >= lo - 1e-6) & (a_lon <= hi + 1e-6)).all(1)
        ok &= (np.abs(a_lat) <= cfg.comfort_lat_accel).all(1)
        ok &= (np.abs(yaw_rate) <= cfg.comfort_yaw_rate).all(1)
        ok &= (np.abs(lon_jerk) <= cfg.comfort_lon_jerk).all(1)
        ok &= (np.abs(jerk) <= cfg.comfort_jerk).all(1)
        ok &= (np.abs(yaw_acc) <= cfg.comfort_yaw_accel).all(1)
        return ok.astype(float)

    def _stop_segment(self, ref: _Ref, u_line: float):
        """The stop line across a path at u: endpoints a, b (half a lane width each side), centre, tangent."""
        q = np.array([ref.line.sample(ref.line.xy[:, 0], u_line), ref.line.sample(ref.line.xy[:, 1], u_line)])
        h = float(ref.line.sample(ref.line.heading, u_line))
        hw = 0.5 * float(ref.line.sample(ref.width, u_line))
        n = np.array([-math.sin(h), math.cos(h)])
        a, b = q + hw * n, q - hw * n
        return (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), q, np.array([math.cos(h), math.sin(h)])

    # ================================================================ emergency brake
    def _emergency_poses(self, line_geo, lines, v0, du) -> np.ndarray:
        """Maximum braking to a stop along paths[0] (its centreline proposal's line)."""
        cfg = self.config
        li = next((i for i, (ref, off, _) in enumerate(lines) if ref.index == 0 and off == 0.0), 0)
        lg = line_geo[li]
        t = PLAN_STEP * np.arange(1, PLAN_POSES + 1)
        t_stop = v0 / cfg.emergency_decel
        tt = np.minimum(t, t_stop)
        s = v0 * tt - 0.5 * cfg.emergency_decel * tt ** 2
        # arc length along the line -> grid u
        g = lg["g"]
        s_line = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * du)])
        u_grid = np.arange(len(g)) * du
        u = np.interp(s, s_line, u_grid)
        x = np.interp(u, u_grid, lg["xy"][:, 0])
        y = np.interp(u, u_grid, lg["xy"][:, 1])
        yaw = np.interp(u, u_grid, lg["yaw"])
        return np.stack([x, y, geometry.wrap_angle(yaw)], axis=1)
