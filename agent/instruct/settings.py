"""The prompt settings (prompts/*.yaml): validated once, shared by the renderer, chain labeller, parser and planners.

A malformed file raises ConfigError with one line naming the file and the key.
"""
from __future__ import annotations

import dataclasses
import os
import string
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from agent.config_files import ConfigError, load_yaml

REPO_ROOT = Path(__file__).resolve().parent.parent.parent
DEFAULT_PROMPTS = REPO_ROOT / "prompts" / "instructdriver.yaml"
PROMPTS_ENV = "SUMO_DRIVE_PROMPTS"  # overrides the default file for every command

SPEEDS = ("accelerate", "keep", "decelerate")
DIRECTIONS = ("straight", "left", "right", "lane_change_left", "lane_change_right", "u_turn")
KEEP_IN_PLACE = "keep_in_place"
FINAL_ACTIONS = (KEEP_IN_PLACE,) + tuple(f"{s}_{d}" for s in SPEEDS for d in DIRECTIONS)

# fields each template may use (and must, for the output lines the parser reads back)
_INPUT_FIELDS = {
    "ego": {"box", "speed", "accel"}, "history": {"poses"}, "previous_plan": {"poses"},
    "traffic_light": {"state", "distance", "next", "time"}, "no_traffic_light": {"range"}, "speed_limit": {"limit"},
    "no_speed_limit": set(), "centerline": {"points"}, "boundaries": {"lines"}, "objects": {"count", "radius"},
    "object": {"category", "index", "box", "pose", "velocity", "prediction"}, "no_objects": {"radius"},
}
# optional input lines, each group all or none: the object in the ego's way along its route
# (agent.instruct.objects), the ego's lane, the next speed-limit change on the route, the next pedestrian crossing
# on it, and the cyclists in or beside the ego's lane (agent.instruct.rules_ahead); an empty template leaves its
# line out
_OPTIONAL_INPUT_GROUPS = (
    {"leader": {"category", "index", "gap", "closing", "ttc"}, "no_leader": set()},
    {"lane": {"width", "offset", "left", "right", "length"}},
    {"limit_ahead": {"limit", "distance"}, "no_limit_ahead": {"range"}},
    {"crossing": {"distance", "count"}, "no_crossing": {"range"}},
    {"cyclists": {"objects"}, "cyclist": {"category", "index", "distance", "offset"}, "no_cyclists": set()},
)
_OUTPUT_FIELDS = {
    "preliminary": {"action"}, "collisions": {"objects"},
    "collision_object": {"category", "index", "where", "distance", "level"}, "collision_separator": set(),
    "no_collisions": set(), "light": {"light"}, "speed": {"speed"}, "lane": {"lane"}, "final": {"action"},
    "trajectory": set(),
}
# an optional output line after the final action: the speed the plan reaches at the end of rules.accel_horizon,
# which the trajectory's progress then keeps to (agent.instruct.speed_target)
_OPTIONAL_OUTPUT_FIELDS = {"target": {"speed"}}
_VOCAB_KEYS = {
    "preliminary": ("straight", "left", "right", "u_turn"), "speed": SPEEDS, "direction": DIRECTIONS,
    "light": ("green", "yellow", "red", "unknown"), "speed_limit": ("exceeded", "approaching", "safe", "none"),
    "lane": ("inside", "left", "right", "left_changing", "right_changing"), "level": ("caution", "critical"),
    "category": ("vehicle", "truck", "bus", "bicycle", "pedestrian"),
}
# phrases a prompts file may add (each group all or none): a light about to switch, a lower limit to brake for
_OPTIONAL_VOCAB_KEYS = {"light": ("red_ending", "green_ending"), "speed_limit": ("lower_ahead",)}
WHERE_COUNT = 8  # sectors of 45 degrees counter-clockwise from front
# how the 16 output poses are written: "poses" = [x, y, yaw] in the ego frame (the paper's way); "steps" = each
# pose as the move from the one before, in that pose's own frame [forward, left, turn] (constant speed and
# curvature repeat one row, which a small model learns far sooner than growing coordinates)
# "route" = each step as [progress along the route path, lateral offset from its centre] (agent.instruct.route_frame)
TRAJECTORY_FORMATS = ("poses", "steps", "route")
# how the constrained decoders choose the number of the chain's speed target: "likeliest" = the most likely token,
# "median" = the median of the model's distribution over the speeds (steadier from one plan to the next where the
# model hesitates between two speeds, such as stopping and going on)
TARGET_CHOICES = ("likeliest", "median")
_INSTRUCTION_FIELDS = {"preliminary_actions", "warning_distance", "critical_distance", "speed_limit_percent",
                       "approaching_margin", "final_actions"}


