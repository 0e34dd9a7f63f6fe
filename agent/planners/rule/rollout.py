"""Roll-out: every proposal driven along its line by an IDM in dt steps over the horizon, vectorised over proposals.

The leader of a proposal at a step is the nearest of its path's stop obstacle (stop line, dead end, route end) and
the agents whose projected forecast lies in its corridor ahead (agents about to enter the corridor count from now
on: entry_lookahead_vru / entry_lookahead_vehicle s). The IDM's acceleration is bounded by the jerk limits,
max_decel and the speed profile ahead; a near-standstill close to the stop gap stops and holds. `with_candidate`
adds another planner's trajectory, as the follower would drive it, as one more row to be scored like a proposal.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.follower import is_standstill, plan_splines
from agent.planners import kinematics as kin
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import PathAgents
from agent.planners.rule.proposals import Line, Proposals
from agent.planners.rule.reference import GRID_STEP, Reference, sample_along
from agent.types import PLAN_POSES, PLAN_STEP


@dataclass
class Rollout:
    """Each proposal's state at every step (P, K + 1; accelerations P, K), in the ego frame of the scene."""

    u: np.ndarray  # progress along the path (m)
    v: np.ndarray  # speed (m/s)
    a: np.ndarray  # acceleration over each step (m/s^2)
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    kappa: np.ndarray  # curvature of the driven line (1/m)
    lane_ok: np.ndarray | None = None  # (R, K + 1): rows appended by with_candidate, whether inside one lane

    def plan_poses(self, row: int, config: RulePlannerConfig) -> np.ndarray:
        """One row's poses at the plan's PLAN_POSES times."""
        k = np.arange(1, PLAN_POSES + 1) * int(round(PLAN_STEP / config.dt))
        return np.stack([self.x[row, k], self.y[row, k], geometry.wrap_angle(self.yaw[row, k])], axis=1)


def simulate(refs: list[Reference], lines: list[Line], proj: list[PathAgents], props: Proposals, v0: float,
             a0: float, length: float, width: float, n_steps: int, config: RulePlannerConfig) -> Rollout:
    """IDM roll-out of every proposal along its line: u, v, a per dt step, and the poses."""
    cfg = config
    du = GRID_STEP
    n_p = len(props)
    p_line, p_path, p_frac = props.line, props.path, props.frac
    dt = cfg.dt
    half_l = 0.5 * length
    g_len = len(lines[0].g)
    # per-proposal lookups on the line grid (starts at u = 0), one row of g_len per proposal, stacked so that
    # one fancy index per step reads all three: desired speed, next grid point's speed cap, d(arc)/du
    vprof = np.stack([refs[j].vprof[refs[j].i0:refs[j].i0 + g_len] for j in range(len(refs))])[p_path]
    g_all = np.stack([ln.g for ln in lines])[p_line]
    v_des_all = np.maximum(p_frac[:, None] * vprof, 0.1)
    vp_next_all = np.concatenate([vprof[:, 1:], vprof[:, -1:]], axis=1)
    table = np.stack([v_des_all, vp_next_all, g_all], axis=-1).reshape(-1, 3)
    row_off = np.arange(n_p) * g_len
    static_u = np.array([refs[j].static_u for j in p_path])

    # agents per proposal: (K + 1, P, A) arrays; outside the corridor the rear is inf (never a leader)
    agent = agent_tensors(refs, lines, proj, p_line, p_path, width, n_steps, cfg)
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
    xs = np.stack([ln.xy[:, 0] for ln in lines])
    ys = np.stack([ln.xy[:, 1] for ln in lines])
    yaws = np.stack([ln.yaw for ln in lines])
    ks = np.stack([ln.kappa for ln in lines])
    pl = p_line[:, None]

    def at(arr):
        return arr[pl, i] * (1 - w) + arr[pl, i + 1] * w

    return Rollout(u=U, v=V, a=A, x=at(xs), y=at(ys), yaw=at(yaws), kappa=at(ks))


def agent_tensors(refs: list[Reference], lines: list[Line], proj: list[PathAgents], p_line: np.ndarray,
                  p_path: np.ndarray, width: float, n_steps: int, config: RulePlannerConfig) -> dict | None:
    """Leader candidates per step and proposal, (K + 1, P, A): rear/front u, speed along the path, in-corridor;
    the jam distance per (proposal, agent) (P, A); None without agents near the proposals' paths."""
    cfg = config
    counts = [len(proj[j].idx) for j in range(len(refs))]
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
            a.T for a in (pr.uk, pr.latk, pr.extk, pr.halfk, pr.vk))
        VALID[j, :c] = True
        VRU[j, :c] = pr.vru
        S0[j, :c] = np.where(pr.isolated, cfg.idm_s0_stopped_vehicle, cfg.idm_s0)
    # per line (path x offset): is the agent where the ego will be when it reaches the agent's u?
    l_path = np.array([ln.ref.index for ln in lines])
    lat0 = np.array([ln.ref.lat0 for ln in lines])[None, :, None]
    slope = np.array([ln.ref.slope0 for ln in lines])[None, :, None]
    blend = np.array([ln.blend for ln in lines])[None, :, None]
    off = np.array([ln.offset for ln in lines])[None, :, None]
    curv = np.array([ln.ref.curv0 for ln in lines])[None, :, None]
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


def with_candidate(sim: Rollout, props: Proposals, poses: np.ndarray, ref0: Reference, ego, width: float,
                   n_steps: int, config: RulePlannerConfig) -> tuple[Rollout, Proposals]:
    """sim and props with one more row: `poses` as the follower would drive them (its spline from the ego's
    speed and yaw rate), sampled every dt; progress and lane membership measured along paths[0]."""
    t = np.arange(n_steps + 1) * config.dt
    if is_standstill(poses):
        x = y = yaw = v = np.zeros_like(t)
    else:
        xy_s, yaw_s = plan_splines(np.vstack([[0.0, 0.0], poses[:, :2]]), np.concatenate([[0.0], poses[:, 2]]),
                                   float(ego.speed), float(ego.yaw_rate))
        (x, y), yaw = xy_s(t).T, yaw_s(t)
        v = np.hypot(*xy_s(t, 1).T)
    yaw_rate = np.gradient(yaw, t)
    u, lat = ref0.line.project(np.stack([x, y], axis=1))
    lane_w = sample_along([ref0], "width", np.zeros(1, np.intp), u[None])[0]
    row = {"u": u, "v": v, "a": np.diff(v) / config.dt, "x": x, "y": y, "yaw": yaw,
           "kappa": np.where(v > 0.1, yaw_rate / np.maximum(v, 0.1), 0.0)}
    grown = Rollout(**{k: np.vstack([getattr(sim, k), row[k][None]]) for k in row},
                    lane_ok=(np.abs(lat) + 0.5 * width <= 0.5 * lane_w + config.lane_tolerance)[None])
    props = Proposals(*(np.append(getattr(props, f), value) for f, value in
                        (("line", 0), ("path", 0), ("off", 0.0), ("frac", 0.0), ("blend", 1.0))))
    return grown, props
