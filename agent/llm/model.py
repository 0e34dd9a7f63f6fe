"""Load a causal language model and an optional LoRA adapter from local directories.

Any Hugging Face causal LM (Llama, Qwen, Mistral, SmolLM families) whose directory holds `config.json`, a
tokenizer and safetensors weights; pickle checkpoints (.bin, .pt) are refused and no model code from the directory
runs (`trust_remote_code=False`). The hub is never contacted (HF_HUB_OFFLINE, local files only). An adapter
directory carries `base_model.json` with the identity of the base it was trained on (a hash of the base's config),
checked before the adapter is applied.
"""
from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import torch
from transformers import AutoModelForCausalLM, AutoTokenizer
from transformers.utils import logging as hf_logging

from agent.config_files import ConfigError
from agent.llm.model_prompts import MODEL_PROMPTS, trained_prompts  # noqa: F401 (imported from here too)

ADAPTER_CONFIG = "adapter_config.json"
ADAPTER_WEIGHTS = "adapter_model.safetensors"
BASE_IDENTITY = "base_model.json"
TOKENIZER_FILE = "tokenizer.json"  # beside an adapter only when its training grew the vocabulary
PICKLE_SUFFIXES = (".bin", ".pt", ".pth", ".ckpt", ".pkl")
# config keys that describe how a copy was saved or loaded, not which model it is
_VOLATILE_KEYS = {"_name_or_path", "transformers_version", "dtype", "torch_dtype", "use_cache",
                  "_attn_implementation", "_attn_implementation_autoset", "quantization_config"}
hf_logging.disable_progress_bar()  # per-tensor loading bars would garble the command line's own

_DTYPES = {"float32": torch.float32, "fp32": torch.float32, "bfloat16": torch.bfloat16, "bf16": torch.bfloat16,
           "float16": torch.float16, "fp16": torch.float16}


class ModelError(ConfigError):
    """A model or adapter directory is missing, malformed or does not fit; the message is one line naming it."""


@dataclass
class LanguageModel:
    """A loaded model (a PeftModel when an adapter is applied), its tokenizer and where it runs."""

    model: torch.nn.Module
    tokenizer: object
    device: torch.device
    dtype: torch.dtype
    base_id: str
    path: Path
    adapter: Path | None = None


def choose_device(device: str | torch.device | None = None) -> torch.device:
    """The given device, else CUDA when present, else CPU."""
    if device is not None:
        return torch.device(device)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def choose_dtype(device: torch.device, dtype: str | torch.dtype | None = None) -> torch.dtype:
    """The given dtype, else bf16 where the device computes it natively (CUDA bf16, CPU AVX512-BF16/AMX), else fp32."""
    if isinstance(dtype, torch.dtype):
        return dtype
    if dtype is not None:
        if dtype not in _DTYPES:
            raise ModelError(f"dtype '{dtype}': expected one of {', '.join(_DTYPES)}")
        return _DTYPES[dtype]
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float32
    if device.type == "cpu" and (torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported()):
        return torch.bfloat16
    return torch.float32


def base_identity(config) -> str:
    """SHA-256 of a model config without the keys that only say how a copy was saved (dtype, versions, path)."""
    data = {k: v for k, v in config.to_dict().items() if k not in _VOLATILE_KEYS}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def check_model_dir(path: str | Path) -> Path:
    """The directory, if it holds config.json and safetensors weights; else ModelError naming what is wrong."""
    path = Path(path)
    if not path.is_dir():
        raise ModelError(f"{path}: model directory not found")
    if not (path / "config.json").is_file():
        raise ModelError(f"{path}: not a model directory (no config.json)")
    if not any(path.glob("*.safetensors")):
        pickles = sorted(p.name for p in path.iterdir() if p.suffix in PICKLE_SUFFIXES)
        found = f" (found {pickles[0]}: pickle checkpoints are refused)" if pickles else ""
        raise ModelError(f"{path}: no safetensors weights{found}")
    return path


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:200]


