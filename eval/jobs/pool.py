"""Local backend: worker processes (spawned, so no simulator state is inherited), one task at a time each.

Each worker runs `eval.jobs.tasks.execute` for the tasks it is sent; every task starts its own libsumo simulation and
closes it. A worker is replaced after `tasks_per_worker` tasks, after an error result, when it dies (the task is
recorded as a crash) and when a task runs past the timeout (killed, recorded as a timeout). Workers die with the
parent (Linux parent-death signal), so a killed batch leaves nothing running. `prepare(task)` gives what a worker is
sent for a task (the task with the planning service's address, eval.jobs.planning_service); the task itself is yielded.
"""
from __future__ import annotations

import collections
import multiprocessing as mp
import signal
import time
from multiprocessing.connection import wait
from typing import Any, Callable, Iterator

TASKS_PER_WORKER = 25
POLL = 0.2  # s


def die_with_parent() -> None:
    """Have the kernel kill this process when its parent dies (Linux)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: orphans finish their task and exit on the closed pipe


def _worker_main(conn) -> None:
    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    from eval.jobs.tasks import execute
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(execute(task))


class _Worker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.task: dict | None = None
        self.started = 0.0
        self.count = 0

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _check(w: _Worker, timeout: float, tasks_per_worker: int) -> tuple[dict | None, bool]:
    """(result or None while still running, whether to retire the worker)."""
    if w.conn.poll():
        try:
            result = w.conn.recv()
        except (EOFError, OSError):
            return {"status": "crash", "reason": f"worker process died (exit code {w.proc.exitcode})"}, True
        w.count += 1
        return result, w.count >= tasks_per_worker or result.get("status") == "error"
    if not w.proc.is_alive():
        return {"status": "crash", "reason": f"worker process died (exit code {w.proc.exitcode})"}, True
    if time.monotonic() - w.started > timeout:
        return {"status": "timeout", "reason": f"no result within {timeout:g} s"}, True
    return None, False


def run_local(tasks: list[dict[str, Any]], workers: int, timeout: float, tasks_per_worker: int = TASKS_PER_WORKER,
              prepare: Callable[[dict], dict] | None = None) -> Iterator[tuple[dict, dict]]:
    """Yield (task, result) as each task finishes, in completion order."""
    ctx = mp.get_context("spawn")
    queue = collections.deque(tasks)
    pool: list[_Worker] = []
    try:
        while queue or pool:
            while queue and len(pool) < workers:
                pool.append(_Worker(ctx))
            for w in list(pool):
                if w.task is None and queue:
                    w.task = queue.popleft()
                    sent = prepare(w.task) if prepare else w.task
                    w.started = time.monotonic()
                    try:
                        w.conn.send(sent)
                    except OSError:  # died while idle: the task goes to a fresh worker
                        queue.appendleft(w.task)
                        w.stop(kill=True)
                        pool.remove(w)
            busy = [w for w in pool if w.task is not None]
            if not busy:
                for w in pool:
                    w.stop()
                pool = []
                continue
            wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=POLL)
            for w in busy:
                result, retire = _check(w, timeout, tasks_per_worker)
                if result is None:
                    continue
                task, w.task = w.task, None
                if retire:
                    w.stop(kill=True)
                    pool.remove(w)
                yield task, result
    finally:
        for w in pool:
            w.stop(kill=True)
