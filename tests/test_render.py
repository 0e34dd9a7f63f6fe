"""Rendering: a logged frame's pixels, episode animations, the render command's bad input and the report figures."""
import json
import math

import imageio.v3 as iio
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from agent.config_files import ConfigError
from eval.jobs.run_log import find_expert, load_run
from eval.rendering import animate
from eval.rendering.frames import EGO_COLOR, SIGNAL_COLORS, FrameRenderer, driven_text, meta_action
from eval.rendering.net_geometry import load_net_geometry
from eval.reports.figures import fallback_reasons, worst_scenarios, write_report
from sumo_drive.cli import main as cli_main

EGO = (-4.8, 30.0, -math.pi / 2)  # heading south in n_in's middle lane, 16 m before its stop line
STOP_LINE = [-6.4, 13.6, -3.2, 13.6]  # the end of n_in_2


def _row(t: float, y: float, state: str = "red", **extra) -> dict:
    return {"t": t, "ego": [EGO[0], y, EGO[2]], "v": 5.0, "progress": 30.0 - y, "limit": 13.89,
            "agents": [["p.0", "pedestrian", -2.0, 11.6, 0.0, 0.5, 0.5, 1.2],
                       ["car.0", "vehicle", -1.6, 40.0, -math.pi / 2, 4.5, 1.8, 8.0]],
            "signals": [["C", 2, state, *STOP_LINE]], **extra}


