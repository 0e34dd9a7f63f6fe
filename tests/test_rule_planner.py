"""Rule planner on synthetic scenes: a straight two-lane road (current lane y = 0, left lane y = 3.2), no SUMO."""
from __future__ import annotations


import numpy as np
import pytest
import shapely

from agent import geometry
from agent.planners.rule import RulePlanner, RulePlannerConfig
from agent.types import PLAN_POSES, AgentState, EgoState, Plan, Pose, RoutePath, Scene, StopLine

from tests.synthetic_scenes import EGO_L, EGO_W, LANE_W, LIMIT, X0, path, scene, vehicle


def speeds(plan: Plan) -> np.ndarray:
    """Mean speed over each 0.5 s interval of a plan (from the origin)."""
    xy = np.vstack([[0.0, 0.0], plan.poses[:, :2]])
    return np.linalg.norm(np.diff(xy, axis=0), axis=1) / 0.5


def front(plan: Plan) -> np.ndarray:
    return plan.poses[:, 0] + 0.5 * EGO_L * np.cos(plan.poses[:, 2])


def overlaps_agent(plan: Plan, a: AgentState) -> bool:
    t = np.arange(1, PLAN_POSES + 1) * 0.5
    ego = geometry.box_corners(plan.poses[:, 0], plan.poses[:, 1], plan.poses[:, 2], EGO_L, EGO_W)
    other = geometry.box_corners(a.x + a.vx * t, a.y + a.vy * t, a.yaw, a.length, a.width)
    return bool(geometry.boxes_overlap(ego, other).any())


def check_plan(plan: Plan) -> None:
    assert plan.poses.shape == (PLAN_POSES, 3)
    assert np.isfinite(plan.poses).all()
    yaw = np.concatenate([[0.0], plan.poses[:, 2]])
    assert np.abs(geometry.wrap_angle(np.diff(yaw))).max() < 0.8  # no jumps (0.8 rad in 0.5 s is a sharp turn)
    for key in ("proposal", "score", "target_speed", "emergency_brake", "n_proposals", "progress", "ttc",
                "speed_limit", "comfort", "no_collision", "drivable_area", "red_light"):
        assert key in plan.meta
    for key in ("score", "target_speed", "progress", "ttc", "speed_limit", "comfort"):
        assert isinstance(plan.meta[key], float)


def test_free_road_accelerates_in_lane_under_limit():
    p = RulePlanner().plan(scene(speed=8.0))
    check_plan(p)
    v = speeds(p)
    assert v[-1] > 12.0 and v[-1] > v[0]
    assert v.max() <= LIMIT + 0.05
    assert np.abs(p.poses[:, 1]).max() < 0.3
    assert not p.meta["emergency_brake"] and p.meta["score"] > 0.9


def test_speed_limit_fraction():
    p = RulePlanner(RulePlannerConfig(speed_limit_fraction=0.9)).plan(scene(speed=8.0))
    assert speeds(p).max() <= 0.9 * LIMIT + 0.05


def test_slows_down_before_a_lower_limit():
    lim = lambda x: np.where(x < 60.0, LIMIT, 8.0)  # noqa: E731
    p = RulePlanner().plan(scene(speed=13.0, limit=lim))
    v = speeds(p)
    x = p.poses[:, 0]
    assert (v[x > 62.0] <= 8.0 + 0.1).all()


def test_stops_behind_stopped_leader():
    lead = vehicle("lead", 30.0, 0.0)
    p = RulePlanner().plan(scene(speed=10.0, agents=[lead]))
    check_plan(p)
    assert not overlaps_agent(p, lead)
    assert front(p).max() < 30.0 - 0.5 * lead.length - 0.5
    assert speeds(p)[-1] < 0.3


def test_stops_before_red_line():
    p = RulePlanner().plan(scene(speed=10.0, stops=[(40.0, "red")]))
    check_plan(p)
    assert front(p).max() < 40.0
    assert speeds(p)[-1] < 0.3


def test_green_passes():
    p = RulePlanner().plan(scene(speed=10.0, stops=[(40.0, "green")]))
    assert front(p).max() > 60.0


def test_yellow_close_passes_far_stops():
    close = RulePlanner().plan(scene(speed=13.0, stops=[(10.0, "yellow")]))
    assert front(close).max() > 40.0
    far = RulePlanner().plan(scene(speed=10.0, stops=[(50.0, "yellow")]))
    assert front(far).max() < 50.0


