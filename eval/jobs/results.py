"""The append-only results file of a batch: one JSON line per finished job, fsynced as soon as it is written."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

RESULTS_FILE = "results.jsonl"


def read_results(path: Path) -> list[dict[str, Any]]:
    """Every complete record (a torn last line from a killed writer is ignored)."""
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


class ResultsLog:
    """Appends records to results.jsonl, one write + fsync each; a torn tail from a killed run is cut first."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        size = os.fstat(self._fd).st_size
        if size:
            data = path.read_bytes()
            keep = data.rfind(b"\n") + 1
            if keep != size:
                os.ftruncate(self._fd, keep)

    def done(self) -> dict[str, dict[str, Any]]:
        """Records by job key (the first record of a key wins)."""
        out: dict[str, dict[str, Any]] = {}
        for rec in read_results(self.path):
            out.setdefault(rec["key"], rec)
        return out

    def append(self, record: dict[str, Any]) -> None:
        os.write(self._fd, (json.dumps(record, sort_keys=True) + "\n").encode())
        os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)
