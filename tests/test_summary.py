"""The run summary reads in a terminal of 80, 100 and 140 columns; every figure with --wide and in summary.csv /
summary.json; a min TTC below the compliance bound is flagged; the progress bar follows an episode."""
from __future__ import annotations

import csv
import json
import sys

import pytest
from rich.console import Console

from agent.episode import EpisodeResult
from sumo_drive.summary import TTC_FLAG, print_summary, write_summary


def _result(network="intersection", route="north_straight", seed=0, status="completed", reason="drove 60 s",
            min_ttc=2.4, llm=False, **metrics) -> EpisodeResult:
    m = {"network": network, "route": route, "seed": seed, "planner": "hybrid" if llm else "rule", "collisions": 1,
         "at_fault_collisions": 0, "red_light_crossings": 0, "yellow_light_crossings": 1, "speeding_seconds": 0.0,
         "offroad_seconds": 0.0, "wrong_way_max_1s": 0.0, "route_progress": 1310.4, "comfortable": True,
         "min_ttc": min_ttc, "ttc_compliant": min_ttc is None or min_ttc >= 0.95, **metrics}
    if llm:
        m["planner_stats"] = {"calls": 120, "driven_llm": 24}
    timing = {"planner_ms_median": 1861.0, "planner_ms_p95": 13721.4, "planner_calls": 120}
    return EpisodeResult(status, reason, m, timing)


ROWS = [(_result(), None), (_result(network="run_simulation", route="PKW9", seed=12, min_ttc=0.9), None),
        (_result(route="north_left", status="route_complete"), None),
        (_result(status="error", reason="SUMO could not start x.sumocfg: Error: [the network] broke"), None)]


def _render(rows, width: int, wide: bool = False) -> str:
    console = Console(width=width, record=True, color_system=None)
    print_summary(rows, console=console, wide=wide)
    return console.export_text()


@pytest.mark.parametrize("width", [80, 100, 140])
@pytest.mark.parametrize("llm", [False, True])
def test_the_narrow_summary_keeps_every_name_number_and_header_whole(width, llm):
    rows = [(_result(llm=llm, **{k: v for k, v in r.metrics.items() if k in ("network", "route", "seed")},
                     status=r.status, reason=r.reason, min_ttc=r.metrics["min_ttc"]), None) for r, _ in ROWS]
    text = _render(rows, width)
    assert max(len(line) for line in text.splitlines()) <= width
    assert "…" not in text and "..." not in text
    for word in ("episode", "status", "coll.", "(fault)", "red", "prog.", "TTC", "plan", "run_simulation", "PKW9",
                 "north_straight", "route", "complete", "completed", "1310", "1861", "0.90"):
        assert word in text, (word, text)
    if llm:
        assert "24/120" in text
    # an error's reason is printed whole under the table, markup-looking text as it is
    assert "intersection north_straight s0: error: SUMO could not start x.sumocfg: Error: [the network] broke" in \
        text.replace("\n", "")


def test_a_min_ttc_below_the_bound_is_flagged_and_one_above_it_is_not():
    text = _render([ROWS[0], ROWS[1]], 100)
    flagged = [line for line in text.splitlines() if "0.90" in line]
    assert flagged and all(TTC_FLAG in line for line in flagged)
    assert TTC_FLAG not in next(line for line in text.splitlines() if "2.40" in line)
    assert f"{TTC_FLAG} min TTC below the compliance bound" in text
    assert TTC_FLAG not in _render([ROWS[0]], 100)


def test_wide_has_every_figure_even_in_80_columns():
    text = _render(ROWS, 80, wide=True)
    for word in ("yellow", "speeding", "wrong way", "comfort", "1861.0 / 13721.4", "SUMO could not start"):
        assert word in text, word
    assert "…" not in text


def test_summary_csv_and_json_hold_every_figure(tmp_path):
    write_summary(ROWS, tmp_path)
    records = json.loads((tmp_path / "summary.json").read_text())
    assert [r["route"] for r in records] == ["north_straight", "PKW9", "north_left", "north_straight"]
    assert records[1]["min_ttc_s"] == 0.9 and records[1]["ttc_compliant"] is False
    assert records[3]["status"] == "error" and "could not start" in records[3]["reason"]
    with open(tmp_path / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows[0]["yellow_lights"] == "1" and rows[0]["plan_ms_p95"] == "13721.4"
    assert rows[0]["progress_vs_expert"] == ""


def test_the_progress_bar_follows_an_episode_on_a_terminal_only(monkeypatch):
    from agent.episode import Episode, EpisodeConfig
    from agent.networks import resolve_network, resolve_route
    from agent.planners.rule import RulePlanner
    from sumo_drive.progress import DriveProgress

    net = resolve_network("intersection")
    config = EpisodeConfig(net, resolve_route(net, "north_straight"), seed=0, duration=2.0)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    with DriveProgress() as piped:
        episode = Episode(config, RulePlanner())
        piped.track(episode, "piped")
        assert episode.observers == ()
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with DriveProgress() as progress:
        episode = Episode(config, RulePlanner())
        progress.track(episode, "intersection")
        result = episode.run()
        task = progress._progress.tasks[0]
    assert result.status == "completed"
    assert task.completed == pytest.approx(2.0) and task.total == 2.0
    assert task.fields["plan"].endswith(" ms") and task.fields["events"] == len(result.events)
