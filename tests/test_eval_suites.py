"""Frozen suites, scenario mining on hand-made logs and the eval command's bad-input handling."""
import math
from collections import Counter

import pytest

from agent.config_files import ConfigError
from eval.scenarios import mining
from eval.scenarios.suite import Scenario, Suite, first_per_type, load_suite, of_types, save_suite


def test_random_suite_has_ten_of_each_of_at_least_ten_types():
    suite = load_suite("sumo14-random")
    counts = Counter(s.type for s in suite.scenarios)
    assert sum(n >= 10 for n in counts.values()) >= 10, counts
    assert set(counts) <= set(mining.SCENARIO_TYPES)
    assert len({s.id for s in suite.scenarios}) == len(suite.scenarios)


def test_smoke_suite_is_small_and_spans_networks():
    suite = load_suite("smoke")
    assert 1 <= len(suite.scenarios) <= 5 and len({s.network for s in suite.scenarios}) == len(suite.scenarios)


def test_suite_round_trips_through_yaml(tmp_path):
    suite = Suite("x", "two scenarios", (Scenario("high_magnitude_speed", "highway", "mainline", 3, 101.5),
                                          Scenario("changing_lane", "grid", "zigzag", 0, 200.0)))
    save_suite(suite, tmp_path / "x.yaml", "a header")
    assert load_suite(tmp_path / "x.yaml") == suite


