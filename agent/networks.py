"""The catalogue of networks: bundled ones under sumo_nets/ and a user's own .sumocfg."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from xml.etree import ElementTree

from agent.config_files import ConfigError, load_yaml
from agent.sumocfg import check_xml, config_entries, config_files, net_file_of, open_xml, read_config

REPO_ROOT = Path(__file__).resolve().parent.parent
AUTO_ROUTE = "auto"


def nets_dir() -> Path:
    """Where bundled networks live (SUMO_DRIVE_NETS overrides the repository's sumo_nets/)."""
    return Path(os.environ.get("SUMO_DRIVE_NETS", REPO_ROOT / "sumo_nets"))


@dataclass(frozen=True)
class EgoRoute:
    """A named route the ego drives: edges in order, and when it enters the simulation."""

    name: str
    edges: tuple[str, ...]
    depart: float
    description: str = ""


@dataclass(frozen=True)
class Network:
    """A SUMO scenario the agent can drive: its .sumocfg and named ego routes (none for a user's own scenario)."""

    name: str
    sumocfg: Path
    description: str = ""
    routes: dict[str, EgoRoute] = field(default_factory=dict)


def _parse_routes(path: Path) -> tuple[str, dict[str, EgoRoute]]:
    data = load_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("routes"), dict) or not data["routes"]:
        raise ConfigError(f"{path}: needs a non-empty 'routes:' mapping")
    routes = {}
    for name, spec in data["routes"].items():
        if not isinstance(spec, dict) or not isinstance(spec.get("edges"), list) or not spec["edges"]:
            raise ConfigError(f"{path}: route '{name}' needs a non-empty 'edges' list")
        try:
            depart = float(spec.get("depart", 0.0))
        except (TypeError, ValueError):
            raise ConfigError(f"{path}: route '{name}' has a non-numeric depart '{spec.get('depart')}'") from None
        if depart < 0:
            raise ConfigError(f"{path}: route '{name}' has a negative depart {depart}")
        routes[str(name)] = EgoRoute(str(name), tuple(str(e) for e in spec["edges"]), depart,
                                     str(spec.get("description", "")))
    return str(data.get("description", "")), routes


def load_bundled(folder: Path) -> Network:
    """A bundled network folder: <name>.sumocfg plus routes.yaml."""
    cfg = folder / f"{folder.name}.sumocfg"
    if not cfg.is_file():
        raise ConfigError(f"{cfg}: file not found")
    description, routes = _parse_routes(folder / "routes.yaml")
    return Network(folder.name, cfg, description, routes)


def bundled_networks() -> dict[str, Network]:
    """All bundled networks by name, sorted."""
    root = nets_dir()
    folders = sorted(p for p in root.iterdir() if (p / "routes.yaml").is_file()) if root.is_dir() else []
    return {p.name: load_bundled(p) for p in folders}


def check_sumocfg(path: Path) -> None:
    """A .sumocfg must be well-formed XML whose net-file is a SUMO network and whose route and additional files
    exist and are well-formed (plain or gzipped): SUMO's own message would be a wall of text, or a crash."""
    root = read_config(path)
    nets = config_entries(path, "net-file", root)
    if not nets:
        raise ConfigError(f"{path}: no <input><net-file value=...> given")
    for name, net_path in nets:
        if not net_path.is_file():
            raise ConfigError(f"{path}: net-file '{name}' not found")
        check_net_file(net_path)
    for option in ("route-files", "additional-files"):
        for name, file in config_entries(path, option, root):
            if not file.is_file():
                raise ConfigError(f"{path}: {option[:-1]} '{name}' not found")
            check_xml(file)


