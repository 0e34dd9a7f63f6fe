"""The chain's final action agrees with 30 hand-checked expert frames across the bundled networks."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from agent import geometry
from agent.instruct.chain import final_action
from agent.instruct.settings import load_prompts
from agent.types import RoutePath
from tests.synthetic_scenes import scene

FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "final_actions.json").read_text())
S = load_prompts()


def test_fixture_spans_networks_and_classes():
    frames = FIXTURE["frames"]
    assert len(frames) == 30 and len({f["network"] for f in frames}) == 5
    assert len({f["expected"] for f in frames}) >= 12


def frame_scene(frame: dict):
    """A fixture frame's scene: the ego at its speed on the frame's lane path."""
    pts = np.array(frame["lane_path"])
    n = len(pts)
    lane = RoutePath(points=pts, s=geometry.arc_length(pts), speed_limit=np.full(n, 13.89),
                     width=np.full(n, frame["lane_width"]), lane_ids=("lane",), lane_offset=0, dead_end=False,
                     stop_lines=())
    return dataclasses.replace(scene(speed=frame["speed"]), paths=(lane,))


@pytest.mark.parametrize("frame", FIXTURE["frames"], ids=lambda f: f"{f['network']}-s{f['seed']}-t{f['time']}")
def test_final_action_matches_the_hand_label(frame):
    assert final_action(frame_scene(frame), np.array(frame["future"]), S) == frame["expected"], frame["note"]
