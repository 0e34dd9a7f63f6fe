"""Episode animations: every `every`-th step of a log drawn by eval/rendering/frames.py into a GIF (Pillow) or MP4
(ffmpeg).

`render_episode(run, path)` animates a finished episode; `LiveRender(path, net_file, title)` is an episode observer
(agent/episode.py) that draws while the episode drives and writes the file on `close()`. MP4 needs the optional
`imageio-ffmpeg` package (`pip install 'sumo-drive[video]'`); `check_output` says so before any work starts.
"""
from __future__ import annotations

import importlib.util
import json
import time
from pathlib import Path
from typing import Any

import imageio.v2 as imageio_v2
import imageio.v3 as iio

from agent.config_files import ConfigError
from agent.episode_log import JsonlEpisodeLog
from agent.sim import STEP_LENGTH
from eval.jobs.run_log import EpisodeRun
from eval.rendering.frames import FrameRenderer
from eval.rendering.net_geometry import load_net_geometry

FRAME_FORMATS = (".png",)
ANIMATION_FORMATS = (".gif", ".mp4")
DEFAULT_EVERY = 2  # steps per animation frame: 5 frames per simulated second, played in real time
ANIMATION_DPI = 80.0  # 1024 x 576 pixels


def check_output(path: Path) -> None:
    """Raise ConfigError unless `path` has a format this module writes (and its encoder is installed)."""
    suffix = path.suffix.lower()
    if suffix not in FRAME_FORMATS + ANIMATION_FORMATS:
        raise ConfigError(f"{path}: unknown output format '{suffix or '(none)'}' "
                          f"(use {', '.join(FRAME_FORMATS + ANIMATION_FORMATS)})")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ConfigError(f"{path}: writing .mp4 needs imageio-ffmpeg (pip install 'sumo-drive[video]'), "
                          "or write a .gif")
    if not path.parent.is_dir():
        raise ConfigError(f"{path.parent}: output directory not found")


class AnimationWriter:
    """Appends RGB frames to a .gif or .mp4 played at `fps`."""

    def __init__(self, path: Path, fps: float):
        self.path, self.frames = path, 0
        if path.suffix.lower() == ".gif":
            self._gif = iio.imopen(path, "w", plugin="pillow")
            self._duration = int(round(1000.0 / fps))
            self._mp4 = None
        else:
            self._gif = None
            self._mp4 = imageio_v2.get_writer(path, format="FFMPEG", fps=fps, codec="libx264", quality=7,
                                              macro_block_size=16)

    def append(self, frame) -> None:
        if self._gif is not None:
            self._gif.write(frame, duration=self._duration, loop=0, bits=8)
        else:
            self._mp4.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        (self._gif or self._mp4).close()


def render_episode(run: EpisodeRun, path: Path, every: int = DEFAULT_EVERY,
                   expert: list[dict[str, Any]] | None = None, progress=None) -> int:
    """Animate every `every`-th row of a finished episode into `path`; returns the number of frames written.
    `progress(done, total)` is called after each frame."""
    renderer = FrameRenderer(load_net_geometry(run.net_file), run.title, dpi=ANIMATION_DPI)
    indices = range(0, len(run.rows), every)
    writer = AnimationWriter(path, fps=1.0 / (STEP_LENGTH * every))
    try:
        for n, i in enumerate(indices, 1):
            writer.append(renderer.draw(run.rows, i, expert))
            if progress:
                progress(n, len(indices))
    finally:
        writer.close()
    return writer.frames


class _Rows:
    """A text sink for JsonlEpisodeLog that keeps the rows as dicts (so live frames are drawn from log rows)."""

    def __init__(self):
        self.rows: list[dict[str, Any]] = []

    def write(self, text: str) -> None:
        self.rows.append(json.loads(text))


class LiveRender:
    """An episode observer that draws every `every`-th step into an animation while the episode drives."""

    def __init__(self, path: Path, net_file: Path, title: str, every: int = DEFAULT_EVERY):
        self.path, self.every = path, every
        self._sink = _Rows()
        self._log = JsonlEpisodeLog(self._sink)
        self._renderer = FrameRenderer(load_net_geometry(net_file), title, dpi=ANIMATION_DPI)
        self._writer = AnimationWriter(path, fps=1.0 / (STEP_LENGTH * every))
        self.seconds = 0.0  # wall clock spent drawing and encoding

    def on_plan(self, scene, plan, origin) -> None:
        self._log.on_plan(scene, plan, origin)

    def on_step(self, frame, events) -> None:
        self._log.on_step(frame, events)
        rows = self._sink.rows
        if (len(rows) - 1) % self.every == 0:
            t0 = time.perf_counter()
            self._writer.append(self._renderer.draw(rows, len(rows) - 1))
            self.seconds += time.perf_counter() - t0

    @property
    def frames(self) -> int:
        return self._writer.frames

    def close(self) -> None:
        """Write the file (a GIF is encoded here); its cost counts in `seconds`."""
        t0 = time.perf_counter()
        self._writer.close()
        self.seconds += time.perf_counter() - t0
