"""`sumo-drive nets`: list bundled networks and their ego routes."""
from __future__ import annotations

from agent.networks import bundled_networks


def add_parser(sub) -> None:
    sub.add_parser("nets", help="list bundled networks and their ego routes")


def main(args) -> int:
    from rich.table import Table

    from sumo_drive.summary import output_console

    table = Table(title="bundled networks")
    for col in ("network", "route", "edges", "depart (s)", "description"):
        table.add_column(col)
    for name, net in bundled_networks().items():
        for i, (rname, route) in enumerate(net.routes.items()):
            table.add_row(name if i == 0 else "", rname, str(len(route.edges)), f"{route.depart:g}",
                          route.description or (net.description if i == 0 else ""))
    output_console().print(table)
    return 0