def test_stays_stopped_at_red_and_starts_on_green():
    planner = RulePlanner()
    x_line = 0.5 * EGO_L + 1.0  # the ego waits 1 m before the line
    p = planner.plan(scene(speed=0.0, stops=[(x_line, "red")], t=0.0))
    assert front(p).max() < x_line
    assert np.abs(p.poses[:, 0]).max() < 0.3
    g = planner.plan(scene(speed=0.0, stops=[(x_line, "green")], t=0.1))
    v = speeds(g)
    assert v[-1] > 5.0
    assert v[0] < 1.0  # a smooth start
    assert g.meta["comfort"] == 1.0


def test_yields_to_crossing_pedestrian():
    ped = vehicle("ped", 30.0, -4.0, vx=0.0, vy=1.4, yaw=np.pi / 2, length=0.5, width=0.5, category="pedestrian")
    p = RulePlanner().plan(scene(speed=10.0, agents=[ped], left=False))
    check_plan(p)
    assert not overlaps_agent(p, ped)
    t = np.arange(1, PLAN_POSES + 1) * 0.5
    ped_y = ped.y + ped.vy * t
    in_lane = np.abs(ped_y) < 0.5 * LANE_W + 0.5
    assert (front(p)[in_lane] < ped.x - 0.25).all()


def test_dead_end_changes_to_left_lane():
    p = RulePlanner().plan(scene(speed=10.0, dead_end=True))
    check_plan(p)
    assert abs(p.poses[-1, 1] - LANE_W) < 0.3
    assert abs(p.poses[-4:, 1] - LANE_W).max() < 0.6
    assert p.meta["lane_change"] and not p.meta["emergency_brake"]


def test_no_lane_change_into_car_alongside():
    car = vehicle("left", 0.0, LANE_W, vx=10.0)
    p = RulePlanner().plan(scene(speed=10.0, dead_end=True, agents=[car]))
    check_plan(p)
    assert not overlaps_agent(p, car)
    assert p.poses[:4, 1].max() < 1.0  # still in its lane for the first 2 s


def test_no_lane_change_without_need():
    near_limit = vehicle("lead", 25.0, 0.0, vx=13.0)
    p = RulePlanner().plan(scene(speed=13.0, agents=[near_limit]))
    assert np.abs(p.poses[:, 1]).max() < 0.6
    assert not overlaps_agent(p, near_limit)


def test_passes_a_slow_leader_in_a_free_lane():
    slow = vehicle("slow", 25.0, 0.0, vx=5.0)
    p = RulePlanner().plan(scene(speed=10.0, agents=[slow]))
    assert p.meta["lane_change"] and abs(p.poses[-1, 1] - LANE_W) < 0.3
    assert not overlaps_agent(p, slow)
    stay = RulePlanner().plan(scene(speed=10.0, agents=[slow], left=False))
    assert np.abs(stay.poses[:, 1]).max() < 0.6 and not overlaps_agent(stay, slow)


def test_emergency_brake_on_cut_in():
    cut = vehicle("cut", 6.5, 1.4, vx=3.0, vy=-1.0)
    p = RulePlanner().plan(scene(speed=12.0, agents=[cut], left=False))
    check_plan(p)
    assert p.meta["emergency_brake"]
    v = speeds(p)
    assert v[0] < 12.0 - 1.0 and v[-1] == pytest.approx(0.0, abs=1e-6)


def test_rear_vehicle_faster_is_ignored():
    rear = vehicle("rear", -9.0, 0.0, vx=15.0)
    p = RulePlanner().plan(scene(speed=10.0, agents=[rear], left=False))
    assert not p.meta["emergency_brake"]


def test_agents_on_a_path_not_in_use():
    """Adjacent paths are scored only when a lane change is allowed; their agents must not confuse the others."""
    s = scene(speed=10.0, agents=[vehicle(f"r{i}", 10.0 * i - 20.0, -LANE_W, vx=9.0) for i in range(6)]
              + [vehicle("lead", 40.0, 0.0, vx=13.0)])  # not slow: no reason to look at other lanes
    right = path(-LANE_W, 300.0, -1)
    s = Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "paths": s.paths + (right,)})
    p = RulePlanner().plan(s)
    check_plan(p)
    assert p.meta["n_proposals"] == 15 and np.abs(p.poses[:, 1]).max() < 0.3


