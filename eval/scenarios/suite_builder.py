"""Regenerates the frozen suites: mine expert runs of every bundled route over a range of seeds, then sample
`sumo14-random` (N per type), pick `smoke` (the earliest, cheapest scenarios of three networks, for CI) and
`sumo14-hard` (per type, the N of a larger pool where the rule planner's R-CLS is lowest, as Test14-hard was
chosen)."""
from __future__ import annotations

import random
from pathlib import Path
from typing import Callable

from eval.jobs.results import RESULTS_FILE, ResultsLog
from eval.jobs.runner import Batch, run_batch, run_tasks
from eval.reports.tables import episode_value
from eval.scenarios.mining import SCENARIO_TYPES
from eval.scenarios.suite import SUITES_DIR, Scenario, Suite, save_suite

PER_TYPE = 10
HARD_POOL = 2  # the hard suite chooses from HARD_POOL x PER_TYPE candidates per type
MIN_GAP = 8.0  # s between two picks of one type from the same reference run
SMOKE_SIZE = 3
SAMPLE_SEED = 14
HEADER = "Frozen scenario suite: regenerate with `sumo-drive eval --build-suites` (scores stay comparable only\n" \
         "while this file is unchanged)."


def bundled_targets() -> list[tuple[str, list[str]]]:
    """(network, its route names) of every bundled network."""
    from agent.networks import bundled_networks
    return [(name, list(network.routes)) for name, network in bundled_networks().items()]


def mine(out: Path, targets: list[tuple[str, list[str]]], seeds: list[int], workers: int, timeout: float,
         progress: Callable | None = None) -> list[tuple[Scenario, list[str]]]:
    """Mining runs of every (network, route) of `targets` x seed (resumable under out/); candidate scenarios with
    their types."""
    tasks = [{"kind": "mine", "key": f"mine|{net}/{route}/s{seed}", "network": net, "route": route, "seed": seed}
             for net, routes in targets for route in routes for seed in seeds]
    log = ResultsLog(out / RESULTS_FILE)
    try:
        done = log.done()
        todo = [t for t in tasks if t["key"] not in done]
        batch = Batch(Suite("mining", "", ()), (), (), out, workers=workers, timeout=timeout)
        for n, (task, result) in enumerate(run_tasks(todo, batch)):
            rec = {"key": task["key"], "kind": "mine", "status": result.get("status"), "reason": result.get("reason"),
                   "candidates": result.get("candidates", [])}
            log.append(rec)
            done[rec["key"]] = rec
            if progress:
                progress(1, len(todo), "mining")
    finally:
        log.close()
    out_list = []
    for t in tasks:
        for start, types in done[t["key"]].get("candidates") or []:
            out_list.append((Scenario("", t["network"], t["route"], t["seed"], float(start)), types))
    return out_list


def sample(candidates: list[tuple[Scenario, list[str]]], per_type: int, seed: int = SAMPLE_SEED,
           exclude: set[str] = frozenset()) -> list[Scenario]:
    """Up to per_type scenarios of each type at random: each scenario once, picks of a type from one reference run
    at least MIN_GAP s apart."""
    rng = random.Random(seed)
    taken = set(exclude)
    picked: list[Scenario] = []
    for stype in SCENARIO_TYPES:
        pool = [sc for sc, types in candidates if stype in types]
        rng.shuffle(pool)
        mine_: list[Scenario] = []
        for sc in pool:
            if len(mine_) >= per_type:
                break
            if sc.id in taken or any(o.reference_id == sc.reference_id and abs(o.start - sc.start) < MIN_GAP
                                     for o in mine_):
                continue
            taken.add(sc.id)
            mine_.append(Scenario(stype, sc.network, sc.route, sc.seed, sc.start))
        picked += mine_
    return picked


def smoke(candidates: list[tuple[Scenario, list[str]]], size: int = SMOKE_SIZE) -> list[Scenario]:
    """The earliest (cheapest) seed-0 scenarios, each of another network and type."""
    picked: list[Scenario] = []
    for sc, types in sorted(candidates, key=lambda c: (c[0].start, c[0].network, c[0].route)):
        fresh = [t for t in types if t not in {p.type for p in picked}]
        if len(picked) < size and sc.seed == 0 and fresh and sc.network not in {p.network for p in picked}:
            picked.append(Scenario(fresh[0], sc.network, sc.route, sc.seed, sc.start))
    return picked


def hardest(pool: Suite, records: list[dict], per_type: int) -> list[Scenario]:
    """Per type, the per_type scenarios of the pool with the lowest rule-planner R-CLS (ties by id). A scenario
    whose run failed (a simulator crash, a timeout) is left out: that measures SUMO, not the planner."""
    score = {r["scenario_id"]: episode_value(r, "cls") for r in records
             if r.get("kind") == "episode" and r.get("status") == "ok"}
    out = []
    for stype in SCENARIO_TYPES:
        of_type = [sc for sc in pool.scenarios if sc.type == stype and sc.id in score]
        out += sorted(of_type, key=lambda sc: (score[sc.id], sc.id))[:per_type]
    return out


def build_suites(work: Path, seeds: list[int], workers: int, timeout: float, with_hard: bool = True,
                 suites_dir: Path = SUITES_DIR, progress: Callable | None = None) -> dict[str, Suite]:
    """Mine, then write sumo14-random.yaml, smoke.yaml (when seed 0 is mined) and (with_hard) sumo14-hard.yaml
    into suites_dir."""
    candidates = mine(work / "mining", bundled_targets(), seeds, workers, timeout, progress)
    contiguous = seeds == list(range(seeds[0], seeds[-1] + 1))
    seeds_text = f"{seeds[0]}-{seeds[-1]}" if contiguous else ",".join(map(str, seeds))
    random_about = f"{PER_TYPE} random scenarios per type, mined from expert runs of every bundled route, seeds {seeds_text}"
    suites = {"sumo14-random": Suite("sumo14-random", random_about, tuple(sample(candidates, PER_TYPE)))}
    if 0 in seeds:  # smoke is made of seed-0 scenarios: without them it stays as it is
        suites["smoke"] = Suite("smoke", "The earliest scenarios of three networks, for CI", tuple(smoke(candidates)))
    if with_hard:
        pool = Suite("sumo14-hard-pool", "", tuple(sample(candidates, HARD_POOL * PER_TYPE, seed=SAMPLE_SEED + 1)))
        records = run_batch(Batch(pool, ("rule",), ("r",), work / "hard-pool", workers=workers, timeout=timeout),
                            progress)
        suites["sumo14-hard"] = Suite("sumo14-hard", f"per type, the {PER_TYPE} of {HARD_POOL * PER_TYPE} mined "
                                                     "scenarios where the rule planner's R-CLS is lowest",
                                      tuple(hardest(pool, records, PER_TYPE)))
    for name, suite in suites.items():
        save_suite(suite, suites_dir / f"{name}.yaml", HEADER)
    return suites
