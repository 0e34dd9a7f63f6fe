"""Lapse episodes: the rule planner drives, but now and then plans as if the road held no other road user.

A lapse (a driver looking away for a moment) carries the ego on into what is ahead: a slower lead, a queue, a
pedestrian on the crossing. The rule planner that labels each frame sees the real scene, so the samples show what
neither SUMO's driver nor the rule planner alone ever shows: being close and closing fast, and braking out of it
(disturbances injected into the expert's driving, labelled by the same expert). A lapse begins only with something
in the ego's way, and ends after its drawn length or once the time to contact falls below its drawn limit, so most
end where braking still avoids the crash. Only the frames from each lapse's start to LAPSE_AFTER seconds after its
end are written, none after the ego's first collision.
"""
from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass

from agent.instruct.objects import RenderedObject, leader_of
from agent.types import Plan, Scene

LAPSE_AFTER = 4.0  # s after a lapse's end whose frames are written
LAPSE_RANGE = 30.0  # m: a lapse begins only with a road user in the ego's way within this gap, not pulling away
LAPSE_COUNT = 40  # lapses drawn per seed (more than an episode uses)


@dataclass(frozen=True)
class LapseDraw:
    """One drawn lapse: at most `duration` s, over once the time to contact is below `contact_time` s; then
    `attention` s before the next may begin."""

    duration: float
    contact_time: float
    attention: float


@dataclass(frozen=True)
class Lapse:
    """From `start` to `end` (sim s) the driver planned without the other road users (`end`: the first instant it
    saw again, or while the lapse lasts the latest one)."""

    start: float
    end: float


def lapse_schedule(seed: int) -> tuple[LapseDraw, ...]:
    """The seed's lapses: 1.5-4 s long, over below 0.6-2 s to contact, 3-6 s of attention after each."""
    rng = random.Random(seed)
    return tuple(LapseDraw(round(rng.uniform(1.5, 4.0), 1), round(rng.uniform(0.6, 2.0), 1),
                           round(rng.uniform(3.0, 6.0), 1)) for _ in range(LAPSE_COUNT))


class LapsingRulePlanner:
    """The rule planner, blind to every other road user during its lapses (see the module docstring); `lapses`
    keeps the ones taken, in sim time."""

    name = "rule-lapsing"
    drives_ego = True

    def __init__(self, schedule: tuple[LapseDraw, ...], prompts=None) -> None:
        from agent.planners.rule import RulePlanner

        self.rule = RulePlanner(prompts=prompts)
        self.schedule = schedule
        self.lapses: list[Lapse] = []
        self.ready = 0.0  # sim s from which the next lapse may begin
        self.lapsing = False

    def plan(self, scene: Scene) -> Plan:
        contact = time_to_contact(scene)
        if self.lapsing:
            draw, lapse = self.schedule[len(self.lapses) - 1], self.lapses[-1]
            if scene.time >= lapse.start + draw.duration - 1e-6 or (contact is not None
                                                                    and contact < draw.contact_time):
                self.lapses[-1] = Lapse(lapse.start, scene.time)
                self.ready = scene.time + draw.attention
                self.lapsing = False
        elif len(self.lapses) < len(self.schedule) and scene.time >= self.ready - 1e-6 and contact is not None \
                and contact >= self.schedule[len(self.lapses)].contact_time:
            self.lapses.append(Lapse(scene.time, scene.time))
            self.lapsing = True
        if self.lapsing:
            self.lapses[-1] = Lapse(self.lapses[-1].start, scene.time)
            scene = dataclasses.replace(scene, agents=())
        return self.rule.plan(scene)


def time_to_contact(scene: Scene) -> float | None:
    """gap / closing speed (s; inf when not closing) to the road user in the ego's way within LAPSE_RANGE, or None
    when there is none or it pulls away from the ego."""
    leader = leader_of(scene, [RenderedObject(i + 1, a.category, a) for i, a in enumerate(scene.agents)])
    if leader is None or leader.gap > LAPSE_RANGE or leader.closing < -1e-6:
        return None
    return leader.time_to_contact(math.inf)


def around_lapses(records: list[dict], lapses: list[Lapse], first_collision: float | None) -> list[dict]:
    """The records from each lapse's start to LAPSE_AFTER after its end and before the ego's first collision, each
    with its seconds since the lapse ended in its meta (negative inside)."""
    kept = []
    for record in records:
        time = record["meta"]["time"]
        if first_collision is not None and time >= first_collision - 1e-6:
            continue
        lapse = next((x for x in lapses if x.start - 1e-6 <= time < x.end + LAPSE_AFTER - 1e-6), None)
        if lapse is not None:
            record["meta"]["after_lapse"] = round(time - lapse.end, 2)
            kept.append(record)
    return kept
