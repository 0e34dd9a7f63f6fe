"""Non-reactive closed loop replays the reference run's persons as well as its vehicles: recorded pedestrians are
placed where they were, step by step, whatever the ego does. Each SUMO run is its own process (libsumo: one each)."""
import gzip
import json
import subprocess
import sys

import pytest

from agent.episode import BACKGROUND_LEAD, Episode, EpisodeConfig
from agent.networks import resolve_network
from agent.planners import make_planner
from agent.sim import STEP_LENGTH, PersonRecord, VehicleRecord
from eval.jobs.tasks import BackgroundFormatError, read_background, write_background
from tests.conftest import REPO

# intersection/north_right seed 1 (in the first sumo14-random, seeds 0-9): pedestrians cross in front of the ego
SCENARIO = {"network": "intersection", "route": "north_right", "seed": 1, "start": 201.3}
LOG_FROM, UNTIL = SCENARIO["start"] - 3.0, 234


def execute(task: dict) -> dict:
    code = "import json, sys; from eval.jobs.tasks import execute; print(json.dumps(execute(json.loads(sys.argv[1]))))"
    result = subprocess.run([sys.executable, "-c", code, json.dumps(task)], capture_output=True, text=True, cwd=REPO,
                            timeout=600)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["status"] == "ok", out
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The reference run and nr episodes of the scenario with the expert, the rule planner and constant speed."""
    out = tmp_path_factory.mktemp("replay_persons")
    execute({"kind": "reference", **SCENARIO, "log_from": LOG_FROM, "until": UNTIL, "dir": str(out / "ref")})
    for planner in ("expert", "rule", "constant"):
        execute({"kind": "episode", "scenario": SCENARIO, "mode": "nr", "planner": planner,
                 "reference_dir": str(out / "ref"), "dir": str(out / planner)})
    return out


def rows(path) -> list[dict]:
    return [json.loads(line) for line in (path / "log.jsonl").read_text().splitlines()]


def pedestrians(path) -> dict[tuple[float, str], list]:
    """(t, id) -> [x, y, yaw] of every pedestrian in the ego's view (the episode log's agents)."""
    return {(r["t"], a[0]): a[2:5] for r in rows(path) for a in r["agents"] if a[1] == "pedestrian"}


def test_background_file_holds_persons_and_refuses_an_old_file(tmp_path):
    log = [(1, [VehicleRecord("car.0", "car", 1.0, 2.0, 0.5, 3.0, 4.5, ("a", "b")),
                PersonRecord("p.0", "ped", 5.0, 6.0, -1.0, 1.2, 0.215, ":C_c1")]),
           (2, [PersonRecord("p.0", "ped", 5.1, 6.0, -1.0, 1.2, 0.215, ":C_w1")])]
    write_background(tmp_path / "bg.jsonl.gz", log)
    assert read_background(tmp_path / "bg.jsonl.gz") == dict(log)
    assert read_background(tmp_path / "bg.jsonl.gz", last_step=1) == dict(log[:1])  # an episode's steps only
    with gzip.open(tmp_path / "old.jsonl.gz", "wt") as f:  # format 1: vehicles only, no format key
        f.write(json.dumps({"vehicles": {"car.0": ["car", 4.5, ["a", "b"]]}}) + "\n")
        f.write(json.dumps([1, [["car.0", 1.0, 2.0, 0.5, 3.0]]]) + "\n")
    with pytest.raises(BackgroundFormatError, match="format 1.*rerun"):
        read_background(tmp_path / "old.jsonl.gz")


REPLAY_ALL_PERSONS = """
import json, math, sys
from agent.networks import resolve_network
from agent.sim import STEP_LENGTH, PersonRecord, Simulation
from eval.jobs.tasks import read_background
background = read_background(sys.argv[1])
worst, compared, steps = 0.0, 0, 0
with Simulation(resolve_network("intersection").sumocfg, 1, demand_vehicles=False) as sim:
    for step in range(1, max(background) + 1):
        sim.replay_background(background.get(step, []))
        sim.step()
        assert round(sim.time / STEP_LENGTH) == step
        want = {r.id: r for r in background.get(step, []) if isinstance(r, PersonRecord)}
        got = {r.id: r for r in sim.record_persons()}
        assert set(got) == set(want), (step, set(got) ^ set(want))
        for pid, r in want.items():
            g = got[pid]
            assert g.edge == r.edge and g.type_id == r.type_id, (step, g, r)
            worst = max(worst, abs(g.x - r.x), abs(g.y - r.y), abs(math.remainder(g.yaw - r.yaw, math.tau)))
            compared += 1
        steps += 1
