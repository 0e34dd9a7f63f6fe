import math

import numpy as np

from agent.follower import TrajectoryFollower
from agent.types import PLAN_TIMES, Plan


def _straight_plan(speed: float) -> Plan:
    poses = np.zeros((16, 3))
    poses[:, 0] = speed * PLAN_TIMES
    return Plan(poses=poses)


def test_follower_passes_through_the_plan_poses_in_world_frame():
    f = TrajectoryFollower()
    origin = (100.0, 50.0, math.pi / 2)  # heading north
    f.set_plan(_straight_plan(10.0), origin, t0=5.0, speed=10.0, yaw_rate=0.0)
    for k, t in enumerate(PLAN_TIMES[:4]):
        x, y, yaw = f.pose_at(5.0 + t)
        assert math.isclose(x, 100.0, abs_tol=1e-6) and math.isclose(y, 50.0 + 10.0 * t, abs_tol=1e-6)
        assert math.isclose(yaw, math.pi / 2, abs_tol=1e-9)


def test_follower_starts_with_the_current_speed():
    f = TrajectoryFollower()
    f.set_plan(_straight_plan(10.0), (0.0, 0.0, 0.0), t0=0.0, speed=6.0, yaw_rate=0.0)
    x1, _, _ = f.pose_at(0.1)
    assert 0.5 < x1 / 0.1 < 7.5  # starts near 6 m/s, not the plan's 10 m/s


def test_stationary_plan_holds_the_ego():
    f = TrajectoryFollower()
    f.set_plan(Plan(poses=np.zeros((16, 3))), (3.0, 4.0, 1.0), t0=0.0, speed=0.0, yaw_rate=0.0)
    assert f.pose_at(0.1) == (3.0, 4.0, 1.0) and f.pose_at(3.0) == (3.0, 4.0, 1.0)


def test_follower_never_reverses_into_a_stop():
    f = TrajectoryFollower()
    poses = np.zeros((16, 3))
    poses[:, 0] = np.minimum(8.0 * PLAN_TIMES, 6.0)  # brake hard to a stop at 6 m
    f.set_plan(Plan(poses=poses), (0.0, 0.0, 0.0), t0=0.0, speed=8.0, yaw_rate=0.0)
    xs = [f.pose_at(t)[0] for t in np.arange(0.1, 8.0, 0.1)]
    assert all(b >= a - 1e-9 for a, b in zip(xs, xs[1:]))