def test_no_paths_fallback():
    s = scene(speed=5.0)
    s = Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "paths": ()})
    p = RulePlanner().plan(s)
    check_plan(p)
    assert p.poses[-1, 0] > 30.0


def _busy_scene(n_agents=30, seed=0):
    """Three lanes (the current one dead-ends at 120 m), 30 road users around the ego, a green light at 90 m."""
    rng = np.random.default_rng(seed)
    agents = []
    slots = [(lane, x) for lane in (-1, 0, 1) for x in np.arange(-45.0, 130.0, 14.0) if not (lane == 0 and abs(x) < 8)]
    for i, k in enumerate(rng.choice(len(slots), size=n_agents - 4, replace=False)):
        lane, x = slots[k]
        agents.append(vehicle(f"v{i}", float(x + rng.uniform(-2, 2)), float(lane * LANE_W + rng.normal(0, 0.15)),
                              vx=float(rng.uniform(6, 13)), vy=float(rng.normal(0, 0.1))))
    for i in range(4):  # pedestrians on the sidewalks
        agents.append(vehicle(f"p{i}", float(rng.uniform(0, 80)), float(rng.choice([-6.0, 7.5])), vx=1.3,
                              yaw=0.0, length=0.5, width=0.5, category="pedestrian"))
    s = scene(speed=10.0, agents=agents, dead_end=True, stops=[(90.0, "green")])
    right = path(-LANE_W, 300.0, -1)
    area = shapely.box(X0, -1.5 * LANE_W, 300.0, 1.5 * LANE_W)
    return Scene(**{**{f: getattr(s, f) for f in s.__dataclass_fields__}, "paths": s.paths + (right,),
                    "drivable_area": area})


def test_busy_scene_uses_every_path():
    p = RulePlanner().plan(_busy_scene())
    check_plan(p)
    assert p.meta["n_proposals"] == 45


