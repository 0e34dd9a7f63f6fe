"""The evaluation report page: figures from batch records, per closed-loop mode."""
import json

import pytest

from eval.jobs.runner import episode_dir
from eval.reports import tables


def _record(planner, mode, scenario, cls, kind="episode", status="ok"):
    return {"kind": kind, "mode": mode, "planner": planner, "scenario_id": scenario, "type": "changing_lane",
            "status": status, "scores": {"cls": cls}}


def test_figures_per_mode_with_latency_from_timing(tmp_path):
    records = [_record("rule", "r", "arterial/eastbound/s1/t172.3", 0.9),
               _record("constant", "r", "arterial/eastbound/s1/t172.3", 0.1),
               _record("rule", "nr", "arterial/eastbound/s1/t172.3", 0.8, status="error")]
    d = episode_dir(tmp_path, "rule", "r", "arterial/eastbound/s1/t172.3")
    d.mkdir(parents=True)
    (d / "timing.json").write_text(json.dumps({"planner_ms_median": 8.5}))
    rows = tables.figure_rows(records, tmp_path, "r")
    assert [(r["planner"], r["scores"]["CLS"], r["latency_ms"]) for r in rows] == [("rule", 90.0, [8.5]),
                                                                                  ("constant", 10.0, [])]
    pages = tables.write_figures(records, tmp_path)
    assert pages == [tmp_path / "figures-r" / "report.md"]  # the only nr episode failed: no nr page
    assert (tmp_path / "figures-r" / "scores.png").stat().st_size > 0
    assert "Worst scenarios" in pages[0].read_text()


def test_the_latency_figure_counts_every_planner_call_and_the_fallbacks_their_reasons(tmp_path):
    records = [{**_record("llm", "r", "arterial/eastbound/s1/t172.3", 0.6),
                "planner_stats": {"calls": 4, "driven_llm": 1, "rejected_collision": 2, "rejected_unparsable": 1}},
               _record("rule", "r", "arterial/eastbound/s1/t172.3", 0.9)]
    new = episode_dir(tmp_path, "llm", "r", "arterial/eastbound/s1/t172.3")
    new.mkdir(parents=True)
    (new / "timing.json").write_text(json.dumps({"planner_ms": [500.0, 510.0, 620.0, 480.0],
                                                 "planner_ms_median": 505.0}))
    old = episode_dir(tmp_path, "rule", "r", "arterial/eastbound/s1/t172.3")  # a run from before per-call times
    old.mkdir(parents=True)
    (old / "timing.json").write_text(json.dumps({"planner_ms_median": 8.5}))
    rows = {r["planner"]: r for r in tables.figure_rows(records, tmp_path, "r")}
    assert rows["llm"]["latency_ms"] == [500.0, 510.0, 620.0, 480.0] and rows["rule"]["latency_ms"] == [8.5]
    assert rows["llm"]["fallbacks"] == {"collision": 2, "unparsable": 1} and rows["rule"]["fallbacks"] == {}


def test_the_ols_table_says_how_many_scenarios_the_miss_rate_gate_zeroed():
    def open_loop(scenario, ok, ols):
        rec = _record("llm-raw", "open", scenario, 0.0)
        rec["suite"], rec["scores"] = "smoke", {"ols": ols, "miss_rate_ok": ok}
        return rec
    records = [open_loop("a", False, 0.0), open_loop("b", False, 0.0), open_loop("c", True, 0.6),
               open_loop("d", True, 0.5)]
    row = tables.table_rows(records)[0]
    assert row["OLS"] == pytest.approx(27.5) and row["OLS miss-gated %"] == 50.0
    assert tables.table_rows([{**records[0], "mode": "r", "scores": {"cls": 0.5}}])[0]["OLS miss-gated %"] is None
