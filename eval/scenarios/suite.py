"""Scenarios and suites: a scenario is (network, route, seed, start time) driven for 15 s at 10 Hz; a suite is a
frozen YAML list of them with a scenario type each (see eval/scenarios/suites/)."""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from agent.config_files import ConfigError, load_yaml

SUITES_DIR = Path(__file__).resolve().parent / "suites"
SCENARIO_DURATION = 15.0  # s of planner control, as in nuPlan
SCENARIO_FIELDS = ("type", "network", "route", "seed", "start")
HELD_OUT_SUITE = "sumo14-random"  # its seeds of the bundled networks are evaluation's only: no dataset drives them


@dataclass(frozen=True)
class Scenario:
    """SUMO drives the ego on `route` until sim time `start` (s); then the planner has SCENARIO_DURATION s.
    The reference is SUMO's own drive of the same network, route and seed."""

    type: str
    network: str  # a bundled network name or a .sumocfg path
    route: str
    seed: int
    start: float

    @property
    def id(self) -> str:
        return f"{self.network}/{self.route}/s{self.seed}/t{self.start:.1f}"

    @property
    def reference_id(self) -> str:
        return f"{self.network}/{self.route}/s{self.seed}"


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    scenarios: tuple[Scenario, ...]

    def types(self) -> list[str]:
        return sorted({s.type for s in self.scenarios})


def held_out_seeds() -> dict[str, set[int]]:
    """Per network, the seeds of HELD_OUT_SUITE's scenarios (empty if the suite file is missing)."""
    path = SUITES_DIR / f"{HELD_OUT_SUITE}.yaml"
    seeds: dict[str, set[int]] = {}
    if path.is_file():
        for sc in load_suite(path).scenarios:
            seeds.setdefault(sc.network, set()).add(sc.seed)
    return seeds


def first_per_type(suite: Suite, n: int) -> Suite:
    """The suite cut to its first n scenarios of each type (same name with '-Nper-type', same order)."""
    kept, seen = [], Counter()
    for sc in suite.scenarios:
        if seen[sc.type] < n:
            seen[sc.type] += 1
            kept.append(sc)
    return Suite(f"{suite.name}-{n}per-type", f"{suite.description} (first {n} of each type)", tuple(kept))


def of_types(suite: Suite, types: list[str]) -> Suite:
    """The suite cut to the scenarios of the given types (same order); an unknown type is a ConfigError."""
    unknown = sorted(set(types) - set(suite.types()))
    if unknown:
        raise ConfigError(f"suite '{suite.name}' has no scenario type '{unknown[0]}' "
                          f"(it has: {', '.join(sorted(suite.types()))})")
    kept = tuple(sc for sc in suite.scenarios if sc.type in types)
    return Suite(f"{suite.name}-{len(types)}types", f"{suite.description} (types {', '.join(types)})", kept)


def _line_of(node) -> str:
    return f":{node.start_mark.line + 1}" if node is not None else ""


def _scenario_nodes(path: Path):
    """The YAML nodes of the scenario entries, for line numbers in error messages (None when unparseable)."""
    try:
        root = yaml.compose(path.read_text(encoding="utf-8"))
        for key, value in root.value:
            if key.value == "scenarios" and isinstance(value, yaml.SequenceNode):
                return value.value
    except Exception:
        pass
    return None


def load_suite(spec: str | Path) -> Suite:
    """A suite by name (eval/scenarios/suites/NAME.yaml) or by path; one-line ConfigError naming the file and line."""
    path = Path(spec)
    if path.suffix not in (".yaml", ".yml"):
        if not (SUITES_DIR / f"{spec}.yaml").is_file():
            known = ", ".join(sorted(p.stem for p in SUITES_DIR.glob("*.yaml"))) or "none"
            raise ConfigError(f"unknown suite '{spec}' (bundled: {known}; or give a .yaml path)")
        path = SUITES_DIR / f"{spec}.yaml"
    data = load_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("scenarios"), list) or not data["scenarios"]:
        raise ConfigError(f"{path}: needs a non-empty 'scenarios:' list")
    nodes = _scenario_nodes(path) or []
    scenarios, seen = [], set()
    for i, entry in enumerate(data["scenarios"]):
        where = f"{path}{_line_of(nodes[i] if i < len(nodes) else None)}"
        if not isinstance(entry, dict) or any(k not in entry for k in SCENARIO_FIELDS):
            raise ConfigError(f"{where}: a scenario needs {', '.join(SCENARIO_FIELDS)}")
        try:
            seed, start = int(entry["seed"]), float(entry["start"])
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: seed must be an integer and start a number") from None
        if seed < 0 or not start >= 0:
            raise ConfigError(f"{where}: seed and start must be non-negative")
        sc = Scenario(str(entry["type"]), str(entry["network"]), str(entry["route"]), seed, start)
        if sc.id in seen:
            raise ConfigError(f"{where}: scenario {sc.id} is listed twice")
        seen.add(sc.id)
        scenarios.append(sc)
    return Suite(str(data.get("name", path.stem)), str(data.get("description", "")), tuple(scenarios))


def save_suite(suite: Suite, path: Path, header: str = "") -> None:
    """Write a suite as YAML (one flow mapping per scenario), with an optional comment header."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]
    lines += [f"name: {suite.name}", f"description: {json.dumps(suite.description)}",
              "scenarios:"]
    for sc in suite.scenarios:
        lines.append("  - " + yaml.safe_dump(asdict(sc), default_flow_style=True, sort_keys=False, width=1000).strip())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
