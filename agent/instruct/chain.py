"""The InstructChain labeller: a Scene plus a future trajectory (the expert's, or a planner's own plan) -> 4 steps.

1. preliminary action from the current lane's centreline heading change;
2. collision considerations: the ego 1 s ahead at constant acceleration vs objects at constant velocity, box
   distance (agent/geometry.py) under the warning / critical distances, where each object is;
3. traffic light of the next signal, speed limit (x the allowed fraction), lane-line contact of the ego's box;
4. final action from the future: keep in place, or {accelerate, keep, decelerate} x direction; with a target line
   in the prompts, the speed the future reaches (agent.instruct.speed_target).
Numbers in the chain are rounded to the prompt precision here, so that a rendered chain parses back equal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agent import geometry
from agent.instruct.objects import RenderedObject, select_objects
from agent.instruct.route_frame import poses_to_route, reference_of
from agent.instruct.rules_ahead import must_brake_for_limit
from agent.instruct.settings import KEEP_IN_PLACE, WHERE_COUNT, PromptSettings
from agent.instruct.speed_target import pose_step_speeds, target_index, target_speed
from agent.types import PLAN_STEP, Scene

CENTERLINE_LENGTH = 50.0  # m of the current lane judged by step 1 (and rendered)


@dataclass(frozen=True)
class CollisionNote:
    index: int  # the object's index in the input
    category: str
    where: str  # one of the vocabulary's `where` directions
    distance: float  # m, predicted box distance, rounded to precision.distance
    level: str  # 'caution' or 'critical'


@dataclass(frozen=True)
class Chain:
    """The four steps as keys of the vocabulary (None: a step the parser could not read)."""

    preliminary: str | None
    collisions: tuple[CollisionNote, ...] | None
    light: str | None
    speed_limit: str | None
    lane: str | None
    final: str | None
    target_speed: float | None = None  # m/s the plan reaches (prompts with a target line; agent.instruct.speed_target)


# ---------------------------------------------------------------- step 1
def preliminary_action(scene: Scene, settings: PromptSettings) -> str:
    """go straight / turn left / turn right / U-turn from the heading change of the centreline's first 50 m."""
    line = np.asarray(scene.lane_centerline, dtype=float)
    if len(line) < 2:
        return "straight"
    s = geometry.arc_length(line)
    keep = s <= CENTERLINE_LENGTH
    h = np.unwrap(geometry.headings(line[keep] if keep.sum() >= 2 else line))
    change = float(h[-2] - h[0]) if len(h) >= 2 else 0.0  # the last vertex repeats its segment's heading
    return _turn_class(change, settings.rules.straight_heading, settings.rules.u_turn_heading)


def _turn_class(change: float, straight: float, u_turn: float) -> str:
    if abs(change) > u_turn:
        return "u_turn"
    if abs(change) <= straight:
        return "straight"
    return "left" if change > 0 else "right"


# ---------------------------------------------------------------- step 2
def where_of(x: float, y: float, settings: PromptSettings) -> str:
    """The 45-degree sector of a point in the ego frame: front, front-left, left, ... counter-clockwise."""
    sector = int(math.floor((math.atan2(y, x) + math.pi / WHERE_COUNT) / (2 * math.pi / WHERE_COUNT))) % WHERE_COUNT
    return settings.vocabulary["where"][sector]


def collision_notes(scene: Scene, objects: list[RenderedObject], settings: PromptSettings) -> tuple[CollisionNote, ...]:
    """Objects whose predicted box comes within the warning distance of the ego's predicted box, nearest first."""
    if not objects:
        return ()
    r, t = settings.rules, settings.rules.collision_horizon
    v, a = max(float(scene.ego.speed), 0.0), float(scene.ego.accel) if math.isfinite(scene.ego.accel) else 0.0
    t_stop = t if a >= 0 or v + a * t >= 0 else v / -a  # constant acceleration, never backwards
    ego_x = v * t_stop + 0.5 * a * t_stop ** 2
    ego_box = geometry.box_corners(ego_x, 0.0, 0.0, scene.ego.length, scene.ego.width)
    ag = [o.agent for o in objects]
    boxes = geometry.box_corners(np.array([g.x + g.vx * t for g in ag]), np.array([g.y + g.vy * t for g in ag]),
                                 np.array([g.yaw for g in ag]), np.array([g.length for g in ag]),
                                 np.array([g.width for g in ag]))
    dist = geometry.box_distance(ego_box[None], boxes)
    nd = settings.precision.distance
    notes = []
    for k in np.argsort(dist, kind="stable"):
        d = float(dist[k])
        if d >= r.warning_distance:
            break
        o = objects[int(k)]
        notes.append(CollisionNote(o.index, o.category, where_of(o.agent.x, o.agent.y, settings), round(d, nd) + 0.0,
                                   "critical" if d < r.critical_distance else "caution"))
    return tuple(notes)


# ---------------------------------------------------------------- step 3
def light_state(scene: Scene, settings: PromptSettings) -> str:
    """The next signal's state; with the prompts' `red_ending` / `green_ending` phrases, a red about to turn green
    or a green about to end (within `rules.signal_soon`) is told apart."""
    tl = scene.traffic_light
    if tl is None or tl.state not in ("green", "yellow", "red") or not tl.distance <= settings.rules.light_range:
        return "unknown"
    if "red_ending" in settings.vocabulary["light"] and tl.switch_in <= settings.rules.signal_soon:
        if tl.state == "red" and tl.next_state == "green":
            return "red_ending"
        if tl.state == "green" and tl.next_state in ("yellow", "red"):
            return "green_ending"
    return tl.state


