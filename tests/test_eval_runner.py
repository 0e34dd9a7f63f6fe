"""Batch jobs on the smoke suite: every job once, resumable after SIGKILL, failures recorded, Ray = local pool."""
import os
import signal
import subprocess
import sys
import time

import pytest

from eval.jobs.results import read_results
from eval.scenarios.suite import Suite, load_suite, save_suite
from tests.conftest import REPO, run_cli

SMOKE = load_suite("smoke")
N_REFS = len({s.reference_id for s in SMOKE.scenarios})


def eval_args(out, *extra):
    return ["eval", "--suite", "smoke", "--out", str(out), *extra]


def keys(out):
    return [r["key"] for r in read_results(out / "results.jsonl")]


def scores(out):
    return {r["key"]: r["scores"] for r in read_results(out / "results.jsonl") if r["kind"] == "episode"}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    result = run_cli(*eval_args(out, "--planner", "rule", "--mode", "all", "--workers", "2"), timeout=900)
    return out, result


def test_smoke_suite_runs_every_job_once_and_writes_reports(local_run):
    out, result = local_run
    assert result.returncode == 0, result.stderr + result.stdout
    records = read_results(out / "results.jsonl")
    assert len(keys(out)) == len(set(keys(out))) == N_REFS + 3 * len(SMOKE.scenarios)
    assert all(r["status"] == "ok" for r in records), [r["reason"] for r in records if r["status"] != "ok"]
    closed = [r["scores"]["cls"] for r in records if r["kind"] == "episode" and r["mode"] != "open"]
    assert all(0.0 <= c <= 1.0 for c in closed) and max(closed) > 0.5
    for name in ("report.csv", "report.md", "types.csv", "types.md"):
        assert (out / name).is_file()
    assert "R-CLS" in (out / "report.md").read_text()
    again = run_cli(*eval_args(out, "--planner", "rule", "--mode", "all"), timeout=300)
    assert again.returncode == 0 and len(keys(out)) == N_REFS + 3 * len(SMOKE.scenarios)  # nothing re-run


def test_ray_backend_gives_the_scores_of_the_local_pool(local_run, tmp_path):
    pytest.importorskip("ray")
    out, _ = local_run
    result = run_cli(*eval_args(tmp_path, "--planner", "rule", "--mode", "all", "--workers", "2", "--backend", "ray"),
                     timeout=900)
    assert result.returncode == 0, result.stderr + result.stdout
    assert scores(tmp_path) == scores(out)


def test_sigkill_then_rerun_finishes_with_every_job_exactly_once(tmp_path):
    args = eval_args(tmp_path, "--planner", "expert,constant", "--mode", "nr")
    proc = subprocess.Popen([sys.executable, "-m", "sumo_drive.cli", *args], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    results = tmp_path / "results.jsonl"
    while proc.poll() is None and len(read_results(results)) < N_REFS + 1:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the batch finished before it could be killed"
    rerun = run_cli(*args, timeout=600)
    assert rerun.returncode == 0, rerun.stderr + rerun.stdout
    expected = N_REFS + 2 * len(SMOKE.scenarios)
    assert len(keys(tmp_path)) == len(set(keys(tmp_path))) == expected
    replayed = [s for k, s in scores(tmp_path).items() if k.endswith("|expert|nr")]
    assert all(s["w_progress"] > 0.99 and s["no_at_fault_collisions"] == 1.0 for s in replayed), replayed


def test_a_failing_scenario_is_recorded_and_the_batch_goes_on(tmp_path):
    good = SMOKE.scenarios[0]
    bad = good.__class__(good.type, good.network, "nowhere", good.seed, good.start)
    save_suite(Suite("mixed", "", (good, bad)), tmp_path / "mixed.yaml")
    out = tmp_path / "run"
    result = run_cli("eval", "--suite", str(tmp_path / "mixed.yaml"), "--planner", "expert", "--mode", "r",
                     "--out", str(out), timeout=600)
    assert result.returncode == 1
    by_key = {r["key"]: r for r in read_results(out / "results.jsonl")}
    assert by_key[f"episode|{good.id}|expert|r"]["status"] == "ok"
    failed = by_key[f"episode|{bad.id}|expert|r"]
    assert failed["status"] == "error" and "unknown route 'nowhere'" in failed["reason"]


def test_a_job_past_its_timeout_is_killed_and_recorded(tmp_path):
    save_suite(Suite("one", "", SMOKE.scenarios[:1]), tmp_path / "one.yaml")
    out = tmp_path / "run"
    result = run_cli("eval", "--suite", str(tmp_path / "one.yaml"), "--planner", "expert", "--mode", "r",
                     "--timeout", "0.01", "--out", str(out), timeout=300)
    assert result.returncode == 1
    records = read_results(out / "results.jsonl")
    assert [r["status"] for r in records] == ["timeout", "error"]
    assert "reference run failed: no result within" in records[1]["reason"]


def test_a_local_ray_instance_binds_to_loopback(monkeypatch):
    """Without --address the Ray backend starts Ray on 127.0.0.1 only (no dashboard) and shuts it down again."""
    import sys
    import types

    calls = {}
    fake = types.SimpleNamespace(
        is_initialized=lambda: False, init=lambda **kw: calls.setdefault("init", kw),
        remote=lambda **kw: (lambda fn: fn), shutdown=lambda: calls.setdefault("shutdown", True))
    monkeypatch.setitem(sys.modules, "ray", fake)
    from eval.jobs.ray_backend import run_ray

    assert list(run_ray([], workers=2, timeout=1.0)) == []
    assert calls["init"]["_node_ip_address"] == "127.0.0.1" and calls["init"]["include_dashboard"] is False
    assert calls["shutdown"]