def load_model(path: str | Path, adapter: str | Path | None = None, *, device: str | torch.device | None = None,
               dtype: str | torch.dtype | None = None, merge: bool = False) -> LanguageModel:
    """Load the model in `path` (and the LoRA adapter in `adapter`) in eval mode on the chosen device and dtype.
    `merge` folds the adapter into the base weights (inference only: the same logits to about 1e-4, without the
    adapter layers' extra work per token)."""
    path = check_model_dir(path)
    device = choose_device(device)
    dtype = choose_dtype(device, dtype)
    try:
        tokenizer = AutoTokenizer.from_pretrained(path, local_files_only=True, trust_remote_code=False)
        model = AutoModelForCausalLM.from_pretrained(path, dtype=dtype, local_files_only=True,
                                                     trust_remote_code=False, use_safetensors=True)
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:
        raise ModelError(f"{path}: cannot load the model ({_one_line(exc)})") from None
    if tokenizer.pad_token_id is None:
        tokenizer.pad_token = tokenizer.eos_token  # pad == eos: padding is masked by position, never by id
    base_id = base_identity(model.config)
    if adapter is not None:
        model, tokenizer = load_adapter(model, tokenizer, adapter, base_id)
        if merge:
            model = model.merge_and_unload()
    model.to(device).eval()
    return LanguageModel(model, tokenizer, device, dtype, base_id, path, Path(adapter) if adapter else None)


def load_adapter(model, tokenizer, adapter: str | Path, base_id: str):
    """Apply the LoRA adapter in `adapter` to `model` after checking that it was trained on this base; returns
    the model and the tokenizer to use (the adapter's own when training grew the vocabulary)."""
    from peft import PeftModel

    adapter = Path(adapter)
    if not (adapter / ADAPTER_CONFIG).is_file():
        raise ModelError(f"{adapter}: not an adapter directory (no {ADAPTER_CONFIG})")
    if not (adapter / ADAPTER_WEIGHTS).is_file():
        pickles = sorted(p.name for p in adapter.iterdir() if p.suffix in PICKLE_SUFFIXES)
        found = f" (found {pickles[0]}: pickle checkpoints are refused)" if pickles else ""
        raise ModelError(f"{adapter}: no {ADAPTER_WEIGHTS}{found}")
    trained_on = read_base_identity(adapter)
    if trained_on != base_id:
        raise ModelError(f"{adapter}: adapter was trained on another base model "
                         f"(config {trained_on[:12]}, this base {base_id[:12]})")
    try:
        if (adapter / TOKENIZER_FILE).is_file():
            tokenizer = AutoTokenizer.from_pretrained(adapter, local_files_only=True, trust_remote_code=False)
            model.resize_token_embeddings(len(tokenizer), mean_resizing=False)  # the added rows come from the adapter
        with warnings.catch_warnings():  # a tied head's copy of the added rows is saved but shared on load
            warnings.filterwarnings("ignore", message="Found unexpected adapter keys")
            return PeftModel.from_pretrained(model, adapter, is_trainable=False), tokenizer
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:
        raise ModelError(f"{adapter}: cannot load the adapter ({_one_line(exc)})") from None


def read_base_identity(adapter: Path) -> str:
    """The base identity stored beside an adapter."""
    try:
        data = json.loads((adapter / BASE_IDENTITY).read_text(encoding="utf-8"))
        return str(data["config_sha256"])
    except FileNotFoundError:
        raise ModelError(f"{adapter}: no {BASE_IDENTITY} (the base model this adapter belongs to is unknown)") from None
    except (OSError, ValueError, KeyError, TypeError):
        raise ModelError(f"{adapter}/{BASE_IDENTITY}: malformed (expected a JSON object with config_sha256)") from None


def save_adapter(model, out: str | Path, base_id: str, base_path: str | Path) -> Path:
    """Save a PeftModel's adapter (safetensors) and the identity of its base into `out`."""
    out = Path(out)
    # added tokens travel as peft's trainable-token rows, not as a copy of the whole embedding matrix
    model.save_pretrained(out, safe_serialization=True, save_embedding_layers=False)
    identity = {"config_sha256": base_id, "base": str(base_path)}
    (out / BASE_IDENTITY).write_text(json.dumps(identity, indent=2) + "\n", encoding="utf-8")
    return out
