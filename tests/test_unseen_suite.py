"""The unseen suite: only held-out generated networks and real scenarios, rebuilt networks checked against their
digest, real scenarios copied before SUMO writes beside them, an `auto` route the same in every mode."""
import json
import os
import subprocess
import sys

import pytest

from agent.config_files import ConfigError
from eval.scenarios import networks
from eval.scenarios.mining import SCENARIO_TYPES
from eval.scenarios.suite import load_suite
from tests.conftest import GENERATED_SEEDS, REPO


def test_the_unseen_suite_names_only_held_out_networks_and_real_scenarios():
    from eval.netgen.generator import is_held_out

    suite = load_suite("unseen")
    generated = [sc for sc in suite.scenarios if sc.network.startswith(networks.GENERATED)]
    real = [sc for sc in suite.scenarios if sc.network.startswith(networks.REAL)]
    assert len(generated) + len(real) == len(suite.scenarios) and generated and real
    seeds = {int(sc.network.removeprefix(networks.GENERATED).partition("#")[0]) for sc in generated}
    assert all(is_held_out(s) for s in seeds) and len(seeds) >= 10
    assert all(sc.route == "auto" for sc in real)
    assert len(suite.types()) >= 10 and set(suite.types()) <= set(SCENARIO_TYPES)


def test_a_rebuilt_network_is_checked_against_the_suites_digest(generated_networks, monkeypatch):
    seed = GENERATED_SEEDS[0]
    folder = generated_networks[seed]
    monkeypatch.setattr(networks, "generated_cache", lambda held_out: folder.parent)
    spec = networks.generated_spec(seed, folder)
    network = networks.resolve_scenario_network(spec)
    assert network.name == spec and network.sumocfg == folder / f"{folder.name}.sumocfg" and network.routes
    with pytest.raises(ConfigError, match="rebuild the suite"):
        networks.resolve_scenario_network(f"generated:{seed}#000000000000")


def test_a_real_scenario_is_copied_before_sumo_writes_beside_it():
    source = networks.scenarios_dir() / "TAVF-Hamburg"
    if not source.is_dir():
        pytest.skip(f"no real scenarios at {source} (set SUMO_DRIVE_SCENARIOS)")
    cfg = networks.real_sumocfg("TAVF-Hamburg")
    assert cfg.parent != source and cfg.name == "run_simulation.sumocfg"
    assert sorted(p.name for p in cfg.parent.iterdir()) == sorted(p.name for p in source.iterdir())
    assert os.access(cfg.parent, os.W_OK)
    with pytest.raises(ConfigError, match="real scenario 'nowhere'"):
        networks.real_sumocfg("nowhere")


AUTO_ROUTE_SCRIPT = """
import json, sys
from pathlib import Path
from eval.jobs.tasks import execute
out = Path(sys.argv[1])
ref = {"kind": "reference", "network": "intersection", "route": "auto", "seed": 3, "log_from": 25.0, "until": 50,
       "dir": str(out / "ref")}
sc = {"type": "x", "network": "intersection", "route": "auto", "seed": 3, "start": 28.0}
episodes = [{"kind": "episode", "scenario": sc, "mode": mode, "planner": "rule", "reference_dir": str(out / "ref"),
             "dir": str(out / mode)} for mode in ("nr", "r")]
results = [execute(task) for task in [ref, *episodes]]
print(json.dumps(results))
"""


def test_an_auto_route_is_the_reference_runs_in_every_mode(tmp_path):
    run = subprocess.run([sys.executable, "-c", AUTO_ROUTE_SCRIPT, str(tmp_path)], capture_output=True, text=True,
                         cwd=REPO, timeout=600)
    assert run.returncode == 0, run.stderr
    assert all(r["status"] == "ok" for r in json.loads(run.stdout.splitlines()[-1])), run.stdout
    picked = json.loads((tmp_path / "ref" / "route.json").read_text())["edges"]
    for mode in ("nr", "r"):
        assert json.loads((tmp_path / mode / "metrics.json").read_text())["route_edges"] == picked, mode