# ---------------------------------------------------------------- closed loop on the synthetic road (world frame)
class World:
    """A straight road along world +x: lanes at the given y, the ego moved along each plan, agents at constant
    velocity. Builds the ego-frame Scene like the scene extraction would (paths[0] = the lane the ego is in)."""

    def __init__(self, lanes=(0.0, LANE_W), ends=None, dead_ends=(), stops=(), agents=()):
        self.lanes = lanes
        self.ends = ends or {}
        self.dead_ends = set(dead_ends)
        self.stops = stops  # (x, state(t) -> str)
        self.agents = list(agents)  # world-frame AgentStates at t = 0 (constant velocity)

    def scene(self, pose, speed, accel, t, yaw_rate=0.0) -> Scene:
        origin = (pose[0], pose[1], pose[2])
        order = sorted(range(len(self.lanes)), key=lambda i: abs(self.lanes[i] - pose[1]))
        cur = order[0]
        paths = []
        for i in [cur] + [i for i in order[1:] if abs(self.lanes[i] - self.lanes[cur]) < 1.5 * LANE_W]:
            xs = np.arange(X0, self.ends.get(i, 400.0) + 1e-9, 2.0)
            pts = geometry.to_frame(np.stack([xs, np.full(len(xs), self.lanes[i])], axis=1), origin)
            stops = tuple(StopLine(s=x - X0, tls_id="tl", link_index=i, state=st(t)) for x, st in self.stops)
            paths.append(RoutePath(points=pts, s=xs - X0, speed_limit=np.full(len(xs), LIMIT),
                                   width=np.full(len(xs), LANE_W), lane_ids=(f"l{i}",),
                                   lane_offset=int(np.sign(self.lanes[i] - self.lanes[cur])),
                                   dead_end=i in self.dead_ends, stop_lines=stops))
        agents = []
        c, s = np.cos(-pose[2]), np.sin(-pose[2])
        for a in self.agents:
            xy = geometry.to_frame(np.array([[a.x + a.vx * t, a.y + a.vy * t]]), origin)[0]
            agents.append(AgentState(a.id, a.category, a.sumo_class, float(xy[0]), float(xy[1]),
                                     float(geometry.wrap_angle(a.yaw - pose[2])), a.vx * c - a.vy * s,
                                     a.vx * s + a.vy * c, 0.0, a.length, a.width))
        lo, hi = min(self.lanes) - 0.5 * LANE_W, max(self.lanes) + 0.5 * LANE_W
        road = shapely.Polygon(geometry.to_frame(np.array([[X0, lo], [500, lo], [500, hi], [X0, hi]]), origin))
        ego = EgoState(speed=speed, accel=accel, yaw_rate=yaw_rate, length=EGO_L, width=EGO_W, history=())
        return Scene(time=t, ego_world=Pose(*origin), ego=ego, agents=tuple(agents), traffic_light=None,
                     speed_limit=LIMIT, lane_centerline=paths[0].points, lane_boundaries=(), paths=tuple(paths),
                     drivable_area=road, route_remaining=1000.0)

    def run(self, pose, speed, seconds, planner=None, dt=0.1, replan=0.5):
        """Closed loop like the episode: plan every `replan` s, follow the plan in between with a cubic spline in
        time that starts at the current velocity; log (t, x, y, yaw, speed, accel, emergency brake) every dt."""
        from scipy.interpolate import CubicSpline

        planner = planner or RulePlanner()
        pose = np.array(pose, dtype=float)
        accel, yaw_rate, log = 0.0, 0.0, []
        per = int(round(replan / dt))
        for k in range(int(round(seconds / dt))):
            t = k * dt
            if k % per == 0:
                plan = planner.plan(self.scene(pose, speed, accel, t, yaw_rate))
                origin = tuple(pose)
                tt = np.concatenate([[0.0], np.arange(1, PLAN_POSES + 1) * 0.5])
                xy = np.vstack([[0.0, 0.0], plan.poses[:, :2]])
                sp = CubicSpline(tt, xy, axis=0, bc_type=((1, np.array([speed, 0.0])), "natural"))
            tau = (k % per + 1) * dt
            p1, d1 = sp(tau), sp(tau, 1)
            new_speed = float(np.hypot(*d1))
            heading = np.arctan2(d1[1], d1[0]) if new_speed > 0.05 else pose[2] - origin[2]
            new = geometry.poses_from_frame(np.array([p1[0], p1[1], heading]), origin)
            forward = (new[0] - pose[0]) * np.cos(pose[2]) + (new[1] - pose[1]) * np.sin(pose[2])
            if np.linalg.norm(plan.poses[-1, :2]) < 0.05 or forward <= 0.0 or new_speed < 1e-3:
                new, new_speed = pose, 0.0  # hold (standstill plan, or a spline overshooting a stop)
            accel = (new_speed - speed) / dt
            yaw_rate = float(geometry.wrap_angle(new[2] - pose[2])) / dt
            pose, speed = new, new_speed
            log.append((t + dt, pose[0], pose[1], pose[2], speed, accel, plan.meta["emergency_brake"]))
        return np.array(log, dtype=float)


def test_closed_loop_red_wait_then_green():
    world = World(lanes=(0.0,), stops=[(40.0, lambda t: "red" if t < 10.0 else "green")])
    log = world.run((0.0, 0.0, 0.0), 10.0, 18.0)
    t, x, v, a = log[:, 0], log[:, 1], log[:, 4], log[:, 5]
    red = t < 10.0
    assert (x[red] + 0.5 * EGO_L < 40.0).all()  # never over the line while red
    stopped = np.nonzero(red & (v < 0.05))[0]
    assert len(stopped) and t[stopped[0]] < 9.0
    waiting = red & (t >= t[stopped[0]])
    assert np.ptp(x[waiting]) < 0.05 and v[waiting].max() < 0.05  # no creeping
    assert x[-1] > 50.0 and v[-1] > 5.0  # started again on green
    assert np.abs(a).max() < 4.5 and not log[:, 6].any()
    assert np.abs(np.diff(a[t > 10.0])).max() / 0.1 < 8.0  # smooth start


def test_closed_loop_dead_end_lane_change():
    world = World(ends={0: 120.0}, dead_ends=[0])
    log = world.run((0.0, 0.0, 0.0), 10.0, 10.0)
    x, y = log[:, 1], log[:, 2]
    assert abs(y[-1] - LANE_W) < 0.2
    assert (y[x > 100.0] > LANE_W - 0.3).all()  # changed well before the dead end
    assert (np.diff(y) > -0.02).all()  # no back and forth
    assert not log[:, 6].any()


