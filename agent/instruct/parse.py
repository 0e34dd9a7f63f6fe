"""LLM text -> chain steps and 16 poses. Never raises on any text: the result says what was wrong.

The trajectory is read from the text after the last `Trajectory:` marker, as [x, y, yaw] groups of plain decimal
numbers (no `eval`; with `trajectory_format: steps` each group is the move from the pose before; with `route`
each is [progress, offset] along the scene's route path, agent.instruct.route_frame); it is rejected for a missing
marker, a wrong count, a non-number, NaN/inf, or a jump no car can make (rules.max_step metres or
rules.max_yaw_step radians in one 0.5 s step; in the route format rules.max_step metres of progress per step,
going backwards or rules.max_offset from the path). Chain lines are matched against the output templates and the
vocabulary; a step that does not read back is None. In the route format the chain's lane decision must agree
with the offsets, and its speed target (where the prompts write one) with the progress (`agreement`).
"""
from __future__ import annotations

import math
import re
import string
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from agent.geometry import steps_to_poses, wrap_angle
from agent.instruct.chain import Chain, CollisionNote
from agent.instruct.route_frame import (STRAIGHT_AHEAD, limits_of, reference_along, reference_of,
                                       route_to_poses, smooth_steps)
from agent.instruct.settings import FINAL_ACTIONS, KEEP_IN_PLACE, PromptSettings
from agent.instruct.speed_target import in_window, speed_agreement
from agent.types import PLAN_POSES, PLAN_STEP, Scene

LANE_SLACK = 1e-3  # m: 'go straight' ends strictly within rules.lane_change_offset of the lane centre
REVERSE_TOLERANCE = 0.5  # m: a route step may go back this little (rounding), no more

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_GROUP = re.compile(r"\[([^\[\]]*)\]")
_INDEX = re.compile(r"[0-9]{1,6}")


@dataclass(frozen=True)
class ParseResult:
    """ok: poses hold PLAN_POSES valid poses (ego frame); else `reason` says why and poses is None."""

    ok: bool
    reason: str
    poses: np.ndarray | None
    chain: Chain | None
    agreement: str = "ok"  # route format: 'ok' or how the chain's lane decision or speed target and the steps disagree
    route: np.ndarray | None = None  # route format: the (16, 2) [progress, offset] steps as written


def parse_output(text: str, settings: PromptSettings, scene: Scene | None = None) -> ParseResult:
    """Read a response. `text` may be anything; a non-string is reported, not raised. A route-relative
    trajectory becomes poses along `scene`'s route path (without a scene: along a straight line ahead), its
    progress made drivable from the ego's speed and acceleration, within the lane limits, and its rounding smoothed
    out (route_frame.smooth_steps; without a scene, from the first step's speed and without limits)."""
    if not isinstance(text, str):
        return ParseResult(False, f"expected text, got {type(text).__name__}", None, None)
    marker = settings.output["trajectory"]
    cut = text.rfind(marker)
    chain = parse_chain(text if cut < 0 else text[:cut], settings)
    if cut < 0:
        return ParseResult(False, f"no '{marker}' in the output", None, chain)
    if settings.trajectory_format != "route":
        poses, reason = parse_trajectory(text[cut + len(marker):], settings)
        return ParseResult(poses is not None, reason, poses, chain)
    ref = reference_of(scene) if scene is not None else reference_along(STRAIGHT_AHEAD)
    steps, reason = parse_route_steps(text[cut + len(marker):], settings)
    if steps is None:
        return ParseResult(False, reason, None, chain)
    if scene is not None:
        speed, accel = float(scene.ego.speed), float(scene.ego.accel) if np.isfinite(scene.ego.accel) else 0.0
    else:
        speed, accel = float(steps[0, 0]) / PLAN_STEP, 0.0
    limits = limits_of(scene) if scene is not None else None
    poses = route_to_poses(smooth_steps(steps, ref, speed, accel, limits), ref)
    agreement = lane_agreement(chain, steps, settings)
    if agreement == "ok" and chain is not None and settings.has_target:
        said = round(speed, settings.precision.speed)  # the ego speed as the prompt says it (the decoders' ramp)
        agreement = speed_agreement(chain.final, chain.target_speed, said, steps[:, 0], settings)
    return ParseResult(True, "ok", poses, chain, agreement, steps)


