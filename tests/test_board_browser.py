"""The board in a real browser (headless Chromium over the DevTools protocol): every page loads without console
errors, from disk and from the server; the scenario table sorts and filters; the replay advances frames and draws
the ego; the comparison shows both runs, the largest regression first."""
import os
import re
import threading

import imageio.v3 as iio
import numpy as np
import pytest

from eval.board.serve import make_server
from eval.board.site import build_site
from tests import board_runs
from tests.browser import Browser, chromium

HIT = "intersection/north_straight/s0/t100.0"
CLEAN = "intersection/north_straight/s1/t100.0"
EGO_RGB = (0x1C, 0x7E, 0xD6)
EGO_PIXELS = """(() => {{ const c = document.getElementById({canvas!r});
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;
  for (let i = 0; i < d.length; i += 4)
    if (Math.abs(d[i] - 28) < 6 && Math.abs(d[i + 1] - 126) < 6 && Math.abs(d[i + 2] - 214) < 6) n++;
  return n; }})()"""


@pytest.fixture(scope="module")
def browser():
    executable = chromium()
    if executable is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    b = Browser(executable)
    yield b
    b.close()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    root = tmp_path_factory.mktemp("board")
    a = board_runs.eval_run(root / "A", collide=(HIT,))
    b = board_runs.eval_run(root / "B", slow=(CLEAN,))
    return build_site([a, b, board_runs.drive_run(root / "drive")], root / "site").path


def open_page(browser, site, page):
    browser.goto(f"file://{site}/{page}")
    return browser


def entry_id(browser, run, scenario, mode):
    return browser.evaluate(f"Board.index().entries.find(e => e.run === {run!r} && e.scenario === {scenario!r} "
                            f"&& e.mode === {mode!r}).id")


def assert_clean(browser, page):
    """No console errors, and no value the page failed to format."""
    assert browser.errors() == [], page
    text = browser.evaluate("document.body.innerText")
    assert not re.search(r"\b(null|undefined|NaN)\b", text), page


def test_every_page_loads_without_console_errors(browser, site):
    for page, ready in [("index.html", "document.querySelectorAll('#failure-counts tbody tr').length"),
                        ("scenarios.html", "document.querySelectorAll('#table tbody tr').length"),
                        ("compare.html", "document.querySelectorAll('#table tbody tr').length")]:
        open_page(browser, site, page)
        assert browser.wait_for(ready), page
        assert_clean(browser, page)
    open_page(browser, site, "index.html")
    for mode in ("open", "nr"):
        open_page(browser, site, f"scenario.html?id={entry_id(browser, 'A', HIT, mode)}")
        assert browser.wait_for("window.boardPlayer !== undefined")
        assert_clean(browser, mode)
    drive = browser.evaluate("Board.index().entries.find(e => e.run === 'drive').id")
    open_page(browser, site, f"scenario.html?id={drive}")
    assert browser.wait_for("window.boardPlayer !== undefined")
    assert_clean(browser, "drive")