def test_closed_loop_follows_slower_leader():
    lead = vehicle("lead", 30.0, 0.0, vx=6.0)
    world = World(lanes=(0.0,), agents=[lead])
    log = world.run((0.0, 0.0, 0.0), 12.0, 15.0)
    t, x, v = log[:, 0], log[:, 1], log[:, 4]
    gap = lead.x + lead.vx * t - 0.5 * lead.length - (x + 0.5 * EGO_L)
    assert gap.min() > 2.0
    assert abs(v[-1] - 6.0) < 0.5


def test_closed_loop_overtakes_parked_car():
    parked = vehicle("parked", 30.0, 0.0)
    log = World(agents=[parked]).run((0.0, 0.0, 0.0), 10.0, 22.0)
    t, x, y, yaw = log[:, 0], log[:, 1], log[:, 2], log[:, 3]
    ego = geometry.box_corners(x, y, yaw, EGO_L, EGO_W)
    assert not geometry.boxes_overlap(ego, geometry.box_corners(30.0, 0.0, 0.0, parked.length, parked.width)).any()
    assert (y[t < 2.5] < 0.1).all()  # held up for blocked_time before pulling out
    assert x[-1] > 40.0 and abs(y[-1] - LANE_W) < 0.2
    assert (y < 0.5 * LANE_W + LANE_W - 0.5 * EGO_W + 0.1).all() and not log[:, 6].any()


def test_queue_at_red_light_is_not_blocked():
    queue = [vehicle("q1", 12.0, 0.0), vehicle("q2", 19.0, 0.0)]
    planner = RulePlanner()
    for k in range(25):  # 12 s stopped behind the queue
        p = planner.plan(scene(speed=0.0, agents=queue, t=0.5 * k))
    assert not p.meta["lane_change"] and np.abs(p.poses[:, 1]).max() < 0.3


# ---------------------------------------------------------------- curves, kinematics and robustness
def _turn_scene(speed=8.0, sharp=False, radius=12.0) -> tuple[Scene, np.ndarray]:
    """Straight 30 m, a right turn (an arc, or a 90 degree kink), then straight; drivable = the lane's surface."""
    pts = [np.stack([np.arange(-50.0, 30.01, 1.0), np.zeros(81)], 1)]
    if sharp:
        pts.append(np.stack([np.full(60, 30.0), -np.arange(1, 61.0)], 1))
    else:
        th = np.linspace(0, np.pi / 2, 40)[1:]
        pts.append(np.stack([30 + radius * np.sin(th), -radius + radius * np.cos(th)], 1))
        pts.append(np.stack([np.full(60, 30 + radius), -radius - np.arange(1, 61.0)], 1))
    line = np.vstack(pts)
    n = len(line)
    rp = RoutePath(points=line, s=geometry.arc_length(line), speed_limit=np.full(n, LIMIT), width=np.full(n, LANE_W),
                   lane_ids=("turn",), lane_offset=0, dead_end=False, stop_lines=())
    area = shapely.LineString(line).buffer(0.5 * LANE_W + (2.5 if sharp else 0.0))
    ego = EgoState(speed=speed, accel=0.0, yaw_rate=0.0, length=EGO_L, width=EGO_W, history=())
    return Scene(time=0.0, ego_world=Pose(0, 0, 0), ego=ego, agents=(), traffic_light=None, speed_limit=LIMIT,
                 lane_centerline=line, lane_boundaries=(), paths=(rp,), drivable_area=area,
                 route_remaining=1000.0), line


def test_turn_follows_the_lane_at_a_comfortable_speed():
    s, line = _turn_scene()
    p = RulePlanner().plan(s)
    check_plan(p)
    assert shapely.distance(shapely.LineString(line), shapely.points(p.poses[:, :2])).max() < 0.3
    v = speeds(p)
    yaw = np.unwrap(np.concatenate([[0.0], p.poses[:, 2]]))
    assert np.abs(v * np.diff(yaw) / 0.5).max() < 3.5  # lateral acceleration (max_lateral_accel 3)
    assert p.poses[-1, 1] < -15.0  # made the turn