def _groups(text: str, width: int, names: str) -> tuple[np.ndarray | None, str]:
    """The PLAN_POSES groups of `width` plain numbers up to the first ']]', or (None, reason)."""
    end = text.find("]]")
    body = text[:end + 2] if end >= 0 else text
    groups = _GROUP.findall(body)
    if len(groups) != PLAN_POSES:
        return None, f"expected {PLAN_POSES} poses, got {len(groups)}"
    values = []
    for k, group in enumerate(groups):
        items = [item.strip() for item in group.split(",")]
        if len(items) != width:
            return None, f"pose {k + 1} has {len(items)} values, expected {width} {names}"
        for item in items:
            if _NON_FINITE.fullmatch(item):
                return None, f"NaN or infinite value in pose {k + 1}"
            if not _NUMBER.fullmatch(item):
                return None, f"non-number '{item[:20]}' in pose {k + 1}"
        values.append([float(item) for item in items])
    out = np.array(values)
    if not np.isfinite(out).all():
        return None, "NaN or infinite value (a number out of range)"
    return out, "ok"


def parse_route_steps(text: str, settings: PromptSettings) -> tuple[np.ndarray | None, str]:
    """([progress, offset] steps (16, 2), 'ok') or (None, reason) for the text after the marker (how fast the
    offset may change is the shield's kinematic check, as for the other formats)."""
    steps, reason = _groups(text, 2, "[progress, offset]")
    if steps is None:
        return None, reason
    r = settings.rules
    k = int(np.argmax(steps[:, 0]))
    if steps[k, 0] > r.max_step:
        return None, f"progress of {steps[k, 0]:.1f} m in step {k + 1} (at most {r.max_step:g} m per step)"
    k = int(np.argmin(steps[:, 0]))
    if steps[k, 0] < -REVERSE_TOLERANCE:
        return None, f"progress of {steps[k, 0]:.1f} m in step {k + 1} (backwards)"
    k = int(np.argmax(np.abs(steps[:, 1])))
    if abs(steps[k, 1]) > r.max_offset:
        return None, f"offset of {steps[k, 1]:.1f} m in step {k + 1} (at most {r.max_offset:g} m from the path)"
    return steps, "ok"


def lane_window(final: str | None, settings: PromptSettings) -> tuple[float, float] | None:
    """The offsets (m) the last step may end at after the chain's final action, or None where it bounds none: a
    lane change ends at least rules.lane_change_offset toward its side, 'go straight' less than that from the lane
    centre (the constrained decoders hold the last offset to it; lane_agreement checks it)."""
    if final is None or final == KEEP_IN_PLACE:
        return None
    limit, far = settings.rules.lane_change_offset, settings.rules.max_offset
    if final.endswith("lane_change_left"):
        return limit, far
    if final.endswith("lane_change_right"):
        return -far, -limit
    if final.endswith("straight"):
        return -limit + LANE_SLACK, limit - LANE_SLACK
    return None


def lane_agreement(chain: Chain | None, steps: np.ndarray, settings: PromptSettings) -> str:
    """'ok', or how the chain's final lane decision and the route offsets disagree (the last step's offset outside
    lane_window)."""
    final = chain.final if chain is not None else None
    window = lane_window(final, settings)
    end = float(steps[-1, 1])
    if window is None or in_window(end, window):
        return "ok"
    if final.endswith("straight"):
        return f"the chain keeps its lane but the trajectory ends {end:.1f} m from the lane centre"
    side = "left" if final.endswith("lane_change_left") else "right"
    return f"the chain changes lane to the {side} but the trajectory ends {end:.1f} m from the lane centre"