@dataclass(frozen=True)
class Rules:
    """The numbers behind the instructions (SI units)."""

    speed_limit_fraction: float
    approaching_margin: float
    warning_distance: float
    critical_distance: float
    collision_horizon: float
    straight_heading: float
    turn_heading: float
    u_turn_heading: float
    lane_change_offset: float
    keep_in_place_speed: float
    accel_threshold: float
    accel_horizon: float
    light_range: float
    max_step: float
    max_yaw_step: float
    # optional in a prompts file (older files do not have them)
    max_offset: float = 8.0  # m: route format, the largest lateral offset from the reference path
    signal_soon: float = 3.0  # s: a light switching within this is about to end (chain step 3)
    max_signal_time: float = 60.0  # s: the time to a signal's next switch is capped here in the input
    limit_decel: float = 1.0  # m/s^2: braking for a lower limit ahead starts where this deceleration is needed
    limit_range: float = 80.0  # m: speed-limit changes farther along the route are not shown
    crossing_range: float = 60.0  # m: pedestrian crossings farther along the route are not shown
    crossing_margin: float = 1.5  # m: a pedestrian this close to a crossing's surface is at it
    cyclist_margin: float = 1.5  # m beside the lane's edge within which a cyclist is shown as beside the lane
    cyclist_range: float = 40.0  # m along the route (behind or ahead) within which cyclists are shown
    target_tolerance: float = 0.15  # m: how far the target step's progress may stray from the chain's target
    ramp_tolerance: float = 0.5  # m: how far a step before it may stray from the ramp from the ego speed to it


@dataclass(frozen=True)
class ObjectsLayout:
    max_count: int
    radius: float
    centerline_points: int
    boundary_points: int
    max_boundaries: int


@dataclass(frozen=True)
class Precision:
    position: int
    yaw: int
    speed: int
    accel: int
    distance: int
    trajectory_position: int
    trajectory_yaw: int


@dataclass(frozen=True, eq=False)
class PromptSettings:
    """Everything in one prompts file. `vocabulary` maps group -> key -> phrase (see the YAML)."""

    path: Path
    rules: Rules
    objects: ObjectsLayout
    precision: Precision
    template: str
    system: str
    instructions: str
    input: dict[str, str]
    output: dict[str, str]
    vocabulary: dict[str, Any]
    trajectory_format: str = "poses"
    target_choice: str = "likeliest"

    @property
    def has_target(self) -> bool:
        """Whether the chain writes the speed its plan reaches (the `output.target` line)."""
        return "target" in self.output

    def final_phrase(self, action: str) -> str:
        """The words of a final-action key (FINAL_ACTIONS)."""
        if action == KEEP_IN_PLACE:
            return self.vocabulary["keep_in_place"]
        speed, direction = action.split("_", 1)
        return self.vocabulary["final"].format(speed=self.vocabulary["speed"][speed],
                                               direction=self.vocabulary["direction"][direction])

    def final_actions_text(self) -> str:
        """'keep in place, or {accelerate / keep speed / decelerate} and {go straight / ...}' from the vocabulary."""
        v = self.vocabulary
        speeds = "{" + " / ".join(v["speed"][k] for k in SPEEDS) + "}"
        directions = "{" + " / ".join(v["direction"][k] for k in DIRECTIONS) + "}"
        return f"{v['keep_in_place']}, or " + v["final"].format(speed=speeds, direction=directions)

    def instruction(self) -> str:
        """The instruction I_t: the system description followed by the planning instructions."""
        v = self.vocabulary
        text = self.instructions.format(
            preliminary_actions=" / ".join(v["preliminary"][k] for k in _VOCAB_KEYS["preliminary"]),
            warning_distance=f"{self.rules.warning_distance:g}", critical_distance=f"{self.rules.critical_distance:g}",
            speed_limit_percent=f"{100 * self.rules.speed_limit_fraction:g}",
            approaching_margin=f"{self.rules.approaching_margin:g}",
            final_actions=self.final_actions_text())
        return f"{self.system}\n{text}"

    def prompt(self, instruction: str, input_text: str, output: str = "") -> str:
        """The full training text (Alpaca template); with output '' the prompt a model continues."""
        return self.template.format(instruction=instruction, input=input_text, output=output)


