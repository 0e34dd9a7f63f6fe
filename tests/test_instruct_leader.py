"""The leader line: the object in the ego's way along its route, the gap to it and how fast it closes."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from agent.config_files import ConfigError
from agent.instruct.objects import RenderedObject, leader_of, select_objects
from agent.instruct.render import MAX_TIME_TO_CONTACT, render_input
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.types import RoutePath
from tests.synthetic_scenes import EGO_L, LANE_W, scene, vehicle

LEADER = load_prompts(REPO_ROOT / "prompts" / "compact-leader.yaml")
COMPACT = load_prompts(REPO_ROOT / "prompts" / "compact.yaml")


def lead(sc):
    return leader_of(sc, select_objects(sc, LEADER))


def test_slower_vehicle_ahead_in_the_lane_leads():
    sc = scene(speed=10.0, agents=[vehicle("far", 40.0, 0.0, vx=4.0), vehicle("near", 20.0, 0.0, vx=4.0)])
    leader = lead(sc)
    assert leader.object.agent.id == "near"
    assert leader.gap == pytest.approx(20.0 - 2.25 - 0.5 * EGO_L) and leader.closing == pytest.approx(6.0)
    assert leader.time_to_contact(MAX_TIME_TO_CONTACT) == pytest.approx(leader.gap / 6.0)


@pytest.mark.parametrize("agent", [
    vehicle("next lane", 10.0, LANE_W, vx=4.0),  # beside the corridor
    vehicle("behind", -10.0, 0.0, vx=12.0),  # behind the front bumper
    vehicle("beyond the path", 320.0, 0.0),  # past the end of the route path (at x = 300 m)
])
def test_objects_out_of_the_way_do_not_lead(agent):
    # shown by hand: select_objects would drop the far one by its radius before leader_of sees it
    assert leader_of(scene(speed=10.0, agents=[agent]), [RenderedObject(1, "vehicle", agent)]) is None


def test_the_agent_in_the_way_is_shown_behind_a_crowd_of_nearer_ones():
    """Eight agents beside and behind the ego are nearer than the car standing in its lane 25 m ahead; the prompt
    shows it in the last of its six places (nearest first still holds) and it leads."""
    crowd = [vehicle(f"c{k}", -3.0 - 2.0 * k, 3.5 * (-1) ** k) for k in range(8)]  # 3.5 ... 17 m, none in the way
    blocker = vehicle("blocker", 25.0, 0.0)
    sc = scene(speed=8.0, agents=[*crowd, blocker])
    shown = select_objects(sc, LEADER)
    assert [o.agent.id for o in shown] == ["c0", "c1", "c2", "c3", "c4", "blocker"]
    assert lead(sc).object.agent.id == "blocker" and lead(sc).object.index == 6
    alone = select_objects(scene(speed=8.0, agents=crowd), LEADER)  # nothing in the way: the six nearest
    assert [o.agent.id for o in alone] == [f"c{k}" for k in range(6)]
    assert lead(scene(speed=8.0, agents=crowd)) is None


def test_pedestrian_crossing_the_lane_leads_and_faster_leader_never_closes():
    walker = vehicle("walker", 12.0, 1.5, vy=-1.2, length=0.5, width=0.5, category="pedestrian")
    leader = lead(scene(speed=8.0, agents=[walker]))
    assert leader.object.category == "pedestrian" and leader.closing == pytest.approx(8.0)
    away = lead(scene(speed=8.0, agents=[vehicle("away", 15.0, 0.0, vx=12.0)]))
    assert away.closing == pytest.approx(-4.0) and away.time_to_contact(MAX_TIME_TO_CONTACT) == MAX_TIME_TO_CONTACT


def test_leader_follows_a_turning_path():
    """On a right turn the cyclist ahead on the path leads, though it is off the ego's straight-ahead axis."""
    s = np.arange(0.0, 60.0, 1.0)
    turn = np.clip((s - 5.0) / 15.0, 0.0, 1.0) * (-np.pi / 2)  # straight for 5 m, then a quarter turn right
    pts = np.stack([np.cumsum(np.cos(turn)), np.cumsum(np.sin(turn))], axis=1) - [1.0, 0.0]
    sc = scene(speed=6.0)
    curved = RoutePath(points=pts, s=np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]),
                       speed_limit=np.full(len(s), 10.0), width=np.full(len(s), LANE_W), lane_ids=("right",),
                       lane_offset=0, dead_end=False, stop_lines=())
    k = 30
    bike = vehicle("bike", *pts[k], vx=0.0, vy=-4.0, yaw=-np.pi / 2, length=1.6, width=0.6, category="bicycle")
    leader = lead(dataclasses.replace(sc, paths=(curved,), agents=(bike,)))
    assert leader is not None and leader.closing == pytest.approx(6.0 - 4.0, abs=0.05)
    assert leader.gap == pytest.approx(k - 0.8 - 0.5 * EGO_L, abs=0.3)


def test_the_leader_line_ends_the_input_only_in_prompts_that_have_it():
    sc = scene(speed=10.0, agents=[vehicle("near", 20.0, 0.0, vx=4.0)])
    text = render_input(sc, select_objects(sc, LEADER), LEADER)
    assert text.splitlines()[-1] == "Leader: vehicle 1, gap 15.2 m, closing 6.0 m/s, contact in 2.5 s"
    assert "Leader" not in render_input(sc, select_objects(sc, COMPACT), COMPACT)
    empty = render_input(scene(speed=10.0), [], LEADER)
    assert empty.splitlines()[-1] == "Leader: none"


def test_a_leader_line_without_its_none_line_fails_in_one_line(tmp_path):
    data = yaml.safe_load((REPO_ROOT / "prompts" / "compact-leader.yaml").read_text())
    del data["input"]["no_leader"]
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError, match=r"p.yaml: 'input.no_leader' must be a one-line string"):
        load_prompts(path)
