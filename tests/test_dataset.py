"""Dataset building: futures from later planning instants, splits, dedupe, ablations; one tiny CLI run."""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from agent.instruct.parse import parse_output
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.planners.rule import RulePlanner
from agent.types import Pose, SpeedHold, TrafficLight
from eval.dataset.builder import (RECOVERY_WINDOW, SCENARIO_TAGS, DatasetJob, RuleLabeller, SampleOptions,
                                  after_release, dedupe_key, episode_samples, expert_futures, labelled_samples,
                                  merge, recovery_hold, route_for, shard_path, split_of)
from tests.conftest import run_cli
from tests.synthetic_scenes import scene, vehicle

S = load_prompts()
META = {"network": "synthetic", "route": "r", "seed": 0, "split": "train"}


def drive(n: int = 21, speed: float = 10.0, heading: float = 0.3, agents=()) -> list:
    """Scenes every 0.5 s of an ego driving straight at `speed` along `heading` in the world."""
    c, s = np.cos(heading), np.sin(heading)
    return [dataclasses.replace(scene(speed=speed, agents=agents), time=100.0 + 0.5 * k,
                                ego_world=Pose(speed * 0.5 * k * c, speed * 0.5 * k * s, heading)) for k in range(n)]


def test_futures_come_from_later_instants_in_the_ego_frame():
    futures = expert_futures(drive())
    assert sorted(futures) == [0, 1, 2, 3, 4]  # 16 later instants needed
    np.testing.assert_allclose(futures[0][:, 0], 5.0 * np.arange(1, 17), atol=1e-9)
    np.testing.assert_allclose(futures[0][:, 1:], 0.0, atol=1e-9)


def test_a_gap_in_the_instants_means_no_future():
    scenes = drive()
    del scenes[10]
    assert sorted(expert_futures(scenes)) == []


def test_split_by_seed():
    assert [split_of(s) for s in (0, 7, 8, 9, 18, 19, 20)] == ["train", "train", "validation", "test", "validation",
                                                             "test", "train"]


def test_a_cyclist_ahead_in_the_lane_is_tagged_vru_ahead_and_one_beside_it_is_not():
    def tags(y):
        bike = vehicle("b", 12.0, y, vx=5.0, length=1.6, width=0.6, category="bicycle")
        return episode_samples(drive(agents=(bike,)), S, SampleOptions(), META)[0]["meta"]["tags"]
    ahead, beside = tags(0.0), tags(3.2)
    assert "vru_ahead" in ahead and "vru_near" in ahead
    assert "vru_ahead" not in beside and "vru_near" in beside


def test_waiting_at_a_red_light_is_tagged_and_moving_off_or_waiting_at_green_is_not():
    def tags(light, accel):
        """The ego stands at the stop line, then drives off at `accel` m/s^2 (0: it stays)."""
        scenes = [dataclasses.replace(s, traffic_light=TrafficLight("tl", 0, light, 1.0),
                                      ego_world=Pose(0.5 * accel * (s.time - 100.0) ** 2, 0.0, 0.0))
                  for s in drive(speed=0.0)]
        return episode_samples(scenes, S, SampleOptions(), META)[0]["meta"]["tags"]
    waiting, moving_off, at_green = tags("red", 0.0), tags("red", 2.0), tags("green", 0.0)
    assert "waiting_at_red" in waiting and "stopped" in waiting
    assert "waiting_at_red" not in moving_off and {"stopped", "signal_red"} <= set(moving_off)
    assert "waiting_at_red" not in at_green and "stopped" in at_green


