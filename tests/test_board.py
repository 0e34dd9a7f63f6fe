"""The evaluation board's data: what it reads from run folders, the failure counts, the compact replay, the map,
bad input, and the loopback server (no listing, no way out of the site)."""
import http.client
import json
import threading

import pytest

from eval.board.map_data import encode_map
from eval.board.replay_data import CATEGORIES, delta, encode_episode, encode_track
from eval.board.runs import network_file
from eval.board.serve import make_server
from eval.board.site import build_site
from eval.board.site import read_data as site_data
from sumo_drive.cli import main as cli_main
from tests import board_runs
from tests.board_runs import SCENARIOS

HIT = "intersection/north_straight/s0/t100.0"
CLEAN = "intersection/north_straight/s1/t100.0"


def read_data(path):
    """The object a data script hands to Board.put."""
    return site_data(path)[2]


def undelta(values, stride=1):
    out = list(values)
    for k in range(stride, len(out)):
        out[k] += out[k - stride]
    return out


@pytest.fixture
def site(tmp_path):
    a = board_runs.eval_run(tmp_path / "A", collide=(HIT,))
    b = board_runs.eval_run(tmp_path / "B", slow=(CLEAN,))
    drive = board_runs.drive_run(tmp_path / "drive")
    summary = build_site([a, b, drive], tmp_path / "site")
    return summary, read_data(tmp_path / "site" / "data" / "index.js")


def test_every_episode_of_every_run_is_on_the_board(site):
    summary, index = site
    assert (summary.runs, summary.episodes, summary.replays) == (3, 13, 13)
    assert [r["label"] for r in index["runs"]] == ["A", "B", "drive"]
    assert {(e["run"], e["mode"]) for e in index["entries"]} == \
        {(run, mode) for run in "AB" for mode in ("open", "nr", "r")} | {("drive", "run")}
    report = index["runs"][0]["tables"]["report"][0]
    assert report["planner"] == "rule" and report["episodes"] == 6
    assert {row["type"] for row in index["runs"][0]["tables"]["types"]} == set(SCENARIOS.values())


def test_a_collision_fails_the_collision_check_and_a_clean_drive_fails_none(site):
    _, index = site
    by = {(e["run"], e["scenario"], e["mode"]): e for e in index["entries"]}
    assert by[("A", HIT, "nr")]["fails"] == ["collision", "ttc"]
    assert by[("A", HIT, "nr")]["score"] == 0.0
    assert by[("A", HIT, "nr")]["events"] == {"collision": 1}
    assert by[("A", CLEAN, "nr")]["fails"] == [] and by[("A", CLEAN, "nr")]["score"] == 100.0
    assert by[("A", HIT, "open")]["fails"] == []  # SUMO drove: open loop fails no closed-loop check
    counts = {(r["run"], r["mode"]): r for r in index["failures"]}
    assert counts[("A", "nr")]["collision"] == 1 and counts[("A", "r")]["collision"] == 1
    assert counts[("B", "nr")]["collision"] == 0 and counts[("drive", "run")]["collision"] == 0
    assert ("A", "open") not in counts


def test_a_slow_drive_loses_progress_score_but_fails_no_check(site):
    _, index = site
    slow = next(e for e in index["entries"] if (e["run"], e["scenario"], e["mode"]) == ("B", CLEAN, "r"))
    assert slow["fails"] == [] and 50.0 < slow["score"] < 100.0


