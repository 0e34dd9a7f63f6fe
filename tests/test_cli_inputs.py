"""Bad input for dataset, train, init-model, eval, render and run: exit 2, one line naming the file or value.

Every case runs the CLI in a fresh process, as a user would; nothing may print a traceback, and a failed command
leaves no half-written output behind.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from tests.conftest import REPO

ERROR_LINE = re.compile(r"^sumo-drive: error: ")
SAMPLES = REPO / "tests" / "fixtures" / "compact_samples.jsonl"


@pytest.fixture(scope="module")
def tmp(tmp_path_factory, tiny_compact_model) -> Path:
    """The files the cases point at."""
    root = tmp_path_factory.mktemp("bad_inputs")
    lines = SAMPLES.read_text().splitlines()
    good = root / "good_data"
    good.mkdir()
    (good / "train.jsonl").write_text("\n".join(lines) + "\n")
    (good / "validation.jsonl").write_text(lines[0] + "\n")
    (root / "no_train").mkdir()
    (root / "no_train" / "validation.jsonl").write_text(lines[0] + "\n")
    for name, train, validation in [("bad_json", lines + ["{broken"], lines[:1]),
                                    ("bad_validation", lines, [lines[0], lines[1], '{"instruction": 1}'])]:
        (root / name).mkdir()
        (root / name / "train.jsonl").write_text("\n".join(train) + "\n")
        (root / name / "validation.jsonl").write_text("\n".join(validation) + "\n")
    shutil.copytree(tiny_compact_model, root / "no_config")
    (root / "no_config" / "config.json").unlink()
    (root / "pickled").mkdir()
    shutil.copy(tiny_compact_model / "config.json", root / "pickled")
    (root / "pickled" / "pytorch_model.bin").write_bytes(b"\x80\x04\x95 not loaded: pickles are refused")
    shutil.copytree(tiny_compact_model, root / "base")
    (root / "full").mkdir()
    (root / "full" / "keep.txt").write_text("mine\n")
    (root / "prompts_bad_yaml.yaml").write_text("rules: {max_step: 25.0}\n  template: x\n")
    (root / "prompts_list.yaml").write_text("- template\n- system\n")
    (root / "suite_tab.yaml").write_text("name: t\nscenarios:\n\t- {type: a}\n")
    (root / "suite_fields.yaml").write_text("name: f\nscenarios:\n  - {type: a, network: highway, route: mainline, "
                                            "seed: 0, start: 93.3}\n  - {type: b, network: highway}\n")
    (root / "suite_seed.yaml").write_text("name: s\nscenarios:\n  - {type: a, network: highway, route: mainline, "
                                          "seed: zero, start: 93.3}\n")
    (root / "empty_run").mkdir()
    return root


CASES = {
    # dataset
    "dataset unknown net in a list": (["dataset", "--nets", "intersection,atlantis"], "unknown network 'atlantis'"),
    "dataset empty seed range": (["dataset", "--seeds", "5-2"], "--seeds '5-2': the range 5-2 runs backwards"),
    "dataset seed list with a hole": (["dataset", "--seeds", "1,,2"], "--seeds '1,,2'"),
    "dataset missing prompts": (["dataset", "--prompts", "{tmp}/absent.yaml"], "absent.yaml: file not found"),
    "dataset malformed prompts": (["dataset", "--prompts", "{tmp}/prompts_bad_yaml.yaml"],
                                  "prompts_bad_yaml.yaml:2: invalid YAML"),
    "dataset prompts not a mapping": (["dataset", "--prompts", "{tmp}/prompts_list.yaml"],
                                      "prompts_list.yaml: expected a mapping"),
    "dataset prompts is a folder": (["dataset", "--prompts", "{tmp}"], "cannot read"),
    # train
    "train missing data": (["train", "--data", "{tmp}/absent", "--base", "{tmp}/base"],
                           "absent: data directory not found"),
    "train no train.jsonl": (["train", "--data", "{tmp}/no_train", "--base", "{tmp}/base"],
                             "no_train/train.jsonl: data file not found"),
    "train malformed line": (["train", "--data", "{tmp}/bad_json", "--base", "{tmp}/base"],
                             "bad_json/train.jsonl:4: not valid JSON"),
    "train bad validation line": (["train", "--data", "{tmp}/bad_validation", "--base", "{tmp}/base"],
                                  "bad_validation/validation.jsonl:3: expected a JSON object"),
    "train base without config": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/no_config"],
                                  "no_config: not a model directory (no config.json)"),
    "train pickle base": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/pickled"],
                          "found pytorch_model.bin: pickle checkpoints are refused"),
    "train lr zero": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/base", "--lr", "0"],
                      "--lr must be a positive finite number, got 0"),
    "train lr inf": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/base", "--lr", "inf"],
                     "--lr must be a positive finite number, got inf"),
    "train lr nan": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/base", "--lr", "nan"],
                     "--lr must be a positive finite number, got nan"),
    "train lr overflow": (["train", "--data", "{tmp}/good_data", "--base", "{tmp}/base", "--lr", "1e400"],
                          "--lr must be a positive finite number, got 1e400"),
    # init-model
    "init-model missing data": (["init-model", "--data", "{tmp}/absent"], "absent/train.jsonl: data file not found"),
    "init-model hidden vs heads": (["init-model", "--data", "{tmp}/good_data", "--hidden", "30", "--heads", "4"],
                                   "--hidden 30 is not a multiple of --heads 4"),
    "init-model hidden zero": (["init-model", "--data", "{tmp}/good_data", "--hidden", "0"],
                               "--hidden must be at least 1, got 0"),
    # eval
    "eval unknown suite name": (["eval", "--suite", "no-such-suite"], "unknown suite 'no-such-suite'"),
    "eval missing suite file": (["eval", "--suite", "{tmp}/absent.yaml"], "absent.yaml: file not found"),
    "eval unknown planner in a list": (["eval", "--planner", "rule,teleporter"], "unknown planner 'teleporter'"),
    "eval empty planner": (["eval", "--planner", ""], "unknown planner ''"),
    "eval suite with a tab": (["eval", "--suite", "{tmp}/suite_tab.yaml"], "suite_tab.yaml:3: invalid YAML"),
    "eval suite entry missing fields": (["eval", "--suite", "{tmp}/suite_fields.yaml"],
                                        "suite_fields.yaml:4: a scenario needs"),
    "eval suite bad seed": (["eval", "--suite", "{tmp}/suite_seed.yaml"],
                            "suite_seed.yaml:3: seed must be an integer"),
    "eval llm missing model": (["eval", "--planner", "llm", "--model", "{tmp}/absent_model"],
                               "absent_model: model directory not found"),
    "eval hybrid pickle model": (["eval", "--planner", "rule,hybrid", "--model", "{tmp}/pickled"],
                                 "pickle checkpoints are refused"),
    # render
    "render missing run dir": (["render", "{tmp}/absent_run", "--out", "{tmp}/frame.png"],
                               "absent_run: run directory not found"),
    "render run dir without a log": (["render", "{tmp}/empty_run", "--out", "{tmp}/frame.gif"], "no log.jsonl"),
    "render every zero": (["render", "{tmp}/empty_run", "--out", "{tmp}/frame.gif", "--every", "0"],
                          "--every must be at least 1"),
    # run
    "run llm missing model": (["run", "--planner", "llm", "--model", "/nonexistent"],
                              "/nonexistent: model directory not found"),
}
WITH_OUT = ("dataset", "train", "init-model", "eval")


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_naming_it_and_exit_2(cli, tmp, name):
    args, message = CASES[name]
    args = [a.replace("{tmp}", str(tmp)) for a in args]
    out = tmp / "out" / name.replace(" ", "_")
    if args[0] in WITH_OUT:
        args += ["--out", str(out)]
    if args[0] in ("dataset", "train", "eval", "run"):
        args.append("--quiet")
    result = cli(*args, timeout=120)
    assert result.returncode == 2, result.stderr + result.stdout
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert ERROR_LINE.match(lines[0]) and message in lines[0], lines[0]
    if args[0] in ("train", "init-model"):
        assert not out.exists() or not any(out.iterdir()), f"{out} was left behind"


def test_init_model_into_a_non_empty_folder_keeps_it(cli, tmp):
    result = cli("init-model", "--data", str(tmp / "good_data"), "--out", str(tmp / "full"), "--hidden", "32",
                 "--heads", "2")
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and ERROR_LINE.match(lines[0]) and f"{tmp / 'full'}: not empty" in lines[0], result.stderr
    assert sorted(p.name for p in (tmp / "full").iterdir()) == ["keep.txt"]
    assert (tmp / "full" / "keep.txt").read_text() == "mine\n"


def test_train_without_quiet_prints_the_same_single_line(cli, tmp):
    """The progress display must not add lines around the error when stderr is not a terminal."""
    result = cli("train", "--data", str(tmp / "absent"), "--base", str(tmp / "base"), "--out", str(tmp / "o"))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"sumo-drive: error: {tmp / 'absent'}: data directory not found"]
