"""A process killed with SIGKILL loses only the work in flight: the dataset command and training resume on a rerun."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import REPO, run_cli

SEEDS = range(10)  # seed 8 is validation, 9 test, the rest train
DATASET_ARGS = ("dataset", "--nets", "intersection", "--seeds", f"{SEEDS[0]}-{SEEDS[-1]}", "--duration", "12",
                "--workers", "1", "--quiet")


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sumo_drive.cli", *args], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _kill_when(proc: subprocess.Popen, ready, timeout: float = 120.0) -> None:
    """SIGKILL the child (and anything it started) as soon as ready() holds; fail if it ended first."""
    deadline = time.monotonic() + timeout
    while not ready():
        if proc.poll() is not None:
            pytest.fail(f"the command ended (exit {proc.returncode}) before it could be killed: "
                        f"{proc.stderr.read()[-2000:]}")
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            pytest.fail("the command made no progress before the timeout")
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL


def _shards(out: Path) -> list[Path]:
    return sorted((out / "episodes").glob("*.jsonl")) if (out / "episodes").is_dir() else []


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dataset_straight")
    result = run_cli(*DATASET_ARGS, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def test_dataset_killed_mid_run_resumes_to_the_same_splits(tmp_path, uninterrupted):
    out = tmp_path / "data"
    proc = _start(*DATASET_ARGS, "--out", str(out))
    _kill_when(proc, lambda: len(_shards(out)) >= 1)
    done = {p.name for p in _shards(out)}
    assert 1 <= len(done) < len(SEEDS), "every episode finished before the kill"
    # a shard write cut short leaves a partial .tmp next to the finished shards: it must not count
    missing = next(s for s in SEEDS if f"intersection__s{s}.jsonl" not in done)
    (out / "episodes" / f"intersection__s{missing}.tmp").write_text('{"instruction": "cut sh')

    rerun = run_cli(*DATASET_ARGS, "--out", str(out))
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes_driven_now"] == len(SEEDS) - len(done)
    assert summary["episodes"] == {"completed": len(SEEDS)}
    assert [p.name for p in _shards(out)] == sorted(f"intersection__s{s}.jsonl" for s in SEEDS)
    for split in ("train", "validation", "test"):
        lines = (out / f"{split}.jsonl").read_text().splitlines()
        assert lines, split
        assert len(lines) == len(set(lines)), f"duplicate lines in {split}.jsonl"
        assert (out / f"{split}.jsonl").read_text() == (uninterrupted / f"{split}.jsonl").read_text(), split
    rows = [json.loads(line) for line in (out / "train.jsonl").read_text().splitlines()]
    assert {r["meta"]["seed"] for r in rows} == {s for s in SEEDS if s % 10 < 8}


def _train_data(path: Path, repeats: int = 8) -> Path:
    path.mkdir(parents=True)
    lines = (REPO / "tests" / "fixtures" / "compact_samples.jsonl").read_text().splitlines()
    (path / "train.jsonl").write_text("\n".join(lines * repeats) + "\n")
    (path / "validation.jsonl").write_text("\n".join(lines) + "\n")
    return path


STEPS = 16


def test_training_killed_after_a_checkpoint_resumes_to_the_full_step_count(tmp_path, tiny_compact_model):
    pytest.importorskip("torch")
    from agent.llm.model import load_model

    data = _train_data(tmp_path / "data", repeats=6)
    out = tmp_path / "model"
    args = ("train", "--data", str(data), "--base", str(tiny_compact_model), "--out", str(out), "--full",
            "--max-steps", str(STEPS), "--epochs", "2", "--checkpoint-every", "2", "--batch-size", "1",
            "--grad-accum", "1", "--precision", "fp32", "--quiet", "--prompts", "prompts/compact.yaml")
    state = out / "checkpoint" / "state.json"
    proc = _start(*args)
    _kill_when(proc, state.is_file)
    step = json.loads(state.read_text())["step"]
    assert 2 <= step < STEPS and not (out / "training.json").exists()

    fresh = run_cli(*args)  # without --resume the checkpoint is neither overwritten nor deleted
    assert fresh.returncode == 2
    lines = fresh.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sumo-drive: error:") and str(out) in lines[0], fresh.stderr
    assert "not empty" in lines[0] and "Traceback" not in fresh.stderr
    assert state.is_file()

    resumed = run_cli(*args, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads((out / "training.json").read_text())
    assert summary["steps"] == STEPS and len(summary["validation_losses"]) == 1
    assert not (out / "checkpoint").exists() and not (out / "checkpoint.writing").exists()
    assert (out / "prompts.yaml").read_text() == (REPO / "prompts" / "compact.yaml").read_text()
    lm = load_model(out, device="cpu", dtype="float32")
    assert lm.model.config.hidden_size == 32


def test_resume_without_a_checkpoint_is_one_line_exit_2(tmp_path, tiny_compact_model):
    data = _train_data(tmp_path / "data", repeats=1)
    out = tmp_path / "model"
    shutil.copytree(tiny_compact_model, out)  # a finished model folder: nothing to resume
    result = run_cli("train", "--data", str(data), "--base", str(tiny_compact_model), "--out", str(out), "--full",
                     "--resume", "--quiet", "--prompts", "prompts/compact.yaml")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "no checkpoint to resume from" in lines[0], result.stderr
