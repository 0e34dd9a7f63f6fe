"""One generated network per seed: the seed picks the layout kind (round-robin) and every draw; the folder
`g<seed>-<kind>/` holds the plain-XML sources, the `.net.xml`, the demand, bus stops, the `.sumocfg`, `routes.yaml`
(the ego routes) and `network.json` (what was drawn and what the network holds). The same seed gives the same bytes.

A draw that fails a check (a tool error, fewer than two ego routes, a trip that does not route) is drawn again from
the next attempt's random stream, so the result is still a function of the seed. Seeds from HELD_OUT_FIRST on are
held out for the `unseen` suite: they are written only into a held-out folder, which no dataset reads.
"""
from __future__ import annotations

import json
import os
import random
import shutil
from pathlib import Path

from agent.config_files import ConfigError
from eval.netgen import arterial, curves, grid, highway, junctions, random_net, roundabout, spider
from eval.netgen.demand import count_demand, draw_demand, write_demand
from eval.netgen.egoroutes import candidate_routes, pick_routes
from eval.netgen.plain import build_net
from eval.netgen.summary import network_stats
from eval.netgen.tools import ToolError, sumo_version
from eval.netgen.validate import folder_problems, smoke_problems

LAYOUTS = {m.KIND: m for m in (grid, spider, random_net, arterial, highway, roundabout, junctions, curves)}
KINDS = tuple(LAYOUTS)
GENERATOR_VERSION = 1
HELD_OUT_FIRST = 900_000  # seeds from here on belong to the unseen suite
MAX_ATTEMPTS = 6
NETWORK_FILE = "network.json"
FOLDER_FILE = "generator.json"
DEPARTS = (60.0, 90.0, 120.0)  # s: the ego enters once the background traffic is established
SUMOCFG = """<?xml version="1.0" encoding="UTF-8"?>
<configuration>
    <input>
        <net-file value="{name}.net.xml"/>
        <route-files value="{name}.rou.xml"/>{additional}
    </input>
    <time>
        <begin value="0"/>
        <end value="3600"/>
        <step-length value="0.1"/>
    </time>
</configuration>
"""


class GenerationError(RuntimeError):
    """No valid network for a seed within MAX_ATTEMPTS draws."""


class Rejected(ValueError):
    """A drawn network fails a check; the next attempt draws again."""


def is_held_out(seed: int) -> bool:
    return seed >= HELD_OUT_FIRST


def kind_of(seed: int) -> str:
    return KINDS[seed % len(KINDS)]


def network_name(seed: int) -> str:
    return f"g{seed:06d}-{kind_of(seed)}"


def provenance() -> dict:
    """What a generated network depends on besides its seed."""
    return {"generator_version": GENERATOR_VERSION, "sumo": sumo_version()}


def prepare_folder(out: Path, held_out: bool) -> None:
    """Create `out` as a folder of training networks or of held-out ones; one kind never goes into the other's."""
    manifest = out / FOLDER_FILE
    if manifest.is_file():
        was = json.loads(manifest.read_text()).get("held_out")
        if was != held_out:
            what = "held-out (unseen-suite)" if was else "training"
            raise ConfigError(f"{out}: holds {what} networks; write {'training' if was else 'held-out'} "
                              f"networks into another folder")
        return
    out.mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps({"held_out": held_out, **provenance()}, indent=2) + "\n")


def check_seeds(seeds: list[int], held_out: bool) -> None:
    """Training folders take no held-out seed and held-out folders only held-out ones (ConfigError naming one)."""
    wrong = [s for s in seeds if is_held_out(s) != held_out]
    if wrong:
        if held_out:
            raise ConfigError(f"seed {wrong[0]} is a training seed: held-out networks have seeds from "
                              f"{HELD_OUT_FIRST} on")
        raise ConfigError(f"seed {wrong[0]} is held out for the unseen suite (seeds from {HELD_OUT_FIRST} on): "
                          f"it is never written into a training folder")


def read_record(folder: Path) -> dict | None:
    path = folder / NETWORK_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _routes_yaml(kind: str, seed: int, routes, departs) -> str:
    lines = [f"description: Generated {kind} network, seed {seed} (sumo-drive networks).", "routes:"]
    for i, (r, depart) in enumerate(zip(routes, departs)):
        lines += [f"  r{i}:", f"    edges: [{', '.join(r.edges)}]", f"    depart: {depart}",
                  f"    description: {len(r.edges)} edges, {r.length:.0f} m, {r.turns} turn(s)."]
    return "\n".join(lines) + "\n"


def _attempt(seed: int, attempt: int, work: Path, name: str) -> dict:
    """Draw, build and check one network in `work`; its record, or Rejected / ToolError."""
    import sumolib

    kind = kind_of(seed)
    rng = random.Random(f"sumo-drive-networks:{seed}:{attempt}")
    plain = LAYOUTS[kind].generate(rng, work)
    net_file = build_net(plain, work, name)
    net = sumolib.net.readNet(str(net_file), withPrograms=True)
    routes = pick_routes(candidate_routes(net), rng)
    if len(routes) < 2:
        raise Rejected(f"{len(routes)} ego route(s) of 600 m")
    departs = [rng.choice(DEPARTS) for _ in routes]
    demand = draw_demand(net, rng, any(e.sidewalk for e in plain.edges.values()),
                         any(e.bike_lane for e in plain.edges.values()))
    additional = write_demand(work, name, net, demand, routes, rng)
    extra = "".join(f'\n        <additional-files value="{a}"/>' for a in additional)
    (work / f"{name}.sumocfg").write_text(SUMOCFG.format(name=name, additional=extra))
    (work / "routes.yaml").write_text(_routes_yaml(kind, seed, routes, departs))
    problems = folder_problems(work, net) or smoke_problems(work)
    if problems:
        raise Rejected("; ".join(problems[:3]))
    return {"name": name, "seed": seed, "kind": kind, "attempt": attempt, **provenance(),
            "layout": plain.params, "stats": network_stats(net, net_file),
            "demand": {"density": demand.density, "per_hour": demand.per_hour, "bus_stops": demand.bus_stops,
                       "routed": count_demand(work / f"{name}.rou.xml")},
            "ego_routes": [{"length_m": r.length, "edges": len(r.edges), "turns": r.turns} for r in routes]}


def generate(seed: int, out: Path, held_out: bool = False) -> dict:
    """Build the network of `seed` into out/<name>/ (kept when it is there from the same generator); its record.
    The folder appears complete or not at all."""
    check_seeds([seed], held_out)
    name = network_name(seed)
    final = out / name
    record = read_record(final)
    if record is not None and {k: record.get(k) for k in provenance()} == provenance():
        return record
    staging = out / f".tmp-{name}-{os.getpid()}"
    work = staging / name
    reasons = []
    for attempt in range(MAX_ATTEMPTS):
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        try:
            record = _attempt(seed, attempt, work, name)
            break
        except (Rejected, ToolError) as exc:
            reasons.append(str(exc))
    else:
        shutil.rmtree(staging, ignore_errors=True)
        raise GenerationError(f"seed {seed}: no valid {kind_of(seed)} network in {MAX_ATTEMPTS} draws "
                              f"(last: {reasons[-1]})")
    record["held_out"] = held_out
    record["rejected_draws"] = reasons
    (work / NETWORK_FILE).write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    shutil.rmtree(final, ignore_errors=True)
    os.replace(work, final)
    staging.rmdir()
    return record