def speed_limit_state(scene: Scene, settings: PromptSettings) -> str:
    """exceeded / approaching (within the margin under the allowed speed) / safe / none; with the prompts'
    `lower_ahead` phrase, a lower limit ahead that needs braking now comes before approaching and safe."""
    limit = scene.speed_limit
    if not (math.isfinite(limit) and limit > 0):
        return "none"
    allowed = settings.rules.speed_limit_fraction * limit
    if scene.ego.speed > allowed:
        return "exceeded"
    if "lower_ahead" in settings.vocabulary["speed_limit"] and must_brake_for_limit(scene, settings.rules):
        return "lower_ahead"
    return "approaching" if scene.ego.speed >= allowed - settings.rules.approaching_margin else "safe"


def lane_contact(scene: Scene) -> str | None:
    """'left' / 'right' when a corner of the ego's box lies beyond its current lane's line, else None."""
    path = scene.route_path
    if path is None:
        return None
    pts = np.asarray(path.points, dtype=float)
    tangent = (pts[1] - pts[0]) / max(float(np.linalg.norm(pts[1] - pts[0])), 1e-9)
    line = np.vstack([pts[0] - scene.ego.length * tangent, pts])  # the path starts at the ego's centre
    corners = geometry.box_corners(0.0, 0.0, 0.0, scene.ego.length, scene.ego.width)
    _, lateral = geometry.project_to_polyline(corners, line)
    half = 0.5 * float(path.width[0])
    if lateral.max() > half:
        return "left"
    if lateral.min() < -half:
        return "right"
    return None


# ---------------------------------------------------------------- step 4
def final_action(scene: Scene, future: np.ndarray, settings: PromptSettings) -> str:
    """The final-action key (settings.FINAL_ACTIONS) of a future: (16, 3) box-centre poses at 0.5 ... 8 s."""
    r = settings.rules
    step_speed = pose_step_speeds(future)  # at 0.25, 0.75, ... s
    if step_speed.mean() < r.keep_in_place_speed:
        return KEEP_IN_PLACE
    n = target_index(settings) + 1
    accel = (step_speed[n - 1] - step_speed[0]) / ((n - 1) * PLAN_STEP)  # the mean second difference
    speed = "accelerate" if accel > r.accel_threshold else "decelerate" if accel < -r.accel_threshold else "keep"
    return f"{speed}_{_direction(scene, future, settings)}"


def _direction(scene: Scene, future: np.ndarray, settings: PromptSettings) -> str:
    r = settings.rules
    heading = float(np.unwrap(np.concatenate([[0.0], np.asarray(future)[:, 2]]))[-1])
    if settings.trajectory_format == "route":  # the same rule as the parser's check of the offsets
        side = _route_lane_change_side(scene, future, settings)
    else:
        side = _lane_change_side(scene, future, r.lane_change_offset)
    turn = _turn_class(heading, r.turn_heading, r.u_turn_heading)
    return side if side is not None and turn == "straight" else turn


def _lane_change_side(scene: Scene, future: np.ndarray, offset: float) -> str | None:
    """Whether the future ends beside the current lane's route path (within the path's length)."""
    path = scene.route_path
    if path is None:
        return None
    s, lateral = geometry.project_to_polyline(np.asarray(future)[-1:, :2], path.points, path.s)
    if not 0.0 < float(s[0]) < path.length - 1.0 or abs(float(lateral[0])) < offset:
        return None
    return "lane_change_left" if lateral[0] > 0 else "lane_change_right"


def _route_lane_change_side(scene: Scene, future: np.ndarray, settings: PromptSettings) -> str | None:
    """Whether the future's last offset, as written, is at least `rules.lane_change_offset` beside the reference
    of a route-relative trajectory."""
    written = poses_to_route(np.asarray(future), reference_of(scene), settings.precision.trajectory_position)
    end = float(written[-1, 1])
    if abs(end) < settings.rules.lane_change_offset:
        return None
    return "lane_change_left" if end > 0 else "lane_change_right"


# ---------------------------------------------------------------- the chain
def label_chain(scene: Scene, objects: list[RenderedObject], future: np.ndarray, settings: PromptSettings) -> Chain:
    """All four steps for a scene, the objects its prompt shows, and the future (16, 3) the chain explains."""
    final = final_action(scene, future, settings)
    contact = lane_contact(scene)
    if contact is None:
        lane = "inside"
    else:
        lane = f"{contact}_changing" if final.endswith(f"lane_change_{contact}") else contact
    return Chain(preliminary=preliminary_action(scene, settings), collisions=collision_notes(scene, objects, settings),
                 light=light_state(scene, settings), speed_limit=speed_limit_state(scene, settings), lane=lane,
                 final=final, target_speed=target_speed(scene, future, settings) if settings.has_target else None)


def chain_for_plan(scene: Scene, poses: np.ndarray, settings: PromptSettings) -> Chain:
    """The chain a planner gives for its own plan: the prompt's objects, the plan as the future."""
    return label_chain(scene, select_objects(scene, settings), poses, settings)
