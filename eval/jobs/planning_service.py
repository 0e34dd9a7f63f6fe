"""The planning service: one process holds the LLM and decodes the prompts of every running episode together.

Episodes keep their own processes (libsumo: one simulation per process) and an LLM planner whose decoder is a
client of the service (ServiceClient): the planner renders, parses and shields as before, and only the decoding moves.
The service's BatchingDecoder adds each request to a lean decoder as it arrives, while the others decode, and
answers it as soon as it is done; a request's answer is the same as the planner's own decoder would give. On the CPU
the service runs one decoder lane per core (each lane a thread with its own copy of the model on one torch thread;
a row's numbers do not depend on the rows beside it, so which lane decodes a request changes nothing), so the
decoding of one batch of episodes can use every core the episodes leave idle while they wait for their plans.

Locally the service is a process with a Unix socket (ServiceProcess: started by the batch, dies with it, started
again when it died; an episode whose service died ends with an error, recorded like any failed job). With Ray it
is an actor per node (eval.jobs.ray_backend). Requests are (prompt, draft); answers are ('ok', Generation) or
('error', message).
"""
from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import os
import queue
import secrets
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import Future
from multiprocessing.connection import Client, Listener
from pathlib import Path
from typing import Any

START_TIMEOUT = 300.0  # s for the service to load its model
REPORT_FILE = "planning_service.json"
TASK_KEY = "planning_service"  # the key of a task that holds the service's address


class PlanningServiceError(RuntimeError):
    """The planning service is gone or refused a request."""


def load_planning_model(model: str | None, adapter: str | None, slots: int = 8):
    """The decoder the LLM planners of (model, adapter) use, loaded as they load it, with room for `slots` rows."""
    return _decoder(*_load_language_model(model, adapter), slots)


def _load_language_model(model: str | None, adapter: str | None):
    """(the language model as the LLM planners load it, its prompt settings)."""
    from agent.instruct.settings import load_prompts
    from agent.llm.model import trained_prompts
    from agent.planners.llm import DEFAULT_MODEL, load_language_model

    model = Path(model) if model else DEFAULT_MODEL
    return load_language_model(model, adapter), load_prompts(trained_prompts(model, adapter))


def _decoder(lm, settings, slots: int):
    from agent.planners.llm import instruction_prefix, make_decoder

    return make_decoder(lm, settings, instruction_prefix(settings), slots=slots)


