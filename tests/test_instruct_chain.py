"""The chain labeller on synthetic scenes: each rule where it fires and where it does not."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agent.instruct.chain import (chain_for_plan, collision_notes, final_action, label_chain, lane_contact,
                                  light_state, preliminary_action, speed_limit_state, where_of)
from agent.instruct.objects import corrected_category, select_objects
from agent.instruct.settings import load_prompts
from agent.types import PLAN_TIMES, TrafficLight
from tests.synthetic_scenes import LANE_W, scene, vehicle

S = load_prompts()


def with_fraction(fraction: float):
    return dataclasses.replace(S, rules=dataclasses.replace(S.rules, speed_limit_fraction=fraction))


def straight(speed: float, accel: float = 0.0, y_end: float = 0.0, yaw_end: float = 0.0) -> np.ndarray:
    t = PLAN_TIMES
    x = speed * t + 0.5 * accel * t ** 2
    w = np.clip(t / t[-1], 0, 1)
    return np.stack([x, y_end * w, yaw_end * w], axis=1)


def arc(line_turn: float, n: int = 51) -> np.ndarray:
    """A 50 m centreline whose heading turns by `line_turn` rad."""
    s = np.linspace(0, 50, n)
    h = line_turn * s / 50
    ds = np.diff(s, prepend=0)
    return np.stack([np.cumsum(np.cos(h) * ds), np.cumsum(np.sin(h) * ds)], axis=1)


@pytest.mark.parametrize("turn, expected", [(0.0, "straight"), (0.1, "straight"), (0.5, "left"), (-0.5, "right"),
                                            (3.0, "u_turn")])
def test_preliminary_action_from_centreline_heading(turn, expected):
    sc = dataclasses.replace(scene(), lane_centerline=arc(turn))
    assert preliminary_action(sc, S) == expected


def test_collision_levels_and_where():
    agents = [vehicle("crit", 0.0, 2.9), vehicle("warn", -1.0, -4.0), vehicle("far", 0.0, 8.0)]
    sc = scene(speed=0.0, agents=agents, left=False)
    notes = collision_notes(sc, select_objects(sc, S), S)
    # box gaps: 2.9 - 0.9 - 0.9 = 1.1 m (critical), 4.0 - 1.8 = 2.2 m (caution), 6.2 m (not listed)
    assert [(n.level, n.where, n.distance) for n in notes] == [("critical", "left", 1.1), ("caution", "right", 2.2)]


def test_collision_uses_the_ego_prediction_at_constant_acceleration():
    leader = vehicle("stopped", 16.0, 0.0)  # 11.25 m between bumpers now
    assert collision_notes(scene(speed=0.0, agents=[leader]), select_objects(scene(agents=[leader]), S), S) == ()
    fast = scene(speed=10.0, accel=1.0, agents=[leader])  # 10.5 m in 1 s -> 0.75 m gap: critical, in front
    (note,) = collision_notes(fast, select_objects(fast, S), S)
    assert (note.level, note.where, note.distance) == ("critical", "front", 0.8)


def test_braking_ego_prediction_stops_instead_of_reversing():
    follower = vehicle("behind", -9.0, 0.0)  # 4.25 m behind the ego's rear bumper
    sc = scene(speed=2.0, accel=-6.0, agents=[follower])  # stops after 1/3 s and 0.33 m
    assert collision_notes(sc, select_objects(sc, S), S) == ()


@pytest.mark.parametrize("x, y, where", [(10, 0, "front"), (10, 10, "front-left"), (0, 5, "left"),
                                         (-10, 9, "rear-left"), (-10, 0, "rear"), (-10, -9, "rear-right"),
                                         (0, -5, "right"), (10, -10, "front-right")])
def test_where_sectors(x, y, where):
    assert where_of(x, y, S) == where


@pytest.mark.parametrize("light, expected", [(None, "unknown"), (("red", 30.0), "red"), (("yellow", 5.0), "yellow"),
                                             (("green", 50.0), "green"), (("red", 150.0), "unknown"),
                                             (("off", 10.0), "unknown")])
def test_light_state(light, expected):
    tl = None if light is None else TrafficLight("tl", 0, light[0], light[1])
    assert light_state(dataclasses.replace(scene(), traffic_light=tl), S) == expected


@pytest.mark.parametrize("speed, fraction, expected", [(14.5, 1.0, "exceeded"), (13.5, 1.0, "approaching"),
                                                       (10.0, 1.0, "safe"), (13.0, 0.9, "exceeded"),
                                                       (12.2, 0.9, "approaching"), (11.0, 0.9, "safe")])
def test_speed_limit_state_follows_the_allowed_fraction(speed, fraction, expected):
    assert speed_limit_state(scene(speed=speed), with_fraction(fraction)) == expected


def test_no_speed_limit():
    assert speed_limit_state(dataclasses.replace(scene(), speed_limit=float("nan")), S) == "none"


def shifted(dy: float):
    """The scene seen from an ego `dy` m left of its lane's centre."""
    sc = scene(left=False)
    p = sc.paths[0]
    return dataclasses.replace(sc, paths=(dataclasses.replace(p, points=p.points - [0.0, dy]),))


