"""The `unseen` suite: scenarios on networks that no dataset may use. Generated networks of held-out seeds (the
generator writes them only into held-out folders, and datasets refuse them), mined and sampled per scenario type as
sumo14-random is, plus `--route auto` drives on the real scenarios of the shared scenarios folder. A generated network
is named `generated:SEED#DIGEST`: the suite rebuilds it from its seed and stops when the rebuild differs."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from eval.scenarios.mining import SCENARIO_TYPES
from eval.scenarios.suite import SUITES_DIR, Suite, save_suite
from eval.scenarios.suite_builder import HEADER, mine, sample

NET_COUNT = 40  # held-out seeds HELD_OUT_FIRST ... + 39: five networks of each layout kind
MINING_SEEDS = [0]  # SUMO seeds mined per generated network
MINED_ROUTES = 1  # routes mined per generated network: r0, which turns somewhere when any route does
REAL_SCENARIOS = ("TAVF-Hamburg",)
REAL_SEEDS = [0, 1, 2, 3, 4]  # each seed picks its own `auto` route
PER_TYPE = 5
REAL_PER_TYPE = 1
REAL_MAX_START = 240.0  # s: a reference run records every vehicle from t = 0; a city at later times outgrows memory
NAME = "unseen"


def net_seeds() -> list[int]:
    from eval.netgen.generator import HELD_OUT_FIRST
    return list(range(HELD_OUT_FIRST, HELD_OUT_FIRST + NET_COUNT))


def generated_targets(workers: int, progress: Callable | None = None) -> list[tuple[str, list[str]]]:
    """Build the held-out networks into the cache; (generated:SEED#DIGEST, the route names mined) of each."""
    from agent.networks import load_bundled
    from eval.netgen.batch import generate_many
    from eval.netgen.generator import network_name
    from eval.scenarios.networks import generated_cache, generated_spec

    seeds = net_seeds()
    out = generated_cache(held_out=True)
    failed = generate_many(seeds, out, held_out=True, workers=workers,
                           progress=(lambda *_: progress(1, len(seeds), "held-out networks")) if progress else None)
    if failed:
        seed, why = sorted(failed.items())[0]
        raise RuntimeError(f"held-out network {seed} could not be generated: {why}")
    return [(generated_spec(s, out / network_name(s)), list(load_bundled(out / network_name(s)).routes)[:MINED_ROUTES])
            for s in seeds]


def build_unseen(work: Path, workers: int, timeout: float, suites_dir: Path = SUITES_DIR,
                 progress: Callable | None = None) -> Suite:
    """Mine the held-out networks and the real scenarios, sample per type, write suites_dir/unseen.yaml."""
    generated = mine(work / "mining-generated", generated_targets(workers, progress), MINING_SEEDS, workers, timeout,
                     progress)
    real_targets = [(f"real:{name}", ["auto"]) for name in REAL_SCENARIOS]
    real = [c for c in mine(work / "mining-real", real_targets, REAL_SEEDS, workers, timeout, progress)
            if c[0].start <= REAL_MAX_START]
    picked = sample(generated, PER_TYPE) + sample(real, REAL_PER_TYPE)
    order = {t: i for i, t in enumerate(SCENARIO_TYPES)}
    picked.sort(key=lambda sc: order[sc.type])  # stable: per type, the generated networks first
    about = (f"{PER_TYPE} random scenarios per type on {NET_COUNT} generated networks of held-out seeds (never "
             f"training data), mined from SUMO seed {MINING_SEEDS[0]} on route r0 of each, and {REAL_PER_TYPE} per "
             f"type from --route auto drives on {', '.join(REAL_SCENARIOS)} (seeds {REAL_SEEDS[0]}-{REAL_SEEDS[-1]}, "
             f"starts up to {REAL_MAX_START:.0f} s)")
    suite = Suite(NAME, about, tuple(picked))
    save_suite(suite, suites_dir / f"{NAME}.yaml", HEADER.replace("--build-suites", "--build-unseen"))
    return suite
