"""The prompts file: the bundled one loads and says what the data are; malformed files fail in one line."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from agent.config_files import ConfigError
from agent.instruct.settings import DEFAULT_PROMPTS, FINAL_ACTIONS, load_prompts


def test_bundled_prompts_describe_this_projects_frame():
    s = load_prompts(DEFAULT_PROMPTS)
    text = s.instruction()
    assert "origin at the centre of the ego's box, +x forward" in text and "+y to its left" in text
    assert "yaw counter-clockwise from +x in radians" in text and "metres, seconds, m/s" in text
    assert "never exceed 100% of the speed limit" in text and "within 3 m" in text and "within 1.5 m" in text
    assert "{" not in s.system  # no unfilled placeholder
    assert len(FINAL_ACTIONS) == 19 and s.final_phrase("decelerate_lane_change_left") == \
        "decelerate and change lane to the left"


def write(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(DEFAULT_PROMPTS.read_text())
    edit(data)
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_an_edited_instruction_changes_the_words(tmp_path):
    path = write(tmp_path, lambda d: d["rules"].update(speed_limit_fraction=0.9))
    s = load_prompts(path)
    assert s.rules.speed_limit_fraction == 0.9 and "never exceed 90% of the speed limit" in s.instruction()


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("rules"), r"'rules' must be a mapping"),
    (lambda d: d["rules"].update(speed_limit_fraction=1.5), r"'rules.speed_limit_fraction' must be in \(0, 1\]"),
    (lambda d: d["rules"].update(warning_distance="far"), r"'rules.warning_distance' must be a non-negative number"),
    (lambda d: d["rules"].update(colour=1), r"unknown key 'rules.colour'"),
    (lambda d: d["output"].update(final="4. Final action: {verb}"), r"'output.final' must use exactly the fields"),
    (lambda d: d["input"].update(object="- {category} {nonsense}"), r"'input.object' must use exactly the fields"),
    (lambda d: d["vocabulary"]["light"].pop("red"), r"'vocabulary.light' must map exactly"),
    (lambda d: d["vocabulary"]["speed"].update(keep="accelerate"), r"'vocabulary.speed' phrases must be distinct"),
    (lambda d: d.update(instructions="obey {rule}"), r"'instructions' uses unknown field \{rule\}"),
    (lambda d: d["precision"].update(yaw=1.5), r"'precision.yaw' must be a non-negative integer"),
    (lambda d: d.update(target_choice="mean"), r"'target_choice' must be one of likeliest, median, got 'mean'"),
    (lambda d: d.update(target_choice="median"), r"'target_choice' needs the speed target line 'output.target'"),
])
def test_malformed_prompts_fail_in_one_line_naming_the_key(tmp_path, edit, message):
    path = write(tmp_path, edit)
    with pytest.raises(ConfigError) as err:
        load_prompts(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    assert re.search(message, str(err.value)), str(err.value)


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("rules:\n  a: [1\n")
    with pytest.raises(ConfigError, match=r"broken.yaml:\d+: invalid YAML"):
        load_prompts(path)
