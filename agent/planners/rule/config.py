"""Every parameter of the rule planner, in one frozen dataclass (SI units).

This is the one place for the planner's behaviour parameters: each part (reference paths, stop lines, proposals,
forecast, lane choice, roll-out, scoring, emergency brake) reads the fields of its section here. A parameter for a
new scene input (say, how to brake for a speed-limit change ahead, or what to do when a signal is about to switch)
is a new field in the section of the part that reads it, with its unit and meaning in the comment. Only the
numerical grid of the reference paths (step, extent, smoothing) is set in reference.py.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RulePlannerConfig:
    """Rule planner parameters (SI units). Defaults follow PDM-Closed where this project's roads allow."""

    # --- proposals
    speed_fractions: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0)  # IDM target speeds, fractions of the limit
    lateral_offsets: tuple[float, ...] = (-0.5, 0.0, 0.5)  # m from each path's centreline (PDM: +-1 m, wider lanes)
    speed_limit_fraction: float = 1.0  # the highest fraction of the lane limit ever targeted
    limit_margin: float = 0.1  # m/s kept below fraction x limit (the follower's spline may overshoot a little)
    blend_time: float = 2.5  # s: the lateral blend runs over max(blend_min_distance, blend_time x speed)
    blend_min_distance: float = 15.0  # m
    lane_change_time: float = 3.5  # s: the same for a shift of more than `lane_change_shift` (quintic jerk 60 d / T^3)
    lane_change_shift: float = 1.0  # m
    blend_min_remaining: float = 1.0  # m: a remembered blend end closer than this starts a fresh blend
    blend_memory_time: float = 1.0  # s: a remembered blend older than this is not continued...
    blend_memory_lateral: float = 1.0  # m: ...nor one whose end lies farther than this from the line
    use_ego_yaw_rate: bool = True  # the blend starts with the ego's current curvature (EgoState.yaw_rate / speed)
    max_blend_curvature: float = 0.05  # 1/m cap on that initial relative curvature
    max_blend_heading_error: float = 0.5  # rad: beyond this the line is a kinematic bicycle tracking the blend
    tracker_lookahead_time: float = 0.8  # s x speed: the pure-pursuit look-ahead distance ...
    tracker_min_lookahead: float = 4.0  # m ... and at least this
    # --- IDM (Treiber) and its limits
    idm_a_max: float = 1.5  # m/s^2 maximum acceleration
    idm_b: float = 2.5  # m/s^2 comfortable deceleration
    idm_s0: float = 2.0  # m minimum gap to a leader
    idm_s0_stopped_vehicle: float = 6.0  # m gap kept to a stopped vehicle that is not queueing (room to pull out)
    idm_headway: float = 1.0  # s time headway (SUMO's drivers keep about 1 s)
    idm_delta: float = 4.0  # acceleration exponent
    hold_speed: float = 0.3  # m/s: slower than this and within hold_gap of the IDM stop gap -> stop and stay
    hold_gap: float = 1.0  # m
    hold_time: float = 0.5  # s over which the last hold_speed is braked away
    max_decel: float = 4.0  # m/s^2: proposals never brake harder (the emergency brake does)
    jerk_up: float = 4.0  # m/s^3: how fast the acceleration may rise (smooth starts; nuPlan long. jerk 4.13)
    jerk_down: float = 4.0  # m/s^3: how fast it may fall (harder cases are the emergency brake's)
    limit_decel: float = 1.0  # m/s^2 used to slow down before a lower speed limit ahead
    overspeed_decel: float = 2.0  # m/s^2 used when already above the limit
    max_lateral_accel: float = 3.0  # m/s^2: curves cap the target speed at sqrt(a / curvature)
    # --- stop lines and route ends
    stop_margin: float = 1.0  # m the front bumper stops before a stop line, a dead end or the route end
    yellow_decel: float = 3.0  # m/s^2: stop at yellow when the line is farther than v^2 / (2 yellow_decel)
    red_decel: float = 4.5  # m/s^2: stop at red unless closer than v^2 / (2 red_decel) (then it is too late)
    stop_decision_memory: float = 2.0  # s a stop/go decision at a light is kept without being renewed
    route_end_slack: float = 5.0  # m: a path that ends before the route's end (or at most this beyond) stops there
    # --- time and vehicle
    dt: float = 0.1  # s IDM step
    horizon: float = 8.0  # s
    max_steer: float = 0.6  # rad: kinematic bicycle steering limit (curvature <= tan(max_steer) / wheelbase)
    emergency_decel: float = 6.0  # m/s^2
    emergency_time: float = 2.0  # s: an infraction this close in every proposal triggers the emergency brake
    # --- obstacles
    corridor_margin: float = 0.4  # m added to the half widths when deciding an agent is in the ego's way
    entry_lookahead_vru: float = 4.0  # s: a pedestrian/bicycle entering the corridor this soon is an obstacle now
    entry_lookahead_vehicle: float = 1.5  # s: the same for vehicles (cut-ins, crossing traffic)
    cut_in_max_shift: float = 3.5  # m: a path-following agent's lateral drift is capped at this
    track_yaw_rates: bool = True  # forecast off-path agents with a yaw rate estimated from successive scenes
    max_agent_yaw_rate: float = 0.6  # rad/s cap on that estimate
    aligned_angle: float = 0.3  # rad: agents this close to parallel (or antiparallel) to a path within
    aligned_distance: float = 12.0  # m of it are lane-keeping: constant velocity, no turn rate
    # --- scoring (nuPlan constants)
    drivable_check_radius: float = 140.0  # m: scene extraction clips the drivable area to a 150 m square
    collision_horizon: float = 4.0  # s over which collisions and TTC are checked (PDM's proposal horizon)
    collision_step: float = 0.2  # s between collision checks (TTC: every 0.5 s)
    collision_margin: float = 0.2  # m the ego box is grown by on every side for the collision check
    ttc_threshold: float = 0.95  # s
    lane_tolerance: float = 0.2  # m the ego box may reach over its lane's edges and still be within one lane
    ttc_probes: tuple[float, ...] = (0.3, 0.6, 0.9)  # s: constant-velocity projections (the TTC monitor's steps)
    stopped_speed: float = 0.05  # m/s: below this the ego is stopped (no collision or TTC is its fault)
    weight_progress: float = 5.0
    weight_ttc: float = 5.0
    weight_speed_limit: float = 4.0
    weight_comfort: float = 2.0
    overspeed_normaliser: float = 2.23  # m/s
    offset_penalty: float = 0.02  # score per metre of lateral offset: offsets are for avoiding, not for cutting
    min_progress: float = 1.0  # m: below this best progress every proposal gets full progress score
    comfort_lon_accel: tuple[float, float] = (-4.05, 2.40)
    comfort_lat_accel: float = 4.89
    comfort_jerk: float = 8.37
    comfort_lon_jerk: float = 4.13
    comfort_yaw_accel: float = 1.93
    comfort_yaw_rate: float = 0.95
    # --- lane changes
    dead_end_factor: float = 0.9  # score factor of proposals on a dead-end path while another path goes on
    blocked_time: float = 2.0  # s held up (see the next lines) before other lanes are tried
    slow_leader_fraction: float = 0.6  # a leader below this fraction of the limit holds the ego up...
    slow_leader_gap: float = 50.0  # m: ...when it is at most this far ahead (and not queueing for a light)
    blocked_speed: float = 0.5  # m/s: ego and leader count as stopped below this
    discretionary_fraction: float = 0.9  # a leader within slow_leader_gap below this fraction of the limit...
    discretionary_factor: float = 0.97  # ...opens the other lanes at this score factor: a lane change must beat
    # staying by 3 % (MOBIL's threshold, in score)
    blocked_signal_distance: float = 80.0  # m: a red/yellow line this far beyond the leader means a queue
    queue_gap: float = 12.0  # m: another stopped vehicle this close ahead of the leader means a queue
    blocked_blend_distance: float = 12.0  # m: the (shorter) blend of a lane change out of such a block
    lane_change_commit_bonus: float = 0.1  # score bonus of the target lane while committed (no flip-flopping)
    lane_change_commit: float = 4.0  # s other paths stay allowed after a lane-change proposal won
    default_speed_limit: float = 13.89  # m/s when the scene gives none
    default_lane_width: float = 3.2  # m