def test_lane_contact():
    assert lane_contact(shifted(0.0)) is None
    assert lane_contact(shifted(0.6)) is None  # corners at 1.5 m < 1.6 m
    assert lane_contact(shifted(0.8)) == "left"
    assert lane_contact(shifted(-0.8)) == "right"


def test_lane_contact_is_steer_back_unless_changing_lanes():
    objects = []
    keep = label_chain(shifted(0.8), objects, straight(10.0), S)
    change = label_chain(shifted(0.8), objects, straight(10.0, y_end=LANE_W), S)
    assert (keep.lane, change.lane) == ("left", "left_changing")


@pytest.mark.parametrize("future, expected", [
    (straight(0.0), "keep_in_place"),
    (straight(0.05), "keep_in_place"),
    (straight(10.0), "keep_straight"),
    (straight(5.0, accel=1.0), "accelerate_straight"),
    (straight(10.0, accel=-1.0), "decelerate_straight"),
    (straight(10.0, yaw_end=1.5), "keep_left"),
    (straight(10.0, yaw_end=-1.5), "keep_right"),
    (straight(10.0, yaw_end=3.0), "keep_u_turn"),
    (straight(10.0, y_end=LANE_W), "keep_lane_change_left"),
    (straight(10.0, y_end=-LANE_W), "keep_lane_change_right"),
    (straight(10.0, y_end=1.0), "keep_straight"),
])
def test_final_action(future, expected):
    assert final_action(scene(speed=10.0), future, S) == expected


def test_acceleration_class_threshold():
    assert final_action(scene(), straight(10.0, accel=0.15), S) == "keep_straight"
    assert final_action(scene(), straight(10.0, accel=0.3), S) == "accelerate_straight"


def test_category_correction_from_box_size():
    unknown_small = dataclasses.replace(vehicle("p", 5, 0, length=0.5, width=0.5), sumo_class="")
    wrong_big = dataclasses.replace(vehicle("v", 5, 0), category="pedestrian", sumo_class="pedestrian")
    long_car = vehicle("t", 5, 0, length=12.0, width=2.5)
    bus = dataclasses.replace(long_car, category="bus", sumo_class="bus")
    assert [corrected_category(a) for a in (unknown_small, wrong_big, long_car, bus, vehicle("c", 5, 0))] == \
        ["pedestrian", "vehicle", "truck", "bus", "vehicle"]
    sc = scene(agents=[unknown_small])
    assert select_objects(sc, S)[0].category == "pedestrian"
    assert select_objects(sc, S, correct_categories=False)[0].category == "vehicle"


def test_nearest_objects_within_radius():
    agents = [vehicle(f"a{k}", 5.0 * k, 0.0) for k in range(1, 12)]  # 5 ... 55 m
    objects = select_objects(scene(agents=agents), S)
    assert [o.agent.id for o in objects] == [f"a{k}" for k in range(1, 9)]  # 8 nearest, all within 40 m
    assert [o.index for o in objects] == list(range(1, 9))


def test_chain_for_plan():
    chain = chain_for_plan(scene(speed=10.0, agents=[vehicle("beside", 0.0, 2.9, vx=10.0)]), straight(10.0), S)
    assert chain.final == "keep_straight" and chain.collisions[0].index == 1
