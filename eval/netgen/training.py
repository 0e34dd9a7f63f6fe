"""Generated networks as training data: a folder written by `sumo-drive networks` (or one network folder of it) as
Network entries, refusing anything held out for the unseen suite."""
from __future__ import annotations

import json
from pathlib import Path

from agent.config_files import ConfigError
from agent.networks import Network, load_bundled
from eval.netgen.generator import FOLDER_FILE, HELD_OUT_FIRST, NETWORK_FILE, is_held_out


def _check_record(folder: Path) -> dict:
    try:
        record = json.loads((folder / NETWORK_FILE).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{folder / NETWORK_FILE}: unreadable ({exc})") from None
    seed = record.get("seed")
    if record.get("held_out") or not isinstance(seed, int) or is_held_out(seed):
        raise ConfigError(f"{folder}: seed {seed} is held out for the unseen suite (seeds from {HELD_OUT_FIRST} "
                          f"on): never training data")
    return record


def training_networks(path: Path) -> list[Network]:
    """The networks of a generated folder (or of one generated network folder), sorted by name; a held-out folder
    or network is a ConfigError."""
    if (path / NETWORK_FILE).is_file():
        folders = [path]
    elif (path / FOLDER_FILE).is_file():
        manifest = json.loads((path / FOLDER_FILE).read_text())
        if manifest.get("held_out"):
            raise ConfigError(f"{path}: holds the unseen suite's held-out networks: never training data")
        folders = sorted(p.parent for p in path.glob(f"*/{NETWORK_FILE}"))
        if not folders:
            raise ConfigError(f"{path}: no generated networks in it yet (sumo-drive networks --out {path})")
    else:
        raise ConfigError(f"{path}: not a folder of generated networks (no {FOLDER_FILE} or {NETWORK_FILE}; "
                          f"make one with sumo-drive networks)")
    for folder in folders:
        _check_record(folder)
    return [load_bundled(folder) for folder in folders]