def usable_cores() -> int:
    """The CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def lane_count(slots: int, cores: int, threads: int = 1) -> int:
    """Decoder lanes for `slots` concurrent requests on `cores` CPU cores when each lane's model runs on `threads`
    torch threads: one per core (per `threads` cores), at most one per request (on two cores two single-threaded
    lanes decode 1.5-1.7x the plans per second of one, from 2 to 8 requests; BENCHMARKS.md)."""
    return max(1, min(cores // max(threads, 1), slots))


def planning_batcher(model: str | None, adapter: str | None, slots: int = 8, lanes: int | None = None):
    """The BatchingDecoder of a service for `slots` concurrent requests: `lanes` decoders (default lane_count on the
    usable cores and the torch threads the model was loaded to use; one when the model runs on a GPU, whose batches
    need no splitting), each taking an even share of the rows."""
    import torch

    lm, settings = _load_language_model(model, adapter)
    if lanes is None:
        on_cpu = lm.device.type == "cpu"
        lanes = lane_count(slots, usable_cores(), torch.get_num_threads()) if on_cpu else 1
    per_lane = -(-slots // lanes)
    decoders = [_decoder(lm, settings, per_lane)] + [load_planning_model(model, adapter, per_lane)
                                                      for _ in range(lanes - 1)]
    return BatchingDecoder(decoders, rows_per_lane=per_lane if lanes > 1 else None)


class BatchingDecoder:
    """Decodes the requests of many threads together; `submit` is thread-safe. With several decoders (lanes),
    each decodes in its own thread the requests it takes from the one queue, at most `rows_per_lane` at a time."""

    def __init__(self, decoders: list, rows_per_lane: int | None = None):
        self.decoders = list(decoders)
        self.rows_per_lane = rows_per_lane
        self.requests: queue.Queue = queue.Queue()
        self.served = [0] * len(self.decoders)
        self.decode_seconds = [0.0] * len(self.decoders)
        for lane, decoder in enumerate(self.decoders):
            threading.Thread(target=self._loop, args=(lane, decoder), daemon=True,
                             name=f"batching-decoder-{lane}").start()

    def submit(self, prompt: str, draft: str = "") -> Future:
        """A future of the Generation for this prompt."""
        future: Future = Future()
        self.requests.put((prompt, draft, future))
        return future

    def _loop(self, lane: int, decoder) -> None:
        owners: dict[int, Future] = {}
        batched = hasattr(decoder, "step")  # the lean decoder; others answer one prompt at a time
        while True:
            while self.rows_per_lane is None or len(owners) < self.rows_per_lane:
                try:
                    prompt, draft, future = self.requests.get(block=not owners)
                except queue.Empty:
                    break
                if not batched:
                    self._answer(lane, future, lambda: decoder.generate(prompt, draft))
                    continue
                try:
                    owners[decoder.add(prompt, draft)] = future
                except Exception as exc:  # a prompt the decoder refuses fails alone
                    future.set_exception(exc)
            if not owners:
                continue
            started = time.perf_counter()
            try:
                finished = decoder.step()
            except Exception as exc:  # the rows in flight fail; the next requests start afresh
                decoder.drop_rows()
                for future in owners.values():
                    future.set_exception(exc)
                owners = {}
                continue
            finally:
                self.decode_seconds[lane] += time.perf_counter() - started
            for row, generation in finished:
                owners.pop(row).set_result(generation)
                self.served[lane] += 1

    def stats(self) -> dict[str, Any]:
        """Requests answered, lanes and the seconds each spent decoding; for lean decoders also forward passes,
        rows per pass and draft tokens kept."""
        out: dict[str, Any] = {"requests": sum(self.served), "lanes": len(self.decoders),
                               "decode_seconds": [round(s, 1) for s in self.decode_seconds]}
        counts = [d.stats for d in self.decoders if getattr(d, "stats", None) is not None and d.stats.steps]
        if counts:
            steps = sum(c.steps for c in counts)
            out.update({"forward_passes": steps, "rows_per_pass": round(sum(c.rows for c in counts) / steps, 2),
                        "draft_tokens": sum(c.drafted for c in counts),
                        "draft_tokens_kept": sum(c.accepted for c in counts)})
        return out

    def _answer(self, lane: int, future: Future, call) -> None:
        started = time.perf_counter()
        try:
            future.set_result(call())
            self.served[lane] += 1
        except Exception as exc:
            future.set_exception(exc)
        finally:
            self.decode_seconds[lane] += time.perf_counter() - started


# ---------------------------------------------------------------- the local service process
def _serve_connection(conn, batching: BatchingDecoder) -> None:
    with conn:
        while True:
            try:
                request = conn.recv()
            except (EOFError, OSError):
                return  # the episode ended (or its worker died)
            if request is None:
                reply = ("stats", batching.stats())
            else:
                try:
                    reply = ("ok", batching.submit(*request).result())
                except Exception as exc:
                    reply = ("error", f"{type(exc).__name__}: {exc}")
            try:
                conn.send(reply)
            except OSError:
                return


def _service_main(address: str, authkey: bytes, model: str | None, adapter: str | None, slots: int, ready) -> None:
    from eval.jobs.pool import die_with_parent

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the batch's to handle
    try:
        batching = planning_batcher(model, adapter, slots)
        listener = Listener(address, family="AF_UNIX", authkey=authkey)
    except Exception as exc:
        ready.send(f"{type(exc).__name__}: {exc}")
        return
    ready.send("ready")
    ready.close()
    while True:
        try:
            conn = listener.accept()
        except (OSError, EOFError, mp.AuthenticationError):
            continue
        threading.Thread(target=_serve_connection, args=(conn, batching), daemon=True).start()


def _new_address() -> str:
    name = f"sumo-drive-planning-{os.getpid()}-{secrets.token_hex(4)}"
    if sys.platform.startswith("linux"):
        return "\0" + name  # an abstract socket: nothing on disk to clean up after a kill
    return str(Path(tempfile.mkdtemp()) / name)


class ServiceProcess:
    """The local planning service of a batch: started on first use, started again when it has died."""

    def __init__(self, model: str | None, adapter: str | None, slots: int = 8):
        self.model, self.adapter, self.slots = model, adapter, slots
        self.authkey = secrets.token_bytes(16)
        self.proc = None
        self.address = ""
        self.failure = ""
        self.starts = 0
        self.served: list[dict[str, Any]] = []  # the stats of each service process that has stopped

    def _start(self) -> None:
        ctx = mp.get_context("spawn")
        ready, child = ctx.Pipe(duplex=False)
        self.address = _new_address()
        self.proc = ctx.Process(target=_service_main, daemon=True, name="planning-service",
                                args=(self.address, self.authkey, self.model, self.adapter, self.slots, child))
        self.proc.start()
        child.close()
        self.starts += 1
        message = ready.recv() if ready.poll(START_TIMEOUT) else f"not ready within {START_TIMEOUT:g} s"
        ready.close()
        if message != "ready":
            self.stop()
            self.failure = f"the planning service did not start: {message}"

    def attach(self, task: dict[str, Any]) -> dict[str, Any]:
        """The task with the service's address (or why there is none) for its LLM planner."""
        if not self.failure and (self.proc is None or not self.proc.is_alive()):
            self._start()
        if self.failure:
            return {**task, TASK_KEY: {"error": self.failure}}
        return {**task, TASK_KEY: {"address": self.address, "authkey": self.authkey}}

    def stop(self) -> None:
        """Stop the service (its stats are kept in `served`)."""
        if self.proc is None:
            return
        if self.proc.is_alive() and not self.failure:
            try:
                with Client(self.address, family="AF_UNIX", authkey=self.authkey) as conn:
                    conn.send(None)
                    if conn.poll(5.0):
                        self.served.append(conn.recv()[1])
            except (OSError, EOFError, mp.AuthenticationError):
                pass
        self.proc.kill()
        self.proc.join()
        self.proc = None

    def write_report(self, path: Path) -> None:
        """planning_service.json: how often the service started and what each process served."""
        report = {"starts": self.starts, "failure": self.failure or None, "processes": self.served}
        Path(path).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


