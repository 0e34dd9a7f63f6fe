import math

import numpy as np
from hypothesis import given, strategies as st

from agent import geometry as g

finite = st.floats(-1e3, 1e3, allow_nan=False)
angles = st.floats(-math.pi, math.pi, allow_nan=False)


def test_overlapping_and_separate_boxes():
    a = g.box_corners(0, 0, 0, 4.0, 2.0)
    assert g.boxes_overlap(a, g.box_corners(3.9, 0, 0.3, 4.0, 2.0))
    assert not g.boxes_overlap(a, g.box_corners(6.0, 0, 0, 4.0, 2.0))
    assert math.isclose(float(g.box_distance(a, g.box_corners(6.0, 0, 0, 4.0, 2.0))), 2.0)
    assert float(g.box_distance(a, g.box_corners(1.0, 0.5, 0, 4.0, 2.0))) == 0.0


def test_rotated_boxes_whose_bounding_boxes_overlap_but_not_the_boxes():
    # two long thin boxes crossing diagonally near, but not touching, each other's corners
    a = g.box_corners(0, 0, math.pi / 4, 6.0, 0.5)
    b = g.box_corners(2.5, -2.5, math.pi / 4, 6.0, 0.5)
    assert not g.boxes_overlap(a, b)
    assert float(g.box_distance(a, b)) > 0


def test_boxes_overlap_broadcasts_over_many_pairs():
    ego = g.box_corners(0, 0, 0, 4.0, 2.0)
    others = g.box_corners(np.array([1.0, 10.0, 0.0]), np.array([0.0, 0.0, 1.9]), 0.0, 4.0, 2.0)
    assert g.boxes_overlap(ego[None], others).tolist() == [True, False, True]


@given(finite, finite, angles, finite, finite, angles)
def test_frames_round_trip(x, y, yaw, ox, oy, oyaw):
    pose = np.array([[x, y, yaw]])
    back = g.poses_from_frame(g.poses_to_frame(pose, (ox, oy, oyaw)), (ox, oy, oyaw))
    assert np.allclose(back[0, :2], pose[0, :2], atol=1e-6)
    assert abs(float(g.wrap_angle(back[0, 2] - yaw))) < 1e-9


@given(st.floats(0, 359.999))
def test_sumo_angle_round_trip(deg):
    assert math.isclose(g.yaw_to_sumo_angle(g.sumo_angle_to_yaw(deg)) % 360, deg, abs_tol=1e-6) or \
        math.isclose(abs(g.yaw_to_sumo_angle(g.sumo_angle_to_yaw(deg)) - deg), 360, abs_tol=1e-6)


def test_sumo_north_is_yaw_pi_over_2_and_bumper_conversion():
    assert math.isclose(g.sumo_angle_to_yaw(0.0), math.pi / 2)
    assert math.isclose(g.sumo_angle_to_yaw(90.0), 0.0, abs_tol=1e-12)
    cx, cy = g.front_bumper_to_center(10.0, 0.0, 0.0, 5.0)
    assert (cx, cy) == (7.5, 0.0)
    assert g.center_to_front_bumper(cx, cy, 0.0, 5.0) == (10.0, 0.0)


def test_projection_gives_arc_length_and_signed_offset():
    line = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    s, lat = g.project_to_polyline(np.array([[5.0, 1.0], [11.0, 5.0]]), line)
    assert np.allclose(s, [5.0, 15.0]) and np.allclose(lat, [1.0, -1.0])


def test_segments_intersect():
    assert g.segments_intersect((0, -1), (0, 1), (-1, 0), (1, 0))
    assert not g.segments_intersect((0, 1), (0, 2), (-1, 0), (1, 0))


def test_offroad_rule_has_a_tolerance():
    import shapely
    road = shapely.box(0, -2, 100, 2)
    inside = g.box_corners(50, 0, 0, 4.5, 1.8)
    slightly_out = g.box_corners(50, 1.3, 0, 4.5, 1.8)  # corners 0.2 m outside
    far_out = g.box_corners(50, 2.1, 0, 4.5, 1.8)  # corners 1.0 m outside
    assert g.is_offroad(np.stack([inside, slightly_out, far_out]), road).tolist() == [False, False, True]