def test_sharp_corner_is_driven_within_the_bicycle_limit():
    from agent.planners.kinematics import max_curvature
    s, _ = _turn_scene(sharp=True)
    p = RulePlanner().plan(s)
    check_plan(p)
    xy = np.vstack([[0.0, 0.0], p.poses[:, :2]])
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    yaw = np.unwrap(np.concatenate([[0.0], p.poses[:, 2]]))
    moving = step > 0.5
    curvature = np.abs(np.diff(yaw))[moving] / step[moving]
    assert curvature.max() <= 1.1 * max_curvature(geometry.wheelbase(EGO_L), RulePlannerConfig().max_steer)


def test_quintic_blend_boundary_conditions():
    from agent.planners.kinematics import quintic_offset
    u = np.array([0.0, 1e-4, 25.0 - 1e-4, 25.0, 40.0])
    d, dd = quintic_offset(u, 25.0, -3.2, 0.1, 0.0, 0.01, derivative=True)
    assert d[0] == pytest.approx(-3.2) and dd[0] == pytest.approx(0.1)
    assert d[3] == pytest.approx(0.0, abs=1e-9) and d[4] == 0.0 and dd[4] == 0.0
    assert (d[2] - d[1]) > 0  # monotone transition in between


def test_speed_profile_brakes_before_a_lower_cap():
    from agent.planners.kinematics import speed_profile
    cap = np.where(np.arange(100) < 60, 14.0, 8.0)
    v = speed_profile(cap, 1.0, 1.0)
    assert v[60:].max() <= 8.0 and v[0] == pytest.approx(np.sqrt(64 + 2.0 * 60))
    assert np.all(np.diff(v[:60]) <= 1e-9)
    assert v[59] == pytest.approx(np.sqrt(64 + 2.0), rel=1e-6)


try:
    from hypothesis import given, settings, strategies as st
except ImportError:  # pragma: no cover
    given = None

if given is not None:
    @settings(max_examples=25, deadline=None)
    @given(speed=st.floats(0.0, 16.0), n=st.integers(0, 8), seed=st.integers(0, 10_000),
           dead_end=st.booleans(), state=st.sampled_from(["red", "yellow", "green"]))
    def test_random_scenes_give_valid_plans(speed, n, seed, dead_end, state):
        rng = np.random.default_rng(seed)
        agents = [vehicle(f"a{i}", float(rng.uniform(-30, 80)), float(rng.uniform(-2, 5)), vx=float(rng.uniform(-3, 14)),
                          vy=float(rng.normal(0, 1)), category=str(rng.choice(["vehicle", "pedestrian", "bicycle"])))
                  for i in range(n)]
        p = RulePlanner().plan(scene(speed=speed, agents=agents, dead_end=dead_end,
                                     stops=[(float(rng.uniform(5, 80)), state)]))
        check_plan(p)
        v = speeds(p)
        assert v.max() <= max(speed, LIMIT) + 0.05


def test_leaving_a_turn_with_a_large_heading_error_stays_on_the_road():
    """The path already starts on the outgoing lane while the ego is still turned 0.8 rad away from it."""
    h = -0.8
    ts = np.arange(-20.0, 150.0, 1.0)
    line = np.stack([ts * np.cos(h) + 0.6, ts * np.sin(h)], 1)
    n = len(line)
    rp = RoutePath(points=line, s=ts - ts[0], speed_limit=np.full(n, LIMIT), width=np.full(n, LANE_W),
                   lane_ids=("out",), lane_offset=0, dead_end=False, stop_lines=())
    area = shapely.union(shapely.LineString(line).buffer(0.5 * LANE_W, cap_style="flat"), shapely.Point(0, 0).buffer(7.0))
    ego = EgoState(speed=4.0, accel=0.0, yaw_rate=-0.6, length=EGO_L, width=EGO_W, history=())
    s = Scene(time=0.0, ego_world=Pose(0, 0, 0), ego=ego, agents=(), traffic_light=None, speed_limit=LIMIT,
              lane_centerline=line, lane_boundaries=(), paths=(rp,), drivable_area=area, route_remaining=1000.0)
    p = RulePlanner().plan(s)
    check_plan(p)
    corners = geometry.box_corners(p.poses[:, 0], p.poses[:, 1], p.poses[:, 2], EGO_L, EGO_W)
    assert not geometry.is_offroad(corners, area).any()
    assert abs(p.poses[0, 2]) < 0.6  # starts from the ego's heading
    assert shapely.distance(shapely.LineString(line), shapely.points(p.poses[-6:, :2])).max() < 0.3
