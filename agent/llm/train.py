"""Fine-tuning on instruction data: LoRA (peft) with the InstructDriver recipe as defaults, or a full fine-tune.

Data: `train.jsonl` and `validation.jsonl` in one folder (or several, pooled), one JSON object per line with string
fields instruction, input and output (`meta` is ignored); the caller maps a row to its prompt text. The loss covers
the response and the EOS token only (labels are built by position, so pad == eos does not mask the EOS label), and
the LM head runs only from the first response position on. The lr warms up linearly for `warmup_epochs`, then
follows a cosine down to `min_lr`. A bad data file is a ConfigError naming file and line. Every `checkpoint_every`
optimizer steps the trainable weights, the optimizer and the step go to `OUT/checkpoint/`; `resume=True` continues
from there with the same data order.

Several GPUs, through accelerate (one process per GPU, the batch per GPU stays `batch_size`):
    accelerate launch --multi_gpu --num_processes 8 -m sumo_drive.cli train --data data/ --base BASE --out OUT
"""
from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import torch
import torch.nn.functional as F

from agent.config_files import ConfigError
from agent.llm.model import ModelError, choose_dtype, load_model, save_adapter
from agent.llm.vocabulary import extend_embeddings, extend_tokenizer, unknown_pieces

LORA_TARGETS = ("q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj")
IGNORE = -100
CHECKPOINT = "checkpoint"
SUMMARY = "training.json"
RESUME_MAY_CHANGE = ("checkpoint_every", "max_steps")  # a resumed run may stop at another step
FIELDS = ("instruction", "input", "output")


@dataclass(frozen=True)
class TrainSettings:
    """The paper's recipe (bias-norm LoRA rank 16, alpha = rank) unless changed."""

    full: bool = False  # full fine-tune instead of LoRA
    rank: int = 16
    alpha: float | None = None  # None: alpha = rank (scale 1)
    bias_norm: bool = False  # also train biases and norm weights
    lr: float = 5e-5
    min_lr: float = 5e-6
    epochs: int = 4
    warmup_epochs: float = 1.0
    weight_decay: float = 0.02
    grad_clip: float = 2.0
    grad_accum: int = 2
    batch_size: int = 1
    max_steps: int | None = None  # optimizer steps; shortens the whole schedule
    checkpoint_every: int = 100  # optimizer steps
    precision: str = "auto"  # auto (bf16 autocast where native), bf16 or fp32
    seed: int = 0
    oversample: tuple[tuple[str, int], ...] = ()  # (tag, copies): a train row tagged so counts `copies` times


@dataclass
class Example:
    ids: list[int]
    labels: list[int]


@dataclass
class TrainResult:
    out: Path
    steps: int
    train_loss: float
    validation_losses: list[float] = field(default_factory=list)
    tokens_per_s: float = 0.0
    elapsed_s: float = 0.0  # training time, validation excluded
    added_tokens: list[str] = field(default_factory=list)  # pieces appended to the base's vocabulary


def read_split(path: Path) -> list[dict]:
    """Rows of one JSONL split; a missing file or a malformed line is a ConfigError naming file and line."""
    if not path.is_file():
        raise ConfigError(f"{path}: data file not found")
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except ValueError:
            raise ConfigError(f"{path}:{number}: not valid JSON") from None
        if not isinstance(row, dict) or not all(isinstance(row.get(k), str) for k in FIELDS):
            raise ConfigError(f"{path}:{number}: expected a JSON object with string fields {', '.join(FIELDS)}")
        rows.append(row)
    return rows


def encode_example(tokenizer, prompt: str, response: str) -> Example:
    """Prompt ids (as generation tokenizes them) + response ids + EOS; labels on the response and EOS only."""
    prompt_ids = tokenizer(prompt, add_special_tokens=True)["input_ids"]
    response_ids = tokenizer(response, add_special_tokens=False)["input_ids"] + [tokenizer.eos_token_id]
    return Example(prompt_ids + response_ids, [IGNORE] * len(prompt_ids) + response_ids)


