"""Open-loop quality and latency of an LLM planner model on the dataset's test split, decoders side by side.

Test samples are taken episode by episode in time order, and each answer is drafted from the model's answer to
the episode's previous sample (as the planner drafts from its previous plan). For every sample: the planner's
decoder (the lean decoder for Llama models) vs the expert's 8 s future: ADE / FDE (m) over the 16 poses,
final-action agreement of the chain, the same errors for a constant-velocity baseline (the speed between the last
history pose and now, straight ahead), and how an instruction on speed is followed (the median of the plan's mean
speed over 8 s divided by the input's speed limit, for the model and for the expert).

Latency, wall clock and CPU time of the process, in the same run:
- the planner's decoder on every sample; on the first `--reference` samples, alternated with it, the decoder that
  runs transformers' forward pass once per chosen token (the one before the lean decoder; its answers must be the
  same token for token) and, for a tokenizer with number tokens, the lean decoder without drafts and without the
  prefix cache (a tokenizer without them, such as SmolLM2's, decodes freely up to `--max-new-tokens`);
- batched: the samples decoded `--batch` at a time (model alone), plans per second;
- the bound: one pass over all weight matrices for one token (matrix-vector products) and the matrix-product rate
  with 256 tokens; a plan's bound is its changed prompt tokens at that rate plus one matrix-vector pass per chosen
  token (forced tokens cost nothing extra when fed with the next choice).

    python benchmarks/bench_llm.py --model models/sumo-drive-compact --data data/leader --samples 200 --threads 1
"""
from __future__ import annotations

import argparse
import json
import os
import random
import resource
import sys
import time
from collections import defaultdict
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


def episode_order(rows: list[dict], samples: int) -> list[dict]:
    """Whole episodes in a seeded random order, each in time order, cut at `samples` rows."""
    episodes = defaultdict(list)
    for row in rows:
        m = row["meta"]
        episodes[(m["network"], m["route"], m["seed"])].append(row)
    keys = sorted(episodes)
    random.Random(0).shuffle(keys)
    ordered = [r for k in keys for r in sorted(episodes[k], key=lambda r: r["meta"]["time"])]
    return ordered[:samples]


