"""Ray backend: the same tasks as Ray remote calls, each in a fresh worker process (max_calls=1), at most
`workers` in flight; a task past the timeout is cancelled (force) and recorded as a timeout, a dead worker as a
crash. Without an address a local Ray instance bound to 127.0.0.1 is started and shut down again."""
from __future__ import annotations

import time
from typing import Any, Iterator

POLL = 0.5  # s


def run_ray(tasks: list[dict[str, Any]], workers: int, timeout: float,
            address: str | None = None) -> Iterator[tuple[dict, dict]]:
    import ray

    from eval.tasks import execute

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
    try:
        while pending or in_flight:
            while pending and len(in_flight) < workers:
                task = pending.pop(0)
                in_flight[remote.remote(task)] = (task, time.monotonic())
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
        if started_here:
            ray.shutdown()
