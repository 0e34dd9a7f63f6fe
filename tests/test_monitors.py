"""Closed-loop monitors on a hand-built road and hand-made StepFrames (no SUMO).

The road: edge E eastbound with two 3.2 m lanes (E_0 centred at y=-1.6, E_1 at y=+1.6), edge W westbound with one
lane at y=4.8, all from x=0 to x=300; the drivable area is y in [-3.2, 6.4]. The ego is 4.8 m x 1.8 m.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from agent import geometry
from agent.monitors import (CollisionMonitor, ComfortMonitor, Monitor, OffRoadMonitor, ProgressMonitor,
                            SpeedingMonitor, TrafficLightMonitor, TTCMonitor, WrongWayMonitor, default_monitors,
                            summarize, update_all)
from agent.roadmap import Lane, RoadMap
from agent.types import Neighbors, Pose, StepFrame, StopLineCrossingCandidate

EGO_L, EGO_W = 4.8, 1.8
DT = 0.1
LIMIT = 13.89


def _lane(lane_id, edge, index, y, x0, x1, width=3.2):
    return Lane(lane_id, edge, index, np.array([[x0, y], [x1, y]], float), width, LIMIT, False, True, ())


@pytest.fixture(scope="module")
def roadmap() -> RoadMap:
    lanes = {ln.id: ln for ln in (_lane("E_0", "E", 0, -1.6, 0, 300), _lane("E_1", "E", 1, 1.6, 0, 300),
                                  _lane("W_0", "W", 0, 4.8, 300, 0))}
    return RoadMap(lanes, [], {})


def car(oid, x, y, yaw=0.0, speed=0.0, category="vehicle", length=4.8, width=1.8):
    return (oid, category, x, y, yaw, speed, length, width)


def neighbors(rows) -> Neighbors:
    if not rows:
        return Neighbors.empty()
    ids, cats, *cols = zip(*rows)
    return Neighbors(tuple(ids), tuple(cats), *(np.array(c, float) for c in cols))


def frame(t, x, y, yaw=0.0, v=10.0, *, others=(), stop_lines=(), limit=LIMIT, sumo=(), progress=0.0,
          prev=None, dt=DT) -> StepFrame:
    """A frame with the ego box centre at (x, y, yaw); `prev` is the previous centre (default: v * dt behind)."""
    front = geometry.center_to_front_bumper(x, y, yaw, EGO_L)
    if prev is None:
        prev = (x - v * dt * math.cos(yaw), y - v * dt * math.sin(yaw), yaw)
    front_prev = geometry.center_to_front_bumper(prev[0], prev[1], prev[2], EGO_L)
    return StepFrame(time=t, dt=dt, ego=Pose(x, y, yaw), ego_length=EGO_L, ego_width=EGO_W, ego_speed=v,
                     ego_front_prev=front_prev, ego_front=front, speed_limit=limit, route_progress=progress,
                     neighbors=neighbors(list(others)), stop_lines=tuple(stop_lines), sumo_collisions=tuple(sumo))


def run(monitor, frames):
    events = []
    for f in frames:
        events.extend(monitor.update(f))
    return events


def straight(n, x0, y0, v, others=lambda k, t: (), yaw=0.0, **kw):
    """n frames of the ego at constant speed v along yaw from (x0, y0); others(k, t) gives the neighbour rows."""
    out = []
    for k in range(n):
        t = k * DT
        x, y = x0 + v * t * math.cos(yaw), y0 + v * t * math.sin(yaw)
        out.append(frame(t, x, y, yaw, v, others=others(k, t), **kw))
    return out


def of_kind(events, kind):
    return [e for e in events if e.kind == kind]


# ---------------------------------------------------------------- collisions
def test_rear_end_into_slower_leader_is_active_front_at_fault(roadmap):
    # leader 3 m ahead (bumper to bumper) at 5 m/s, ego at 10 m/s: contact after 0.6 s, stays in contact
    frames = straight(20, 50.0, -1.6, 10.0, lambda k, t: [car("lead", 50 + 4.8 + 3 + 5 * t, -1.6, speed=5.0)])
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert len(ev) == 1
    d = ev[0].details
    assert d["collision_type"] == "active_front" and d["at_fault"] is True
    assert d["other_id"] == "lead" and d["ego_speed"] == 10.0 and d["other_speed"] == 5.0
    assert d["sumo_reported"] is False
    s = m.summary()
    assert s["collisions"] == 1 and s["at_fault_collisions"] == 1 and s["at_fault_collisions_vru"] == 0


def test_being_rear_ended_is_not_at_fault(roadmap):
    frames = straight(20, 50.0, -1.6, 5.0, lambda k, t: [car("follower", 50 - 4.8 - 2 + 10 * t, -1.6, speed=10.0)])
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert [e.details["collision_type"] for e in ev] == ["active_rear"]
    assert ev[0].details["at_fault"] is False
    assert m.summary()["at_fault_collisions"] == 0 and m.summary()["collisions"] == 1


def test_stopped_ego_hit_is_not_at_fault(roadmap):
    frames = [frame(k * DT, 50.0, -1.6, v=0.0, others=[car("c", 50 - 6.0 + 8 * k * DT, -1.6, speed=8.0)])
              for k in range(10)]
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert [(e.details["collision_type"], e.details["at_fault"]) for e in ev] == [("stopped_ego", False)]


def test_side_swipe_while_straddling_lanes_is_at_fault_and_sumo_missed_it(roadmap):
    # the ego drifts left across the lane line into a car alongside in E_1 (shorter than the ego: neither bumper
    # reaches it); SUMO reports nothing
    def frames():
        out = []
        for k in range(20):
            t = k * DT
            y = -0.2 + 0.05 * k
            out.append(frame(t, 50 + 10 * t, y, 0.0, 10.0, others=[car("side", 50 + 10 * t, 1.9, speed=10.0,
                                                                           length=4.0)]))
        return out

    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames()), "collision")
    assert len(ev) == 1
    d = ev[0].details
    assert d["collision_type"] == "active_lateral" and d["at_fault"] is True and d["sumo_reported"] is False
    assert m.summary()["sumo_only_collisions"] == 0


def test_lateral_contact_within_own_lane_is_not_at_fault(roadmap):
    # the ego keeps the centre of E_0; the other car drifts in from E_1
    frames = straight(20, 50.0, -1.6, 10.0,
                      lambda k, t: [car("drifter", 50 + 10 * t, 0.5 - 0.05 * k, speed=10.0, length=4.0)])
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert [(e.details["collision_type"], e.details["at_fault"]) for e in ev] == [("active_lateral", False)]


def test_pedestrian_contact_counts_as_vru(roadmap):
    # a pedestrian crossing in front of the ego at 1.3 m/s, met by the front bumper (an active front collision)
    frames = straight(20, 50.0, -1.6, 8.0, lambda k, t: [car("ped", 50 + 8.0, -2.0 + 1.3 * t, yaw=math.pi / 2,
                                                              speed=1.3, category="pedestrian", length=0.5,
                                                              width=0.5)])
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert len(ev) == 1
    assert ev[0].details["category"] == "pedestrian" and ev[0].details["collision_type"] == "active_front"
    s = m.summary()
    assert s["at_fault_collisions"] == 1 and s["at_fault_collisions_vru"] == 1


def test_standing_pedestrian_is_stopped_other_at_fault(roadmap):
    frames = straight(10, 50.0, -1.6, 8.0, lambda k, t: [car("ped", 56.0, -1.0, speed=0.0, category="pedestrian",
                                                              length=0.5, width=0.5)])
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert [(e.details["collision_type"], e.details["at_fault"]) for e in ev] == [("stopped_other", True)]
    assert m.summary()["at_fault_collisions_vru"] == 1


def test_no_contact_at_half_metre_gap(roadmap):
    frames = straight(30, 50.0, -1.6, 10.0, lambda k, t: [
        car("lead", 50 + 10 * t + 4.8 + 0.5, -1.6, speed=10.0),  # 0.5 m ahead, same speed
        car("beside", 50 + 10 * t, -1.6 + 1.8 + 0.5, speed=10.0),  # 0.5 m to the left
        car("ped", 50 + 10 * t - 3.0, -1.6 - 0.9 - 0.5 - 0.25, speed=10.0, category="pedestrian", length=0.5,
            width=0.5)])
    m = CollisionMonitor(roadmap)
    assert run(m, frames) == []
    assert m.summary()["collisions"] == 0


def test_contact_rearms_after_separation(roadmap):
    frames = []
    for k, gap in enumerate([1.0, -0.2, -0.3, 0.5, 1.0, -0.1, 1.0]):
        frames.append(frame(k * DT, 50.0, -1.6, 0.0, 10.0, others=[car("lead", 50 + 4.8 + gap, -1.6, speed=5.0)]))
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert [e.time for e in ev] == pytest.approx([0.1, 0.5])


def test_sumo_reported_and_sumo_only_pairs(roadmap):
    # SUMO lists the pair during our contact -> sumo_reported / confirmed
    frames = [frame(k * DT, 50.0, -1.6, 0.0, 10.0, others=[car("lead", 50 + 4.6, -1.6, speed=5.0)],
                    sumo=[("ego", "lead")]) for k in range(3)]
    m = CollisionMonitor(roadmap)
    ev = of_kind(run(m, frames), "collision")
    assert len(ev) == 1 and ev[0].details["sumo_reported"] is True
    assert m.summary()["sumo_confirmed_collisions"] == 1 and m.summary()["sumo_only_collisions"] == 0
    # SUMO lists a pair (either order) our box test does not see: counted once per spell, not a collision
    m = CollisionMonitor(roadmap)
    frames = [frame(k * DT, 50.0, -1.6, 0.0, 10.0, others=[car("lead", 50 + 4.8 + 1.0, -1.6, speed=5.0)],
                    sumo=[("lead", "ego"), ("bg1", "bg2")]) for k in range(3)]
    ev = run(m, frames)
    s = m.summary()
    assert s["collisions"] == 0 and s["sumo_only_collisions"] == 1
    assert [e.kind for e in ev] == ["sumo_only_collision"]


# ---------------------------------------------------------------- traffic lights
STOP = ((100.0, 0.0), (100.0, -3.2))  # across E_0 at x = 100


def _approach(state, stop_front_at=None):
    """The ego approaches the stop line at 10 m/s; optionally it stops with its front bumper at `stop_front_at`."""
    frames, x_c = [], 90.0
    line = StopLineCrossingCandidate(STOP[0], STOP[1], "tls1", 3, state)
    for k in range(25):
        nxt = x_c + 1.0
        if stop_front_at is not None:
            nxt = min(nxt, stop_front_at - EGO_L / 2)
        v = (nxt - x_c) / DT
        frames.append(frame(k * DT, nxt, -1.6, 0.0, v, stop_lines=[line], prev=(x_c, -1.6, 0.0)))
        x_c = nxt
    return frames


def test_red_light_run_is_counted_once():
    m = TrafficLightMonitor()
    ev = run(m, _approach("red"))
    assert [e.kind for e in ev] == ["red_light"]
    assert m.summary() == {"red_light_crossings": 1, "yellow_light_crossings": 0}


def test_green_pass_and_stopping_before_the_line_are_fine():
    for frames in (_approach("green"), _approach("red", stop_front_at=99.8), _approach("off")):
        m = TrafficLightMonitor()
        assert run(m, frames) == []
        assert m.summary()["red_light_crossings"] == 0


def test_yellow_is_counted_apart():
    m = TrafficLightMonitor()
    ev = run(m, _approach("yellow"))
    assert [e.kind for e in ev] == ["yellow_light"]
    assert m.summary() == {"red_light_crossings": 0, "yellow_light_crossings": 1}


def test_stopping_on_the_line_then_going_counts_once():
    line = StopLineCrossingCandidate(STOP[0], STOP[1], "tls1", 3, "red")
    fronts = [98.0, 99.0, 100.0, 100.0, 100.0, 101.0, 102.0]
    frames = []
    for k in range(1, len(fronts)):
        c_prev, c_now = fronts[k - 1] - EGO_L / 2, fronts[k] - EGO_L / 2
        frames.append(frame(k * DT, c_now, -1.6, 0.0, (c_now - c_prev) / DT, stop_lines=[line],
                            prev=(c_prev, -1.6, 0.0)))
    m = TrafficLightMonitor()
    ev = run(m, frames)
    assert len(ev) == 1 and ev[0].time == pytest.approx(5 * DT)


# ---------------------------------------------------------------- speeding
def test_speeding_is_measured():
    frames = straight(10, 0.0, -1.6, 15.0) + [frame(1.0 + k * DT, 20.0, -1.6, v=10.0) for k in range(10)]
    m = SpeedingMonitor()
    ev = run(m, frames)
    assert [e.kind for e in ev] == ["speeding"]
    s = m.summary()
    assert s["speeding_seconds"] == pytest.approx(1.0)
    assert s["max_overspeed"] == pytest.approx(15.0 - LIMIT)
    # mean overspeed over the 2 s episode = 1.11 * 1 s / 2 s
    assert s["speed_limit_compliance"] == pytest.approx(1 - (15.0 - LIMIT) / 2 / 2.23)


def test_driving_at_the_limit_or_without_a_limit_is_not_speeding():
    frames = straight(20, 0.0, -1.6, LIMIT) + straight(10, 50.0, -1.6, 30.0, limit=float("nan"))
    m = SpeedingMonitor()
    assert run(m, frames) == []
    assert m.summary() == {"speeding_seconds": 0.0, "max_overspeed": 0.0, "speed_limit_compliance": 1.0}


def test_speeding_compliance_clips_at_zero_and_spells_give_events():
    frames = (straight(5, 0.0, -1.6, 25.0) + straight(5, 20.0, -1.6, 5.0) + straight(5, 30.0, -1.6, 25.0))
    m = SpeedingMonitor()
    assert [e.kind for e in run(m, frames)] == ["speeding", "speeding"]
    assert m.summary()["speed_limit_compliance"] == 0.0


# ---------------------------------------------------------------- off-road
def test_offroad_by_one_metre(roadmap):
    y = -3.2 - 1.0 + EGO_W / 2  # lowest corners 1 m below the road edge
    m = OffRoadMonitor(roadmap)
    ev = run(m, straight(10, 50.0, y, 10.0))
    assert [e.kind for e in ev] == ["offroad"]
    s = m.summary()
    assert s["drivable_area_compliant"] is False
    assert s["offroad_seconds"] == pytest.approx(1.0)
    assert s["max_offroad_distance"] == pytest.approx(1.0)


def test_within_offroad_tolerance(roadmap):
    y = -3.2 - 0.2 + EGO_W / 2  # 0.2 m out: inside the 0.3 m tolerance
    m = OffRoadMonitor(roadmap)
    assert run(m, straight(10, 50.0, y, 10.0) + straight(10, 60.0, -1.6, 10.0)) == []
    s = m.summary()
    assert s["drivable_area_compliant"] is True and s["offroad_seconds"] == 0.0
    assert s["max_offroad_distance"] == pytest.approx(0.2)


# ---------------------------------------------------------------- wrong way
def test_wrong_way(roadmap):
    m = WrongWayMonitor(roadmap)
    ev = run(m, straight(20, 50.0, 4.8, 10.0, yaw=0.0))  # eastbound on the westbound lane
    assert [e.kind for e in ev] == ["wrong_way"]
    s = m.summary()
    assert s["wrong_way_max_1s"] == pytest.approx(10.0)
    assert s["driving_direction_compliance"] == 0.0


def test_short_wrong_way_spell_halves_the_score(roadmap):
    m = WrongWayMonitor(roadmap)
    run(m, straight(4, 50.0, 4.8, 10.0, yaw=0.0) + straight(10, 53.0, 1.6, 10.0))  # 3 m against, then back
    s = m.summary()
    assert s["wrong_way_max_1s"] == pytest.approx(3.0)
    assert s["driving_direction_compliance"] == 0.5


def test_right_way(roadmap):
    m = WrongWayMonitor(roadmap)
    frames = straight(20, 200.0, 4.8, 10.0, yaw=math.pi) + straight(20, 50.0, 1.6, 10.0, yaw=0.05)
    assert run(m, frames) == []
    assert m.summary()["wrong_way_max_1s"] == 0.0 and m.summary()["driving_direction_compliance"] == 1.0


# ---------------------------------------------------------------- progress
def test_progress():
    m = ProgressMonitor()
    run(m, [frame(k * DT, 10.0 * k * DT, -1.6, v=10.0 if k < 10 else 0.0, progress=k * 1.0) for k in range(20)])
    s = m.summary()
    assert s["route_progress"] == 19.0 and s["mean_speed"] == pytest.approx(5.0)
    assert s["duration"] == pytest.approx(2.0)


# ---------------------------------------------------------------- comfort
def _profile(speeds, yaw_rate=0.0):
    frames, x, y, yaw = [], 0.0, -1.6, 0.0
    for k, v in enumerate(speeds):
        frames.append(frame(k * DT, x, y, yaw, v))
        x += v * DT * math.cos(yaw)
        y += v * DT * math.sin(yaw)
        yaw += yaw_rate * DT
    return frames


def test_harsh_braking_is_uncomfortable():
    speeds = [15.0] * 10 + list(np.maximum(15.0 - 0.8 * np.arange(1, 20), 0.0)) + [0.0] * 10  # -8 m/s^2
    m = ComfortMonitor()
    run(m, _profile(speeds))
    s = m.summary()
    assert s["min_lon_accel"] < -7.0
    assert s["comfortable"] is False and s["comfort_fraction"] < 1.0


def test_smooth_cruise_is_comfortable():
    m = ComfortMonitor()
    run(m, _profile([10.0] * 50))
    s = m.summary()
    assert s["comfortable"] is True and s["comfort_fraction"] == 1.0
    assert s["max_abs_lon_accel"] < 1e-6 and s["max_abs_yaw_rate"] < 1e-6


def test_gentle_acceleration_is_comfortable_and_tight_turn_is_not():
    m = ComfortMonitor()
    run(m, _profile(list(5.0 + 1.0 * np.arange(50) * DT)))  # +1 m/s^2
    s = m.summary()
    assert s["comfortable"] is True and s["max_lon_accel"] == pytest.approx(1.0, abs=1e-6)
    m = ComfortMonitor()
    run(m, _profile([10.0] * 50, yaw_rate=0.6))  # 6 m/s^2 lateral
    s = m.summary()
    assert s["max_abs_lat_accel"] == pytest.approx(6.0, rel=1e-3) and s["comfortable"] is False


# ---------------------------------------------------------------- TTC
def test_ttc_closing_on_a_stopped_car():
    m = TTCMonitor()
    # 20 m bumper-to-bumper gap at 10 m/s: contact at 2.0 s (sampled every 0.3 s -> 2.1)
    run(m, [frame(0.0, 50.0, -1.6, v=10.0, others=[car("stopped", 50 + 4.8 + 20.0, -1.6)])])
    s = m.summary()
    assert 1.8 <= s["min_ttc"] <= 2.4 and s["ttc_compliant"] is True
    m = TTCMonitor()
    ev = run(m, [frame(0.0, 50.0, -1.6, v=10.0, others=[car("stopped", 50 + 4.8 + 5.0, -1.6)])])
    s = m.summary()
    assert s["min_ttc"] == pytest.approx(0.6) and s["ttc_compliant"] is False
    assert [e.kind for e in ev] == ["low_ttc"] and ev[0].details["other_id"] == "stopped"


def test_ttc_ignores_leaders_moving_away_followers_and_a_stopped_ego():
    m = TTCMonitor()
    frames = straight(10, 50.0, -1.6, 10.0, lambda k, t: [
        car("away", 50 + 10 * t + 4.8 + 2.0 + 5 * t, -1.6, speed=15.0),  # leader pulling away
        car("behind", 50 - 4.8 - 4.0 + 12 * t, -1.6, speed=22.0),  # closing from behind: its problem
        car("oncoming", 120 - 10 * t, 4.8, yaw=math.pi, speed=10.0),  # passes in its own lane
    ])
    frames.append(frame(1.0, 60.0, -1.6, v=0.0, others=[car("stopped", 60 + 4.8 + 1.0, -1.6)]))
    assert run(m, frames) == []
    s = m.summary()
    assert s["min_ttc"] is None and s["ttc_compliant"] is True


def test_ttc_crossing_car_hitting_the_front():
    # a car crossing from the right, 10 m ahead and 6 m to the right, 6 m/s northwards: meets the ego's front
    m = TTCMonitor()
    run(m, [frame(0.0, 50.0, -1.6, v=10.0, others=[car("cross", 50 + 10.0, -1.6 - 6.0, yaw=math.pi / 2,
                                                          speed=6.0)])])
    assert m.summary()["min_ttc"] is not None and m.summary()["min_ttc"] <= 1.5


# ---------------------------------------------------------------- the set
def _busy_frames(n=40, k_neighbors=30, seed=0):
    rng = np.random.default_rng(seed)
    rows = [car(f"v{i}", float(rng.uniform(20, 120)), float(rng.choice([-1.6, 1.6, 4.8])),
                yaw=float(rng.choice([0.0, math.pi])), speed=float(rng.uniform(0, 12)))
            for i in range(k_neighbors)]
    line = StopLineCrossingCandidate(STOP[0], STOP[1], "tls1", 0, "red")
    return [frame(k * DT, 60.0 + k * 1.0, -1.6, 0.0, 10.0, others=rows, stop_lines=[line],
                  sumo=[("ego", "v0")] if k % 7 == 0 else (), progress=k * 1.0) for k in range(n)]


def test_summary_is_plain_json(roadmap):
    ms = default_monitors(roadmap)
    assert all(isinstance(m, Monitor) for m in ms)
    for f in _busy_frames():
        update_all(ms, f)
    s = summarize(ms)
    json.dumps(s, allow_nan=False)
    for k, v in s.items():
        assert v is None or type(v) in (int, float, bool, str), (k, type(v))
    expected = {"collisions", "at_fault_collisions", "at_fault_collisions_vru", "sumo_only_collisions",
                "red_light_crossings", "yellow_light_crossings", "speeding_seconds", "max_overspeed",
                "speed_limit_compliance", "offroad_seconds", "max_offroad_distance", "drivable_area_compliant",
                "wrong_way_max_1s", "driving_direction_compliance", "route_progress", "mean_speed", "min_ttc",
                "ttc_compliant", "comfortable", "comfort_fraction"}
    assert expected <= s.keys()


def test_summarize_rejects_duplicate_keys():
    with pytest.raises(ValueError):
        summarize([SpeedingMonitor(), SpeedingMonitor()])


def test_empty_episode_summaries(roadmap):
    s = summarize(default_monitors(roadmap))
    json.dumps(s, allow_nan=False)
    assert s["collisions"] == 0 and s["comfortable"] is True and s["min_ttc"] is None
