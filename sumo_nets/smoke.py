#!/usr/bin/env python3
"""Smoke-run bundled networks with libsumo: background collisions, max waiting, ego routes driven to the end.

    python sumo_nets/smoke.py all [--end 600]

Uses the collision options the project's adapter uses. Each routes.yaml route is inserted as a default
passenger car at its depart time; the run lasts at least --end seconds and until every ego has arrived
(at most 400 s after the last depart).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import yaml

NETS_DIR = Path(__file__).resolve().parent
OPTS = ["--collision.action", "warn", "--collision.check-junctions", "true", "--collision.mingap-factor", "0",
        "--time-to-teleport", "-1", "--seed", "42", "--no-step-log", "--no-warnings"]


def smoke(name: str, end: float) -> bool:
    import libsumo as ls
    import sumo

    os.environ.setdefault("SUMO_HOME", sumo.SUMO_HOME)
    folder = NETS_DIR / name
    routes = yaml.safe_load((folder / "routes.yaml").read_text(encoding="utf-8"))["routes"]
    ls.start(["sumo", "-c", str(folder / f"{name}.sumocfg"), *OPTS])
    pending, ego = dict(routes), {}
    collisions, maxwait, maxped, maxveh = set(), (0.0, ""), 0.0, 0
    stop_at = max(end, max(r["depart"] for r in routes.values()) + 400)
    while True:
        t = ls.simulation.getTime()
        for rn, r in list(pending.items()):
            if t >= r["depart"]:
                ls.route.add(f"R_{rn}", r["edges"])
                ls.vehicle.add(f"ego_{rn}", f"R_{rn}", departLane="best", departSpeed="max")
                ego[rn] = {}
                del pending[rn]
        ls.simulationStep()
        t = ls.simulation.getTime()
        ids = set(ls.vehicle.getIDList())
        maxveh = max(maxveh, len(ids))
        for v in ids:
            if not v.startswith("ego_") and ls.vehicle.getWaitingTime(v) > maxwait[0]:
                maxwait = (ls.vehicle.getWaitingTime(v), v)
        for p in ls.person.getIDList():
            maxped = max(maxped, ls.person.getWaitingTime(p))
        for c in ls.simulation.getCollisions():
            collisions.add((c.collider, c.victim, c.type))
        for rn, s in ego.items():
            if f"ego_{rn}" in ids:
                s.setdefault("in", t)
            elif "in" in s and "out" not in s:
                s["out"] = t
        done = not pending and all("out" in s for s in ego.values())
        if t >= stop_at or (t >= end and done):
            break
    ls.close()
    ok = done and not collisions
    print(f"{name}: t={t:.0f}s max vehicles {maxveh}, background collisions {len(collisions)}, "
          f"max vehicle waiting {maxwait[0]:.1f}s ({maxwait[1]}), max person waiting {maxped:.1f}s")
    for rn, s in ego.items():
        dur = f"{s['out'] - s['in']:.1f}s" if "out" in s else "DID NOT ARRIVE"
        print(f"  ego {rn}: {dur}")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", default=["all"])
    ap.add_argument("--end", type=float, default=600.0)
    args = ap.parse_args()
    names = sorted(p.parent.name for p in NETS_DIR.glob("*/routes.yaml")) if "all" in args.names else args.names
    # libsumo runs one simulation per process: one subprocess per network.
    if len(names) > 1:
        import subprocess
        rc = [subprocess.call([sys.executable, __file__, n, "--end", str(args.end)]) for n in names]
        return max(rc)
    return 0 if smoke(names[0], args.end) else 1


if __name__ == "__main__":
    sys.exit(main())
