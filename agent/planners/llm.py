"""The LLM planner: scene -> InstructChain prompt -> model -> chain + trajectory, behind a safety shield.

Every call renders the prompt with the model's own prompts file, decodes greedily (grammar-constrained for
tokenizers with one token per number, else stopped once the trajectory is complete) and parses the answer. The rule
planner then scores the LLM's trajectory with its own rules (the same roll-out and checks as its proposals):
- shield (default): an unparsable answer, a route-relative trajectory whose offsets disagree with the chain's
  lane decision, or a trajectory predicted to collide at fault, leave the drivable area, cross a red stop line or
  exceed the kinematic limits, is replaced by the rule planner's plan for this cycle;
- hybrid: the LLM's trajectory is one more proposal, driven when it passes the shield and scores within
  HYBRID_MARGIN of the rule planner's best (the model drives unless the rule planner is clearly better);
- no shield (raw evaluation): the LLM's trajectory is driven whatever it is; an unparsable answer brakes to a stop.
Each call's prompt/generated tokens, latency, parse result and decision go to Plan.meta; stats() counts them.
"""
from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agent.follower import is_standstill, plan_splines
from agent.instruct.objects import select_objects
from agent.instruct.parse import parse_output
from agent.instruct.render import render_input
from agent.instruct.settings import REPO_ROOT, load_prompts
from agent.planners.rule import RulePlanner
from agent.types import PLAN_TIMES, Plan, Scene

DEFAULT_MODEL = REPO_ROOT / "models" / "sumo-drive-compact"
HYBRID_MARGIN = 0.15  # hybrid: how far (on the rule planner's 0-1 score) the model's plan may trail its best
SMALL_MODEL = 50_000_000  # parameters under which CPU inference runs on one thread
STOP_DECEL = 3.0  # m/s^2: the unshielded planner's answer to an unparsable output


@dataclass(frozen=True)
class KinematicLimits:
    """What a car can do (SI units); a trajectory beyond them is not driven by the shield."""

    max_accel: float = 4.0
    max_decel: float = 9.0
    max_lateral_accel: float = 6.0
    max_yaw_rate: float = 1.2
    standstill_speed: float = 0.5  # m/s: above it a plan that stays in place is an instant stop
    dt: float = 0.1


def kinematic_violation(poses: np.ndarray, speed: float, yaw_rate: float,
                        limits: KinematicLimits = KinematicLimits()) -> str | None:
    """Why the follower could not drive these poses with a real car, or None."""
    if is_standstill(poses):  # the follower holds the ego where it is
        return f"stops dead from {speed:.1f} m/s" if speed > limits.standstill_speed else None
    t = np.arange(0.0, PLAN_TIMES[-1] + 1e-9, limits.dt)
    xy, yaw = plan_splines(np.vstack([[0.0, 0.0], poses[:, :2]]), np.concatenate([[0.0], poses[:, 2]]), speed,
                           yaw_rate)
    v = np.hypot(*xy(t, 1).T)
    accel = np.diff(v) / limits.dt
    rate = yaw(t, 1)
    lateral = v * rate
    checks = ((accel.max(), limits.max_accel, "acceleration", "m/s^2"),
              (-accel.min(), limits.max_decel, "deceleration", "m/s^2"),
              (np.abs(lateral).max(), limits.max_lateral_accel, "lateral acceleration", "m/s^2"),
              (np.abs(rate).max(), limits.max_yaw_rate, "yaw rate", "rad/s"))
    for value, limit, what, unit in checks:
        if value > limit:
            return f"{what} {value:.1f} {unit} above {limit:g}"
    return None


def stop_poses(speed: float, decel: float = STOP_DECEL) -> np.ndarray:
    """Braking straight ahead to a stop."""
    t = np.minimum(PLAN_TIMES, speed / decel)
    poses = np.zeros((len(PLAN_TIMES), 3))
    poses[:, 0] = speed * t - 0.5 * decel * t * t
    return poses


def reason_kind(reason: str) -> str:
    """'acceleration 5.1 m/s^2 above 4' -> 'acceleration'; 'unparsable: ...' -> 'unparsable' (for counting)."""
    words = re.match(r"[A-Za-z -]*", reason.split(":")[0]).group().split()
    while words and words[-1] in ("at", "from"):
        words.pop()
    return "_".join(words).replace("-", "_") or "other"


def shield_reason(candidate: dict) -> str | None:
    """The first rule the rule planner's roll-out of the LLM trajectory breaks, or None."""
    when = candidate.get("first_infraction_time")
    at = f" at {when:.1f} s" if when is not None else ""
    if candidate["no_collision"] == 0:
        return f"predicted at-fault collision{at}"
    if candidate["drivable_area"] == 0:
        return f"leaves the drivable area{at}"
    if candidate["red_light"] == 0:
        return f"crosses a red stop line{at}"
    return None


class StoppedGenerator:
    """Free greedy decoding that stops once the text after the trajectory marker closes its list."""

    def __init__(self, generator, marker: str, max_new_tokens: int = 600):
        self.generator, self.marker, self.max_new_tokens = generator, marker, max_new_tokens

    def generate(self, prompt: str, draft: str = ""):
        """The answer (`draft` is for decoders that speculate; this one does not)."""
        from agent.llm.answers import trajectory_closed

        return self.generator.generate(prompt, max_new_tokens=self.max_new_tokens,
                                       stop=lambda text: trajectory_closed(text, self.marker))[0]