def timed(call):
    """(result, wall s, CPU s of the process, all its threads) of call()."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = call()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def weight_bound(model, repeats: int = 20) -> dict:
    """Matrix-vector pass over every weight matrix (one token) and the matrix-product rate with 256 tokens."""
    import torch

    mats = [p.detach() for name, p in model.named_parameters() if p.dim() == 2 and "embed_tokens" not in name]
    if model.config.tie_word_embeddings:
        mats.append(model.get_output_embeddings().weight.detach())
    params = sum(m.numel() for m in mats)
    head = model.get_output_embeddings().weight.numel()

    def best(m_tokens: int) -> tuple[float, float]:
        xs = {m.shape[1]: torch.randn(m_tokens, m.shape[1], dtype=m.dtype) for m in mats}
        walls, cpus = [], []
        for _ in range(repeats):
            _, w, c = timed(lambda: [torch.nn.functional.linear(xs[m.shape[1]], m) for m in mats])
            walls.append(w)
            cpus.append(c)
        return float(np.median(walls)), float(np.median(cpus))

    mv_wall, mv_cpu = best(1)
    mm_wall, mm_cpu = best(256)
    flops = 2 * 256 * params
    return {"weights": params, "head_weights": head, "matvec_ms_wall": 1e3 * mv_wall, "matvec_ms_cpu": 1e3 * mv_cpu,
            "matmul_gflops_wall": flops / mm_wall / 1e9, "matmul_gflops_cpu": flops / mm_cpu / 1e9}


def plan_bound_ms(prompt_changed: int, chosen: int, bound: dict, clock: str) -> float:
    """A plan's bound: the changed prompt tokens through every weight but the head at the matrix-product rate, and
    one matrix-vector pass per chosen token."""
    body = bound["weights"] - bound["head_weights"]
    prefill = prompt_changed * 2 * body / (bound[f"matmul_gflops_{clock}"] * 1e9)
    return 1e3 * prefill + chosen * bound[f"matvec_ms_{clock}"]


def median(values) -> float | None:
    return float(np.median(values)) if len(values) else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--adapter", type=Path, default=None)
    ap.add_argument("--data", type=Path, required=True, help="dataset folder with test.jsonl")
    ap.add_argument("--prompts", type=Path, default=None,
                    help="prompts file (default: the one the adapter or model was trained with)")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--reference", type=int, default=40,
                    help="samples also decoded by the earlier decoders (alternated with the planner's)")
    ap.add_argument("--batch", type=int, default=8, help="prompts per batch in the batched measurement")
    ap.add_argument("--max-new-tokens", type=int, default=600,
                    help="free decoding (a tokenizer without number tokens): the longest answer")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args()
    import torch

    from agent.llm.constrained import ConstrainedDecoder, PoseGrammar
    from agent.llm.generate import Generator
    from agent.llm.lean_decoder import LeanDecoder, lean_decoder
    from agent.planners.llm import StoppedGenerator

    if args.threads:
        torch.set_num_threads(args.threads)
    load_start = os.getloadavg()
    lm = load_model(args.model, args.adapter, merge=True)  # as the planner loads it
    settings = load_prompts(args.prompts or trained_prompts(args.model, args.adapter))
    rows = [json.loads(line) for line in (args.data / "test.jsonl").read_text().splitlines() if line.strip()]
    rows = episode_order(rows, args.samples)
    prefix = instruction_prefix(settings)
    decoder = make_decoder(lm, settings, prefix)
    lean = isinstance(decoder, LeanDecoder)
    constrained = PoseGrammar.supports(lm.tokenizer)
    others = {}
    if lean and constrained:
        others = {"before": ConstrainedDecoder(lm, settings, prefix),
                  "no_drafts": lean_decoder(lm, settings, prefix, draft_tokens=0),
                  "no_prefix_cache": lean_decoder(lm, settings, "")}
    elif lean:
        decoder = lean_decoder(lm, settings, prefix, max_new_tokens=args.max_new_tokens)
        others = {"before": StoppedGenerator(Generator(lm, prefix), settings.output["trajectory"],
                                              args.max_new_tokens)}
    forced = sum(kind == "token" for kind, _ in PoseGrammar(lm.tokenizer, settings).slots()) if constrained else 0
    bound = weight_bound(lm.model)
    model_err, cv_err, agree, failures, model_ratio, expert_ratio = [], [], [], [], [], []
    wall, cpu, prompt_tokens, new_tokens, passes, bound_wall, bound_cpu = [], [], [], [], [], [], []
    other_wall, other_cpu, identical = defaultdict(list), defaultdict(list), []
    previous: dict[tuple, str] = {}
    prompts, drafts = [], []
    for i, row in enumerate(rows):
        m = row["meta"]
        episode = (m["network"], m["route"], m["seed"])
        prompt = settings.prompt(row["instruction"], row["input"])
        draft = previous.get(episode, "")
        prompts.append(prompt)
        drafts.append(draft)
        steps_before = decoder.stats.steps if lean else 0
        gen, w, c = timed(lambda: decoder.generate(prompt, draft))
        if i < args.reference:
            for name, other in others.items():
                got, ow, oc = timed(lambda: other.generate(prompt, draft))
                other_wall[name].append(ow)
                other_cpu[name].append(oc)
                if name == "before":
                    identical.append(got.text == gen.text)
        previous[episode] = gen.text
        wall.append(w)
        cpu.append(c)
        passes.append(decoder.stats.steps - steps_before if lean else gen.generated_tokens)
        prompt_tokens.append(gen.prompt_tokens)
        new_tokens.append(gen.generated_tokens)
        changed = gen.prompt_tokens - (len(decoder.prefix_ids) if lean else 0)
        chosen = gen.generated_tokens - (forced if gen.finish == "stop" and constrained else 0)
        bound_wall.append(plan_bound_ms(changed, chosen, bound, "wall"))
        bound_cpu.append(plan_bound_ms(changed, chosen, bound, "cpu"))
        truth = parse_output(row["output"], settings)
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
    batched = {}
    if lean:
        batch = lean_decoder(lm, settings, prefix, slots=args.batch, max_new_tokens=args.max_new_tokens)
        chunks = [(prompts[k:k + args.batch], drafts[k:k + args.batch]) for k in range(0, len(prompts), args.batch)]
        _, bw, bc = timed(lambda: [batch.generate_batch(p, d) for p, d in chunks])
        batched = {"batch": args.batch, "plans_per_s_wall": len(prompts) / bw, "plans_per_s_cpu": len(prompts) / bc,
                   "rows_per_pass": batch.stats.rows / batch.stats.steps}
    stats = decoder.stats if lean else None
    mm, c = np.array(model_err).reshape(-1, 2), np.array(cv_err)
    result = {
        "model": str(args.model), "adapter": str(args.adapter) if args.adapter else None, "samples": len(rows),
        "parsed": len(model_err), "parse_failures": failures[:5],
        "ade_m": float(mm[:, 0].mean()) if len(mm) else None, "fde_m": float(mm[:, 1].mean()) if len(mm) else None,
        "cv_ade_m": float(c[:, 0].mean()), "cv_fde_m": float(c[:, 1].mean()),
        "final_action_agreement": float(np.mean(agree)) if agree else None,
        "speed_over_limit_median": median(model_ratio), "expert_speed_over_limit_median": median(expert_ratio),
        "decoder": type(decoder).__name__,
        "latency_ms_median_wall": 1e3 * median(wall), "latency_ms_p95_wall": 1e3 * float(np.percentile(wall, 95)),
        "latency_ms_median_cpu": 1e3 * median(cpu), "latency_ms_p95_cpu": 1e3 * float(np.percentile(cpu, 95)),
        "bound_ms_median_wall": median(bound_wall), "bound_ms_median_cpu": median(bound_cpu),
        "ratio_to_bound_wall": median(np.array(wall) * 1e3 / np.array(bound_wall)),
        "ratio_to_bound_cpu": median(np.array(cpu) * 1e3 / np.array(bound_cpu)),
        "forward_passes_median": median(passes), "prompt_tokens_median": median(prompt_tokens),
        "generated_tokens_median": median(new_tokens),
        "draft_acceptance": stats.acceptance if stats else None,
        "reference_samples": len(identical), "identical_to_before": int(sum(identical)),
        "others_ms_median_wall": {k: 1e3 * median(v) for k, v in other_wall.items()},
        "others_ms_median_cpu": {k: 1e3 * median(v) for k, v in other_cpu.items()},
        "same_samples_planner_ms_median_wall": 1e3 * median(wall[:len(identical)]) if identical else None,
        "same_samples_planner_ms_median_cpu": 1e3 * median(cpu[:len(identical)]) if identical else None,
        "batched": batched, "bound": bound, "torch_threads": torch.get_num_threads(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "load_average_start_end": [round(load_start[0], 2), round(os.getloadavg()[0], 2)],
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