def test_pages_load_from_the_server_too(browser, site):
    server = make_server(site, 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        host, port = server.server_address[:2]
        browser.goto(f"http://{host}:{port}/scenarios.html")
        assert browser.wait_for("document.querySelectorAll('#table tbody tr').length") == 13
        assert browser.errors() == []
    finally:
        browser.goto("about:blank")  # no request of the page (its icon) still open when the server stops
        server.shutdown()
        server.server_close()


def test_a_missing_episode_is_said_on_the_page(browser, site):
    open_page(browser, site, "scenario.html?id=nope")
    assert "No episode 'nope'" in browser.wait_for("document.querySelector('.problem')?.textContent")
    assert browser.errors() == []


def _scores(browser):
    return browser.evaluate("[...document.querySelectorAll('#table tbody tr:not([hidden])')]"
                            ".map(tr => tr.children[7].textContent)")


def test_scenario_table_sorts_by_a_clicked_column(browser, site):
    open_page(browser, site, "scenarios.html")
    browser.wait_for("document.querySelectorAll('#table tbody tr').length")
    numbers = lambda cells: [float(c) for c in cells if c != "–"]  # noqa: E731
    ascending = numbers(_scores(browser))
    assert ascending == sorted(ascending) and ascending[0] < ascending[-1]
    browser.evaluate("document.querySelector('th[data-key=score]').click()")
    descending = numbers(_scores(browser))
    assert descending == sorted(ascending, reverse=True)
    browser.evaluate("document.querySelector('th[data-key=scenario]').click()")
    names = browser.evaluate("[...document.querySelectorAll('#table tbody tr')].map(tr => tr.children[1].textContent)")
    assert names == sorted(names)
    assert browser.evaluate("document.querySelector('th[data-key=scenario]').className") == "sortable asc"


def test_scenario_table_filters_and_overview_counts_link_to_the_failing_scenarios(browser, site):
    open_page(browser, site, "index.html")
    href = browser.wait_for("[...document.querySelectorAll('#failure-counts td.count.fail a')]"
                            ".map(a => a.getAttribute('href'))")
    collision = [h for h in href if "fail=collision" in h]
    assert len(collision) == 2  # run A, modes nr and r
    open_page(browser, site, collision[0])
    browser.wait_for("document.querySelectorAll('#table tbody tr').length")
    shown = browser.evaluate("[...document.querySelectorAll('#table tbody tr:not([hidden])')]"
                             ".map(tr => [tr.children[1].textContent, tr.children[4].textContent])")
    assert shown == [[HIT, "A"]]
    assert browser.evaluate("document.getElementById('count').textContent") == "1 of 13 episodes"
    browser.evaluate("const s = document.getElementById('f-fail'); s.value = ''; "
                     "s.dispatchEvent(new Event('input', {bubbles: true}))")
    assert browser.evaluate("document.getElementById('count').textContent") == "2 of 13 episodes"  # A, nr only
    thumbs = browser.wait_for("document.querySelectorAll('canvas.thumb[data-drawn]').length")
    assert thumbs >= 1


def test_replay_advances_frames_and_shows_the_chain_in_force(browser, site, tmp_path):
    open_page(browser, site, "index.html")
    open_page(browser, site, f"scenario.html?id={entry_id(browser, 'A', HIT, 'nr')}")
    browser.wait_for("window.boardPlayer !== undefined")
    assert browser.evaluate("window.boardPlayer.replays[0].frame") == 0
    assert browser.evaluate("document.getElementById('chain').textContent").endswith("(step 0)")
    assert browser.evaluate(EGO_PIXELS.format(canvas="replay")) > 100
    first = browser.screenshot(tmp_path / "first.png")
    browser.evaluate("document.getElementById('rate').value = '8';"
                     "document.getElementById('rate').dispatchEvent(new Event('change'));"
                     "document.getElementById('play').click()")
    assert browser.wait_for("window.boardPlayer.replays[0].frame >= 20", timeout=10)
    browser.evaluate("document.getElementById('play').click()")  # pause
    frame = browser.evaluate("window.boardPlayer.replays[0].frame")
    assert not browser.evaluate("window.boardPlayer.playing")
    chain = browser.evaluate("document.getElementById('chain').textContent")
    assert chain.endswith(f"(step {frame - frame % 5})")
    later = browser.screenshot(tmp_path / "later.png")
    assert not np.array_equal(iio.imread(first), iio.imread(later))
    browser.evaluate("window.boardPlayer.seek(3.05)")  # the collision at step 30
    assert browser.evaluate("document.querySelector('#events li.alert.past')?.textContent").endswith(
        "collision with car.0 (vehicle, active_front, at fault)")
    assert browser.evaluate("document.querySelector('#meta').textContent").startswith("model plan driven")
    assert browser.errors() == []


def test_compare_shows_both_runs_largest_regression_first(browser, site):
    open_page(browser, site, "compare.html?a=A%20%C2%B7%20rule&b=B%20%C2%B7%20rule")
    browser.wait_for("document.querySelectorAll('#table tbody tr').length")
    rows = browser.evaluate("[...document.querySelectorAll('#table tbody tr')]"
                            ".map(tr => [tr.children[0].textContent, tr.children[2].textContent,"
                            " tr.children[5].textContent])")
    deltas = [float(r[2]) if r[2] != "–" else None for r in rows]
    assert rows[0][0] == CLEAN and deltas[0] < 0  # B drove slower there
    assert rows[-1][0] == HIT and deltas[-1] == 100.0  # A collided there, B did not
    assert [d for d in deltas if d is not None] == sorted(d for d in deltas if d is not None)
    link = browser.evaluate("document.querySelector('#table tbody tr td:last-child a').getAttribute('href')")
    open_page(browser, site, link)
    browser.wait_for("window.boardPlayer !== undefined")
    heads = browser.evaluate("[...document.querySelectorAll('#detail h3')].map(h => h.textContent)")
    assert heads[0].startswith("A: A · rule") and heads[1].startswith("B: B · rule")
    assert browser.evaluate(EGO_PIXELS.format(canvas="replay-A")) > 100
    assert browser.evaluate(EGO_PIXELS.format(canvas="replay-B")) > 100
    browser.evaluate("window.boardPlayer.seek(3.0)")
    frames = browser.evaluate("window.boardPlayer.replays.map(r => r.frame)")
    assert frames == [30, 30]  # played in step
    assert browser.errors() == []