def _fields(template: str) -> set[str]:
    return {name for _, name, _, _ in string.Formatter().parse(template) if name is not None}


def _section(data: dict, key: str, path: Path) -> dict:
    value = data.get(key)
    if not isinstance(value, dict):
        raise ConfigError(f"{path}: '{key}' must be a mapping")
    return value


def _numbers(cls, raw: dict, section: str, path: Path, integer: bool = False):
    values = {}
    for name, spec in cls.__dataclass_fields__.items():
        if name not in raw and spec.default is not dataclasses.MISSING:
            continue
        value = raw.get(name)
        ok = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok or not value >= 0 or value == float("inf"):
            kind = "a non-negative integer" if integer else "a non-negative number"
            raise ConfigError(f"{path}: '{section}.{name}' must be {kind}, got {value!r}")
        values[name] = value if integer else float(value)
    extra = set(raw) - set(values)
    if extra:
        raise ConfigError(f"{path}: unknown key '{section}.{sorted(extra)[0]}'")
    return cls(**values)


def _templates(raw: dict, allowed: dict[str, set[str]], section: str, path: Path, exact: bool) -> dict[str, str]:
    out = {}
    for name, fields in allowed.items():
        text = raw.get(name)
        if not isinstance(text, str) or "\n" in text:
            raise ConfigError(f"{path}: '{section}.{name}' must be a one-line string")
        try:
            used = _fields(text)
        except ValueError as exc:
            raise ConfigError(f"{path}: '{section}.{name}': {exc}") from None
        if used - fields or (exact and used != fields):
            raise ConfigError(f"{path}: '{section}.{name}' must use exactly the fields "
                              f"{{{', '.join(sorted(fields)) or ''}}}, got {{{', '.join(sorted(used))}}}")
        out[name] = text
    return out


def _vocabulary(raw: dict, path: Path) -> dict[str, Any]:
    vocab: dict[str, Any] = {}
    for group, keys in _VOCAB_KEYS.items():
        entries = raw.get(group)
        optional = _OPTIONAL_VOCAB_KEYS.get(group, ())
        if not isinstance(entries, dict) or set(entries) not in (set(keys), set(keys) | set(optional)):
            extra = f" (and optionally all of {', '.join(optional)})" if optional else ""
            raise ConfigError(f"{path}: 'vocabulary.{group}' must map exactly {', '.join(keys)}{extra} to phrases")
        phrases = {str(k): str(v).strip() for k, v in entries.items()}
        if any(not p or "\n" in p for p in phrases.values()) or len(set(phrases.values())) != len(phrases):
            raise ConfigError(f"{path}: 'vocabulary.{group}' phrases must be distinct, non-empty, one line each")
        vocab[group] = phrases
    where = raw.get("where")
    if not isinstance(where, list) or len(where) != WHERE_COUNT or len({str(w) for w in where}) != WHERE_COUNT:
        raise ConfigError(f"{path}: 'vocabulary.where' must list {WHERE_COUNT} distinct directions from front, CCW")
    vocab["where"] = [str(w) for w in where]
    keep = raw.get("keep_in_place")
    final = raw.get("final")
    if not isinstance(keep, str) or not keep.strip():
        raise ConfigError(f"{path}: 'vocabulary.keep_in_place' must be a phrase")
    if not isinstance(final, str) or _fields(final) != {"speed", "direction"}:
        raise ConfigError(f"{path}: 'vocabulary.final' must use exactly the fields {{direction, speed}}")
    vocab["keep_in_place"], vocab["final"] = keep.strip(), final
    return vocab


