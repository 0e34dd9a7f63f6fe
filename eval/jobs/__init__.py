"""Jobs that run many episodes: what one worker does for one job (tasks.py), the batch of a suite x planners x
modes (runner.py) on local worker processes (pool.py) or on Ray (ray_backend.py), the append-only results file
(results.py), the planning service that batches the LLM calls of running episodes (planning_service.py), and a
finished episode read back from disk (run_log.py)."""
