"""nuPlan-style scores on hand-made logs: no simulator."""
import math

import numpy as np
import pytest

from eval.scoring import scores

PERFECT = {"at_fault_collisions": 0, "drivable_area_compliant": True, "driving_direction_compliance": 1.0,
           "ttc_compliant": True, "speed_limit_compliance": 1.0, "comfortable": True, "red_light_crossings": 0}


def straight_log(speed=10.0, seconds=30.0, t0=100.0):
    n = int(round(seconds / 0.1))
    return [{"t": round(t0 + 0.1 * i, 1), "ego": [speed * 0.1 * i, 0.0, 0.0], "v": speed,
             "progress": speed * 0.1 * i} for i in range(n + 1)]


def with_plans(ref, every=5, dx=0.0, dyaw=0.0, until=15.0):
    """Rows carrying plans made one step earlier, along the reference (shifted by dx m and dyaw rad)."""
    rows = []
    for i in range(1, int(until / 0.1)):
        row = dict(ref[i])
        if (i - 1) % every == 0:
            x0 = ref[i - 1]["ego"][0]
            row["plan"] = [[x0 + 10.0 * 0.5 * k + dx, 0.0, dyaw] for k in range(1, 17)]
        rows.append(row)
    return rows


def test_plans_on_the_reference_future_score_one():
    ref = straight_log()
    out = scores.open_loop(with_plans(ref), ref)
    assert out["ols"] == pytest.approx(1.0)
    assert out["ade"] == pytest.approx(0.0, abs=1e-9) and out["miss_rate_8s"] == 0.0


def test_displacement_and_heading_errors_lower_the_score():
    ref = straight_log()
    out = scores.open_loop(with_plans(ref, dx=2.0, dyaw=0.2), ref)
    assert out["ade"] == pytest.approx(2.0) and out["fhe"] == pytest.approx(0.2)
    assert out["ols"] == pytest.approx((2 * (1 - 2 / 8) + 4 * (1 - 0.2 / 0.8)) / 6)


def test_too_many_misses_zero_the_open_loop_score():
    ref = straight_log()
    assert scores.open_loop(with_plans(ref, dx=7.0), ref)["ols"] == 0.0  # > 6 m at 3 s on every plan


def test_horizons_beyond_the_reference_are_left_out():
    ref = straight_log(seconds=18.0)
    out = scores.open_loop(with_plans(ref, until=15.0), ref)
    assert out["ols"] == pytest.approx(1.0)
    assert scores.open_loop([{"t": 1.0, "ego": [0, 0, 0]}], ref) == {"ols": None}


def test_perfect_drive_scores_one_and_multipliers_zero_it():
    assert scores.closed_loop(PERFECT, 100.0, 100.0)["cls"] == pytest.approx(1.0)
    for key, bad in (("at_fault_collisions", 1), ("drivable_area_compliant", False)):
        assert scores.closed_loop({**PERFECT, key: bad}, 100.0, 100.0)["cls"] == 0.0
    assert scores.closed_loop({**PERFECT, "driving_direction_compliance": 0.5}, 100, 100)["cls"] == pytest.approx(0.5)
    assert scores.closed_loop(PERFECT, 10.0, 100.0)["cls"] == 0.0  # not making progress (< 0.2 of the expert)


def test_weighted_metrics_use_nuplan_weights():
    out = scores.closed_loop({**PERFECT, "ttc_compliant": False, "comfortable": False}, 50.0, 100.0)
    assert out["cls"] == pytest.approx((5 * 0.5 + 0 + 4 * 1 + 0) / 16)


def test_red_light_multiplier_only_in_the_tl_variant():
    out = scores.closed_loop({**PERFECT, "red_light_crossings": 1}, 100.0, 100.0)
    assert out["cls"] == pytest.approx(1.0) and out["cls_tl"] == pytest.approx(scores.RED_LIGHT_MULTIPLIER)


def test_progress_relative_to_the_expert_between_start_and_end():
    ref = straight_log(speed=10.0, t0=100.0)
    assert scores.expert_progress(ref, 105.0, 120.0) == pytest.approx(150.0)
    assert scores.progress_ratio(0.0, 1.0) == 1.0  # the expert stood still too
    assert scores.progress_ratio(30.0, 60.0) == pytest.approx(0.5)
    assert math.isclose(scores.progress_ratio(90.0, 60.0), 1.0)


def test_closed_loop_scores_are_deterministic_functions_of_the_log():
    ref = straight_log()
    rows = ref[1:151]
    a = scores.score_episode("r", rows, PERFECT, ref, 100.0, 15.0)
    b = scores.score_episode("r", [dict(r) for r in rows], dict(PERFECT), list(ref), 100.0, 15.0)
    assert a == b and np.isfinite(a["cls"])