def parse_settings(data: Any, path: Path) -> PromptSettings:
    """Validate a parsed prompts file."""
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    texts = {}
    for key in ("template", "system", "instructions"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise ConfigError(f"{path}: '{key}' must be a non-empty string")
        texts[key] = data[key]
    try:
        used = _fields(texts["instructions"])
        template_fields = _fields(texts["template"])
    except ValueError as exc:
        raise ConfigError(f"{path}: 'instructions' or 'template': {exc}") from None
    if used - _INSTRUCTION_FIELDS:
        raise ConfigError(f"{path}: 'instructions' uses unknown field {{{sorted(used - _INSTRUCTION_FIELDS)[0]}}}")
    if template_fields != {"instruction", "input", "output"}:
        raise ConfigError(f"{path}: 'template' must use exactly the fields {{instruction, input, output}}")
    if _fields(texts["system"]):
        raise ConfigError(f"{path}: 'system' takes no {{fields}} (write braces as {{{{ and }}}})")
    rules = _numbers(Rules, _section(data, "rules", path), "rules", path)
    if not 0 < rules.speed_limit_fraction <= 1:
        raise ConfigError(f"{path}: 'rules.speed_limit_fraction' must be in (0, 1], got {rules.speed_limit_fraction}")
    if rules.critical_distance > rules.warning_distance:
        raise ConfigError(f"{path}: 'rules.critical_distance' must not exceed 'rules.warning_distance'")
    objects = _numbers(ObjectsLayout, _section(data, "objects", path), "objects", path)
    for name in ("max_count", "centerline_points", "boundary_points", "max_boundaries"):
        if not float(getattr(objects, name)).is_integer():
            raise ConfigError(f"{path}: 'objects.{name}' must be a whole number, got {getattr(objects, name)}")
    objects = ObjectsLayout(int(objects.max_count), objects.radius, int(objects.centerline_points),
                            int(objects.boundary_points), int(objects.max_boundaries))
    if objects.centerline_points < 2 or objects.boundary_points < 2:
        raise ConfigError(f"{path}: 'objects.centerline_points' and 'objects.boundary_points' must be at least 2")
    precision = _numbers(Precision, _section(data, "precision", path), "precision", path, integer=True)
    if max(vars(precision).values()) > 6:
        raise ConfigError(f"{path}: 'precision' decimals must be at most 6")
    raw_input = _section(data, "input", path)
    inp = _templates(raw_input, _INPUT_FIELDS, "input", path, exact=False)
    for group in _OPTIONAL_INPUT_GROUPS:
        if any(name in raw_input for name in group):
            inp.update(_templates(raw_input, group, "input", path, exact=False))
    raw_output = _section(data, "output", path)
    out = _templates(raw_output, _OUTPUT_FIELDS, "output", path, exact=True)
    if "target" in raw_output:
        out.update(_templates(raw_output, _OPTIONAL_OUTPUT_FIELDS, "output", path, exact=True))
    vocab = _vocabulary(_section(data, "vocabulary", path), path)
    trajectory_format = data.get("trajectory_format", TRAJECTORY_FORMATS[0])
    if trajectory_format not in TRAJECTORY_FORMATS:
        raise ConfigError(f"{path}: 'trajectory_format' must be one of {', '.join(TRAJECTORY_FORMATS)}, "
                          f"got {trajectory_format!r}")
    target_choice = data.get("target_choice", TARGET_CHOICES[0])
    if target_choice not in TARGET_CHOICES:
        raise ConfigError(f"{path}: 'target_choice' must be one of {', '.join(TARGET_CHOICES)}, got {target_choice!r}")
    if "target_choice" in data and "target" not in out:
        raise ConfigError(f"{path}: 'target_choice' needs the speed target line 'output.target'")
    settings = PromptSettings(path, rules, objects, precision, texts["template"], texts["system"].strip(),
                              texts["instructions"].strip(), inp, out, vocab, trajectory_format, target_choice)
    settings.instruction()  # every placeholder resolves
    return settings


@lru_cache(maxsize=8)
def _load(path: Path, mtime_ns: int) -> PromptSettings:
    return parse_settings(load_yaml(path), path)


def default_prompts_path() -> Path:
    """The prompts file every command uses unless told otherwise ($SUMO_DRIVE_PROMPTS, else the bundled one)."""
    return Path(os.environ.get(PROMPTS_ENV) or DEFAULT_PROMPTS)


def load_prompts(path: str | Path | None = None) -> PromptSettings:
    """Read and validate a prompts file (cached while the file is unchanged)."""
    path = Path(path) if path is not None else default_prompts_path()
    try:
        mtime = path.stat().st_mtime_ns
    except OSError:
        mtime = -1  # load_yaml reports the missing file
    return _load(path, mtime)
