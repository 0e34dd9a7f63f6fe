"""Scoring: every rolled-out proposal checked with agent/geometry.py's rules and scored the way nuPlan scores a drive.

score = multipliers (no at-fault collision, drivable area, no red-light crossing) x the weighted mean of progress,
TTC, speed limit and comfort (weights 5, 5, 4, 2) x the path's factor from the lane choice. Each check is one
function on (proposal x time) arrays. The ranking prefers the centreline (an offset must buy more than
offset_penalty per metre) and then path 0; when every own proposal fails a multiplier, the one that fails latest
ranks first, and the emergency brake takes over if that is within emergency_time (planner.py).
"""
from __future__ import annotations

import math

import numpy as np
import shapely

from agent import geometry
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import Forecast, agents_at
from agent.planners.rule.proposals import Proposals, lateral_many
from agent.planners.rule.reference import Reference, sample_along
from agent.planners.rule.rollout import Rollout
from agent.types import PLAN_POSES, PLAN_STEP, Scene

SCORE_KEYS = ("no_collision", "drivable_area", "red_light", "progress", "ttc", "speed_limit", "comfort")


def score_proposals(scene: Scene, refs: list[Reference], fc: Forecast, sim: Rollout, props: Proposals,
                    length: float, width: float, n_steps: int, path_factor: np.ndarray,
                    config: RulePlannerConfig) -> dict:
    """Multipliers, weighted metrics, scores, the ranking and the first infraction time of every proposal (P,)."""
    cfg = config
    n_p = len(props)
    p_path, p_off = props.path, props.off
    per = int(round(PLAN_STEP / cfg.dt))
    k5 = np.arange(1, PLAN_POSES + 1) * per  # 0.5 ... 8 s
    t5 = k5 * cfg.dt
    first_fail = np.full(n_p, np.inf)
    single = single_lane(refs, props, sim.u, width, cfg)  # (P, K + 1); rows given by sim come last
    if sim.lane_ok is not None:
        single[n_p - len(sim.lane_ok):] = sim.lane_ok

    no_collision, ttc_ok, coll_t = collisions_and_ttc(fc, sim, single, k5, t5, length, width, cfg)
    first_fail = np.minimum(first_fail, coll_t)
    drivable_ok, t_off = drivable_area(scene, sim, k5, t5, length, width, cfg)
    first_fail = np.minimum(first_fail, t_off)
    red_ok = red_light(refs, sim, length, n_steps, first_fail, cfg)

    # ---- weighted metrics
    progress_m = sim.u[:, -1]
    multipliers = no_collision * drivable_ok * red_ok
    ok = multipliers > 0
    best_progress = progress_m[ok].max() if ok.any() else progress_m.max()
    progress = np.ones(n_p) if best_progress < cfg.min_progress else \
        np.clip(progress_m / max(best_progress, 1e-9), 0.0, 1.0)

    lim = sample_along(refs, "limit", p_path, sim.u)
    overspeed = np.maximum(sim.v - lim, 0.0).mean(axis=1)
    speed_score = np.clip(1.0 - overspeed / cfg.overspeed_normaliser, 0.0, 1.0)

    comfort_ok = comfort(sim, cfg)
    w_sum = cfg.weight_progress + cfg.weight_ttc + cfg.weight_speed_limit + cfg.weight_comfort
    weighted = (cfg.weight_progress * progress + cfg.weight_ttc * ttc_ok + cfg.weight_speed_limit * speed_score
                + cfg.weight_comfort * comfort_ok) / w_sum
    score = multipliers * weighted * path_factor[p_path]
    # prefer the centreline (an offset must buy more than offset_penalty), then the current path; if every
    # proposal fails, the one that fails latest
    tie = cfg.offset_penalty * np.abs(p_off) + 1e-4 * (p_path != 0)
    own = n_p - (0 if sim.lane_ok is None else len(sim.lane_ok))  # the planner's own proposals come first
    if (score[:own] > 0).any():  # else the own proposal that fails latest (a valid candidate ranks above)
        rank = score - tie
    else:
        rank = np.where(np.isfinite(first_fail), first_fail, 1e3) + 1e-3 * weighted - tie
    return {"score": score, "rank": rank, "first_fail": first_fail, "no_collision": no_collision,
            "drivable_area": drivable_ok, "red_light": red_ok, "progress": progress, "ttc": ttc_ok,
            "speed_limit": speed_score, "comfort": comfort_ok}