def test_replay_keeps_poses_road_users_signals_plans_and_events(tmp_path):
    log = board_runs.rows(collide=True)
    data = json.loads(json.dumps(encode_episode(log)))
    ego = undelta(data["ego"], 3)
    assert [ego[3 * i + 1] / 100 for i in range(len(log))] == pytest.approx([r["ego"][1] for r in log], abs=0.005)
    assert [t / 100 for t in undelta(data["t"])] == pytest.approx([r["t"] for r in log])
    assert data["agents"]["id"] == ["car.0", "p.0"]
    assert [CATEGORIES[c] for c in data["agents"]["cat"]] == ["vehicle", "pedestrian"]
    (agent, first, *values), _ = data["tracks"]
    track = undelta(values, 4)
    assert (agent, first) == (0, 0) and len(track) == 4 * len(log)
    assert [track[4 * i + 1] / 100 for i in range(len(log))] == pytest.approx([r["agents"][0][3] for r in log],
                                                                              abs=0.005)
    assert data["signals"][0] == [0, 0] and data["signals"][25] == [0, 2]  # red, then green
    assert [r[0] for r in data["replans"]] == list(range(0, len(log), 5))
    step, poses, chain, meta = data["replans"][1]
    plan = undelta([*(round(100 * v) if k < 2 else round(1000 * v) for k, v in enumerate(log[step]["ego"])),
                    *poses], 3)[3:]
    assert [plan[3 * k + 1] / 100 for k in range(16)] == pytest.approx([p[1] for p in log[step]["plan"]], abs=0.005)
    assert data["texts"][chain] == log[step]["chain"]
    meta = dict(zip(data["meta_keys"], meta))
    assert meta == {**log[step]["plan_meta"], "llm_chain": meta["llm_chain"]}
    assert data["texts"][meta["llm_chain"]] == "1. Preliminary action: stop"
    assert data["events"] == [[30, "collision", "collision with car.0 (vehicle, active_front, at fault)",
                               {"other_id": "car.0", "category": "vehicle", "collision_type": "active_front",
                                "at_fault": True}]]


