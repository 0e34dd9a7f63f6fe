"""Lane choice: which route paths the proposals may use this cycle, and how a lane change once begun is kept.

Path 0 (the lane the ego is in) is always allowed. The other paths are allowed when path 0 dead-ends while another
goes on (the dead-end paths then score dead_end_factor), while a lane change is committed (lane_change_commit s
after a proposal on another path won), when the ego has been held up for blocked_time s (a stopped vehicle ahead
that is not queueing, or one crawling far below the limit without a light ahead: an overtake), and at the score
factor discretionary_factor behind a moving slow leader (a discretionary change must beat staying by 3 %). While
committed, the proposals on the lanes of the blend being driven get lane_change_commit_bonus in the ranking.
"""
from __future__ import annotations

import math

import numpy as np

from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.forecast import PathAgents
from agent.planners.rule.reference import Reference
from agent.types import Scene


class LaneChoice:
    """The lane-change state of one episode: since when the ego is held up, until when a lane change is committed,
    and whether an overtake is on."""

    def __init__(self, config: RulePlannerConfig):
        self.config = config
        self.blocked_since: float | None = None
        self.lane_change_until = -math.inf
        self.overtaking = False

    def allowed_paths(self, scene: Scene, refs: list[Reference], proj: list[PathAgents],
                      length: float) -> tuple[list[int], np.ndarray, bool]:
        """Indices of the paths proposals may use, score factors per path, and whether an overtake is on."""
        cfg = self.config
        allowed = [0]
        factor = np.ones(len(refs))
        others = list(range(1, len(refs)))
        if not others:
            self.blocked_since = None
            self.overtaking = False
            return allowed, factor, False
        # a dead end needs a lane change: other paths allowed, the dead-end ones scored lower
        reach = [math.inf if not r.path.dead_end else r.end_u for r in refs]
        need = refs[0].path.dead_end and any(reach[j] > reach[0] + 1.0 for j in others)
        for j, r in enumerate(refs):
            if r.path.dead_end and any(reach[i] > reach[j] + 1.0 for i in range(len(refs))):
                factor[j] = cfg.dead_end_factor
        blocked = self._update_blocked(scene, refs[0], proj[0], length)
        committed = self.committed(scene.time)
        overtake = (blocked and scene.time - self.blocked_since >= cfg.blocked_time) or \
            (committed and self.overtaking)
        if need or committed or overtake:
            allowed += others
        elif self._slow_leader(scene, refs[0], proj[0], length):
            allowed += others
            factor[others] *= cfg.discretionary_factor
        self.overtaking = overtake
        return allowed, factor, overtake

    def committed(self, time: float) -> bool:
        """Whether a lane change that won recently is still to be kept."""
        return time < self.lane_change_until

    def won(self, time: float, path_index: int) -> None:
        """A proposal on `path_index` was chosen at `time` (not 0: a lane change, committed from now on)."""
        if path_index != 0:
            self.lane_change_until = time + self.config.lane_change_commit

    def commit_bonus(self, rank: np.ndarray, score: np.ndarray, refs: list[Reference], p_path: np.ndarray,
                     lanes: set[str]) -> np.ndarray:
        """The ranking with the bonus for the proposals that pass every multiplier on the `lanes` being changed to
        (hysteresis: a lane change under way keeps going unless something fails or beats it)."""
        same = np.array([bool(lanes & set(refs[j].path.lane_ids)) for j in p_path])
        return rank + self.config.lane_change_commit_bonus * (same & (score > 0))

    def _slow_leader(self, scene: Scene, ref0: Reference, pr: PathAgents, length: float) -> bool:
        """A moving vehicle ahead in the ego's lane, within slow_leader_gap, below discretionary_fraction of the
        limit (a queue or not): other lanes may then be worth changing to. (A stopped one is _update_blocked's.)"""
        leader = self._leader(scene, ref0, pr, length)
        if leader is None:
            return False
        lead, gap = leader
        cfg = self.config
        return gap < cfg.slow_leader_gap and \
            cfg.blocked_speed <= float(pr.vk[lead, 0]) < cfg.discretionary_fraction * scene.speed_limit

    def _leader(self, scene: Scene, ref0: Reference, pr: PathAgents, length: float) -> tuple[int, float] | None:
        """The nearest vehicle ahead in the ego's lane on path 0: (index into pr, bumper gap in m), or None."""
        if len(pr.idx) == 0:
            return None
        u, lat = pr.uk[:, 0], pr.latk[:, 0]
        gap = u - pr.extk[:, 0] - 0.5 * length
        in_lane = np.abs(lat - ref0.lat0) < 0.5 * scene.ego.width + pr.halfk[:, 0] + self.config.corridor_margin
        ahead = in_lane & (gap > -0.5)
        if not ahead.any():
            return None
        lead = int(np.argmin(np.where(ahead, gap, np.inf)))
        return lead, float(gap[lead])

    def _update_blocked(self, scene: Scene, ref0: Reference, pr: PathAgents, length: float) -> bool:
        """Whether the ego is held up: a stopped vehicle that is not queueing is ahead (see isolated_stops), or
        it follows a vehicle that moves far below the limit (a bicycle, a crawling truck) without a light ahead
        that the planner stops for anyway. Tracks since when."""
        cfg = self.config
        blocked = False
        leader = self._leader(scene, ref0, pr, length)
        if leader is not None:
            lead, gap = leader
            lead_speed = float(pr.vk[lead, 0])
            if gap < cfg.slow_leader_gap:
                stopped_ahead = bool(pr.isolated[lead] and not pr.vru[lead])
                crawling = (cfg.blocked_speed <= lead_speed < cfg.slow_leader_fraction * scene.speed_limit
                            and not self._queue_ahead(ref0, pr, lead))
                blocked = stopped_ahead or crawling
        if blocked:
            if self.blocked_since is None:
                self.blocked_since = scene.time
        else:
            self.blocked_since = None
        return blocked

    def _queue_ahead(self, ref0: Reference, pr: PathAgents, lead: int) -> bool:
        """Whether the leader is slowing for a light the planner stops for (then the whole lane is slow)."""
        u = pr.uk[lead, 0]
        return any(u - 1.0 < u_line < u + self.config.blocked_signal_distance for u_line, _ in ref0.stops)