def test_unknown_suite_and_malformed_files_name_the_problem(tmp_path):
    with pytest.raises(ConfigError, match="unknown suite 'nosuch'"):
        load_suite("nosuch")
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios:\n  - {type: a, network: highway, route: mainline, seed: 0, start: 1}\n  - {type: b\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:\d+: invalid YAML"):
        load_suite(bad)
    bad.write_text("scenarios:\n  - {type: a, network: highway, route: mainline, seed: 0, start: 1}\n"
                   "  - {type: b, network: highway, seed: 0, start: 1}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:3: a scenario needs"):
        load_suite(bad)


def _rows(speeds, yaws, agents=None):
    x = y = 0.0
    rows = []
    for i, (v, yaw) in enumerate(zip(speeds, yaws)):
        rows.append({"t": round(100 + 0.1 * i, 1), "ego": [x, y, yaw], "v": v, "progress": 0.1 * v * i,
                     "limit": 13.9, "agents": agents(i, x, y) if agents else [], "signals": []})
        x, y = x + 0.1 * v * math.cos(yaw), y + 0.1 * v * math.sin(yaw)
    return rows


def test_taggers_see_a_left_turn_and_a_lead_vehicle():
    n = 200
    yaws = [0.0] * 30 + [min(1.57, 0.02 * i) for i in range(n - 30)]
    lead = lambda i, x, y: [["lead", "truck", x + 20.0, y, 0.0, 12.0, 2.5, 8.0]]
    w = mining.Window(_rows([8.0] * n, yaws, lead), [], frozenset())
    assert mining.starting_left_turn(w) and not mining.starting_right_turn(w)
    assert mining.behind_long_vehicle(w) and not mining.high_magnitude_speed(w)
    still = mining.Window(_rows([0.0] * n, [0.0] * n, lambda i, x, y: [["q", "vehicle", x + 7, y, 0, 4.5, 1.8, 0]]),
                          [], frozenset())
    assert mining.stationary_in_traffic(still)


def test_lane_changes_come_from_the_lane_samples():
    n = 200
    samples = [mining.LaneSample(round(100 + 0.5 * k, 2), "e1_0" if k < 6 else "e1_1", False, None)
               for k in range(30)]
    w = mining.Window(_rows([20.0] * n, [0.0] * n), samples, frozenset())
    assert mining.changing_lane(w) and mining.high_magnitude_speed(w)


BAD_INPUT = [
    (["eval", "--suite", "nosuch", "--out", "{tmp}/o"], "unknown suite 'nosuch'"),
    (["eval", "--suite", "smoke", "--planner", "teleporter", "--out", "{tmp}/o"], "unknown planner 'teleporter'"),
    (["eval", "--suite", "smoke", "--mode", "sideways", "--out", "{tmp}/o"], "unknown mode 'sideways'"),
    (["eval", "--suite", "smoke", "--workers", "0", "--out", "{tmp}/o"], "--workers must be at least 1"),
    (["eval", "--suite", "smoke", "--workers", "two", "--out", "{tmp}/o"], "--workers 'two' is not an integer"),
    (["eval", "--suite", "smoke", "--out", "{tmp}/afile/o"], "not writable"),
    (["eval", "--suite", "{tmp}/bad.yaml", "--out", "{tmp}/o"], "bad.yaml:3: invalid YAML"),
    (["eval", "--compare", "{tmp}/nothing"], "no results.jsonl"),
]


@pytest.mark.parametrize("args,message", BAD_INPUT, ids=[" ".join(a[:4]) for a, _ in BAD_INPUT])
def test_eval_bad_input_is_one_line_and_exit_2(cli, tmp_path, args, message):
    (tmp_path / "afile").write_text("")
    (tmp_path / "bad.yaml").write_text("scenarios:\n  - {type: a\n")
    result = cli(*(a.replace("{tmp}", str(tmp_path)) for a in args))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_first_per_type_keeps_the_order_and_n_of_each_type():
    suite = load_suite("sumo14-random")
    cut = first_per_type(suite, 2)
    assert cut.types() == suite.types()
    assert all(sum(s.type == t for s in cut.scenarios) == min(2, sum(s.type == t for s in suite.scenarios))
               for t in suite.types())
    assert list(cut.scenarios) == [s for s in suite.scenarios if s in cut.scenarios]
    assert cut.name == "sumo14-random-2per-type"


def test_of_types_keeps_only_those_types_and_names_an_unknown_one():
    suite = load_suite("sumo14-random")
    cut = of_types(suite, ["high_magnitude_speed", "stopping_with_lead"])
    assert cut.types() == ["high_magnitude_speed", "stopping_with_lead"]
    assert list(cut.scenarios) == [s for s in suite.scenarios if s.type in cut.types()]
    with pytest.raises(ConfigError, match="no scenario type 'flying'.*it has: behind_long_vehicle"):
        of_types(suite, ["high_magnitude_speed", "flying"])


def test_the_bundled_hard_suite_has_the_types_and_sizes_of_the_random_suite_of_its_mining():
    hard, rand = load_suite("sumo14-hard"), load_suite("sumo14-random-v1")  # both from seeds 0-9
    assert hard.types() == rand.types() and len(hard.types()) == 14
    count = lambda suite, t: sum(s.type == t for s in suite.scenarios)  # noqa: E731
    assert all(count(hard, t) == count(rand, t) for t in rand.types())
    assert len(set(hard.scenarios)) == len(hard.scenarios)


def test_hardest_takes_the_lowest_scores_and_leaves_out_failed_runs():
    from eval.scenarios.suite_builder import hardest
    pool = Suite("pool", "", tuple(Scenario("starting_left_turn", "grid", "zigzag", seed, 200.0) for seed in range(4)))
    records = [{"kind": "episode", "scenario_id": sc.id, "status": "ok", "scores": {"cls": cls}}
               for sc, cls in zip(pool.scenarios, (0.9, 0.5, 0.7, 0.0))]
    records[3] = {"kind": "episode", "scenario_id": pool.scenarios[3].id, "status": "crash", "scores": None}
    assert hardest(pool, records, 2) == [pool.scenarios[1], pool.scenarios[2]]


def test_suite_builder_writes_smoke_only_from_seed_zero(tmp_path, monkeypatch):
    from eval.scenarios import suite_builder

    def fake_mine(out, targets, seeds, workers, timeout, progress=None):
        return [(Scenario("", "highway", "mainline", seed, 100.0 + 10 * k), ["high_magnitude_speed"])
                for seed in seeds for k in range(3)]

    monkeypatch.setattr(suite_builder, "mine", fake_mine)
    built = suite_builder.build_suites(tmp_path, [1000, 1001], 1, 60.0, with_hard=False, suites_dir=tmp_path)
    assert set(built) == {"sumo14-random"} and not (tmp_path / "smoke.yaml").exists()
    random_suite = load_suite(tmp_path / "sumo14-random.yaml")
    assert {s.seed for s in random_suite.scenarios} <= {1000, 1001} and "seeds 1000-1001" in random_suite.description
    built = suite_builder.build_suites(tmp_path, [0, 1], 1, 60.0, with_hard=False, suites_dir=tmp_path)
    assert {s.seed for s in load_suite(tmp_path / "smoke.yaml").scenarios} == {0}
