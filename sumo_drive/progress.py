"""What `run` and `attach` show while an episode drives: a progress bar on a terminal (sim time under the planner,
the planner's latency, the events so far), nothing when stderr is not a terminal."""
from __future__ import annotations

import statistics
import sys
from contextlib import AbstractContextManager

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn


class _EpisodeBar:
    """An episode observer that moves one task of the bar."""

    def __init__(self, progress: Progress, title: str, duration: float, latencies: list[float]):
        self._progress, self._latencies = progress, latencies
        self._task = progress.add_task(title, total=duration, plan="-", events=0)
        self._start: float | None = None
        self._events = 0

    def on_plan(self, scene, plan, origin) -> None:
        pass

    def on_step(self, frame, events) -> None:
        if self._start is None:
            self._start = frame.time - frame.dt
        self._events += len(events)
        plan = f"{1000 * statistics.median(self._latencies):.0f} ms" if self._latencies else "-"
        self._progress.update(self._task, completed=frame.time - self._start, plan=plan, events=self._events)


class DriveProgress(AbstractContextManager):
    """A progress bar for the episodes of one command (off when `enabled` is False or stderr is not a terminal)."""

    def __init__(self, enabled: bool = True):
        self._progress = None
        if enabled and sys.stderr.isatty():
            self._progress = Progress(
                TextColumn("{task.description}"), BarColumn(bar_width=None),
                TextColumn("{task.completed:.1f}/{task.total:.0f} s"), TextColumn("plan {task.fields[plan]}"),
                TextColumn("{task.fields[events]} events"), TimeElapsedColumn(),
                console=Console(stderr=True), transient=True)

    def __enter__(self) -> "DriveProgress":
        if self._progress is not None:
            self._progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()

    def track(self, episode, title: str) -> None:
        """Show `episode` (an agent.episode.Episode about to run) as a task of the bar."""
        if self._progress is not None:
            bar = _EpisodeBar(self._progress, title, episode.config.duration, episode.latencies)
            episode.observers = (*episode.observers, bar)