def single_lane(refs: list[Reference], props: Proposals, u: np.ndarray, width: float,
                config: RulePlannerConfig) -> np.ndarray:
    """Whether the ego box lies within one lane of its proposal's path at u (P, T)."""
    d = lateral_many(refs, props, u)
    lane_w = sample_along(refs, "width", props.path, u)
    return np.abs(d) + 0.5 * width <= 0.5 * lane_w + config.lane_tolerance


def collisions_and_ttc(fc: Forecast, sim: Rollout, single: np.ndarray, k5: np.ndarray, t5: np.ndarray,
                       length: float, width: float, config: RulePlannerConfig):
    """No at-fault collision (P,) checked every collision_step s with the ego box grown by collision_margin, TTC
    within threshold (P,) at the 0.5 s samples, both up to collision_horizon; and the first collision time (P,)."""
    cfg = config
    n_p = sim.u.shape[0]
    no_collision = np.ones(n_p)
    ttc_ok = np.ones(n_p)
    coll_t = np.full(n_p, np.inf)
    if fc.n == 0:
        return no_collision, ttc_ok, coll_t
    ex, ey, eyaw, ev = sim.x[:, k5], sim.y[:, k5], sim.yaw[:, k5], sim.v[:, k5]
    al, aw = fc.length, fc.width
    step = max(int(round(cfg.collision_step / cfg.dt)), 1)
    kc = np.arange(step, int(round(cfg.collision_horizon / cfg.dt)) + 1, step)
    tc = kc * cfg.dt
    ap, avel = agents_at(fc, tc)
    lane_c = single[:, kc]
    m2 = 2.0 * cfg.collision_margin  # a margin for the follower's tracking error
    coll_t = at_fault_overlaps(sim.x[:, kc], sim.y[:, kc], sim.yaw[:, kc], sim.v[:, kc], lane_c, ap, al, aw,
                               length + m2, width + m2, tc, 0.0, avel, cfg)
    no_collision = np.where(np.isfinite(coll_t), 0.0, 1.0)
    n_c = int(np.sum(t5 <= cfg.collision_horizon + 1e-9))
    ap5, avel5 = fc.poses[:, 1:n_c + 1], fc.vel[:, 1:n_c + 1]  # (A, Tc, .) at 0.5 ... horizon
    lane5 = single[:, k5[:n_c]]
    for probe in cfg.ttc_probes:
        if probe > cfg.ttc_threshold + 1e-9:
            continue
        tt = at_fault_overlaps(ex[:, :n_c], ey[:, :n_c], eyaw[:, :n_c], ev[:, :n_c], lane5, ap5, al, aw, length,
                               width, t5[:n_c], probe, avel5, cfg, ttc=True)
        ttc_ok = np.where(np.isfinite(tt), 0.0, ttc_ok)
    return no_collision, ttc_ok, coll_t


def at_fault_overlaps(ex, ey, eyaw, ev, single_lane, ap, al, aw, length, width, t, probe, avel,
                      config: RulePlannerConfig, ttc: bool = False) -> np.ndarray:
    """Earliest time (P,) at which the ego (projected `probe` s ahead at constant velocity, like the agents)
    overlaps an agent in a way that is the ego's fault; inf if never.

    With `ttc` the TTC monitor's rule instead: the contact counts when the agent's centre is ahead of the
    ego's (positive x in its frame) before the projection, or while the ego changes lanes.

    The at-fault rule of nuPlan, classified at the first overlap of each (proposal, agent) pair by where the
    agent's centre lies in the ego's box frame: never while the ego is stopped; always in front of the ego's
    front bumper, or ahead of its centre while the ego is faster (a cut-in it could brake for); beside or
    behind it (lateral / rear-end) only while the ego is not within one lane (changing lanes).
    """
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
    moving = ev[pi, ti] >= config.stopped_speed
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


