"""`sumo-drive attach`: one vehicle driven inside a SUMO that another program started (`--remote-port P
--num-clients 2`), stepping in lockstep with that program's own TraCI client, which keeps reading the ego."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.conftest import REPO, run_cli

traci = pytest.importorskip("traci")
sumo = pytest.importorskip("sumo", reason="needs the eclipse-sumo extra for a sumo binary")

SCENARIO = REPO / "sumo_nets" / "intersection" / "intersection.sumocfg"
EGO = "n_straight.3"  # departs at t = 33.9 s
CLIENT_STEPS = 700  # the other client's steps: past the ego's 3 s warm-up and 20 s drive, then some


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_sumo(port: int, clients: int) -> subprocess.Popen:
    binary = Path(sumo.SUMO_HOME) / "bin" / "sumo"
    return subprocess.Popen([str(binary), "-c", str(SCENARIO), "--remote-port", str(port), "--num-clients",
                             str(clients), "--seed", "0", "--no-step-log", "true"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class OtherClient(threading.Thread):
    """The program that runs the co-simulation: client 1, stepping and reading the ego every step."""

    def __init__(self, port: int, steps: int = CLIENT_STEPS):
        super().__init__(daemon=True)
        self.port, self.steps = port, steps
        self.ego_positions: list[tuple[float, float]] = []
        self.types_before = self.types_after = None
        self.stepped = 0
        self.error: Exception | None = None
        self.ego_seen = threading.Event()

    def run(self) -> None:
        try:
            conn = traci.connect(self.port, numRetries=30, host="127.0.0.1")
            conn.setOrder(1)
            self.types_before = set(conn.vehicletype.getIDList())
            for _ in range(self.steps):
                conn.simulationStep()
                self.stepped += 1
                if EGO in conn.vehicle.getIDList():
                    self.ego_positions.append(conn.vehicle.getPosition(EGO))
                    self.ego_seen.set()
            self.types_after = set(conn.vehicletype.getIDList())
            conn.close()
        except Exception as exc:  # reported by the test
            self.error = exc


@pytest.fixture
def cosimulation():
    """A SUMO waiting for two clients and the other client connected; both stopped whatever the test does."""
    port = _free_port()
    proc = _start_sumo(port, clients=2)
    client = OtherClient(port)
    client.start()
    yield port, client
    proc.kill()
    proc.wait(timeout=30)
    client.join(timeout=30)


def test_attach_drives_the_ego_20_s_beside_another_client(cosimulation, tmp_path):
    port, client = cosimulation
    result = run_cli("attach", "--port", str(port), "--ego", EGO, "--order", "2", "--duration", "20", "--out",
                     str(tmp_path), "--quiet", timeout=240)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["sim_seconds"] == 20.0, metrics["reason"]
    assert metrics["route"] == EGO and metrics["at_fault_collisions"] == 0
    assert metrics["route_progress"] > 100
    client.join(timeout=120)
    assert client.error is None and client.stepped == CLIENT_STEPS  # SUMO went on after attach disconnected
    # the other client saw the ego move every step, and nothing of its world beyond the ego changed (SUMO keeps the
    # ego's own speed settings in a type of its own, TYPE@VEHICLE)
    assert len(client.ego_positions) > 230
    assert client.ego_positions[-1] != client.ego_positions[0]
    assert client.types_before <= client.types_after
    assert all(t.endswith(f"@{EGO}") for t in client.types_after - client.types_before)
    assert EGO in result.stdout


def test_ctrl_c_disconnects_cleanly_and_keeps_the_results(cosimulation, tmp_path):
    port, client = cosimulation
    proc = subprocess.Popen([sys.executable, "-m", "sumo_drive.cli", "attach", "--port", str(port), "--ego", EGO,
                             "--duration", "60", "--out", str(tmp_path), "--quiet"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        assert client.ego_seen.wait(timeout=120)
        time.sleep(3.0)  # into the planner's drive
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["steps"] > 0
    client.join(timeout=120)
    assert client.error is None and client.stepped == CLIENT_STEPS  # SUMO was left running for the other client


def test_nothing_listening_is_one_line(tmp_path):
    result = run_cli("attach", "--port", str(_free_port()), "--ego", EGO)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines()[-1].startswith("sumo-drive: error: nothing listens on 127.0.0.1:")
    assert "Traceback" not in result.stderr


def test_a_vehicle_that_never_appears_is_one_line():
    port = _free_port()
    proc = _start_sumo(port, clients=1)
    try:
        result = run_cli("attach", "--port", str(port), "--ego", "nobody", "--quiet", timeout=240)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "sumo-drive: error: vehicle 'nobody' did not appear within 120 s (t=120.1s)"]
