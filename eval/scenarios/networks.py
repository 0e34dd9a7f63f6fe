"""The networks a suite names: a bundled name or a .sumocfg path (agent.networks); `generated:SEED#DIGEST`, a
generated network rebuilt from its seed into a cache folder and checked against the digest the suite was frozen
with; `real:NAME`, a real scenario of the shared scenarios folder, copied into a temporary folder per process
(SUMO writes its logs beside the config, and the shared folder stays untouched)."""
from __future__ import annotations

import atexit
import fcntl
import hashlib
import os
import shutil
import stat
import tempfile
from dataclasses import replace
from pathlib import Path

from agent.config_files import ConfigError
from agent.networks import REPO_ROOT, Network, load_bundled, resolve_network

GENERATED = "generated:"
REAL = "real:"
DIGEST_CHARS = 12
_COPIES: dict[str, Path] = {}  # real scenario name -> its copy in this process


def cache_dir() -> Path:
    """Where generated suite networks are rebuilt (SUMO_DRIVE_CACHE overrides ~/.cache/sumo-drive)."""
    return Path(os.environ.get("SUMO_DRIVE_CACHE", Path.home() / ".cache" / "sumo-drive")) / "networks"


def scenarios_dir() -> Path:
    """The real scenarios (SUMO_DRIVE_SCENARIOS overrides ../shared/scenarios beside the repository)."""
    return Path(os.environ.get("SUMO_DRIVE_SCENARIOS", REPO_ROOT.parent / "shared" / "scenarios"))


def network_digest(folder: Path) -> str:
    """A digest of a generated network's files (its record network.json left out)."""
    from eval.netgen.generator import NETWORK_FILE

    h = hashlib.sha256()
    for path in sorted(p for p in folder.iterdir() if p.is_file() and p.name != NETWORK_FILE):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:DIGEST_CHARS]


def generated_spec(seed: int, folder: Path) -> str:
    return f"{GENERATED}{seed}#{network_digest(folder)}"


def generated_cache(held_out: bool) -> Path:
    """The cache folder of generated suite networks for this generator and SUMO version."""
    from eval.netgen.generator import provenance

    p = provenance()
    return cache_dir() / f"sumo{p['sumo']}-v{p['generator_version']}" / ("held-out" if held_out else "training")


def generated_folder(spec: str) -> Path:
    """The folder of `generated:SEED#DIGEST`, built into the cache when missing (one process at a time)."""
    from eval.netgen.generator import generate, is_held_out, network_name, prepare_folder

    seed_text, _, digest = spec.removeprefix(GENERATED).partition("#")
    if not seed_text.isdigit():
        raise ConfigError(f"network '{spec}': expected generated:SEED#DIGEST")
    seed, held_out = int(seed_text), is_held_out(int(seed_text))
    out = generated_cache(held_out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        prepare_folder(out, held_out)
        generate(seed, out, held_out)
    folder = out / network_name(seed)
    if digest and network_digest(folder) != digest:
        raise ConfigError(f"network '{spec}': rebuilt from its seed it has digest {network_digest(folder)}, not "
                          f"{digest} (the generator or SUMO changed since the suite was frozen: rebuild the suite)")
    return folder


def real_sumocfg(name: str) -> Path:
    """The .sumocfg of real scenario `name` in this process's writable copy of it."""
    if name in _COPIES:
        return _COPIES[name]
    source = scenarios_dir() / name
    configs = sorted(source.glob("*.sumocfg")) if source.is_dir() else []
    if len(configs) != 1:
        raise ConfigError(f"real scenario '{name}': expected one .sumocfg in {source} "
                          f"({'found ' + str(len(configs)) if source.is_dir() else 'no such folder'})")
    tmp = Path(tempfile.mkdtemp(prefix=f"sumo-drive-{name}-"))
    atexit.register(shutil.rmtree, tmp, True)
    copy = tmp / name
    shutil.copytree(source, copy)
    for path in [copy, *copy.iterdir()]:  # the shared folder is read-only; SUMO writes its log beside the config
        path.chmod(path.stat().st_mode | stat.S_IWUSR)
    _COPIES[name] = copy / configs[0].name
    return _COPIES[name]


def resolve_scenario_network(spec: str) -> Network:
    """The Network a suite's `network` field names; generated and real ones keep the spec as their name, so logs
    name them the same way."""
    if spec.startswith(GENERATED):
        return replace(load_bundled(generated_folder(spec)), name=spec)
    if spec.startswith(REAL):
        return replace(resolve_network(str(real_sumocfg(spec.removeprefix(REAL)))), name=spec)
    return resolve_network(spec)
