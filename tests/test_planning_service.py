"""The planning service batches the LLM calls of concurrent episodes without changing a single answer or score."""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from eval.jobs.planning_service import (REPORT_FILE, TASK_KEY, PlanningServiceError, ServiceProcess,  # noqa: E402
                                        client_for, lane_count, load_planning_model, planning_batcher)
from eval.jobs.results import read_results  # noqa: E402
from tests.conftest import REPO, run_cli  # noqa: E402

FIXTURES = Path(__file__).parent / "fixtures"


def _prompts(model_dir: Path) -> list[str]:
    from agent.instruct.settings import load_prompts

    settings = load_prompts(model_dir / "prompts.yaml")
    rows = [json.loads(line) for line in (FIXTURES / "compact_samples.jsonl").read_text().splitlines()]
    return [settings.prompt(r["instruction"], r["input"]) for r in rows]


def _answer(gen):
    return gen.text, gen.generated_tokens, gen.finish


@pytest.mark.parametrize("lanes", [1, 2])
def test_concurrent_requests_are_decoded_together_with_the_answers_of_one_at_a_time(tiny_compact_model, lanes):
    prompts = _prompts(tiny_compact_model)
    alone = [_answer(load_planning_model(str(tiny_compact_model), None).generate(p)) for p in prompts]
    batching = planning_batcher(str(tiny_compact_model), None, slots=len(prompts), lanes=lanes)
    results: dict[int, object] = {}
    start = threading.Barrier(len(prompts))

    def ask(i: int) -> None:
        start.wait()
        results[i] = batching.submit(prompts[i]).result(timeout=120)

    threads = [threading.Thread(target=ask, args=(i,)) for i in range(len(prompts))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [_answer(results[i]) for i in range(len(prompts))] == alone
    stats = batching.stats()
    assert stats["requests"] == len(prompts) and stats["lanes"] == lanes
    assert stats["rows_per_pass"] > (1.5 if lanes == 1 else 1.0)
    assert all(s > 0 for s in batching.served), "every lane decoded some of the requests"
    assert len(stats["decode_seconds"]) == lanes and all(s > 0 for s in stats["decode_seconds"])


def test_a_service_has_a_lane_per_core_and_at_most_one_per_request():
    assert lane_count(8, cores=2) == 2
    assert lane_count(2, cores=2) == 2
    assert lane_count(8, cores=16) == 8
    assert lane_count(1, cores=2) == 1
    assert lane_count(4, cores=1) == 1
    assert lane_count(8, cores=2, threads=2) == 1  # a model that uses both cores itself
    assert lane_count(8, cores=16, threads=4) == 4


def _ask_and_die(address: str, authkey: bytes, prompt: str) -> None:
    from multiprocessing.connection import Client

    conn = Client(address, family="AF_UNIX", authkey=authkey)
    conn.send((prompt, ""))
    os._exit(0)  # gone before the answer comes


def test_a_dead_service_fails_its_callers_and_is_started_again(tiny_compact_model):
    prompt = _prompts(tiny_compact_model)[0]
    service = ServiceProcess(str(tiny_compact_model), None, slots=2)
    try:
        task = service.attach({"kind": "episode"})
        client = client_for(task)
        expected = _answer(client.generate(prompt))
        # a caller that dies while its request decodes leaves the service serving the others
        info = task[TASK_KEY]
        dying = mp.get_context("spawn").Process(target=_ask_and_die, args=(info["address"], info["authkey"], prompt))
        dying.start()
        dying.join()
        assert _answer(client.generate(prompt)) == expected
        service.proc.kill()
        service.proc.join()
        with pytest.raises(PlanningServiceError, match="died"):
            client.generate(prompt)
        again = service.attach({"kind": "episode"})
        assert service.starts == 2 and again[TASK_KEY]["address"] != info["address"]
        assert _answer(client_for(again).generate(prompt)) == expected
    finally:
        service.stop()
    assert service.served and service.served[-1]["requests"] == 1


def test_a_service_that_cannot_start_gives_each_task_the_reason(tmp_path):
    service = ServiceProcess(str(tmp_path), None)
    task = service.attach({"kind": "episode"})
    with pytest.raises(PlanningServiceError, match="did not start: .*not a model directory"):
        client_for(task)
    assert service.attach({"kind": "episode"})[TASK_KEY] == task[TASK_KEY] and service.starts == 1  # tried once


# ---------------------------------------------------------------- closed loop with the bundled model
EVAL = ("eval", "--suite", "smoke", "--planner", "llm-raw", "--mode", "nr", "--timeout", "1800", "--quiet")


def _scores(out: Path) -> dict:
    return {r["key"]: r["scores"] for r in read_results(out / "results.jsonl") if r["kind"] == "episode"}


def _with_references(source: Path, target: Path) -> Path:
    """A fresh run folder that has the reference runs of `source` already (they are the same for every planner)."""
    target.mkdir(parents=True)
    shutil.copytree(source / "references", target / "references")
    lines = [line for line in (source / "results.jsonl").read_text().splitlines() if '"kind": "reference"' in line]
    (target / "results.jsonl").write_text("".join(line + "\n" for line in lines))
    return target


@pytest.fixture(scope="module")
def unbatched(tmp_path_factory) -> Path:
    """One worker: every episode loads the bundled model itself (no planning service)."""
    out = tmp_path_factory.mktemp("unbatched")
    result = run_cli(*EVAL, "--workers", "1", "--out", str(out), timeout=1200)
    assert result.returncode == 0, result.stderr + result.stdout
    assert not (out / REPORT_FILE).exists()
    return out


def test_batched_episodes_score_as_unbatched_ones_and_a_killed_batch_resumes(unbatched, tmp_path):
    out = _with_references(unbatched, tmp_path / "batched")
    args = [sys.executable, "-m", "sumo_drive.cli", *EVAL, "--workers", "3", "--out", str(out)]
    proc = subprocess.Popen(args, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    n_refs = len(read_results(out / "results.jsonl"))
    deadline = time.monotonic() + 900
    while proc.poll() is None and len(read_results(out / "results.jsonl")) < n_refs + 1:
        assert time.monotonic() < deadline, "no episode finished"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch, its workers and its planning service
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the batch finished before it could be killed"
    rerun = run_cli(*EVAL, "--workers", "3", "--out", str(out), timeout=1200)
    assert rerun.returncode == 0, rerun.stderr + rerun.stdout
    keys = [r["key"] for r in read_results(out / "results.jsonl")]
    assert len(keys) == len(set(keys)) == len(read_results(unbatched / "results.jsonl"))
    assert _scores(out) == _scores(unbatched)
    report = json.loads((out / REPORT_FILE).read_text())
    served = report["processes"][0]
    assert report["starts"] == 1 and served["requests"] >= 30
    # decoded together: several rows in a pass, or several lanes at work (each may hold one row at a time)
    lanes = served["decode_seconds"]
    assert served["rows_per_pass"] > 1.0 or (len(lanes) > 1 and min(lanes) > 0)


def test_ray_backend_plans_through_a_planning_actor_with_the_same_scores(unbatched, tmp_path):
    pytest.importorskip("ray")
    out = _with_references(unbatched, tmp_path / "ray")
    result = run_cli(*EVAL, "--workers", "2", "--backend", "ray", "--types", "high_magnitude_speed,changing_lane",
                     "--out", str(out), timeout=1200)
    assert result.returncode == 0, result.stderr + result.stdout
    got = _scores(out)
    assert len(got) == 2 and got == {k: v for k, v in _scores(unbatched).items() if k in got}
