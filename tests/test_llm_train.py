"""Fine-tuning on a tiny Llama and data made in the test: response-only labels, loss falls, checkpoints resume."""
from __future__ import annotations

import json

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("peft")

from tests.tiny_models import write_data  # noqa: E402

import agent.llm.train as training  # noqa: E402
from agent.llm.model import load_model  # noqa: E402
from agent.llm.train import TrainSettings, collate, encode_example, lr_at, response_loss, train  # noqa: E402
from sumo_drive.cli import main as cli  # noqa: E402


def prompt_of(row):
    return f"### Instruction: {row['instruction']} ### Input: {row['input']} ### Response:"


def _loss(model_dir, data, adapter=None):
    """Mean response loss over train.jsonl."""
    lm = load_model(model_dir, adapter, dtype="float32", device="cpu")
    rows = training.read_split(data / "train.jsonl")
    batches = [collate([encode_example(lm.tokenizer, prompt_of(r), r["output"])], 1, "cpu") for r in rows]
    with torch.no_grad():
        return sum(float(response_loss(lm.model, b)) for b in batches) / len(batches)


def test_labels_cover_the_response_and_eos_although_pad_is_eos(tiny_base):
    tok = load_model(tiny_base, device="cpu", dtype="float32").tokenizer
    assert tok.pad_token_id == tok.eos_token_id
    example = encode_example(tok, "### Input: speed 1.2 ### Response:", " go straight")
    prompt = len(tok("### Input: speed 1.2 ### Response:")["input_ids"])
    assert example.labels[:prompt] == [-100] * prompt
    assert example.labels[prompt:] == example.ids[prompt:] and example.labels[-1] == tok.eos_token_id
    batch = collate([example, encode_example(tok, "x", " y")], tok.pad_token_id, "cpu")
    assert batch["labels"][0, -1] == tok.eos_token_id and batch["labels"][1, -1] == -100


def test_schedule_warms_up_then_decays_to_min_lr():
    lrs = [lr_at(s, 40, 10, 5e-5, 5e-6) for s in range(40)]
    assert lrs[0] == pytest.approx(5e-6) and lrs[9] == pytest.approx(5e-5)
    assert all(a >= b for a, b in zip(lrs[9:], lrs[10:])) and lrs[-1] == pytest.approx(5e-6)


@pytest.mark.parametrize("full", [False, True])
def test_a_few_steps_lower_the_loss(tiny_base, tmp_path, full):
    data = write_data(tmp_path / "data")
    before = _loss(tiny_base, data)
    settings = TrainSettings(full=full, rank=8, lr=3e-2 if not full else 1e-2, min_lr=1e-3, epochs=3,
                             warmup_epochs=0.5, grad_accum=1, precision="fp32")
    result = train(data, tiny_base, tmp_path / "out", prompt_of, settings)
    after = _loss(tmp_path / "out", data) if full else _loss(tiny_base, data, tmp_path / "out")
    assert after < before - 2
    assert result.steps == 18 and len(result.validation_losses) == 3 and result.tokens_per_s > 0
    summary = json.loads((tmp_path / "out" / "training.json").read_text())
    assert summary["validation_losses"] == result.validation_losses
    assert not (tmp_path / "out" / "checkpoint").exists()


def _adapter(out):
    from safetensors.torch import load_file
    return load_file(out / "adapter_model.safetensors")


def _interrupt_at_first_checkpoint(args: list[str], monkeypatch) -> None:
    """Run the train command until it has written its first checkpoint, then stop it as Ctrl-C would."""
    save = training._save_checkpoint

    def save_then_stop(*a, **k):
        save(*a, **k)
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "_save_checkpoint", save_then_stop)
    assert cli(args) == 130
    monkeypatch.setattr(training, "_save_checkpoint", save)


def test_train_command_resumes_from_a_checkpoint(tiny_base, tmp_path, monkeypatch):
    data = write_data(tmp_path / "data")
    args = ["train", "--data", str(data), "--base", str(tiny_base), "--epochs", "2", "--lr", "1e-2",
            "--rank", "4", "--checkpoint-every", "2", "--precision", "fp32", "--quiet"]
    assert cli(args + ["--out", str(tmp_path / "straight")]) == 0
    interrupted = tmp_path / "interrupted"
    _interrupt_at_first_checkpoint(args + ["--out", str(interrupted)], monkeypatch)
    assert json.loads((interrupted / "checkpoint" / "state.json").read_text())["step"] == 2
    assert cli(args + ["--out", str(interrupted)]) == 2  # no --resume: the folder is not empty
    assert cli(args + ["--out", str(interrupted), "--resume"]) == 0
    straight, resumed = _adapter(tmp_path / "straight"), _adapter(interrupted)
    assert straight.keys() == resumed.keys()
    assert all(torch.allclose(straight[k], resumed[k], atol=1e-6) for k in straight)
    summary = json.loads((interrupted / "training.json").read_text())
    assert summary["steps"] == 6 and len(summary["validation_losses"]) == 2