def drivable_area(scene: Scene, sim: Rollout, k5: np.ndarray, t5: np.ndarray, length: float, width: float,
                  config: RulePlannerConfig) -> tuple[np.ndarray, np.ndarray]:
    """Whether every box corner stays on the drivable area at the 0.5 s samples (P,), and the first time one
    leaves it (P, inf if never). Not judged when the ego is off-road now, or beyond drivable_check_radius."""
    n_p = sim.u.shape[0]
    drivable_ok = np.ones(n_p)
    t_off = np.full(n_p, np.inf)
    area = scene.drivable_area
    if area is None or getattr(area, "is_empty", False):
        return drivable_ok, t_off
    here = geometry.box_corners(0.0, 0.0, 0.0, length, width)
    if bool(geometry.is_offroad(here, area)):
        return drivable_ok, t_off
    corners = geometry.box_corners(sim.x[:, k5], sim.y[:, k5], sim.yaw[:, k5], length, width)  # (P, T, 4, 2)
    flat = corners.reshape(-1, 2)
    inside = shapely.contains_xy(area, flat[:, 0], flat[:, 1])
    # the scene's area is clipped around the ego: corners beyond the check radius are not judged
    inside |= np.hypot(flat[:, 0], flat[:, 1]) > config.drivable_check_radius
    dist = np.zeros(len(flat))
    out = ~inside
    if out.any():
        dist[out] = geometry.offroad_distance(flat[out][:, None, :], area)
    off = (dist.reshape(corners.shape[:-1]).max(-1) > geometry.OFFROAD_TOLERANCE)  # (P, T)
    t_off = np.where(off, t5[None, :], np.inf).min(axis=1)
    drivable_ok = np.where(np.isfinite(t_off), 0.0, 1.0)
    return drivable_ok, t_off


def red_light(refs: list[Reference], sim: Rollout, length: float, n_steps: int, first_fail: np.ndarray,
              config: RulePlannerConfig) -> np.ndarray:
    """Whether the front bumper stays behind every red line the planner decided to stop for (P,), checked at every
    roll-out step; lowers `first_fail` (in place) to the time of the first crossing."""
    n_p = sim.u.shape[0]
    red_ok = np.ones(n_p)
    red_lines = [(ref, u_line) for ref in refs for u_line, sl in ref.stops if sl.state == "red"]
    if not red_lines:
        return red_ok
    fx = sim.x + 0.5 * length * np.cos(sim.yaw)
    fy = sim.y + 0.5 * length * np.sin(sim.yaw)
    t_all = np.arange(n_steps + 1) * config.dt
    for ref, u_line in red_lines:
        a, b, q, tan = ref.stop_segment(u_line)
        along = (fx - q[0]) * tan[0] + (fy - q[1]) * tan[1]
        cand = (along[:, :-1] < 0) & (along[:, 1:] >= 0)
        for p, k in zip(*np.nonzero(cand)):
            if geometry.segments_intersect((fx[p, k], fy[p, k]), (fx[p, k + 1], fy[p, k + 1]), a, b):
                red_ok[p] = 0.0
                first_fail[p] = min(first_fail[p], t_all[k + 1])
    return red_ok


def comfort(sim: Rollout, config: RulePlannerConfig) -> np.ndarray:
    """nuPlan comfort (1 if every bound holds over the horizon), from the dt roll-out."""
    cfg = config
    dt = cfg.dt
    a_lon = sim.a  # (P, K)
    v = 0.5 * (sim.v[:, 1:] + sim.v[:, :-1])
    kap = 0.5 * (sim.kappa[:, 1:] + sim.kappa[:, :-1])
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
