"""The evaluation report page: figures from batch records, per closed-loop mode."""
import json

from eval import report
from eval.runner import episode_dir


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
    rows = report.figure_rows(records, tmp_path, "r")
    assert [(r["planner"], r["scores"]["CLS"], r["latency_ms"]) for r in rows] == [("rule", 90.0, [8.5]),
                                                                                  ("constant", 10.0, [])]
    pages = report.write_figures(records, tmp_path)
    assert pages == [tmp_path / "figures-r" / "report.md"]  # the only nr episode failed: no nr page
    assert (tmp_path / "figures-r" / "scores.png").stat().st_size > 0
    assert "Worst scenarios" in pages[0].read_text()
