"""Model and adapter loading on a tiny Llama built in the test: safetensors only, the base's identity checked."""
from __future__ import annotations

import json
import shutil

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("peft")

from tests.tiny_models import model_dir  # noqa: E402

from agent.llm.model import ModelError, choose_dtype, load_model, save_adapter  # noqa: E402
from agent.llm.train import add_lora  # noqa: E402


def _logits(model, ids):
    with torch.no_grad():
        return model(input_ids=torch.tensor([ids])).logits


def _trained_adapter(base, out):
    """A LoRA adapter with non-zero weights (a fresh one is the identity), saved to `out`."""
    lm = load_model(base, dtype="float32", device="cpu")
    model = add_lora(lm.model, rank=4)
    torch.manual_seed(1)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if "lora_B" in name:
                p.normal_(0, 0.5)
    save_adapter(model, out, lm.base_id, base)
    return lm, model


def test_adapter_round_trip_gives_identical_logits(tiny_base, tmp_path):
    lm, model = _trained_adapter(tiny_base, tmp_path / "adapter")
    ids = lm.tokenizer("speed 5.2 m/s, light red.")["input_ids"]
    model.eval()
    expected = _logits(model, ids)
    loaded = load_model(tiny_base, tmp_path / "adapter", dtype="float32", device="cpu")
    base_only = load_model(tiny_base, dtype="float32", device="cpu")
    assert torch.allclose(_logits(loaded.model, ids), expected, atol=1e-5)
    assert not torch.allclose(_logits(base_only.model, ids), expected, atol=1e-3)  # the adapter does change them
    assert (tmp_path / "adapter" / "adapter_model.safetensors").is_file()


def test_adapter_on_another_base_is_a_one_line_error(tiny_base, tmp_path):
    _trained_adapter(tiny_base, tmp_path / "adapter")
    other = model_dir(tmp_path / "other", rope_theta=500.0)  # same shapes, another model
    with pytest.raises(ModelError, match="trained on another base model") as err:
        load_model(other, tmp_path / "adapter", dtype="float32", device="cpu")
    assert "\n" not in str(err.value)


def test_pickle_checkpoints_are_refused(tiny_base, tmp_path):
    pickled = tmp_path / "pickled"
    shutil.copytree(tiny_base, pickled)
    (pickled / "model.safetensors").unlink()
    torch.save({}, pickled / "pytorch_model.bin")
    with pytest.raises(ModelError, match="no safetensors weights.*pytorch_model.bin.*refused"):
        load_model(pickled, device="cpu")
    adapter = tmp_path / "adapter"
    _trained_adapter(tiny_base, adapter)
    (adapter / "adapter_model.safetensors").rename(adapter / "adapter_model.bin")
    with pytest.raises(ModelError, match="adapter_model.bin"):
        load_model(tiny_base, adapter, device="cpu")


@pytest.mark.parametrize("damage, message", [
    (lambda d: shutil.rmtree(d), "model directory not found"),
    (lambda d: (d / "config.json").unlink(), "no config.json"),
    (lambda d: (d / "config.json").write_text("{not json"), "cannot load the model"),
])
def test_bad_model_directories_are_named(tiny_base, tmp_path, damage, message):
    broken = tmp_path / "broken"
    shutil.copytree(tiny_base, broken)
    damage(broken)
    with pytest.raises(ModelError, match=message) as err:
        load_model(broken, device="cpu")
    assert str(broken) in str(err.value) and "\n" not in str(err.value)


def test_adapter_without_base_identity_is_refused(tiny_base, tmp_path):
    _trained_adapter(tiny_base, tmp_path / "adapter")
    (tmp_path / "adapter" / "base_model.json").unlink()
    with pytest.raises(ModelError, match="base_model.json"):
        load_model(tiny_base, tmp_path / "adapter", device="cpu")
    (tmp_path / "adapter" / "base_model.json").write_text(json.dumps({"other": 1}))
    with pytest.raises(ModelError, match="malformed"):
        load_model(tiny_base, tmp_path / "adapter", device="cpu")


def test_dtype_is_chosen_or_given():
    cpu = torch.device("cpu")
    assert choose_dtype(cpu) in (torch.bfloat16, torch.float32)
    assert choose_dtype(cpu, "fp32") is torch.float32 and choose_dtype(cpu, torch.float16) is torch.float16
    with pytest.raises(ModelError, match="dtype 'float8'"):
        choose_dtype(cpu, "float8")


def test_model_code_in_the_directory_never_runs(tiny_base, tmp_path):
    """A config that points at custom code in the model directory: the code is not imported (trust_remote_code
    is off); the model loads as the built-in architecture or not at all, with a one-line error."""
    evil = tmp_path / "evil"
    shutil.copytree(tiny_base, evil)
    marker = tmp_path / "ran"
    (evil / "modeling_evil.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    config = json.loads((evil / "config.json").read_text())
    config["auto_map"] = {"AutoModelForCausalLM": "modeling_evil.EvilForCausalLM"}
    (evil / "config.json").write_text(json.dumps(config))
    try:
        load_model(evil, device="cpu")
    except ModelError as exc:
        assert str(evil) in str(exc) and "\n" not in str(exc)
    assert not marker.exists()


def test_trained_prompts_prefer_the_adapter_then_the_model(tmp_path):
    from agent.llm.model import trained_prompts
    model, adapter = tmp_path / "model", tmp_path / "adapter"
    model.mkdir()
    adapter.mkdir()
    assert trained_prompts(model, adapter) is None
    (model / "prompts.yaml").write_text("m")
    assert trained_prompts(model, adapter) == model / "prompts.yaml" == trained_prompts(model)
    (adapter / "prompts.yaml").write_text("a")
    assert trained_prompts(model, adapter) == adapter / "prompts.yaml"
