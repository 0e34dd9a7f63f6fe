"""Lapse episodes: the rule planner drives blind to other road users for a moment and labels with its real plan."""
from __future__ import annotations

import dataclasses
import json
import math
import re

import pytest

from agent.instruct.settings import REPO_ROOT
from eval.dataset.lapses import (LAPSE_AFTER, LAPSE_RANGE, Lapse, LapseDraw, LapsingRulePlanner, around_lapses,
                                 lapse_schedule, time_to_contact)
from tests.conftest import run_cli
from tests.synthetic_scenes import EGO_L, scene, vehicle


def test_lapse_schedules_are_seeded_and_in_range():
    draws = lapse_schedule(3)
    assert draws == lapse_schedule(3) and draws != lapse_schedule(4) and len(set(draws)) > 30
    assert all(1.5 <= d.duration <= 4.0 and 0.6 <= d.contact_time <= 2.0 and 3.0 <= d.attention <= 6.0
               for d in draws)


def test_time_to_contact_is_to_what_stands_in_the_way_and_does_not_pull_away():
    standing = scene(speed=10.0, agents=[vehicle("standing", 25.0, 0.0)])
    assert time_to_contact(standing) == pytest.approx((25.0 - 2.25 - 0.5 * EGO_L) / 10.0)
    assert time_to_contact(scene(speed=10.0, agents=[vehicle("same", 25.0, 0.0, vx=10.0)])) == math.inf
    assert time_to_contact(scene(speed=10.0, agents=[vehicle("faster", 25.0, 0.0, vx=12.0)])) is None
    assert time_to_contact(scene(speed=10.0, agents=[vehicle("far", LAPSE_RANGE + 10.0, 0.0)])) is None
    assert time_to_contact(scene(speed=10.0)) is None


def _progress(plan) -> float:
    return float(plan.poses[-1, 0])


def test_a_lapse_drives_on_toward_a_standing_car_and_ends_once_contact_is_near():
    draw = LapseDraw(duration=4.0, contact_time=1.0, attention=3.0)
    planner = LapsingRulePlanner((draw, draw))
    far = dataclasses.replace(scene(speed=10.0, agents=[vehicle("standing", 27.0, 0.0)]), time=100.0)
    blind = planner.plan(far)  # 2.2 s to contact: the lapse begins, the car is not seen
    assert planner.lapsing and _progress(blind) > 27.0
    near = dataclasses.replace(scene(speed=10.0, agents=[vehicle("standing", 12.0, 0.0)]), time=100.5)
    seeing = planner.plan(near)  # 0.9 s to contact: below the draw's 1 s, it sees again and brakes
    assert not planner.lapsing and _progress(seeing) < 12.0
    assert planner.lapses == [Lapse(100.0, 100.5)] and planner.ready == pytest.approx(103.5)
    nothing = dataclasses.replace(scene(speed=10.0), time=104.0)
    planner.plan(nothing)  # nothing ahead: no lapse begins
    assert not planner.lapsing and len(planner.lapses) == 1


def test_a_lapse_does_not_begin_when_contact_is_already_near_and_ends_after_its_length():
    draw = LapseDraw(duration=1.0, contact_time=1.0, attention=3.0)
    planner = LapsingRulePlanner((draw,))
    planner.plan(dataclasses.replace(scene(speed=10.0, agents=[vehicle("close", 10.0, 0.0)]), time=10.0))
    assert not planner.lapses
    queue = [vehicle("slow", 27.0, 0.0, vx=8.0)]
    for k in range(4):
        planner.plan(dataclasses.replace(scene(speed=10.0, agents=queue), time=20.0 + 0.5 * k))
    assert planner.lapses == [Lapse(20.0, 21.0)] and not planner.lapsing


def test_around_lapses_keeps_the_lapse_and_what_follows_until_the_first_collision():
    records = [{"meta": {"time": 100.0 + 0.5 * k}} for k in range(40)]
    kept = around_lapses([dict(r, meta=dict(r["meta"])) for r in records], [Lapse(102.0, 103.0)], None)
    assert [r["meta"]["after_lapse"] for r in kept] == [0.5 * k - 1.0 for k in range(int(2 * (1.0 + LAPSE_AFTER)))]
    cut = around_lapses([dict(r, meta=dict(r["meta"])) for r in records], [Lapse(102.0, 103.0)], 104.0)
    assert [r["meta"]["time"] for r in cut] == [102.0, 102.5, 103.0, 103.5]


def test_lapse_samples_close_in_on_a_lead_and_are_labelled_braking(tmp_path):
    out = tmp_path / "data"
    result = run_cli("dataset", "--lapses", "--nets", "intersection", "--seeds", "0", "--duration", "40",
                     "--prompts", str(REPO_ROOT / "prompts" / "compact-route.yaml"), "--workers", "1", "--quiet",
                     "--out", str(out))
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "train.jsonl").read_text().splitlines()]
    assert len(rows) >= 8 and all(-4.0 - 1e-9 <= r["meta"]["after_lapse"] < LAPSE_AFTER for r in rows)
    assert all(r["meta"]["label"] == "rule" for r in rows)
    closing = []
    for r in rows:
        m = re.search(r"Leader: \S+ \d+, gap ([\d.]+) m, closing (-?[\d.]+) m/s", r["input"])
        if m and float(m.group(1)) < 10.0 and float(m.group(2)) > 3.0:
            closing.append(r["meta"]["final_action"])
    assert closing and all(a.startswith("decelerate") for a in closing)


def test_lapses_refuse_other_drivers_in_one_line(tmp_path):
    for extra in (("--recoveries",), ("--previous-plan",)):
        result = run_cli("dataset", "--lapses", *extra, "--out", str(tmp_path / "o"))
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert f"does not combine with {extra[0]}" in result.stderr