def parse_trajectory(text: str, settings: PromptSettings) -> tuple[np.ndarray | None, str]:
    """(poses, 'ok') or (None, reason) for the text after the marker (formats poses and steps)."""
    poses, reason = _groups(text, 3, "[x, y, yaw]")
    if poses is None:
        return None, reason
    if settings.trajectory_format == "steps":
        if np.abs(poses).max() > 1e6:
            return None, "a step of more than 1e6 (a number out of range)"
        k = int(np.argmax(np.abs(poses[:, 2])))
        if abs(poses[k, 2]) > settings.rules.max_yaw_step:  # as written: 26 rad is no turn, whatever it wraps to
            return None, f"turn of {poses[k, 2]:.2f} rad in step {k + 1} (at most {settings.rules.max_yaw_step:g} rad)"
        poses = steps_to_poses(poses)
    r = settings.rules
    steps = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], poses[:, :2]]), axis=0), axis=1)
    yaw_steps = np.abs(wrap_angle(np.diff(np.concatenate([[0.0], poses[:, 2]]))))
    k = int(np.argmax(steps))
    if steps[k] > r.max_step:
        return None, f"jump of {steps[k]:.1f} m into pose {k + 1} (at most {r.max_step:g} m per step)"
    k = int(np.argmax(yaw_steps))
    if yaw_steps[k] > r.max_yaw_step:
        return None, f"turn of {yaw_steps[k]:.2f} rad into pose {k + 1} (at most {r.max_yaw_step:g} rad per step)"
    return poses, "ok"


@lru_cache(maxsize=8)
def _matchers(settings: PromptSettings) -> dict:
    o, v = settings.output, settings.vocabulary
    return {
        "lines": {name: template_regex(o[name]) for name in ("preliminary", "collisions", "light", "speed", "lane",
                                                              "final", "target") if name in o},
        "object": template_regex(o["collision_object"]),
        "preliminary": _reverse(v["preliminary"]), "light": _reverse(v["light"]),
        "speed": _reverse(v["speed_limit"]), "lane": _reverse(v["lane"]), "level": _reverse(v["level"]),
        "category": _reverse(v["category"]), "final": {settings.final_phrase(a): a for a in FINAL_ACTIONS},
    }


def _reverse(mapping: dict[str, str]) -> dict[str, str]:
    return {phrase: key for key, phrase in mapping.items()}


def template_regex(template: str) -> re.Pattern:
    """A one-line template of the prompts file as a regex: each {field} a named group (match a stripped line)."""
    parts = []
    for literal, name, _, _ in string.Formatter().parse(template.strip()):
        parts.append(re.escape(literal))
        if name is not None:
            parts.append(f"(?P<{name}>.+?)")
    return re.compile("".join(parts))


def parse_chain(text: str, settings: PromptSettings) -> Chain | None:
    """The steps found in the text before the trajectory; None when no step line is recognised."""
    m = _matchers(settings)
    found: dict[str, str] = {}
    for line in text.splitlines():
        line = line.strip()
        for name, regex in m["lines"].items():
            hit = regex.fullmatch(line)
            if hit and name not in found:
                found[name] = next(iter(hit.groupdict().values()))
                break
    if not found:
        return None
    return Chain(
        preliminary=m["preliminary"].get(found.get("preliminary")),
        collisions=_collisions(found["collisions"], settings, m) if "collisions" in found else None,
        light=m["light"].get(found.get("light")), speed_limit=m["speed"].get(found.get("speed")),
        lane=m["lane"].get(found.get("lane")), final=m["final"].get(found.get("final")),
        target_speed=_speed(found.get("target")))


def _speed(text: str | None) -> float | None:
    """A non-negative finite number of the chain's text, else None."""
    if text is None or not _NUMBER.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) and value >= 0 else None


def _collisions(text: str, settings: PromptSettings, m: dict) -> tuple[CollisionNote, ...] | None:
    o = settings.output
    if text == o["no_collisions"].strip():
        return ()
    notes = []
    for item in text.split(o["collision_separator"].strip() or o["collision_separator"]):
        hit = m["object"].fullmatch(item.strip())
        if hit is None:
            return None
        g = hit.groupdict()
        category, level = m["category"].get(g["category"]), m["level"].get(g["level"])
        if (category is None or level is None or g["where"] not in settings.vocabulary["where"]
                or not _INDEX.fullmatch(g["index"]) or not _NUMBER.fullmatch(g["distance"])):
            return None
        distance = float(g["distance"])
        if not math.isfinite(distance):
            return None
        notes.append(CollisionNote(int(g["index"]), category, g["where"], distance, level))
    return tuple(notes)
