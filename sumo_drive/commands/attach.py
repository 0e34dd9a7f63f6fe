"""`sumo-drive attach`: drive one vehicle inside a SUMO that another program runs, as one more TraCI client."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agent.networks import Network
from sumo_drive.commands.common import EXIT_FAILURE, count, planner_from_args
from sumo_drive.commands.run import add_drive_arguments, drive, report

DEFAULT_ORDER = 2  # after the program that runs the scenario, which usually steps first as client 1


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port '{text}' is not an integer") from None
    if not 0 < value < 65536:
        raise argparse.ArgumentTypeError(f"--port must be between 1 and 65535, got {text}")
    return value


def add_parser(sub) -> None:
    p = sub.add_parser("attach", help="drive one vehicle inside a SUMO that another program started with "
                                      "--remote-port PORT --num-clients K (over TraCI, in lockstep)")
    p.add_argument("--port", type=_port, required=True, help="SUMO's --remote-port")
    p.add_argument("--host", default="127.0.0.1", help="where SUMO runs")
    p.add_argument("--ego", required=True, metavar="VEHICLE_ID",
                   help="the vehicle to drive: taken over when it appears (at once if it is already driving), "
                        "its route becomes the ego's")
    p.add_argument("--order", type=count("--order"), default=DEFAULT_ORDER,
                   help="this client's place in the stepping order of SUMO's clients (TraCI setOrder)")
    add_drive_arguments(p)


def main(args) -> int:
    from agent.episode import EpisodeConfig
    from agent.sim import RemoteSumo

    planner = planner_from_args(args)
    remote = RemoteSumo(port=args.port, host=args.host, order=args.order)
    network = Network(f"{args.host}:{args.port}", Path(), "a SUMO that another program runs")
    config = EpisodeConfig(network=network, route=None, duration=args.duration, warmup=args.warmup,
                           replan_period=args.replan_period, ego_vehicle=args.ego, remote=remote)
    rows, interrupted = drive([config], planner, args)
    result = rows[0][0]
    if result.status == "error" and result.metrics.get("steps", 0) == 0:
        sys.stderr.write(f"sumo-drive: error: {result.reason}\n")  # nothing was driven: no table to show
        return EXIT_FAILURE
    return report(rows, interrupted, args)