def check_net_file(path: Path) -> None:
    """A SUMO network must be well-formed XML (plain or gzipped) with a <net> root and lanes: libsumo crashes the
    process otherwise."""
    lanes = 0
    try:
        with open_xml(path) as f:
            events = ElementTree.iterparse(f, events=("start",))
            _, root = next(events)
            if root.tag != "net":
                raise ConfigError(f"{path}: not a SUMO network (root element <{root.tag}>, expected <net>)")
            for _, element in events:
                lanes += element.tag == "lane"
                element.clear()
    except ElementTree.ParseError as exc:
        raise ConfigError(f"{path}:{exc.position[0]}: malformed XML") from None
    except StopIteration:
        raise ConfigError(f"{path}: empty file") from None
    except (OSError, EOFError) as exc:  # a truncated or corrupt gzip stream
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    if lanes == 0:
        raise ConfigError(f"{path}: the network has no lanes")


def resolve_network(spec: str) -> Network:
    """A bundled network by name, or a path to any .sumocfg (routes picked with --route auto)."""
    if spec.endswith(".sumocfg") or os.sep in spec:
        path = Path(spec)
        if not path.is_file():
            raise ConfigError(f"{spec}: file not found")
        if path.suffix != ".sumocfg":
            raise ConfigError(f"{spec}: expected a .sumocfg file")
        check_sumocfg(path)
        routes_yaml = path.parent / "routes.yaml"
        if routes_yaml.is_file():
            description, routes = _parse_routes(routes_yaml)
            return Network(path.stem, path, description, routes)
        return Network(path.stem, path, f"user scenario {path}")
    nets = bundled_networks()
    if spec not in nets:
        raise ConfigError(f"unknown network '{spec}' (bundled: {', '.join(nets) or 'none'}; or give a .sumocfg path)")
    return nets[spec]


def resolve_route(network: Network, name: str | None) -> EgoRoute | None:
    """The named route; None means 'auto' (chosen from the scenario's demand once the simulation runs)."""
    if name in (None, ""):
        return next(iter(network.routes.values())) if network.routes else None
    if name == AUTO_ROUTE:
        return None
    if name not in network.routes:
        known = ", ".join(network.routes) or "none; use --route auto"
        raise ConfigError(f"unknown route '{name}' for network '{network.name}' (routes: {known})")
    return network.routes[name]


def net_edge_ids(net_file: Path) -> frozenset[str]:
    """The ids of a network's normal edges (no internal junction edges); read once per file version."""
    return _edge_ids(net_file.resolve(), net_file.stat().st_mtime_ns)


@lru_cache(maxsize=8)
def _edge_ids(net_file: Path, _mtime_ns: int) -> frozenset[str]:
    ids = set()
    with open_xml(net_file) as f:
        for _, element in ElementTree.iterparse(f, events=("end",)):
            if element.tag == "edge" and element.get("function") != "internal":
                ids.add(element.get("id"))
            element.clear()
    return frozenset(ids)


def check_route_edges(network: Network, route: EgoRoute) -> None:
    """Every edge of a named route exists in the network (SUMO would only say so once it runs)."""
    edges = net_edge_ids(net_file_of(network.sumocfg))
    for edge in route.edges:
        if edge not in edges:
            raise ConfigError(f"{network.sumocfg.parent / 'routes.yaml'}: route '{route.name}' names edge '{edge}', "
                              f"which the network does not have")


def demand_depart(network: Network, vehicle_id: str) -> float:
    """When a vehicle of the scenario's own demand departs (a `flow` makes FLOW.0, FLOW.1, ... from its begin);
    ConfigError when no route file has it. A depart that is not a time (e.g. 'triggered') counts as 0."""
    flow_id, _, number = vehicle_id.rpartition(".")
    for route_file in config_files(network.sumocfg, "route-files"):
        with open_xml(route_file) as f:
            for _, element in ElementTree.iterparse(f, events=("end",)):
                if element.tag in ("vehicle", "trip") and element.get("id") == vehicle_id:
                    return _seconds(element.get("depart"))
                if element.tag == "flow" and element.get("id") == flow_id and number.isdigit():
                    return _seconds(element.get("begin"))
                element.clear()
    raise ConfigError(f"vehicle '{vehicle_id}' is not in the demand of {network.sumocfg} "
                      f"(its route files name no such vehicle, trip or flow)")


def _seconds(value: str | None) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return 0.0
