"""Ray backend: the same tasks as Ray remote calls, each in a fresh worker process (max_calls=1), at most
`workers` in flight; a task past the timeout is cancelled (force) and recorded as a timeout, a dead worker as a
crash. Without an address a local Ray instance bound to 127.0.0.1 is started and shut down again.

With `planning` (model, adapter), the planning service runs as Ray actors: one per node, one per GPU on a node that
has GPUs, each batching the LLM calls of the episodes on its node (an episode on a node without one asks any). An
actor that dies is restarted by Ray; the episodes waiting on it end with an error, recorded like any failed job.
"""
from __future__ import annotations

import os
import time
from typing import Any, Iterator

from eval.jobs.planning_service import TASK_KEY, PlanningServiceError

POLL = 0.5  # s
ACTOR_PREFIX = "sumo-drive-planning"


class PlanningActor:
    """The planning service in a Ray actor (threaded: every episode's call waits in its own thread)."""

    def __init__(self, model: str | None, adapter: str | None, slots: int):
        from eval.jobs.planning_service import planning_batcher
        self.batching = planning_batcher(model, adapter, slots)

    def generate(self, prompt: str, draft: str = ""):
        return self.batching.submit(prompt, draft).result()


def start_actors(planning: tuple[str | None, str | None], slots: int) -> tuple[dict[str, list[str]], list]:
    """Start the planning actors; (node id -> the names of its actors, their handles)."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    actors: dict[str, list[str]] = {}
    handles = []
    for node in ray.nodes():
        if not node.get("Alive"):
            continue
        node_id = node["NodeID"]
        gpus = int(node.get("Resources", {}).get("GPU", 0))
        for k in range(max(1, gpus)):
            name = f"{ACTOR_PREFIX}-{node_id[:12]}-{k}-{os.getpid()}"
            handles.append(ray.remote(PlanningActor).options(
                name=name, num_cpus=0, num_gpus=1 if gpus else 0, max_concurrency=4 * slots + 4, max_restarts=-1,
                scheduling_strategy=NodeAffinitySchedulingStrategy(node_id, soft=False)).remote(*planning, slots))
            actors.setdefault(node_id, []).append(name)
    ray.get([h.__ray_ready__.remote() for h in handles])  # the models are loaded before the episodes start
    return actors, handles


class ActorClient:
    """A decoder for the LLM planner that asks a planning actor on this task's node."""

    def __init__(self, actors: dict[str, list[str]]):
        import ray

        node = ray.get_runtime_context().get_node_id()
        names = actors.get(node) or [n for group in actors.values() for n in group]
        self.actor = ray.get_actor(names[os.getpid() % len(names)])

    def generate(self, prompt: str, draft: str = ""):
        import ray

        try:
            return ray.get(self.actor.generate.remote(prompt, draft))
        except ray.exceptions.RayActorError as exc:
            raise PlanningServiceError(f"the planning actor died ({str(exc).splitlines()[0]})") from None


def run_ray(tasks: list[dict[str, Any]], workers: int, timeout: float, address: str | None = None,
            planning: tuple[str | None, str | None] | None = None) -> Iterator[tuple[dict, dict]]:
    import ray

    from eval.jobs.tasks import execute

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False,
                     configure_logging=False)
    remote = ray.remote(num_cpus=1, max_calls=1, max_retries=0)(execute)
    pending = list(tasks)
    in_flight: dict[Any, tuple[dict, float]] = {}
    service: dict[str, Any] = {}
    actors: list = []
    try:
        if planning is not None:
            try:
                names, actors = start_actors(planning, workers)
                service = {TASK_KEY: {"actors": names}}
            except Exception as exc:  # every task is recorded with the reason
                service = {TASK_KEY: {"error": f"the planning actors did not start: {str(exc).splitlines()[0]}"}}
        while pending or in_flight:
            while pending and len(in_flight) < workers:
                task = pending.pop(0)
                in_flight[remote.remote({**task, **service})] = (task, time.monotonic())
            ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=POLL)
            for ref in ready:
                task, _ = in_flight.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # the worker died (segfault, out of memory) or Ray lost it
                    result = {"status": "crash", "reason": f"{type(exc).__name__}: {str(exc).splitlines()[0]}"}
                yield task, result
            now = time.monotonic()
            for ref, (task, t0) in list(in_flight.items()):
                if now - t0 > timeout:
                    ray.cancel(ref, force=True)
                    del in_flight[ref]
                    yield task, {"status": "timeout", "reason": f"no result within {timeout:g} s"}
    finally:
        for ref in in_flight:
            ray.cancel(ref, force=True)
        for actor in actors:
            ray.kill(actor)
        if started_here:
            ray.shutdown()