def add_lora(model, rank: int = 16, alpha: float | None = None, bias_norm: bool = False,
             new_token_ids: list[int] | None = None):
    """Wrap `model` with LoRA adapters on the attention and MLP projections it has (peft); the embeddings of
    `new_token_ids` (tokens added to the base's vocabulary) are trained too."""
    from peft import LoraConfig, get_peft_model

    names = {name.rsplit(".", 1)[-1] for name, _ in model.named_modules()}
    targets = [t for t in LORA_TARGETS if t in names]
    if not targets:
        raise ModelError(f"the model has none of the projections {', '.join(LORA_TARGETS)} for LoRA")
    norms = sorted({name.rsplit(".", 1)[-1] for name, m in model.named_modules()
                    if "norm" in type(m).__name__.lower()}) if bias_norm else None
    config = LoraConfig(r=rank, lora_alpha=alpha if alpha is not None else rank, lora_dropout=0.0,
                        target_modules=targets, bias="all" if bias_norm else "none", modules_to_save=norms,
                        trainable_token_indices=list(new_token_ids) if new_token_ids else None,
                        task_type="CAUSAL_LM")
    return get_peft_model(model, config)


def lr_at(step: int, total: int, warmup: int, lr: float, min_lr: float) -> float:
    """Linear warm-up over `warmup` steps, then a cosine from lr to min_lr at the last step."""
    if step < warmup:
        return lr * (step + 1) / warmup
    progress = (step - warmup) / max(1, total - warmup - 1)
    return min_lr + (lr - min_lr) * 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))


def collate(examples: list[Example], pad_id: int, device) -> dict[str, torch.Tensor]:
    """Right-padded ids, mask and labels (padding masked by position)."""
    width = max(len(e.ids) for e in examples)
    ids = [e.ids + [pad_id] * (width - len(e.ids)) for e in examples]
    mask = [[1] * len(e.ids) + [0] * (width - len(e.ids)) for e in examples]
    labels = [e.labels + [IGNORE] * (width - len(e.labels)) for e in examples]
    return {k: torch.tensor(v, device=device) for k, v in (("input_ids", ids), ("attention_mask", mask),
                                                           ("labels", labels))}


def response_loss(model, batch: dict[str, torch.Tensor], reduction: str = "mean") -> torch.Tensor:
    """Cross-entropy on the labelled positions; logits are computed from the first labelled position on."""
    labels = batch["labels"]
    labelled = (labels != IGNORE).any(dim=0).nonzero()
    start = max(1, int(labelled[0])) if len(labelled) else 1
    logits = model(input_ids=batch["input_ids"], attention_mask=batch["attention_mask"],
                   logits_to_keep=labels.shape[1] - start + 1).logits[:, :-1]
    return F.cross_entropy(logits.reshape(-1, logits.shape[-1]).float(), labels[:, start:].reshape(-1),
                           ignore_index=IGNORE, reduction=reduction)


def _encode_split(splits: list[tuple[Path, list[dict]]], tokenizer, prompt_of: Callable[[dict], str],
                  context: int | None) -> list[Example]:
    examples = []
    for path, rows in splits:
        for number, row in enumerate(rows, 1):
            example = encode_example(tokenizer, prompt_of(row), row["output"])
            if context and len(example.ids) > context:
                raise ConfigError(f"{path}: row {number} has {len(example.ids)} tokens, more than the model's "
                                  f"context of {context}")
            examples.append(example)
    return examples


def oversample_counts(rows: list[dict], oversample: tuple[tuple[str, int], ...]) -> list[int]:
    """How many times each row counts: the largest `copies` among the oversampled tags in its meta.tags, else 1.
    A tag that no row has is a ConfigError (a misspelt tag would silently change nothing)."""
    copies = dict(oversample)
    counts, seen = [], set()
    for row in rows:
        hits = copies.keys() & set((row.get("meta") or {}).get("tags") or ())
        seen |= hits
        counts.append(max((copies[tag] for tag in hits), default=1))
    if copies.keys() - seen:
        raise ConfigError(f"--oversample: no training row is tagged {', '.join(sorted(copies.keys() - seen))}")
    return counts