print(json.dumps({"worst": worst, "compared": compared, "steps": steps}))
"""


def test_a_replay_run_places_every_recorded_person_where_it_was_each_step(runs):
    """All persons of the network (not only those near the ego), from the reference's background file."""
    result = subprocess.run([sys.executable, "-c", REPLAY_ALL_PERSONS, str(runs / "ref" / "background.jsonl.gz")],
                            capture_output=True, text=True, cwd=REPO, timeout=600)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["steps"] > 2000 and out["compared"] > 10000, out
    assert out["worst"] < 0.01, out  # the file keeps mm and 1e-5 rad


def test_the_expert_in_nr_sees_the_reference_pedestrians_in_its_scene(runs):
    """The ego's view (context subscription, front position -> box centre, size per type) of the replayed persons
    equals the reference run's, step by step."""
    ref, nr = pedestrians(runs / "ref"), pedestrians(runs / "expert")
    nr_times = {r["t"] for r in rows(runs / "expert")}
    ref_same = {k: v for k, v in ref.items() if k[0] in nr_times}
    assert len(nr_times) == 150 and len(ref_same) > 500
    assert set(nr) == set(ref_same)
    assert all(max(abs(a - b) for a, b in zip(nr[k], ref[k])) <= 0.011 for k in nr)  # the log rounds to cm


def test_nr_pedestrians_do_not_depend_on_what_the_ego_does(runs):
    """`rule` stops for the pedestrians, `constant` drives on: the persons both egos see are in the same places.
    With SUMO-simulated persons (persons kept in the replay run's demand) this fails: they react to the ego."""
    ego = {name: {r["t"]: r["ego"] for r in rows(runs / name)} for name in ("rule", "constant")}
    assert max(abs(ego["rule"][t][0] - ego["constant"][t][0]) + abs(ego["rule"][t][1] - ego["constant"][t][1])
               for t in ego["rule"]) > 50.0  # the two egos really did different things
    rule, constant = pedestrians(runs / "rule"), pedestrians(runs / "constant")
    common = set(rule) & set(constant)
    assert len(common) > 300
    moved = [(k, rule[k], constant[k]) for k in sorted(common)
             if max(abs(a - b) for a, b in zip(rule[k], constant[k])) > 0.011]
    assert not moved, moved[:5]


class _CountingSim:
    """What Episode._step asks of a simulation: which steps got the background placed, how often the ego."""

    def __init__(self):
        self.time, self.background_steps, self.ego_moves = 0.0, [], 0

    def replay_background(self, records):
        self.background_steps.append(round(self.time / STEP_LENGTH) + 1)

    def replay_ego(self, records):
        self.ego_moves += 1

    def step(self):
        self.time += STEP_LENGTH


def test_nr_places_the_background_from_shortly_before_the_start_and_the_ego_all_along():
    """Nothing is measured before the start, so the warm-up does without the background until BACKGROUND_LEAD
    before it (placing every vehicle every step of a 200 s warm-up was most of an nr episode's time)."""
    start = 20.0
    record = [VehicleRecord("car.0", "car", 1.0, 2.0, 0.5, 3.0, 4.5, ("a", "b"))]
    config = EpisodeConfig(resolve_network("intersection"), None, start_time=start,
                           replay={step: record for step in range(1, 400)})
    sim = _CountingSim()
    episode = Episode(config, make_planner("constant"))
    for _ in range(300):
        episode._step(sim, replay_ego=True)
    first = round((start - BACKGROUND_LEAD) / STEP_LENGTH)
    assert sim.background_steps == list(range(first + 1, 301))
    assert sim.ego_moves == 300
