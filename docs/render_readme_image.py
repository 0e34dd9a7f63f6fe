"""Regenerate docs/img/render_intersection.png, the README's rendered frame: the rule planner drives the bundled
intersection (route north_straight, seed 0) and the frame is the instant, while it waits at a red light, with the
most pedestrians crossing in front of it.

    python docs/render_readme_image.py        (or: make readme-image)
"""
from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

OUT = REPO / "docs" / "img" / "render_intersection.png"
DRIVE = ["run", "--net", "intersection", "--route", "north_straight", "--seed", "0", "--planner", "rule",
         "--duration", "40", "--quiet"]
AHEAD = 15.0  # m in front of the ego, and
ASIDE = 8.0  # m to either side of its axis, in which a pedestrian counts as crossing in front of it


def pedestrians_ahead(row: dict) -> int:
    x, y, yaw = row["ego"]
    count = 0
    for _id, category, ax, ay, *_ in row["agents"]:
        forward = (ax - x) * math.cos(yaw) + (ay - y) * math.sin(yaw)
        left = -(ax - x) * math.sin(yaw) + (ay - y) * math.cos(yaw)
        count += category == "pedestrian" and 0.0 < forward < AHEAD and abs(left) < ASIDE
    return count


def pick_frame(rows: list[dict]) -> int:
    """The row, among those where the ego stands at a red signal, with the most pedestrians ahead (the first)."""
    from eval.rendering.frames import FrameRenderer
    waiting = [i for i, r in enumerate(rows)
               if r["v"] < 0.1 and (FrameRenderer._signal_ahead(r) or ("", 0.0))[0] == "red"]
    if not waiting:
        raise SystemExit("the drive never waited at a red light; nothing to draw")
    return max(waiting, key=lambda i: (pedestrians_ahead(rows[i]), -i))


def main() -> int:
    import imageio.v3 as iio

    from eval.jobs.run_log import load_run
    from eval.rendering.frames import FrameRenderer
    from eval.rendering.net_geometry import load_net_geometry
    from sumo_drive.cli import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        if cli([*DRIVE, "--out", tmp]) != 0:
            return 1
        run = load_run(Path(tmp))
    i = pick_frame(run.rows)
    iio.imwrite(OUT, FrameRenderer(load_net_geometry(run.net_file), run.title).draw(run.rows, i))
    print(f"wrote {OUT.relative_to(REPO)} (t={run.rows[i]['t']:g} s, {pedestrians_ahead(run.rows[i])} pedestrians "
          "ahead)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