def test_keep_tags_writes_only_the_tagged_frames_and_every_tag_is_known(tmp_path):
    bike = vehicle("b", 12.0, 0.0, vx=5.0, length=1.6, width=0.6, category="bicycle")
    rows = (episode_samples(drive(agents=(bike,)), S, SampleOptions(), META)[:2]
            + episode_samples(drive(), S, SampleOptions(), META)[:3])
    assert {t for r in rows for t in r["meta"]["tags"]} <= set(SCENARIO_TAGS)
    net = dataclasses.make_dataclass("Net", ["name"])("synthetic")
    path = shard_path(tmp_path, net, 0)
    path.parent.mkdir(parents=True)
    path.write_text("".join(json.dumps({**r, "_key": str(i)}) + "\n" for i, r in enumerate(rows)))

    def kept(tags):
        job = DatasetJob(networks=(net,), seeds=(0,), out=tmp_path, prompts=tmp_path, keep_tags=tags)
        records, stats = merge(job)
        return records["train"], stats.get("not_kept", 0)
    every, _ = kept(())
    mined, left_out = kept(("vru_ahead", "stopped"))
    assert len(every) == 5 and left_out == 3
    assert len(mined) == 2 and all("vru_ahead" in r["meta"]["tags"] for r in mined)


def test_samples_and_ablations():
    scenes = drive()
    (full, *_) = episode_samples(scenes, S, SampleOptions(), META)
    assert set(full) == {"instruction", "input", "output", "meta"}
    assert full["meta"]["final_action"] == "keep_straight" and full["meta"]["time"] == 100.0
    assert full["output"].startswith("1. Preliminary action: go straight")
    assert "\nTrajectory:\n[[5.00," in full["output"]
    bare = episode_samples(scenes, S, SampleOptions(chain=False), META)[0]
    assert bare["output"].startswith("Trajectory:\n")
    subset = episode_samples(scenes, S, SampleOptions(steps=(1, 4)), META)[0]["output"].splitlines()
    assert subset[0].startswith("1.") and subset[1].startswith("4.") and len(subset) == 4
    with_plan = episode_samples(scenes, S, SampleOptions(previous_plan=True), META)
    assert len(with_plan) == 4  # the first instant has no previous plan
    assert "Previous plan: [[0.00,0.00,0.00],[5.00,0.00,0.00]," in with_plan[0]["input"]
    assert "Previous plan" not in full["input"]


def test_dedupe_key_ignores_differences_below_one_unit():
    a = {"input": "speed 10.04 at [1.2,3.4]", "output": "x"}
    assert dedupe_key(a) == dedupe_key({"input": "speed 10.3 at [1.4,3.1]", "output": "x"})
    assert dedupe_key(a) != dedupe_key({"input": "speed 12.0 at [1.2,3.4]", "output": "x"})


def test_dataset_command_writes_splits_and_resumes(tmp_path):
    out = tmp_path / "data"
    args = ("dataset", "--nets", "intersection", "--seeds", "9", "--duration", "20", "--workers", "1", "--quiet",
            "--out", str(out))
    first = run_cli(*args)
    assert first.returncode == 0, first.stderr
    rows = [json.loads(line) for line in (out / "test.jsonl").read_text().splitlines()]
    assert len(rows) >= 15 and (out / "train.jsonl").read_text() == ""
    assert all(set(r) == {"instruction", "input", "output", "meta"} for r in rows)
    assert {type(v).__name__ for r in rows for v in r["meta"].values()} <= {"str", "int", "float", "list"}
    assert all(r["meta"]["tags"] and r["meta"]["seed"] == 9 for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"]["test"] == len(rows) and summary["episodes_driven_now"] == 1
    again = run_cli(*args)
    assert again.returncode == 0 and json.loads((out / "summary.json").read_text())["episodes_driven_now"] == 0
    assert "samples" in again.stdout


def test_dataset_bad_input_is_one_line_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    bad_yaml = tmp_path / "p.yaml"
    bad_yaml.write_text("rules: [1\n")
    cases = [(("--nets", "nowhere"), "unknown network 'nowhere'"), (("--seeds", "3-x"), "--seeds '3-x'"),
             (("--out", str(blocker / "sub")), "cannot write there"), (("--prompts", str(bad_yaml)), "p.yaml:2"),
             (("--steps", "1,7"), "chain steps are 1, 2, 3 and 4"),
             (("--keep-tags", "vru_ahead,bikes"), "unknown tag 'bikes'")]
    for extra, message in cases:
        result = run_cli("dataset", "--out", str(tmp_path / "o"), *extra)
        assert result.returncode == 2, (extra, result.stderr)
        assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_dataset_refuses_the_held_out_suites_seeds(tmp_path):
    from eval.scenarios.suite import held_out_seeds
    from sumo_drive.cli import build_parser
    from sumo_drive.commands.common import parse_seeds

    held = held_out_seeds()
    net, seeds = sorted(held.items())[0]
    seed = min(seeds)
    result = run_cli("dataset", "--nets", net, "--seeds", f"0,{seed}", "--out", str(tmp_path / "o"))
    assert result.returncode == 2, result.stderr
    assert f"seed {seed} on network '{net}' is held out" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "o" / "episodes").exists()
    default = set(parse_seeds(build_parser().parse_args(["dataset"]).seeds, "--seeds"))
    assert not any(default & s for s in held.values()), held