class ServiceClient:
    """A decoder for the LLM planner that asks the service at `address` (generate(prompt, draft) -> Generation)."""

    def __init__(self, address: str, authkey: bytes):
        try:
            self.conn = Client(address, family="AF_UNIX", authkey=authkey)
        except (OSError, EOFError, mp.AuthenticationError) as exc:
            raise PlanningServiceError(f"cannot reach the planning service ({exc})") from None

    def generate(self, prompt: str, draft: str = ""):
        t0 = time.perf_counter()
        try:
            self.conn.send((prompt, draft))
            status, value = self.conn.recv()
        except (EOFError, OSError):
            raise PlanningServiceError("the planning service died") from None
        if status != "ok":
            raise PlanningServiceError(f"the planning service could not answer: {value}")
        return dataclasses.replace(value, latency_s=time.perf_counter() - t0)  # the wait, queueing included


def client_for(task: dict[str, Any]):
    """The decoder an episode task's LLM planner uses: the planning service's client, or None (the planner loads
    its own model). A task whose service could not start raises its reason."""
    info = task.get(TASK_KEY)
    if info is None:
        return None
    if "error" in info:
        raise PlanningServiceError(info["error"])
    if "actors" in info:
        from eval.jobs.ray_backend import ActorClient
        return ActorClient(info["actors"])
    return ServiceClient(info["address"], info["authkey"])
