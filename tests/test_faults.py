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


def _run_with_step_hook(tmp_path, monkeypatch, hook=lambda simulation: None, after_step=None):
    """Drive 20 s with the rule planner; `hook(simulation)` runs once before the step after its 6th plan (3 s),
    `after_step(simulation)` once after a step after its 7th."""
    from agent import sim as sim_module
    from agent.planners.rule import RulePlanner

    class Counting(RulePlanner):
        calls = 0

        def plan(self, scene):
            Counting.calls += 1
            return super().plan(scene)

    original, done = sim_module.Simulation.step, []

    def step(self):
        if Counting.calls == 6 and not done:
            done.append(True)
            hook(self)  # a broken simulator: the step itself fails
        original(self)
        if Counting.calls == 7 and len(done) == 1 and after_step:
            done.append(True)
            after_step(self)  # SUMO removes the ego during this step

    monkeypatch.setattr(sim_module.Simulation, "step", step)
    net = resolve_network("intersection")
    config = EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=20.0)
    with open(tmp_path / "log.jsonl", "w") as log:
        result = Episode(config, Counting(), (JsonlEpisodeLog(log),)).run()
    write_outputs(result, tmp_path)
    return result, json.loads((tmp_path / "metrics.json").read_text())


def test_the_ego_removed_by_sumo_ends_the_episode_as_ego_lost(tmp_path, monkeypatch):
    from agent.sim import EGO_ID

    def remove(simulation):
        simulation._sim.vehicle.remove(EGO_ID)

    result, metrics = _run_with_step_hook(tmp_path, monkeypatch, after_step=remove)
    assert result.status == "ego_lost" and "removed or teleported the ego" in result.reason, result.reason
    assert 0 < metrics["steps"] < 200 and "collisions" in metrics
    # one line per step with the ego; the step in which SUMO removed it has no frame
    assert len((tmp_path / "log.jsonl").read_text().splitlines()) == metrics["steps"] - 1


def test_a_libsumo_failure_mid_episode_ends_it_with_a_reason_and_partial_metrics(tmp_path, monkeypatch):
    from agent.sim import SimulationError

    def fail(simulation):  # what the adapter raises when libsumo's step fails; raised after the step, because
        # a failure between the ego's moveToXY and the step made the next simulation in this process segfault
        raise SimulationError(f"simulation step failed at t={simulation.time:.1f}s: connection lost")

    result, metrics = _run_with_step_hook(tmp_path, monkeypatch, after_step=fail)
    assert result.status == "error" and result.reason.startswith("simulation step failed at t=")
    assert "connection lost" in result.reason
    assert metrics["status"] == "error" and 0 < metrics["steps"] < 200 and "collisions" in metrics


def test_a_simulation_can_start_after_the_faults_above():
    """Each faulty episode closed its SUMO: a new one in the same process starts and drives."""
    net = resolve_network("intersection")
    config = EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=2.0)
    from agent.planners.rule import RulePlanner
    assert Episode(config, RulePlanner()).run().status == "completed"