def _read_folders(folders: list[Path], name: str) -> list[tuple[Path, list[dict]]]:
    return [(folder / name, read_split(folder / name)) for folder in folders]


def _fingerprint(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def train(data: str | Path | Sequence[str | Path], base: str | Path, out: str | Path,
          prompt_of: Callable[[dict], str], settings: TrainSettings = TrainSettings(), resume: bool = False,
          report: Callable[[dict], None] | None = None) -> TrainResult:
    """Fine-tune `base` on train.jsonl of the `data` folder (or of several, pooled), validate on their
    validation.jsonl (when they have rows) after each epoch, save to `out`.

    `report` (main process only) gets {"event": "start" | "step" | "epoch", ...} dicts for a progress display.
    """
    from accelerate import Accelerator

    folders = [Path(d) for d in ([data] if isinstance(data, (str, Path)) else data)]
    out = Path(out)
    for folder in folders:
        if not folder.is_dir():
            raise ConfigError(f"{folder}: data directory not found")
    train_splits = _read_folders(folders, "train.jsonl")
    validation_splits = _read_folders(folders, "validation.jsonl")
    train_rows = [row for _, rows in train_splits for row in rows]
    if not train_rows:
        raise ConfigError(f"{train_splits[0][0]}: no rows")
    repeats = oversample_counts(train_rows, settings.oversample)
    checkpoint = _check_out(out, resume)

    probe = choose_dtype(torch.device("cuda" if torch.cuda.is_available() else "cpu"))
    bf16 = settings.precision == "bf16" or (settings.precision == "auto" and probe == torch.bfloat16)
    accelerator = Accelerator()  # precision via torch.autocast: accelerate fixes its own once per process
    autocast = partial(torch.autocast, accelerator.device.type, dtype=torch.bfloat16, enabled=bf16)
    report = report if (report and accelerator.is_main_process) else (lambda event: None)
    lm = load_model(base, device=accelerator.device, dtype=torch.float32)
    added = unknown_pieces(lm.tokenizer, (prompt_of(r) + r["output"] for r in train_rows))
    added_ids = []
    if added:  # a word-level tokenizer meets words or numbers it was not built with
        lm.tokenizer = extend_tokenizer(lm.tokenizer, added)
        added_ids = extend_embeddings(lm.model, lm.tokenizer, added)
    context = getattr(lm.model.config, "max_position_embeddings", None)
    train_set = _encode_split(train_splits, lm.tokenizer, prompt_of, context)
    train_set = [e for e, k in zip(train_set, repeats) for _ in range(k)]
    validation_set = _encode_split(validation_splits, lm.tokenizer, prompt_of, context)
    torch.manual_seed(settings.seed)
    model = lm.model
    if settings.full:
        model.requires_grad_(True)
    else:
        model = add_lora(model, settings.rank, settings.alpha, settings.bias_norm, added_ids)
    model.train()
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = _optimizer(params, settings)

    world, rank = accelerator.num_processes, accelerator.process_index
    per_rank = len(train_set) // world if world > 1 else len(train_set)
    if per_rank == 0:
        raise ConfigError(f"{train_splits[0][0]}: {len(train_set)} rows for {world} processes")
    micro_per_epoch = math.ceil(per_rank / settings.batch_size)
    steps_per_epoch = math.ceil(micro_per_epoch / settings.grad_accum)
    total = steps_per_epoch * settings.epochs
    if settings.max_steps is not None:
        total = min(total, settings.max_steps)
    warmup = min(total, round(total * settings.warmup_epochs / settings.epochs))
    identity = {"settings": {k: v for k, v in asdict(settings).items() if k not in RESUME_MAY_CHANGE},
                "base_id": lm.base_id, "world": world,
                "train": [_fingerprint(path) for path, _ in train_splits],
                "validation": [_fingerprint(path) for path, _ in validation_splits]}
    identity = json.loads(json.dumps(identity))  # as the checkpoint stores it (tuples become lists)

    step, history, tokens, elapsed, last_loss = 0, [], 0, 0.0, float("nan")
    if resume:
        state = json.loads((checkpoint / "state.json").read_text(encoding="utf-8"))
        stored = state["identity"]
        stored["settings"] = {k: v for k, v in stored["settings"].items() if k not in RESUME_MAY_CHANGE}
        if stored != identity:
            changed = [k for k in identity if stored.get(k) != identity[k]]
            raise ModelError(f"{checkpoint}: was written with other {', '.join(changed)}; resume with the same "
                             f"data, base and options")
        _load_checkpoint(model, optimizer, checkpoint, accelerator.device)
        step, history, tokens, elapsed = state["step"], state["history"], state["tokens"], state["elapsed_s"]
        last_loss = state["train_loss"]
    model, optimizer = accelerator.prepare(model, optimizer)
    pad_id = lm.tokenizer.pad_token_id

    report({"event": "start", "step": step, "total": total, "examples": len(train_set),
            "trainable": sum(p.numel() for p in params)})
    started = time.perf_counter() - elapsed
    while step < total:
        epoch = step // steps_per_epoch
        order = torch.randperm(len(train_set), generator=torch.Generator().manual_seed(settings.seed * 1000 + epoch))
        mine = order[:per_rank * world][rank::world].tolist() if world > 1 else order.tolist()
        batches = [mine[i:i + settings.batch_size] for i in range(0, len(mine), settings.batch_size)]
        in_epoch = step - epoch * steps_per_epoch
        for group_start in range(in_epoch * settings.grad_accum, len(batches), settings.grad_accum):
            group = batches[group_start:group_start + settings.grad_accum]
            for g in optimizer.param_groups:
                g["lr"] = lr_at(step, total, warmup, settings.lr, settings.min_lr)
            losses = []
            for k, indices in enumerate(group):
                batch = collate([train_set[i] for i in indices], pad_id, accelerator.device)
                sync = k == len(group) - 1
                with (nullcontext() if sync else accelerator.no_sync(model)), autocast():
                    loss = response_loss(model, batch)
                    accelerator.backward(loss / len(group))
                losses.append(loss.item())
                tokens += int(batch["attention_mask"].sum()) * world
            accelerator.clip_grad_norm_(model.parameters(), settings.grad_clip)
            optimizer.step()
            optimizer.zero_grad(set_to_none=True)
            step += 1
            last_loss = sum(losses) / len(losses)
            now = time.perf_counter() - started
            report({"event": "step", "step": step, "total": total, "loss": last_loss,
                    "lr": optimizer.param_groups[0]["lr"], "tokens_per_s": tokens / max(now, 1e-9)})
            epoch_done = step % steps_per_epoch == 0 or step == total
            if epoch_done and validation_set:
                paused = time.perf_counter()
                history.append(_validate(model, validation_set, pad_id, accelerator, autocast))
                started += time.perf_counter() - paused  # tokens/s counts training time only
                report({"event": "epoch", "epoch": len(history), "step": step, "validation_loss": history[-1]})
            if step % settings.checkpoint_every == 0 and step < total:
                _save_checkpoint(accelerator, model, optimizer, checkpoint,
                                 {"identity": identity, "step": step, "history": history, "tokens": tokens,
                                  "elapsed_s": time.perf_counter() - started, "train_loss": last_loss})
            if step == total:
                break

    elapsed = time.perf_counter() - started
    result = TrainResult(out, step, last_loss, history, tokens / max(elapsed, 1e-9), elapsed, added)
    accelerator.wait_for_everyone()
    if accelerator.is_main_process:
        _save_result(accelerator.unwrap_model(model), lm, out, settings, result)
        shutil.rmtree(checkpoint, ignore_errors=True)
    return result


def _check_out(out: Path, resume: bool) -> Path:
    """The checkpoint folder; a resume needs one, a fresh run an empty or new `out`."""
    checkpoint = out / CHECKPOINT
    if resume and not (checkpoint / "state.json").is_file():
        raise ModelError(f"{out}: no checkpoint to resume from")
    if not resume and out.exists() and any(out.iterdir()):
        raise ModelError(f"{out}: not empty (--resume continues a checkpoint; or choose another --out)")
    return checkpoint


def _optimizer(params: list[torch.nn.Parameter], settings: TrainSettings) -> torch.optim.AdamW:
    """AdamW; weight decay on matrices only (not on biases and norm weights)."""
    groups = [{"params": [p for p in params if p.ndim >= 2], "weight_decay": settings.weight_decay},
              {"params": [p for p in params if p.ndim < 2], "weight_decay": 0.0}]
    return torch.optim.AdamW([g for g in groups if g["params"]], lr=settings.lr)


def _validate(model, examples: list[Example], pad_id: int, accelerator, autocast) -> float:
    """Mean per-token response loss over the validation examples (shared across processes)."""
    model.eval()
    total = torch.zeros(2, device=accelerator.device)
    with torch.no_grad(), autocast():
        for example in examples[accelerator.process_index::accelerator.num_processes]:
            batch = collate([example], pad_id, accelerator.device)
            total[0] += response_loss(model, batch, reduction="sum").float()
            total[1] += (batch["labels"] != IGNORE).sum()
    model.train()
    total = accelerator.reduce(total, reduction="sum")
    return float(total[0] / total[1])


def _save_checkpoint(accelerator, model, optimizer, checkpoint: Path, state: dict) -> None:
    """Trainable weights, optimizer and step, written to a fresh folder and then swapped in."""
    from safetensors.torch import save_file

    accelerator.wait_for_everyone()
    if not accelerator.is_main_process:
        return
    fresh = checkpoint.with_name(CHECKPOINT + ".writing")
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    weights = {n: p.detach().cpu().contiguous() for n, p in accelerator.unwrap_model(model).named_parameters()
               if p.requires_grad}
    save_file(weights, fresh / "trainable.safetensors")
    torch.save(optimizer.state_dict(), fresh / "optimizer.pt")
    (fresh / "state.json").write_text(json.dumps(state) + "\n", encoding="utf-8")
    shutil.rmtree(checkpoint, ignore_errors=True)
    fresh.rename(checkpoint)


def _load_checkpoint(model, optimizer, checkpoint: Path, device) -> None:
    from safetensors.torch import load_file

    weights = load_file(checkpoint / "trainable.safetensors", device=str(device))
    params = dict(model.named_parameters())
    missing = [n for n, p in params.items() if p.requires_grad and n not in weights]
    if missing or any(n not in params for n in weights):
        raise ModelError(f"{checkpoint}: its weights do not match the model ({(missing or list(weights))[0]})")
    with torch.no_grad():
        for name, tensor in weights.items():
            params[name].copy_(tensor)
    optimizer.load_state_dict(torch.load(checkpoint / "optimizer.pt", map_location=device, weights_only=True))


def _save_result(model, lm, out: Path, settings: TrainSettings, result: TrainResult) -> None:
    """The adapter (with its base's identity) or, after a full fine-tune, the whole model and tokenizer."""
    out.mkdir(parents=True, exist_ok=True)
    if settings.full:
        model.save_pretrained(out, safe_serialization=True)
        lm.tokenizer.save_pretrained(out)
    else:
        save_adapter(model, out, lm.base_id, lm.path)
        if result.added_tokens:  # the adapter reads them with its own, grown tokenizer
            lm.tokenizer.save_pretrained(out)
    summary = {"base": str(lm.path), "settings": asdict(settings), "steps": result.steps,
               "added_tokens": result.added_tokens,
               "train_loss": result.train_loss, "validation_losses": result.validation_losses,
               "tokens_per_s": round(result.tokens_per_s, 1), "elapsed_s": round(result.elapsed_s, 1)}
    (out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
