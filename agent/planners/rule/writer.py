"""The plan the rule planner returns: the chosen poses, the metadata that says how they were chosen, and the
InstructChain text that explains them (agent/instruct writes it from the scene and the poses).

Plan.meta: the winning proposal's name ('path{j}_off{offset}_v{fraction}', or 'emergency_brake'), its score and every
score part (SCORE_KEYS), target speed, path index, lateral offset, speed fraction, whether it changes lanes or
overtakes, the first infraction time, the number of proposals and, when a candidate was scored, its scores and
whether it ranks above the winner ('candidate').
"""
from __future__ import annotations

import math

import numpy as np

from agent.instruct.chain import chain_for_plan
from agent.instruct.render import render_chain
from agent.instruct.settings import PromptSettings
from agent.planners.rule.proposals import Proposals
from agent.planners.rule.reference import Reference
from agent.planners.rule.scoring import SCORE_KEYS
from agent.types import Plan, Scene


def plan_meta(props: Proposals, scores: dict, best: int, refs: list[Reference], emergency: bool, overtaking: bool,
              candidate_scores: dict | None) -> dict:
    """The metadata of a plan whose winner is row `best` of the planner's own proposals and scores."""
    p_path, p_off, p_frac = props.path, props.off, props.frac
    first_fail = scores["first_fail"]
    ref_b = refs[int(p_path[best])]
    best_name = props.name(best)
    meta = {
        "proposal": "emergency_brake" if emergency else best_name,
        "best_proposal": best_name,  # the winner; with the emergency brake, the proposal that failed last
        "score": float(scores["score"][best]),
        "target_speed": 0.0 if emergency else float(p_frac[best] * ref_b.vprof[ref_b.i0]),
        "emergency_brake": emergency,
        "n_proposals": int(len(props.line)),
        "path_index": 0 if emergency else int(p_path[best]),
        "lateral_offset": float(p_off[best]),
        "speed_fraction": float(p_frac[best]),
        "lane_change": bool(p_path[best] != 0) and not emergency,
        "overtaking": bool(overtaking),
        "first_infraction_time": float(first_fail[best]) if np.isfinite(first_fail[best]) else None,
    }
    for key in SCORE_KEYS:
        meta[key] = float(scores[key][best])
    if candidate_scores is not None:
        fail = float(candidate_scores["first_fail"][0])
        meta["candidate"] = {**{key: float(candidate_scores[key][0]) for key in SCORE_KEYS + ("score",)},
                             "first_infraction_time": fail if math.isfinite(fail) else None,
                             "beats_best": bool(candidate_scores["rank"][0] > scores["rank"][best])}
    return meta


def write_plan(scene: Scene, poses: np.ndarray, meta: dict, prompts: PromptSettings) -> Plan:
    """The Plan: poses, the InstructChain text that explains them in `prompts`' words, and `meta`."""
    poses = np.asarray(poses, dtype=float)
    chain = render_chain(chain_for_plan(scene, poses, prompts), prompts)
    return Plan(poses=poses, chain=chain, meta=meta)
