"""Scene -> prompt input text, and chain + trajectory -> response text, at the precision the prompts file sets.

Numbers are fixed-point decimals of plain Python floats (`precision` in the YAML): no exponent, never "-0.0",
and a non-finite input number is written as 0. Lines follow the `input` and `output` templates in their order.
"""
from __future__ import annotations

import math

import numpy as np

from agent import geometry
from agent.instruct.chain import CENTERLINE_LENGTH, Chain
from agent.instruct.objects import RenderedObject, leader_of
from agent.instruct.route_frame import poses_to_route, reference_of
from agent.instruct.rules_ahead import crossing_ahead, cyclists_beside, lane_facts, limit_change_ahead
from agent.instruct.settings import PromptSettings
from agent.types import Scene

ALL_STEPS = (1, 2, 3, 4)
MAX_TIME_TO_CONTACT = 20.0  # s: the leader line's time to contact is capped here (also when the gap grows)


def fmt(value: float, decimals: int) -> str:
    """A number at fixed precision; '-0.0' becomes '0.0', non-finite becomes 0."""
    v = float(value)
    text = f"{v if math.isfinite(v) else 0.0:.{decimals}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def fmt_list(values, decimals) -> str:
    """'[a, b, ...]'; decimals is one int or one per value."""
    values = [float(v) for v in values]
    nds = decimals if isinstance(decimals, (list, tuple)) else [decimals] * len(values)
    return "[" + ",".join(fmt(v, nd) for v, nd in zip(values, nds)) + "]"


def fmt_rows(rows, decimals) -> str:
    """'[[..], [..]]' for a 2-D array-like."""
    return "[" + ",".join(fmt_list(r, decimals) for r in rows) + "]"


def _resampled(line: np.ndarray, n: int, length: float | None = None) -> np.ndarray:
    """n points equally spaced along the first `length` m of a polyline (all of it when None)."""
    line = np.asarray(line, dtype=float)
    if len(line) < 2:
        return line
    s = geometry.arc_length(line)
    end = s[-1] if length is None else min(s[-1], length)
    t = np.linspace(0.0, end, n)
    return np.stack([np.interp(t, s, line[:, 0]), np.interp(t, s, line[:, 1])], axis=1)


def render_trajectory(poses: np.ndarray, settings: PromptSettings, scene: Scene | None = None) -> str:
    """Ego-frame poses as the prompts file writes them (`trajectory_format`: poses, steps between them, or
    [progress, offset] steps along the scene's route path, which needs the scene)."""
    p = settings.precision
    if settings.trajectory_format == "route":
        if scene is None:
            raise ValueError("a route-relative trajectory is written along a scene's route path: pass the scene")
        return fmt_rows(poses_to_route(poses, reference_of(scene), p.trajectory_position), p.trajectory_position)
    if settings.trajectory_format == "steps":
        poses = geometry.poses_to_steps(poses, (p.trajectory_position, p.trajectory_yaw))
    return fmt_rows(poses, [p.trajectory_position, p.trajectory_position, p.trajectory_yaw])


def render_input(scene: Scene, objects: list[RenderedObject], settings: PromptSettings,
                 previous_plan: np.ndarray | None = None) -> str:
    """The observation text: ego, history, (previous plan), light, limit, centreline, boundaries, objects and,
    when the prompts file has the leader lines, the object in the ego's way."""
    t, p, lay = settings.input, settings.precision, settings.objects
    pose_nd = [p.position, p.position, p.yaw]
    ego = scene.ego
    lines = [t["ego"].format(box=fmt_rows(geometry.box_corners(0.0, 0.0, 0.0, ego.length, ego.width), p.position),
                             speed=fmt(ego.speed, p.speed), accel=fmt(ego.accel, p.accel)),
             t["history"].format(poses=fmt_rows([(h.x, h.y, h.yaw) for h in ego.history], pose_nd))]
    if previous_plan is not None:
        lines.append(t["previous_plan"].format(poses=render_trajectory(previous_plan, settings, scene)))
    tl, r = scene.traffic_light, settings.rules
    if tl is not None and tl.state in ("green", "yellow", "red") and tl.distance <= r.light_range:
        lines.append(t["traffic_light"].format(state=tl.state, distance=fmt(max(tl.distance, 0.0), p.distance),
                                               next=tl.next_state or tl.state,
                                               time=fmt(min(tl.switch_in, r.max_signal_time), p.distance)))
    else:
        lines.append(t["no_traffic_light"].format(range=f"{r.light_range:g}"))
    if math.isfinite(scene.speed_limit) and scene.speed_limit > 0:
        lines.append(t["speed_limit"].format(limit=fmt(scene.speed_limit, p.speed)))
    else:
        lines.append(t["no_speed_limit"])
    if "limit_ahead" in t:
        change = limit_change_ahead(scene, r)
        lines.append(t["no_limit_ahead"].format(range=f"{r.limit_range:g}") if change is None else
                     t["limit_ahead"].format(limit=fmt(change.limit, p.speed), distance=fmt(change.distance,
                                                                                             p.distance)))
    centre = _resampled(scene.lane_centerline, lay.centerline_points, CENTERLINE_LENGTH)
    lines.append(t["centerline"].format(points=fmt_rows(centre, p.position)))
    bounds = [_resampled(b, lay.boundary_points) for b in scene.lane_boundaries[:lay.max_boundaries] if len(b) >= 2]
    lines.append(t["boundaries"].format(lines=fmt_rows_of_rows(bounds, p.position)))
    if "lane" in t:
        lane = lane_facts(scene, r)
        lines.append(t["lane"].format(
            width=fmt(lane.width if lane else 0.0, p.distance), offset=fmt(lane.offset if lane else 0.0, p.distance),
            left=lane.left if lane else 0, right=lane.right if lane else 0,
            length=fmt(lane.length if lane else 0.0, p.distance)))
    if objects:
        lines.append(t["objects"].format(count=len(objects), radius=f"{lay.radius:g}"))
        for o in objects:
            a = o.agent
            lines.append(t["object"].format(
                category=settings.vocabulary["category"][o.category], index=o.index,
                box=fmt_rows(geometry.box_corners(a.x, a.y, a.yaw, a.length, a.width), p.position),
                pose=fmt_list((a.x, a.y, a.yaw), pose_nd), velocity=fmt_list((a.vx, a.vy), p.speed),
                prediction=fmt_list((a.x + a.vx, a.y + a.vy), p.position)))
    else:
        lines.append(t["no_objects"].format(radius=f"{lay.radius:g}"))
    if "leader" in t:
        lines.append(_leader_line(scene, objects, settings))
    if "crossing" in t:
        crossing = crossing_ahead(scene, r)
        lines.append(t["no_crossing"].format(range=f"{r.crossing_range:g}") if crossing is None else
                     t["crossing"].format(distance=fmt(crossing.distance, p.distance), count=crossing.pedestrians))
    if "cyclists" in t:
        lines.append(_cyclists_line(scene, objects, settings))
    return "\n".join(line for line in lines if line)