def test_a_road_user_out_of_view_for_a_step_starts_a_new_track():
    log = board_runs.rows()
    log[10]["agents"] = log[10]["agents"][1:]  # car.0 missing at step 10
    tracks = encode_episode(log)["tracks"]
    assert [(t[0], t[1], (len(t) - 2) // 4) for t in tracks] == [(0, 0, 10), (1, 0, 40), (0, 11, 29)]


def test_delta_and_expert_track():
    assert delta([5, 7, 4, 10], 2) == [5, 7, -1, 3]
    track = encode_track(board_runs.rows())
    assert len(track["t"]) == board_runs.STEPS and len(track["ego"]) == 3 * board_runs.STEPS


def test_map_is_the_network_simplified_within_its_bounds():
    data = encode_map(network_file("intersection"))
    xmin, ymin, xmax, ymax = data["bounds"]
    for layer in ("road", "sidewalk", "stripes", "edges", "dividers"):
        assert data[layer], layer
        for shape in data[layer]:
            xs, ys = shape[0::2], shape[1::2]
            assert xmin * 10 - 50 <= min(xs) and max(xs) <= xmax * 10 + 50
            assert ymin * 10 - 50 <= min(ys) and max(ys) <= ymax * 10 + 50


def test_one_unreadable_log_leaves_that_episode_without_replay_only(tmp_path):
    a = board_runs.eval_run(tmp_path / "A")
    from eval.jobs.runner import episode_dir
    (episode_dir(a, "rule", "nr", HIT) / "log.jsonl").write_text("{not json\n")
    summary = build_site([a], tmp_path / "site")
    index = read_data(tmp_path / "site" / "data" / "index.js")
    broken = [e for e in index["entries"] if "problem" in e]
    assert summary.replays == 5 and len(broken) == 1
    assert "malformed JSON" in broken[0]["problem"] and not broken[0]["replay"]


def test_board_command_builds_and_rebuilds_a_site(tmp_path, capsys):
    a = board_runs.eval_run(tmp_path / "A")
    assert cli_main(["board", str(a), "--out", str(tmp_path / "site"), "--quiet"]) == 0
    assert "6 episodes (6 replays)" in capsys.readouterr().out
    assert cli_main(["board", str(a), "--out", str(tmp_path / "site"), "--quiet"]) == 0  # an earlier board: replaced
    assert len(list((tmp_path / "site" / "data" / "episodes").iterdir())) == 6


@pytest.mark.parametrize("case", ["not a run", "out is another folder", "out is a file", "bad port"])
def test_board_command_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case):
    a = board_runs.eval_run(tmp_path / "A")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    (tmp_path / "file").write_text("")
    argv = {"not a run": [str(tmp_path / "other"), "--out", str(tmp_path / "site")],
            "out is another folder": [str(a), "--out", str(tmp_path / "other")],
            "out is a file": [str(a), "--out", str(tmp_path / "file")],
            "bad port": [str(a), "--out", str(tmp_path / "site"), "--serve", "--port", "70000"]}[case]
    assert _exit_code(["board", *argv, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err and "Traceback" not in err
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def _exit_code(argv):
    try:
        return cli_main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return exc.code


@pytest.fixture
def server(tmp_path):
    summary = build_site([board_runs.eval_run(tmp_path / "A")], tmp_path / "site")
    (tmp_path / "secret.txt").write_text("outside")
    (summary.path / "data" / "link.txt").symlink_to(tmp_path / "secret.txt")
    srv = make_server(summary.path, 0)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def _get(srv, path):
    conn = http.client.HTTPConnection(*srv.server_address[:2], timeout=10)
    conn.request("GET", path)
    response = conn.getresponse()
    body = response.read()
    conn.close()
    return response.status, body


def test_server_listens_on_loopback_and_serves_the_site(server):
    assert server.server_address[0] == "127.0.0.1"
    status, body = _get(server, "/")
    assert status == 200 and b"Evaluation board" in body
    assert _get(server, "/data/index.js")[0] == 200
    assert _get(server, "/scenario.html?id=x")[0] == 200


@pytest.mark.parametrize("path", ["/data/", "/data/episodes/", "/assets", "/../secret.txt", "/../../etc/passwd",
                                  "/%2e%2e/secret.txt", "/data/..%2f..%2fsecret.txt", "/data/link.txt",
                                  "//etc/passwd", "/missing.html"])
def test_server_lists_no_folder_and_serves_nothing_outside_the_site(server, path):
    status, body = _get(server, path)
    assert status in (301, 404)
    assert b"outside" not in body and b"root:" not in body and b"Directory listing" not in body
    if status == 301:  # a folder without its slash is redirected to it, and that is not listed either
        assert _get(server, path + "/")[0] == 404


def test_a_drive_run_is_scored_against_an_expert_log_beside_it(tmp_path):
    drive = board_runs.drive_run(tmp_path / "drive")
    alone = read_data_of(build_site([drive], tmp_path / "site1"))
    assert alone["entries"][0]["score"] is None and alone["entries"][0]["fails"] == []
    expert = board_runs.drive_run(tmp_path / "expert")
    (expert / "metrics.json").write_text(json.dumps({**json.loads((expert / "metrics.json").read_text()),
                                                     "planner": "expert"}))
    paired = read_data_of(build_site([drive], tmp_path / "site2"))
    assert paired["entries"][0]["score"] == 100.0
    episode = site_data(tmp_path / "site2" / "data" / "episodes" / f"{paired['entries'][0]['id']}.js")[2]
    assert episode["expert"] is not None
    assert (tmp_path / "site2" / "data" / "experts" / f"{episode['expert']}.js").is_file()


def read_data_of(summary):
    return read_data(summary.path / "data" / "index.js")


def test_two_worker_processes_build_the_same_board(tmp_path):
    runs = [board_runs.eval_run(tmp_path / "A", collide=(HIT,)), board_runs.drive_run(tmp_path / "drive")]
    one, two = build_site(runs, tmp_path / "one"), build_site(runs, tmp_path / "two", workers=2)
    assert read_data_of(one) == read_data_of(two) and one.bytes == two.bytes
    for path in (tmp_path / "one" / "data").rglob("*.js"):
        assert path.read_text() == (tmp_path / "two" / path.relative_to(tmp_path / "one")).read_text()
