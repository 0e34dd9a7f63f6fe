"""One YAML edit ("never exceed 90% of the speed limit") reaches the rule planner's driving and chain and the
chain labeller's data, end to end through the CLI."""
from __future__ import annotations

import json
import re

import yaml

from agent.instruct.parse import parse_chain
from agent.instruct.settings import DEFAULT_PROMPTS, PROMPTS_ENV, load_prompts
from agent.planners import make_planner
from tests.conftest import run_cli
from tests.synthetic_scenes import scene


def prompts_at(tmp_path, fraction: float):
    data = yaml.safe_load(DEFAULT_PROMPTS.read_text())
    data["rules"]["speed_limit_fraction"] = fraction
    path = tmp_path / "prompts.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def highest_speed_share(tmp_path, env: dict | None, name: str) -> tuple[float, list[str]]:
    """The highest speed / limit after the first 5 s of an arterial drive, and the chains of that time."""
    out = tmp_path / name
    result = run_cli("run", "--quiet", "--net", "arterial", "--route", "eastbound", "--planner", "rule", "--seed", "0",
                     "--duration", "20", "--out", str(out), env=env)
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()][50:]  # 5 s to slow down
    return max(r["v"] / r["limit"] for r in rows if r["limit"]), [r["chain"] for r in rows if "chain" in r]


def test_rule_planner_follows_the_yaml_speed_fraction(tmp_path, monkeypatch):
    path = prompts_at(tmp_path, 0.9)
    share_default, _ = highest_speed_share(tmp_path, None, "default")
    share_90, chains = highest_speed_share(tmp_path, {PROMPTS_ENV: str(path)}, "ninety")
    assert share_default > 0.93  # the default drives close to the limit
    assert share_90 <= 0.905  # the edited instruction caps it at 90%
    settings = load_prompts(path)
    parsed = [parse_chain(c, settings) for c in chains]
    assert all(p is not None and p.final is not None and p.speed_limit is not None for p in parsed)
    assert {p.speed_limit for p in parsed} <= {"safe", "approaching"}  # it never exceeds its own rule
    monkeypatch.setenv(PROMPTS_ENV, str(path))
    assert make_planner("rule").config.speed_limit_fraction == 0.9


def test_rule_planner_chain_uses_the_same_settings(tmp_path):
    from agent.planners.rule import RulePlanner

    strict = load_prompts(prompts_at(tmp_path, 0.9))
    fast = scene(speed=13.0)  # 94% of 13.89 m/s
    assert "Speed limit: exceeded, decelerate" in RulePlanner(prompts=strict).plan(fast).chain
    assert "Speed limit: exceeded" not in RulePlanner(prompts=load_prompts(DEFAULT_PROMPTS)).plan(fast).chain


def test_new_data_follow_the_yaml_speed_fraction(tmp_path):
    """The dataset's expert aims at the fraction of the limit (at 100 % SUMO's driver runs at the limit, above
    90 %), and the chain labels each frame against the fraction."""
    path = prompts_at(tmp_path, 0.9)
    out = tmp_path / "data"
    result = run_cli("dataset", "--nets", "highway", "--seeds", "9", "--duration", "20", "--workers", "1", "--quiet",
                     "--prompts", str(path), "--out", str(out))
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / "test.jsonl").read_text().splitlines()]
    assert rows and all("never exceed 90% of the speed limit" in r["instruction"] for r in rows)
    labelled = {"over": 0, "near": 0}
    for r in rows:
        speed = float(re.search(r"velocity \[([\d.]+),0\.0\]", r["input"]).group(1))
        limit = float(re.search(r"Speed limit: ([\d.]+) m/s", r["input"]).group(1))
        exceeded = "Speed limit: exceeded" in r["output"]
        if speed > 0.9 * limit + 0.1:
            assert exceeded
            labelled["over"] += 1
        elif speed < 0.9 * limit - 0.1:
            assert not exceeded
        labelled["near"] += speed > 0.8 * limit
    assert labelled["over"] == 0 and labelled["near"] > len(rows) / 2
