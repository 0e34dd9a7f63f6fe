"""The real SUMO scenarios shared beside the repository (`../shared/scenarios/`), copied before a run writes."""
from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = Path(os.environ.get("SUMO_DRIVE_SCENARIOS", REPO.parent / "shared" / "scenarios"))


def copy_scenario(name: str, dest: Path) -> Path:
    """A writable copy of the shared scenario `name` in dest/name (skips the test when the collection is absent)."""
    source = SCENARIOS / name
    if not source.is_dir():
        pytest.skip(f"the shared scenario collection is not at {SCENARIOS} (set SUMO_DRIVE_SCENARIOS)")
    target = dest / name
    shutil.copytree(source, target)
    for path in (target, *target.rglob("*")):
        path.chmod(path.stat().st_mode | stat.S_IWUSR)
    return target