def test_a_resumed_run_may_stop_earlier_but_not_change_what_it_learns(tiny_base, tmp_path, monkeypatch):
    data = write_data(tmp_path / "data")
    args = ["train", "--data", str(data), "--base", str(tiny_base), "--epochs", "2", "--lr", "1e-2",
            "--rank", "4", "--checkpoint-every", "2", "--precision", "fp32", "--quiet"]
    out = tmp_path / "out"
    _interrupt_at_first_checkpoint(args + ["--out", str(out)], monkeypatch)
    assert cli(args + ["--out", str(out), "--resume", "--lr", "1e-3"]) == 2  # another learning rate: refused
    assert cli(args + ["--out", str(out), "--resume", "--max-steps", "2"]) == 0  # stop where the checkpoint is
    assert json.loads((out / "training.json").read_text())["steps"] == 2


@pytest.mark.parametrize("change, message", [
    (lambda d: (d / "validation.jsonl").unlink(), "validation.jsonl: data file not found"),
    (lambda d: (d / "train.jsonl").write_text('{"instruction": "a"}\n'), "train.jsonl:1: expected a JSON object"),
    (lambda d: (d / "train.jsonl").write_text("not json\n"), "train.jsonl:1: not valid JSON"),
])
def test_bad_data_is_one_line_and_exit_2(tiny_base, tmp_path, capsys, change, message):
    data = write_data(tmp_path / "data")
    change(data)
    code = cli(["train", "--data", str(data), "--base", str(tiny_base), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1


@pytest.mark.parametrize("extra, message", [
    (["--lr", "-1"], "--lr must be a positive"),
    (["--epochs", "two"], "--epochs 'two' is not an integer"),
    (["--base", "/nonexistent/model"], "/nonexistent/model: model directory not found"),
])
def test_bad_arguments_are_one_line_and_exit_2(tiny_base, tmp_path, capsys, extra, message):
    data = write_data(tmp_path / "data")
    args = ["train", "--data", str(data), "--base", str(tiny_base), "--out", str(tmp_path / "o"), "--quiet"]
    try:
        code = cli(args + extra)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1


def test_several_data_folders_are_pooled(tiny_base, tmp_path):
    first, second = write_data(tmp_path / "a", n_train=6), write_data(tmp_path / "b", n_train=4, n_validation=3)
    events = []
    settings = TrainSettings(rank=4, epochs=1, warmup_epochs=0.0, grad_accum=1, precision="fp32")
    result = train([first, second], tiny_base, tmp_path / "out", prompt_of, settings, report=events.append)
    start = next(e for e in events if e["event"] == "start")
    assert start["examples"] == 10 and result.steps == 10 and len(result.validation_losses) == 1
    missing = tmp_path / "nowhere"
    with pytest.raises(training.ConfigError, match="nowhere: data directory not found"):
        train([first, missing], tiny_base, tmp_path / "out2", prompt_of, settings)


def test_oversampled_tags_repeat_their_rows_and_an_unknown_tag_is_an_error(tiny_base, tmp_path):
    rows = [{"meta": {"tags": ["vru_ahead", "lead_vehicle"]}}, {"meta": {"tags": ["cruise"]}}, {}]
    assert training.oversample_counts(rows, (("vru_ahead", 8), ("lead_vehicle", 3))) == [8, 1, 1]
    assert training.oversample_counts(rows, ()) == [1, 1, 1]
    data = write_data(tmp_path / "data", n_train=6)
    lines = (data / "train.jsonl").read_text().splitlines()
    tagged = [json.dumps({**json.loads(line), "meta": {"tags": ["vru_ahead"]}}) if i < 2 else line
              for i, line in enumerate(lines)]
    (data / "train.jsonl").write_text("\n".join(tagged) + "\n")
    events = []
    settings = TrainSettings(rank=4, epochs=1, warmup_epochs=0.0, grad_accum=1, max_steps=1, precision="fp32",
                             oversample=(("vru_ahead", 4),))
    train(data, tiny_base, tmp_path / "out", prompt_of, settings, report=events.append)
    # two tagged rows count four times each, the other four once
    assert next(e for e in events if e["event"] == "start")["examples"] == 2 * 4 + 4
    with pytest.raises(training.ConfigError, match="no training row is tagged stopped"):
        train(data, tiny_base, tmp_path / "out2", prompt_of, TrainSettings(oversample=(("stopped", 2),)))


def test_a_bad_oversample_spec_is_one_line_and_exit_2(tiny_base, tmp_path, capsys):
    data = write_data(tmp_path / "data")
    args = ["train", "--data", str(data), "--base", str(tiny_base), "--out", str(tmp_path / "o"), "--quiet",
            "--oversample", "vru_ahead"]
    try:
        code = cli(args)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and "--oversample 'vru_ahead': expected TAG=COPIES" in err and err.count("\n") == 1