def make_decoder(lm, settings, prefix: str = "", slots: int = 1):
    """The decoder for a model: the lean decoder (agent.llm.lean_decoder) for Llama-architecture models, else
    transformers' forward pass; grammar-constrained where the tokenizer has number and bracket tokens, else free
    greedy decoding stopped at the end of the trajectory. `prefix` (the instruction) is cached once; `slots` is how
    many prompts the lean decoder makes room for at first (it grows)."""
    from agent.llm import lean
    from agent.llm.constrained import ConstrainedDecoder, PoseGrammar
    from agent.llm.generate import Generator
    from agent.llm.lean_decoder import lean_decoder

    if lean.supports(lm.model):
        return lean_decoder(lm, settings, prefix, slots=slots)
    if PoseGrammar.supports(lm.tokenizer):
        return ConstrainedDecoder(lm, settings, prefix)
    return StoppedGenerator(Generator(lm, prefix or None), settings.output["trajectory"])


def load_language_model(model: str | Path, adapter: str | Path | None = None, device: str | None = None,
                        dtype: str | None = None):
    """A model loaded as the planner runs it: adapter merged; a small model on the CPU runs on one thread."""
    from agent.llm.model import load_model

    lm = load_model(model, adapter, device=device, dtype=dtype, merge=True)
    if lm.device.type == "cpu" and sum(p.numel() for p in lm.model.parameters()) < SMALL_MODEL:
        import torch
        torch.set_num_threads(1)  # a small model is dispatch-bound: more threads only contend (see BENCHMARKS)
    return lm


def instruction_prefix(settings) -> str:
    """The constant text of every prompt before its input (what the decoders cache)."""
    return settings.prompt(settings.instruction(), "\x00").split("\x00", 1)[0]


class LLMPlanner:
    """Plans with a language model; mode 'shield' (default), 'hybrid' or 'raw' (no shield)."""

    drives_ego = True
    MODES = ("shield", "hybrid", "raw")

    def __init__(self, model: str | Path | None = None, adapter: str | Path | None = None, mode: str = "shield",
                 prompts: str | Path | None = None, device: str | None = None, dtype: str | None = None,
                 limits: KinematicLimits = KinematicLimits(), decoder=None):
        """`decoder` (anything with generate(prompt, draft) -> Generation, such as a planning service's client)
        answers the prompts instead of a model loaded here; `model` and `adapter` then only name the prompts."""
        from agent.llm.model_prompts import trained_prompts

        if mode not in self.MODES:
            raise ValueError(f"unknown LLM planner mode '{mode}' (choose from {', '.join(self.MODES)})")
        self.mode = mode
        self.name = {"shield": "llm", "raw": "llm-raw", "hybrid": "hybrid"}[mode]
        model = Path(model) if model is not None else DEFAULT_MODEL
        if prompts is None:
            prompts = trained_prompts(model, adapter)
        self.settings = load_prompts(prompts)
        self.limits = limits
        self.rule = RulePlanner(prompts=self.settings)
        self.instruction = self.settings.instruction()
        self.lm = None
        if decoder is None:
            self.lm = load_language_model(model, adapter, device, dtype)
            decoder = make_decoder(self.lm, self.settings, instruction_prefix(self.settings))
        self.decoder = decoder
        self.counts: Counter = Counter()
        self.previous_answer = ""

    def reset(self) -> None:
        """Forget the counts and the previous answer (a new episode)."""
        self.counts = Counter()
        self.previous_answer = ""

    def stats(self) -> dict:
        """Counts over the episode: calls, which planner's trajectory was driven, fallback reasons by kind."""
        return dict(sorted(self.counts.items()))

    def plan(self, scene: Scene) -> Plan:
        objects = select_objects(scene, self.settings)
        prompt = self.settings.prompt(self.instruction, render_input(scene, objects, self.settings))
        gen = self.decoder.generate(prompt, self.previous_answer)  # the last answer drafts this one
        self.previous_answer = gen.text
        parsed = parse_output(gen.text, self.settings, scene)
        poses = parsed.poses if parsed.ok else None
        rule_plan = self.rule.plan(scene, candidate=poses)
        candidate = rule_plan.meta.get("candidate")
        if poses is None:
            reason = f"unparsable: {parsed.reason}"
        elif parsed.agreement != "ok":
            reason = f"chain disagrees with trajectory: {parsed.agreement}"
        else:
            reason = kinematic_violation(poses, scene.ego.speed, scene.ego.yaw_rate, self.limits) or \
                shield_reason(candidate)
        if self.mode == "hybrid":
            use_llm = poses is not None and reason is None and (
                candidate["beats_best"] or candidate["score"] >= rule_plan.meta["score"] - HYBRID_MARGIN)
        elif self.mode == "shield":
            use_llm = reason is None
        else:
            use_llm = True
            if poses is None:
                poses = stop_poses(scene.ego.speed)
        self.counts["calls"] += 1
        self.counts["driven_llm" if use_llm else "driven_rule"] += 1
        if reason is not None:
            self.counts["rejected_" + reason_kind(reason)] += 1
        chain_text = gen.text.rsplit(self.settings.output["trajectory"], 1)[0].strip()
        meta = {"planner": self.name, "driven": "llm" if use_llm else "rule", "llm_reason": reason or "ok",
                "prompt_tokens": gen.prompt_tokens, "generated_tokens": gen.generated_tokens,
                "llm_latency_ms": round(1000 * gen.latency_s, 1), "llm_finish": gen.finish,
                "llm_chain": chain_text, "llm_score": None if candidate is None else candidate["score"],
                "rule_score": rule_plan.meta["score"]}
        if use_llm:
            return Plan(poses=np.asarray(poses, dtype=float), chain=chain_text, meta=meta)
        return Plan(poses=rule_plan.poses, chain=rule_plan.chain, meta={**meta, "rule": rule_plan.meta["proposal"]})

