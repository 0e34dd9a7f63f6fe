"""Faults inside an episode end it with a status and a reason; what was measured so far is kept."""
import json

import numpy as np

from agent.episode import Episode, EpisodeConfig, write_outputs
from agent.episode_log import JsonlEpisodeLog
from agent.networks import resolve_network, resolve_route
from agent.types import PLAN_TIMES, Plan


class CrashingPlanner:
    """Drives straight at 10 m/s, then raises on its fifth call."""

    name = "crashing"
    drives_ego = True

    def __init__(self):
        self.calls = 0

    def plan(self, scene):
        self.calls += 1
        if self.calls == 5:
            raise RuntimeError("planner exploded")
        poses = np.zeros((len(PLAN_TIMES), 3))
        poses[:, 0] = 10.0 * PLAN_TIMES
        return Plan(poses=poses)


def test_a_planner_exception_ends_the_episode_with_partial_metrics_and_log(tmp_path):
    net = resolve_network("intersection")
    config = EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=20.0)
    with open(tmp_path / "log.jsonl", "w") as log:
        result = Episode(config, CrashingPlanner(), (JsonlEpisodeLog(log),)).run()
    write_outputs(result, tmp_path)
    assert result.status == "error" and "RuntimeError: planner exploded" in result.reason
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "error" and metrics["steps"] == 20  # four plans of 0.5 s each were driven
    assert "collisions" in metrics  # the monitors' partial summary is kept
    assert len((tmp_path / "log.jsonl").read_text().splitlines()) == 20