def _write_run(folder, rows, planner="rule", seed=0):
    folder.mkdir(parents=True)
    (folder / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (folder / "metrics.json").write_text(json.dumps({"network": "intersection", "route": "north_straight",
                                                     "seed": seed, "planner": planner}))
    return folder


@pytest.fixture
def run_dir(tmp_path):
    plan = [[EGO[0], EGO[1] - 0.8 * k, EGO[2]] for k in range(1, 17)]
    rows = [_row(100.0, EGO[1] + 1.0), _row(100.1, EGO[1] + 0.5),
            _row(100.2, EGO[1], plan=plan, chain="1. Preliminary action: go straight", plan_meta={"proposal": "p"}),
            _row(100.3, EGO[1] - 0.5, events=[{"kind": "red_light", "tls_id": "C", "link_index": 2}])]
    return _write_run(tmp_path / "episode", rows)


def _pixel(renderer: FrameRenderer, image: np.ndarray, x: float, y: float) -> np.ndarray:
    px, py = renderer.ax.transData.transform((x, y))
    return image[int(round(image.shape[0] - py)), int(round(px))] / 255.0


def test_logged_frame_shows_ego_and_red_stop_line_where_they_are(run_dir):
    run = load_run(run_dir)
    renderer = FrameRenderer(load_net_geometry(run.net_file), run.title)
    image = renderer.draw(run.rows, 2)
    assert image.shape == (720, 1280, 3) and image.dtype == np.uint8
    assert np.allclose(_pixel(renderer, image, EGO[0], EGO[1] + 1.5), to_rgb(EGO_COLOR), atol=0.02)
    middle = ((STOP_LINE[0] + STOP_LINE[2]) / 2, STOP_LINE[1])
    assert np.allclose(_pixel(renderer, image, *middle), to_rgb(SIGNAL_COLORS["red"]), atol=0.02)
    assert not np.allclose(_pixel(renderer, image, EGO[0] + 12.0, EGO[1]), to_rgb(EGO_COLOR), atol=0.1)


def test_stop_line_takes_the_logged_state(run_dir):
    run = load_run(run_dir)
    renderer = FrameRenderer(load_net_geometry(run.net_file), run.title)
    image = renderer.draw([_row(100.0, EGO[1], state="green")], 0)
    middle = ((STOP_LINE[0] + STOP_LINE[2]) / 2, STOP_LINE[1])
    assert np.allclose(_pixel(renderer, image, *middle), to_rgb(SIGNAL_COLORS["green"]), atol=0.02)


def test_episode_gif_has_one_frame_per_rendered_step(run_dir, tmp_path):
    run = load_run(run_dir)
    for every in (1, 3):
        path = tmp_path / f"every{every}.gif"
        assert animate.render_episode(run, path, every=every) == len(range(0, len(run.rows), every))
        frames = iio.imread(path, index=None)
        assert frames.shape[0] == len(range(0, len(run.rows), every))
        assert frames.shape[1:3] == (576, 1024)


def test_render_command_writes_png_of_the_default_frame(run_dir, tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert cli_main(["render", str(run_dir), "--out", str(out)]) == 0
    assert "t=100.3 s" in capsys.readouterr().err  # the first red light
    assert iio.imread(out).shape[:2] == (720, 1280)


def test_render_command_bad_input_is_one_line_and_exit_2(run_dir, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    cases = [
        ([str(tmp_path / "absent"), "--out", str(tmp_path / "a.png")], "run directory not found"),
        ([str(tmp_path / "empty"), "--out", str(tmp_path / "a.png")], "no log.jsonl"),
        ([str(run_dir), "--frame", "7", "--out", str(tmp_path / "a.png")], "no step at t=7 s"),
        ([str(run_dir), "--out", str(tmp_path / "a.bmp")], "unknown output format '.bmp'"),
        ([str(run_dir), "--frame", "100", "--out", str(tmp_path / "a.gif")], "--frame applies to a .png"),
    ]
    for args, message in cases:
        code = cli_main(["render", *args])
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and message in lines[0] and "Traceback" not in err, err


def test_mp4_without_ffmpeg_says_so(monkeypatch, tmp_path):
    monkeypatch.setattr(animate.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ConfigError, match="imageio-ffmpeg"):
        animate.check_output(tmp_path / "a.mp4")


def test_expert_run_next_to_the_episode_is_found(run_dir):
    expert_rows = [_row(100.0 + 0.1 * k, EGO[1] - k) for k in range(5)]
    _write_run(run_dir.parent / "expert_run", expert_rows, planner="expert")
    _write_run(run_dir.parent / "other_seed", expert_rows, planner="expert", seed=1)
    found = find_expert(load_run(run_dir))
    assert found is not None and found[0].name == "expert_run" and len(found[1]) == 5


def test_live_render_while_driving_has_one_frame_per_rendered_step(cli, tmp_path):
    gif = tmp_path / "live.gif"
    result = cli("run", "--duration", "5", "--render", str(gif), "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    steps = len((tmp_path / "run" / "log.jsonl").read_text().splitlines())
    assert iio.imread(gif, index=None).shape[0] == len(range(0, steps, animate.DEFAULT_EVERY))
    assert "ms per frame" in result.stderr


def test_report_from_plain_rows(tmp_path, run_dir):
    rows = [{"scenario_id": f"s{k}", "type": ("left_turn", "following")[k % 2], "planner": p,
             "scores": {"CLS": 10.0 * k + (5 if p == "rule" else 0)}, "latency_ms": [5.0 + k, 8.0, 12.0],
             "fallbacks": {"unparsable": k} if p == "llm" else {}}
            for k in range(6) for p in ("rule", "llm")]
    rows[1]["run_dir"] = str(run_dir)  # s0 by llm, the worst
    assert [(r["scenario_id"], r["planner"]) for r in worst_scenarios(rows, n=3)] == \
        [("s0", "llm"), ("s0", "rule"), ("s1", "llm")]
    assert fallback_reasons([r for r in rows if r["planner"] == "rule"], tmp_path / "none.png") is None
    report = write_report(rows, tmp_path / "report")
    text = report.read_text()
    for name in ("scores.png", "latency.png", "fallbacks.png"):
        assert (report.parent / name).is_file() and name in text
    assert "thumbnails/00.png" in text and (report.parent / "thumbnails" / "00.png").is_file()
    assert iio.imread(report.parent / "thumbnails" / "00.png").shape[:2] == (576, 1024)  # the panel text reads


CHAIN = """1. Preliminary action: go straight
2. Collision considerations: none
3. Traffic light: red, stop at the stop line
Speed limit: safe
Lane lines: within the lane
4. Final action: keep in place"""


def test_the_action_row_is_the_chains_meta_action_not_a_proposal_id():
    row = {"chain": CHAIN, "plan_meta": {"proposal": "path0_off+0.0_v1.0", "target_speed": 13.2}}
    assert meta_action(row) == "keep in place"
    assert meta_action({"chain": "", "plan_meta": {"proposal": "emergency_brake"}}) == "emergency_brake"


def test_the_driven_row_says_whose_plan_an_llm_planner_drove():
    assert driven_text({"driven": "llm", "llm_reason": "ok"}) == "the model's plan"
    assert driven_text({"driven": "rule", "llm_reason": "ok"}) == "the rule planner's plan (it scored higher)"
    assert "unparsable" in driven_text({"driven": "rule", "llm_reason": "unparsable: 15 poses"})


def _frame(stop_lines=(), ahead=None):
    from agent.types import Neighbors, Pose, StepFrame
    return StepFrame(time=1.0, dt=0.1, ego=Pose(0.0, 0.0, 0.0), ego_length=5.0, ego_width=1.8, ego_speed=5.0,
                     ego_front_prev=(2.0, 0.0), ego_front=(2.5, 0.0), speed_limit=13.9, route_progress=3.0,
                     neighbors=Neighbors.empty(), stop_lines=stop_lines, sumo_collisions=(), signal_ahead=ahead)


def test_the_log_holds_the_next_signal_at_any_distance_once():
    import io

    from agent.episode_log import JsonlEpisodeLog
    from agent.types import StopLineCrossingCandidate
    far = StopLineCrossingCandidate((80.0, -1.6), (80.0, 1.6), "C", 2, "red")
    near = StopLineCrossingCandidate((10.0, -1.6), (10.0, 1.6), "D", 0, "green")
    out = io.StringIO()
    log = JsonlEpisodeLog(out)
    log.on_step(_frame(ahead=far), [])  # no stop line within the monitors' 15 m: the signal ahead still shows
    log.on_step(_frame(stop_lines=(far,), ahead=far), [])  # near enough for the monitors: logged once
    log.on_step(_frame(stop_lines=(near,), ahead=far), [])
    rows = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [[s[:3] for s in r["signals"]] for r in rows] == [[["C", 2, "red"]], [["C", 2, "red"]],
                                                            [["D", 0, "green"], ["C", 2, "red"]]]


def test_a_drive_logs_the_signal_ahead_from_its_first_step(tmp_path):
    """The intersection's north approach starts 340 m before the stop line (the monitors look 15 m ahead)."""
    from agent.episode import Episode, EpisodeConfig
    from agent.episode_log import JsonlEpisodeLog
    from agent.networks import resolve_network, resolve_route
    from agent.planners.rule import RulePlanner
    net = resolve_network("intersection")
    config = EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=2.0)
    with open(tmp_path / "log.jsonl", "w") as f:
        assert Episode(config, RulePlanner(), (JsonlEpisodeLog(f),)).run().status == "completed"
    rows = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert rows and all([s[0] for s in r["signals"]] == ["C"] for r in rows)
    assert all(r["ego"][1] - r["signals"][0][4] > 300 for r in rows)  # far up the approach
