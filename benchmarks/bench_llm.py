"""Open-loop quality and latency of an LLM planner model on the dataset's test split.

For N test samples: the model's answer (greedy; grammar-constrained where the tokenizer allows it) vs the expert's
8 s future: ADE / FDE (m) over the 16 poses, final-action agreement of the chain, and the same errors for a
constant-velocity baseline (the speed between the last history pose and now, straight ahead). How an instruction
on speed is followed: the median of the plan's mean speed over 8 s divided by the input's speed limit, for the
model and for the expert. Latency: median and p95 ms per plan, prompt and generated tokens, with the instruction's
key/value cache and (on a subset) without.

    python benchmarks/bench_llm.py --model models/sumo-drive-compact --data data/compact --samples 200
"""
from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from agent.instruct.parse import parse_output  # noqa: E402
from agent.instruct.settings import load_prompts  # noqa: E402
from agent.llm.model import load_model, trained_prompts  # noqa: E402
from agent.planners.llm import instruction_prefix, make_decoder  # noqa: E402
from agent.types import PLAN_TIMES  # noqa: E402


def history_speed(input_text: str, settings) -> float:
    """Speed (m/s) from the input's last history pose (0.5 s ago) to the ego's pose now."""
    head = settings.input["history"].split("{poses}")[0]
    line = next(line for line in input_text.splitlines() if line.startswith(head))
    last = json.loads(line[len(head):])[-1]
    return float(np.hypot(last[0], last[1]) / 0.5)


def speed_limit(input_text: str, settings) -> float | None:
    """The input's speed limit (m/s), None when it has none."""
    head, tail = settings.input["speed_limit"].split("{limit}")
    line = next((line for line in input_text.splitlines() if line.startswith(head)), None)
    return float(line[len(head):len(line) - len(tail)]) if line else None


def limit_ratio(poses: np.ndarray, limit: float) -> float:
    """Mean speed of a 16-pose plan over its 8 s (path length / time) divided by the limit."""
    path = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], poses[:, :2]]), axis=0), axis=1).sum()
    return float(path / PLAN_TIMES[-1] / limit)


def errors(poses: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    d = np.linalg.norm(poses[:, :2] - truth[:, :2], axis=1)
    return float(d.mean()), float(d[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--adapter", type=Path, default=None)
    ap.add_argument("--data", type=Path, required=True, help="dataset folder with test.jsonl")
    ap.add_argument("--prompts", type=Path, default=None,
                    help="prompts file (default: the one the adapter or model was trained with)")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--uncached", type=int, default=20, help="samples also timed without the prefix cache")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args()
    import torch
    if args.threads:
        torch.set_num_threads(args.threads)
    lm = load_model(args.model, args.adapter, merge=True)  # as the planner loads it
    settings = load_prompts(args.prompts or trained_prompts(args.model, args.adapter))
    rows = [json.loads(line) for line in (args.data / "test.jsonl").read_text().splitlines() if line.strip()]
    rows = random.Random(0).sample(rows, min(args.samples, len(rows)))
    decoder = make_decoder(lm, settings, instruction_prefix(settings))
    model_err, cv_err, latency, prompt_tokens, new_tokens, agree, failures = [], [], [], [], [], [], []
    model_ratio, expert_ratio = [], []
    for row in rows:
        truth = parse_output(row["output"], settings)
        gen = decoder.generate(settings.prompt(row["instruction"], row["input"]))
        latency.append(1000 * gen.latency_s)
        prompt_tokens.append(gen.prompt_tokens)
        new_tokens.append(gen.generated_tokens)
        got = parse_output(gen.text, settings)
        cv = np.zeros_like(truth.poses)
        cv[:, 0] = history_speed(row["input"], settings) * PLAN_TIMES
        cv_err.append(errors(cv, truth.poses))
        if not got.ok:
            failures.append(got.reason)
            continue
        model_err.append(errors(got.poses, truth.poses))
        limit = speed_limit(row["input"], settings)
        if limit:
            model_ratio.append(limit_ratio(got.poses, limit))
            expert_ratio.append(limit_ratio(truth.poses, limit))
        agree.append(got.chain is not None and truth.chain is not None and got.chain.final == truth.chain.final)
    uncached = make_decoder(lm, settings)
    latency_uncached = [1000 * uncached.generate(settings.prompt(r["instruction"], r["input"])).latency_s
                        for r in rows[:args.uncached]]
    m, c = np.array(model_err).reshape(-1, 2), np.array(cv_err)
    result = {
        "model": str(args.model), "adapter": str(args.adapter) if args.adapter else None, "samples": len(rows), "parsed": len(model_err), "parse_failures": failures[:5],
        "ade_m": float(m[:, 0].mean()) if len(m) else None, "fde_m": float(m[:, 1].mean()) if len(m) else None,
        "cv_ade_m": float(c[:, 0].mean()), "cv_fde_m": float(c[:, 1].mean()),
        "final_action_agreement": float(np.mean(agree)) if agree else None,
        "speed_over_limit_median": float(np.median(model_ratio)) if model_ratio else None,
        "expert_speed_over_limit_median": float(np.median(expert_ratio)) if expert_ratio else None,
        "latency_ms_median": float(np.median(latency)), "latency_ms_p95": float(np.percentile(latency, 95)),
        "latency_ms_median_uncached": float(np.median(latency_uncached)) if latency_uncached else None,
        "prompt_tokens_median": float(np.median(prompt_tokens)),
        "generated_tokens_median": float(np.median(new_tokens)),
        "torch_threads": torch.get_num_threads(),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