def _cyclists_line(scene: Scene, objects: list[RenderedObject], settings: PromptSettings) -> str:
    near = cyclists_beside(scene, objects, settings.rules)
    if not near:
        return settings.input["no_cyclists"]
    p, t = settings.precision, settings.input
    items = [t["cyclist"].format(category=settings.vocabulary["category"][c.object.category], index=c.object.index,
                                 distance=fmt(c.along, p.distance), offset=fmt(c.offset, p.distance)) for c in near]
    return t["cyclists"].format(objects="; ".join(items))


def _leader_line(scene: Scene, objects: list[RenderedObject], settings: PromptSettings) -> str:
    leader = leader_of(scene, objects)
    if leader is None:
        return settings.input["no_leader"]
    p = settings.precision
    return settings.input["leader"].format(
        category=settings.vocabulary["category"][leader.object.category], index=leader.object.index,
        gap=fmt(leader.gap, p.distance), closing=fmt(leader.closing, p.speed),
        ttc=fmt(leader.time_to_contact(MAX_TIME_TO_CONTACT), p.distance))


def fmt_rows_of_rows(lines: list[np.ndarray], decimals: int) -> str:
    return "[" + ",".join(fmt_rows(b, decimals) for b in lines) + "]"


def render_chain(chain: Chain, settings: PromptSettings, steps: tuple[int, ...] = ALL_STEPS) -> str:
    """The chain's lines for the chosen steps (1-4), in order."""
    o, v, nd = settings.output, settings.vocabulary, settings.precision.distance
    lines = []
    if 1 in steps:
        lines.append(o["preliminary"].format(action=v["preliminary"][chain.preliminary]))
    if 2 in steps:
        notes = [o["collision_object"].format(category=v["category"][n.category], index=n.index, where=n.where,
                                              distance=fmt(n.distance, nd), level=v["level"][n.level])
                 for n in chain.collisions]
        lines.append(o["collisions"].format(objects=o["collision_separator"].join(notes) or o["no_collisions"]))
    if 3 in steps:
        lines += [o["light"].format(light=v["light"][chain.light]),
                  o["speed"].format(speed=v["speed_limit"][chain.speed_limit]),
                  o["lane"].format(lane=v["lane"][chain.lane])]
    if 4 in steps:
        lines.append(o["final"].format(action=settings.final_phrase(chain.final)))
        if settings.has_target and chain.target_speed is not None:
            lines.append(o["target"].format(speed=fmt(chain.target_speed, settings.precision.speed)))
    return "\n".join(lines)


def render_output(chain: Chain | None, poses: np.ndarray, settings: PromptSettings,
                  steps: tuple[int, ...] = ALL_STEPS, scene: Scene | None = None) -> str:
    """The response: chain steps (none with chain None or no steps), `Trajectory:` and the 16 poses (the scene
    they answer is needed for a route-relative trajectory)."""
    head = render_chain(chain, settings, steps) if chain is not None and steps else ""
    tail = f"{settings.output['trajectory']}\n{render_trajectory(poses, settings, scene)}"
    return f"{head}\n{tail}" if head else tail
