"""The rule planner: a PDM-Closed analogue (centreline proposals x IDM speeds, scored with the monitors' rules).

One call, one module per step:
1. reference.py: every RoutePath becomes a reference line on a 1 m grid in the ego frame (u = arc length from the
   ego's projection), with its speed profile and where it makes the ego stop (stop_lines.py: red and yellow lines);
2. forecast.py: every agent forecast over the horizon (along a path, or at a constant turn rate) and projected onto
   each path;
3. lane_choice.py: which paths may be used (lane changes where the route needs them, out of a block, past a slow
   leader); proposals.py: allowed paths x lateral offsets x IDM target speeds, each line a quintic lateral blend
   from the ego's pose (a kinematic bicycle's path where that is too sharp);
4. rollout.py: an IDM (0.1 s steps over 8 s, vectorised over proposals) drives each proposal along its line;
   leaders are the agents in the ego's corridor ahead, stop lines it stops for, dead ends and the route end;
5. scoring.py: each proposal checked with agent/geometry.py (box overlap, off-road, stop-line crossing) and scored
   nuPlan-style: multipliers (at-fault collision, drivable area, red light) x weighted mean (progress 5, TTC 5,
   speed limit 4, comfort 2);
6. the best proposal wins; if every proposal fails a multiplier within `emergency_time`, the plan is a maximum
   brake along paths[0] (emergency.py); writer.py writes the Plan: poses, metadata and the InstructChain.
Every parameter is a field of RulePlannerConfig (config.py).

The planner keeps a little state between calls of one episode: stop/go decisions at yellow lights (stop_lines.py),
how long the ego has been blocked and a lane-change commitment (lane_choice.py), the end of the lateral blend being
driven, so that replanning continues one manoeuvre (proposals.py), and agents' yaw rates from their headings in
successive scenes (forecast.py). A scene time earlier than the last one resets it.
"""
from __future__ import annotations

import math

import numpy as np

from agent.instruct.settings import PromptSettings, load_prompts
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.emergency import emergency_poses
from agent.planners.rule.forecast import AgentForecaster, project_agents
from agent.planners.rule.lane_choice import LaneChoice
from agent.planners.rule.proposals import BlendMemory, make_lines, make_proposals
from agent.planners.rule.reference import build_references
from agent.planners.rule.rollout import simulate, with_candidate
from agent.planners.rule.scoring import score_proposals
from agent.planners.rule.stop_lines import StopLineDecisions
from agent.planners.rule.writer import plan_meta, write_plan
from agent.types import PLAN_POSES, PLAN_STEP, Plan, Scene


class RulePlanner:
    """PDM-Closed-style rule planner. See the module docstring."""

    name = "rule"
    drives_ego = True

    def __init__(self, config: RulePlannerConfig | None = None, prompts: PromptSettings | None = None):
        self.prompts = prompts if prompts is not None else load_prompts()  # the chain's words and rules
        rules = self.prompts.rules  # the limits the chain labels with are the ones the planner drives by
        self.config = config or RulePlannerConfig(speed_limit_fraction=rules.speed_limit_fraction,
                                                  limit_decel=rules.limit_decel)
        self._reset()

    def _reset(self) -> None:
        """Forget the episode: stop decisions, lane-change state, the blend being driven, agents' headings."""
        self.stop_lines = StopLineDecisions(self.config)
        self.lanes = LaneChoice(self.config)
        self.blend = BlendMemory(self.config)
        self.forecaster = AgentForecaster(self.config)
        self._last_time = -math.inf

    def plan(self, scene: Scene, candidate: np.ndarray | None = None) -> Plan:
        """The best of the planner's own proposals. A `candidate` (PLAN_POSES ego-frame poses from another
        planner, driven by the follower) is rolled out and scored with the same rules as one more proposal (its
        progress counts in the normalisation); its scores, and whether it ranks above the winner, go to
        meta['candidate']. The returned poses are always the planner's own."""
        cfg = self.config
        if scene.time < self._last_time:  # a new episode with the same planner: forget the old one
            self._reset()
        self._last_time = scene.time
        self.stop_lines.forget_old(scene.time)

        ego = scene.ego
        length, width = float(ego.length), float(ego.width)
        v0 = max(float(ego.speed), 0.0)
        n_steps = int(round(cfg.horizon / cfg.dt))
        refs = build_references(scene, v0, cfg, self.stop_lines)

        # agents: forecasts at 0.5 s, projected on every path
        times5 = np.arange(PLAN_POSES + 1) * PLAN_STEP  # 0 ... 8 s
        fc = self.forecaster.forecast(scene, refs, times5)
        proj = [project_agents(ref, fc, times5, length, width, n_steps, cfg) for ref in refs]

        # proposals on the paths that may be used, rolled out
        allowed, path_factor, overtaking = self.lanes.allowed_paths(scene, refs, proj, length)
        lines = make_lines(scene, refs, allowed, v0, length, overtaking, self.blend, cfg)
        props = make_proposals(lines, cfg)
        a0 = float(ego.accel) if np.isfinite(ego.accel) else 0.0
        sim = simulate(refs, lines, proj, props, v0, a0, length, width, n_steps, cfg)

        # scores (a candidate as one more row, scored with the others, then set apart)
        scored_sim, scored_props = sim, props
        if candidate is not None:
            scored_sim, scored_props = with_candidate(sim, props, candidate, refs[0], ego, width, n_steps, cfg)
        scores = score_proposals(scene, refs, fc, scored_sim, scored_props, length, width, n_steps, path_factor, cfg)
        own = len(props)
        cand_scores = None
        if candidate is not None:
            cand_scores = {k: v[own:] for k, v in scores.items()}
            scores = {k: v[:own] for k, v in scores.items()}
        if self.lanes.committed(scene.time) and self.blend.lanes is not None:
            scores["rank"] = self.lanes.commit_bonus(scores["rank"], scores["score"], refs, props.path,
                                                     self.blend.lanes)

        # the winner, or the emergency brake
        best = int(scores["rank"].argmax())
        emergency = bool(scores["first_fail"][best] <= cfg.emergency_time + 1e-9)
        if emergency:
            poses = emergency_poses(lines, v0, cfg)
        else:
            poses = sim.plan_poses(best, cfg)
            self.lanes.won(scene.time, int(props.path[best]))
            self.blend.remember(scene, lines[int(props.line[best])])
        meta = plan_meta(props, scores, best, refs, emergency, overtaking, cand_scores)
        return write_plan(scene, poses, meta, self.prompts)