def test_on_policy_samples_carry_the_rule_planners_plan():
    scenes = drive(n=6)
    labeller = RuleLabeller(S)
    for s in scenes:
        labeller.on_plan(s, None, (s.ego_world.x, s.ego_world.y, s.ego_world.yaw))
    reference = RulePlanner(prompts=S)
    expected = [reference.plan(s).poses for s in scenes]
    rows = labelled_samples(labeller.scenes, labeller.labels, S, SampleOptions(), META)
    assert len(rows) == 6 and all(r["meta"]["label"] == "rule" for r in rows)  # every instant, no future needed
    for row, poses in zip(rows, expected):
        parsed = parse_output(row["output"], S)
        assert parsed.ok
        np.testing.assert_allclose(parsed.poses[:, :2], poses[:, :2], atol=0.006)


def test_dataset_command_with_a_driver_model(tmp_path, tiny_compact_model):
    """An untrained model drives, whatever it answers; every instant is still labelled by the rule planner."""
    out = tmp_path / "data"
    result = run_cli("dataset", "--driver", str(tiny_compact_model), "--nets", "intersection", "--seeds", "9",
                     "--duration", "5", "--workers", "1", "--quiet", "--out", str(out))
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "test.jsonl").read_text().splitlines()]
    compact = load_prompts(tiny_compact_model / "prompts.yaml")
    assert len(rows) >= 8 and all(r["meta"]["label"] == "rule" for r in rows)
    assert all(r["instruction"] == compact.instruction() and parse_output(r["output"], compact).ok for r in rows)


def test_a_driver_on_several_workers_decodes_in_the_planning_service_with_the_same_samples(tmp_path,
                                                                                          tiny_compact_model):
    args = ("dataset", "--driver", str(tiny_compact_model), "--nets", "intersection", "--seeds", "9,19",
            "--duration", "4", "--quiet")
    alone = run_cli(*args, "--workers", "1", "--out", str(tmp_path / "alone"))
    batched = run_cli(*args, "--workers", "2", "--out", str(tmp_path / "batched"))
    assert alone.returncode == 0 and batched.returncode == 0, alone.stderr + batched.stderr
    assert (tmp_path / "batched" / "test.jsonl").read_text() == (tmp_path / "alone" / "test.jsonl").read_text()
    assert not (tmp_path / "alone" / "planning_service.json").exists()
    report = json.loads((tmp_path / "batched" / "planning_service.json").read_text())
    assert report["starts"] == 1 and report["processes"][0]["requests"] >= 16  # 2 episodes x 8 planning instants


def test_driver_reads_its_own_prompts_while_samples_take_another_format(tmp_path, tiny_compact_model):
    """A model trained on compact.yaml collects data for one trained on compact-leader.yaml."""
    out = tmp_path / "data"
    leader = REPO_ROOT / "prompts" / "compact-leader.yaml"
    result = run_cli("dataset", "--driver", str(tiny_compact_model), "--prompts", str(leader), "--nets",
                     "intersection", "--seeds", "9", "--duration", "3", "--workers", "1", "--quiet", "--out", str(out))
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "test.jsonl").read_text().splitlines()]
    assert rows and all(r["input"].splitlines()[-1].startswith("Leader: ") for r in rows)
    assert all(r["instruction"] == load_prompts(leader).instruction() for r in rows)


