"""The rule planner and the monitors behave exactly as recorded in tests/fixtures/rule_planner_golden.json.gz: the
same plans (poses to 1e-12), chains and plan metadata on the benchmark's scenes, with and without a candidate, on
synthetic scenes and drives, and the same metrics and events on fixed closed-loop episodes.

A change that is meant to change behaviour re-records the fixture: `python -m tests.rule_planner_golden --write`.
"""
import subprocess
import sys

import pytest

from tests import rule_planner_golden as golden
from tests.conftest import REPO

HINT = "if the change is intended, re-record with: python -m tests.rule_planner_golden --write"


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """(expected, actual): the fixture and a fresh recording (in its own process: libsumo holds one simulation)."""
    out = tmp_path_factory.mktemp("golden") / "now.json.gz"
    result = subprocess.run([sys.executable, "-m", "tests.rule_planner_golden", "--out", str(out)],
                            capture_output=True, text=True, cwd=REPO, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return golden.read(golden.FIXTURE), golden.read(out)


@pytest.mark.parametrize("part", ["bench_plans", "bench_candidate_plans", "synthetic_plans", "synthetic_drives",
                                  "expert_drives", "episodes"])
def test_matches_the_recording(recordings, part):
    expected, actual = recordings
    diff = golden.differences(expected[part], actual[part], part)
    assert not diff, "\n".join(diff + [HINT])


def test_the_comparison_sees_a_changed_pose_chain_or_metric():
    plan = {"poses": [[1.0, 2.0, 0.1]], "chain": "keep lane", "meta": {"score": 0.9, "proposal": "path0"}}
    assert golden.differences(plan, {**plan, "poses": [[1.0, 2.0, 0.1 + 1e-13]]}) == []
    assert golden.differences(plan, {**plan, "poses": [[1.0, 2.0 + 1e-9, 0.1]]}) == [
        ".poses[0][1]: 2.0 != 2.000000001"]
    assert golden.differences(plan, {**plan, "chain": "keep lane."}) == [".chain: 'keep lane' != 'keep lane.'"]
    assert golden.differences(plan, {**plan, "meta": {"score": 0.9}}) == [".meta: keys ['proposal'] differ"]
    assert golden.differences({"m": 1}, {"m": 1.0}) == [".m: 1 != 1.0"]