def test_driver_bad_input_is_one_line_exit_2(tmp_path, tiny_compact_model):
    cases = [(("--driver", str(tmp_path)), "no model.safetensors there"),
             (("--driver", str(tiny_compact_model), "--previous-plan"), "does not combine with --driver"),
             (("--driver", str(tiny_compact_model), "--recoveries"), "does not combine with --driver"),
             (("--driver", str(tiny_compact_model), "--lapses"), "does not combine with --driver")]
    for extra, message in cases:
        result = run_cli("dataset", "--out", str(tmp_path / "o"), *extra)
        assert result.returncode == 2, (extra, result.stderr)
        assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_recovery_holds_are_seeded_and_long_enough_to_creep_before_the_release():
    holds = [recovery_hold(seed) for seed in range(200)]
    assert recovery_hold(7) == recovery_hold(7) and len(set(holds)) > 150
    assert all(h.start == 0.0 and 5.5 <= h.duration <= 8.0 and 0.0 <= h.speed <= 2.5 for h in holds)
    assert 0.15 < sum(h.speed == 0.0 for h in holds) / len(holds) < 0.45  # stops and creeps both


def test_after_release_keeps_only_the_window_after_the_release():
    records = [{"meta": {"time": 100.0 + 0.5 * k}} for k in range(60)]
    kept = after_release(records, 100.0, SpeedHold(0.0, 6.0, 1.0))
    assert [r["meta"]["released"] for r in kept] == [0.5 * k for k in range(int(RECOVERY_WINDOW / 0.5))]
    assert kept[0]["meta"]["time"] == 106.0


def _expert_speeds(seed: int, holds: tuple) -> dict[float, float]:
    """Ego speed at each planning instant (s after the take-over) of SUMO's driver on the intersection."""
    from agent.episode import Episode, EpisodeConfig, SceneRecorder
    from agent.networks import bundled_networks
    from agent.planners.simple import ExpertPlanner

    net = bundled_networks()["intersection"]
    recorder = SceneRecorder()
    config = EpisodeConfig(network=net, route=route_for(net, seed), seed=seed, duration=10.0, expert_holds=holds)
    assert Episode(config, ExpertPlanner(), (recorder,)).run().status == "completed"
    start = recorder.scenes[0].time
    return {round(s.time - start, 1): s.ego.speed for s in recorder.scenes}


def test_a_held_expert_creeps_until_the_release_and_then_drives_on():
    held = _expert_speeds(202, (SpeedHold(0.0, 6.0, 1.0),))
    free = _expert_speeds(202, ())
    creeping = [t for t in held if 4.0 <= t < 6.0]
    assert creeping and all(held[t] <= 1.05 for t in creeping)
    assert all(free[t] > 3.0 for t in creeping)  # the same seed without the hold does not creep
    assert held[9.5] > 3.0 and held[9.5] > held[6.5] + 2.0


def test_recovery_samples_move_off_from_the_held_speed(tmp_path):
    out = tmp_path / "data"
    compact = REPO_ROOT / "prompts" / "compact.yaml"
    result = run_cli("dataset", "--recoveries", "--nets", "intersection", "--seeds", "202", "--duration", "24",
                     "--prompts", str(compact), "--workers", "1", "--quiet", "--out", str(out))
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "train.jsonl").read_text().splitlines()]
    assert len(rows) >= 12 and all(0.0 <= r["meta"]["released"] < RECOVERY_WINDOW for r in rows)
    first = min(rows, key=lambda r: r["meta"]["released"])
    assert first["meta"]["released"] == 0.0
    speed = float(first["input"].split("speed ", 1)[1].split(",", 1)[0])
    assert speed <= recovery_hold(202).speed + 0.2
    poses = parse_output(first["output"], load_prompts(compact)).poses
    steps = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], poses[:, :2]]), axis=0), axis=1)
    assert steps[3] > steps[0] + 0.5 and first["meta"]["final_action"].startswith("accelerate")
