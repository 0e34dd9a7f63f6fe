"""The instruction dataset: expert episodes -> Alpaca-style JSONL (instruction / input / output / meta).

One episode per (network, seed); the seed picks the network's route round-robin. SUMO's driver keeps the ego
(agent.planners.simple.ExpertPlanner), aiming at the prompts' speed-limit fraction of each lane's limit; an observer
keeps the Scene of every 0.5 s planning instant, and a frame becomes a sample when the 16 later instants of the same
episode (its 8 s future) exist.

Recoveries (`recoveries`): SUMO's driver is held to a crawl or a stop for a few seconds from the take-over on
(`recovery_hold`: the speed and length from the seed), then let go; only the frames of the RECOVERY_WINDOW after the
release are written, each with its own undisturbed 8 s future. They show what the expert alone rarely does: moving
off from a standstill or a creep with the road ahead free (SUMO's driver never waits at a green light), while a red
light or a queue ahead still holds it.

Lapses (`lapses`, eval.dataset.lapses): the rule planner drives but now and then plans blind to the other road users,
so the ego closes on what is ahead; the rule planner, seeing the real scene, labels every frame, and only the frames
around the lapses are written.

On-policy data (DAgger): with a `driver` model, the model drives the ego alone (no shield) and every planning instant
is a sample labelled with the rule planner's plan for that scene, so the data show the states the model's own
mistakes lead to and how to get out of them. The driver reads its own prompts; the samples are written in the job's.
With several workers the driver's model sits in one planning service (eval.jobs.planning_service) that batches the
calls of all running episodes.

Each episode's samples go to `episodes/NET__sSEED.jsonl` under the output folder as it finishes, so a rerun with the
same settings resumes.
Then: split by seed (seed % 10 == 8 validation, 9 test, else train), keep only the frames with one of the job's
`keep_tags` when it names any (mining rare scenes), drop near-identical frames (identical after rounding every
number to an integer) within a split, write `train.jsonl`, `validation.jsonl`, `test.jsonl` and
`summary.json` (samples, tokens with the default tokenizer when installed, final-action balance, speed).
"""
from __future__ import annotations

import hashlib
import json
import os
import random
import re
import shutil
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from agent import geometry
from agent.config_files import ConfigError
from agent.instruct.chain import Chain, label_chain
from agent.instruct.objects import VRU, select_objects
from agent.instruct.render import ALL_STEPS, render_input, render_output
from agent.instruct.settings import FINAL_ACTIONS, PromptSettings, load_prompts
from agent.networks import Network
from agent.types import PLAN_POSES, PLAN_STEP, Plan, Scene, SpeedHold
from eval.dataset.lapses import LAPSE_AFTER, LAPSE_RANGE, LapsingRulePlanner, around_lapses, lapse_schedule

SPLITS = ("train", "validation", "test")
EPISODE_TIMEOUT = 3600.0  # s before a dataset episode's worker is killed
TASKS_PER_WORKER = 50
SHARD_DIR = "episodes"
MANIFEST = "manifest.json"
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
RECOVERY_WINDOW = 8.0  # s after a hold's release whose frames a recovery episode writes
SCENARIO_TAGS = ("stopped", "waiting_at_red", "signal_green", "signal_yellow", "signal_red", "curve_ahead",
                 "lane_change", "speeding", "collision_caution", "collision_critical", "vru_near", "vru_ahead",
                 "lead_vehicle", "cruise")


def split_of(seed: int) -> str:
    """Seeds ending in 8 are validation, in 9 test, the rest train: no frame of a test seed is ever trained on."""
    return {8: "validation", 9: "test"}.get(seed % 10, "train")


@dataclass(frozen=True)
class SampleOptions:
    """What a sample contains (the paper's ablations): chain on/off, which steps, previous plan, category fix."""

    chain: bool = True
    steps: tuple[int, ...] = ALL_STEPS
    previous_plan: bool = False
    category_correction: bool = True


@dataclass(frozen=True)
class DatasetJob:
    networks: tuple[Network, ...]
    seeds: tuple[int, ...]
    out: Path
    prompts: Path
    options: SampleOptions = field(default_factory=SampleOptions)
    duration: float = 30.0  # s of expert driving after the warm-up, per episode
    warmup: float = 3.0
    workers: int = 2
    driver: Path | None = None  # a model directory: it drives, the rule planner labels (on-policy data)
    keep_tags: tuple[str, ...] = ()  # mining: only frames with one of these tags are written (empty: every frame)
    recoveries: bool = False  # expert episodes held slow, then let go; only the frames after the release
    lapses: bool = False  # the rule planner drives with lapses, labels with its own plan; only the frames around them

    def fingerprint(self) -> str:
        """What makes shards reusable: the prompts file's text, the options, the episode lengths, the tag names, the
        driver, the recoveries, the lapses (a changed definition under an existing tag name is not noticed)."""
        spec = {"prompts": self.prompts.read_text(encoding="utf-8"), "options": asdict(self.options),
                "duration": self.duration, "warmup": self.warmup, "tags": SCENARIO_TAGS}
        if self.driver is not None:
            spec["driver"] = hashlib.sha256((self.driver / "model.safetensors").read_bytes()).hexdigest()
        if self.recoveries:
            spec["recoveries"] = {"window": RECOVERY_WINDOW, "hold": asdict(recovery_hold(0))}
        if self.lapses:
            spec["lapses"] = {"after": LAPSE_AFTER, "range": LAPSE_RANGE,
                              "schedule": [asdict(d) for d in lapse_schedule(0)[:3]]}
        return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


class SceneCollector:
    """An episode observer that keeps every planning instant's Scene and ego world pose."""

    def __init__(self) -> None:
        self.scenes: list[Scene] = []

    def on_plan(self, scene: Scene, plan: Plan | None, origin: tuple[float, float, float]) -> None:
        self.scenes.append(scene)

    def on_step(self, frame, events) -> None:
        pass


class RuleLabeller(SceneCollector):
    """A SceneCollector that also keeps the rule planner's plan for every scene (the on-policy labels) and the sim
    time of the ego's first collision."""

    def __init__(self, settings: PromptSettings) -> None:
        from agent.planners.rule import RulePlanner

        super().__init__()
        self.rule = RulePlanner(prompts=settings)
        self.labels: list[np.ndarray] = []
        self.first_collision: float | None = None

    def on_plan(self, scene: Scene, plan: Plan | None, origin: tuple[float, float, float]) -> None:
        super().on_plan(scene, plan, origin)
        self.labels.append(self.rule.plan(scene).poses)

    def on_step(self, frame, events) -> None:
        if self.first_collision is None and any(e.kind == "collision" for e in events):
            self.first_collision = frame.time


# ---------------------------------------------------------------- samples of one episode
def _tick(t: float) -> int:
    return int(round(t / PLAN_STEP))


def expert_futures(scenes: list[Scene]) -> dict[int, np.ndarray]:
    """For each scene index with 8 s of later instants: the ego's 16 future poses in that scene's ego frame."""
    by_tick = {_tick(s.time): s for s in scenes}
    out = {}
    for i, scene in enumerate(scenes):
        later = [by_tick.get(_tick(scene.time) + k) for k in range(1, PLAN_POSES + 1)]
        if any(s is None for s in later):
            continue
        world = np.array([(s.ego_world.x, s.ego_world.y, s.ego_world.yaw) for s in later])
        out[i] = geometry.poses_to_frame(world, (scene.ego_world.x, scene.ego_world.y, scene.ego_world.yaw))
    return out


def scenario_tags(scene: Scene, chain: Chain, objects) -> list[str]:
    """Coarse tags for filtering and balance (never empty: 'cruise' when nothing else applies)."""
    tags = []
    if scene.ego.speed < 0.5:
        tags.append("stopped")
        if chain.light.startswith("red") and chain.final == "keep_in_place":
            tags.append("waiting_at_red")
    if chain.light != "unknown":
        tags.append(f"signal_{chain.light.split('_')[0]}")
    if chain.preliminary != "straight":
        tags.append("curve_ahead")
    if "lane_change" in chain.final:
        tags.append("lane_change")
    if chain.speed_limit == "exceeded":
        tags.append("speeding")
    if chain.collisions:
        tags.append("collision_" + ("critical" if any(n.level == "critical" for n in chain.collisions) else "caution"))
    if any(o.category in VRU and np.hypot(o.agent.x, o.agent.y) < 20.0 for o in objects):
        tags.append("vru_near")
    ahead = [o for o in objects if o.agent.x > 0.0 and abs(o.agent.y) < 2.0]  # within 2 m of the ego's axis
    if any(o.category in VRU and o.agent.x < 20.0 for o in ahead):
        tags.append("vru_ahead")
    if any(o.agent.x < 30.0 for o in ahead):
        tags.append("lead_vehicle")
    return tags or ["cruise"]


def dedupe_key(record: dict) -> str:
    """Identical for frames that differ only below one unit in every number (a queue at a red light)."""
    coarse = _NUMBER.sub(lambda m: str(round(float(m.group()))), record["input"] + "\n" + record["output"])
    return hashlib.blake2b(coarse.encode(), digest_size=8).hexdigest()


def _record(scene: Scene, future: np.ndarray, previous: np.ndarray | None, settings: PromptSettings,
            options: SampleOptions, meta: dict) -> dict:
    objects = select_objects(scene, settings, options.category_correction)
    chain = label_chain(scene, objects, future, settings)
    return {
        "instruction": settings.instruction(),
        "input": render_input(scene, objects, settings, previous),
        "output": render_output(chain if options.chain else None, future, settings, options.steps, scene),
        "meta": {**meta, "time": round(scene.time, 2), "final_action": chain.final,
                 "tags": scenario_tags(scene, chain, objects)},
    }


def labelled_samples(scenes: list[Scene], labels: list[np.ndarray], settings: PromptSettings,
                     options: SampleOptions, meta: dict) -> list[dict]:
    """One sample per planning instant, its response the label plan (poses in that scene's ego frame)."""
    return [_record(scene, poses, None, settings, options, {**meta, "label": "rule"})
            for scene, poses in zip(scenes, labels)]


def episode_samples(scenes: list[Scene], settings: PromptSettings, options: SampleOptions, meta: dict) -> list[dict]:
    """The samples of one episode's planning instants, in time order."""
    futures = expert_futures(scenes)
    index_of_tick = {_tick(s.time): i for i, s in enumerate(scenes)}
    records = []
    for i, future in futures.items():
        scene = scenes[i]
        previous = None
        if options.previous_plan:
            j = index_of_tick.get(_tick(scene.time) - 1)
            if j is None or j not in futures:
                continue
            prev_world = geometry.poses_from_frame(futures[j], _origin(scenes[j]))  # its plan, t ... t + 7.5 s
            previous = geometry.poses_to_frame(prev_world, _origin(scene))
        records.append(_record(scene, future, previous, settings, options, meta))
    return records


def recovery_hold(seed: int) -> SpeedHold:
    """The slow-down of a recovery episode: from the take-over on, long enough to brake from a city speed and
    creep for 2 s (the prompt's history) before the release; a stop in 3 of 10 seeds, else 0.2-2.5 m/s."""
    rng = random.Random(seed)
    speed = 0.0 if rng.random() < 0.3 else round(rng.uniform(0.2, 2.5), 2)
    return SpeedHold(start=0.0, duration=round(rng.uniform(5.5, 8.0), 1), speed=speed)


def after_release(records: list[dict], start: float, hold: SpeedHold) -> list[dict]:
    """The records of the RECOVERY_WINDOW after the hold's release (`start`: the take-over's sim time), each with
    its seconds since the release in its meta."""
    release = start + hold.end
    kept = [r for r in records if release - 1e-6 <= r["meta"]["time"] < release + RECOVERY_WINDOW - 1e-6]
    for r in kept:
        r["meta"]["released"] = round(r["meta"]["time"] - release, 2)
    return kept


def _origin(scene: Scene) -> tuple[float, float, float]:
    return scene.ego_world.x, scene.ego_world.y, scene.ego_world.yaw


# ---------------------------------------------------------------- one episode in a worker process
def route_for(network: Network, seed: int):
    """The network's named routes in turn: seed k drives route k mod (number of routes)."""
    routes = list(network.routes.values())
    return routes[seed % len(routes)]


def shard_path(out: Path, network: Network, seed: int) -> Path:
    return out / SHARD_DIR / f"{network.name}__s{seed}.jsonl"


def run_episode(task: tuple[DatasetJob, Network, int], decoder=None) -> dict:
    """Drive one expert episode and write its shard; returns what happened (counts, status). With a driver,
    `decoder` (a planning service's client) answers its prompts instead of a model loaded here."""
    from agent.episode import Episode, EpisodeConfig
    from agent.planners.simple import ExpertPlanner

    job, network, seed = task
    cpu_start = time.process_time()
    settings = load_prompts(job.prompts)
    route = route_for(network, seed)
    hold = recovery_hold(seed) if job.recoveries else None
    config = EpisodeConfig(network=network, route=route, seed=seed, duration=job.duration, warmup=job.warmup,
                           expert_speed_factor=settings.rules.speed_limit_fraction,
                           expert_holds=(hold,) if hold else ())
    meta = {"network": network.name, "route": route.name, "seed": seed, "split": split_of(seed)}
    if job.driver is None and not job.lapses:
        collector = SceneCollector()
        result = Episode(config, ExpertPlanner(), (collector,)).run()
        records = episode_samples(collector.scenes, settings, job.options, meta)
        if hold and collector.scenes:
            records = after_release(records, collector.scenes[0].time, hold)
    else:
        labeller = RuleLabeller(settings)
        if job.driver is not None:
            from agent.planners.llm import LLMPlanner

            driver = LLMPlanner(model=job.driver, mode="raw", decoder=decoder)  # it reads the prompts it trained on
        else:
            driver = LapsingRulePlanner(lapse_schedule(seed), settings)
        result = Episode(config, driver, (labeller,)).run()
        records = labelled_samples(labeller.scenes, labeller.labels, settings, job.options, meta)
        if job.lapses:
            records = around_lapses(records, driver.lapses, labeller.first_collision)
    write_shard(job, network, seed, records, result.status, result.reason, time.process_time() - cpu_start)
    return {"network": network.name, "seed": seed, "samples": len(records), "status": result.status,
            "reason": result.reason}


def write_shard(job: DatasetJob, network: Network, seed: int, records: list[dict], status: str, reason: str,
                cpu_seconds: float) -> None:
    """An episode's samples and a last line with how it ended, written whole or not at all."""
    path = shard_path(job.out, network, seed)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        for record in records:
            f.write(json.dumps({**record, "_key": dedupe_key(record)}) + "\n")
        f.write(json.dumps({"_episode": {"status": status, "reason": reason, "cpu_seconds": cpu_seconds}}) + "\n")
    os.replace(tmp, path)


def run_episode_task(task: dict) -> dict:
    """One episode as a worker-pool task (eval.jobs.tasks.execute); its LLM driver asks the planning service if the
    task names one."""
    from eval.jobs.planning_service import client_for

    return run_episode((task["job"], task["network"], task["seed"]), client_for(task))


# ---------------------------------------------------------------- the whole job
def prepare_out(job: DatasetJob) -> list[tuple[Network, int]]:
    """Create the output folder; keep shards made with the same fingerprint; the episodes still to drive."""
    shards = job.out / SHARD_DIR
    manifest = shards / MANIFEST
    fingerprint = job.fingerprint()
    if manifest.is_file() and json.loads(manifest.read_text()).get("fingerprint") != fingerprint:
        shutil.rmtree(shards)  # made with other prompts or options: not reusable
    shards.mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps({"fingerprint": fingerprint}) + "\n")
    return [(net, seed) for net in job.networks for seed in job.seeds if not shard_path(job.out, net, seed).is_file()]


def drive_episodes(job: DatasetJob, todo: list[tuple[Network, int]], progress=None) -> list[dict]:
    """Run the missing episodes on `job.workers` processes (libsumo: one simulation per process); with several, an
    LLM driver decodes in one planning service that batches the episodes' calls. An episode whose worker crashed,
    timed out or raised gets a shard without samples that says so."""
    from eval.jobs.planning_service import REPORT_FILE, ServiceProcess
    from eval.jobs.pool import run_local

    results = []
    if job.workers <= 1:
        for net, seed in todo:
            results.append(run_episode((job, net, seed)))
            if progress:
                progress(results[-1])
        return results
    tasks = [{"kind": "dataset", "key": f"dataset|{net.name}|{seed}", "job": job, "network": net, "seed": seed}
             for net, seed in todo]
    service = ServiceProcess(str(job.driver), None, slots=job.workers) if job.driver is not None else None
    try:
        for task, res in run_local(tasks, job.workers, EPISODE_TIMEOUT, TASKS_PER_WORKER,
                                   prepare=service.attach if service else None):
            if "samples" not in res:
                reason = f"{res.get('status', 'error')}: {res.get('reason', '')}"
                write_shard(job, task["network"], task["seed"], [], "error", reason, 0.0)
                res = {"network": task["network"].name, "seed": task["seed"], "samples": 0, "status": "error",
                       "reason": reason}
            results.append(res)
            if progress:
                progress(res)
    finally:
        if service is not None:
            service.stop()
            service.write_report(job.out / REPORT_FILE)
    return results


def merge(job: DatasetJob) -> tuple[dict[str, list[dict]], dict]:
    """Read every shard of the job, keep the frames with a kept tag, dedupe within each split; (records per split,
    episode statistics). Shards hold every frame, so one set of episodes serves any `keep_tags`."""
    kept: dict[str, list[dict]] = {s: [] for s in SPLITS}
    seen: dict[str, set[str]] = {s: set() for s in SPLITS}
    stats: Counter = Counter()
    keep = set(job.keep_tags)
    for net in job.networks:
        for seed in job.seeds:
            path = shard_path(job.out, net, seed)
            if not path.is_file():
                stats["missing"] += 1
                continue
            for line in path.read_text(encoding="utf-8").splitlines():
                row = json.loads(line)
                if "_episode" in row:
                    stats[f"episodes_{row['_episode']['status']}"] += 1
                    stats["cpu_seconds"] += row["_episode"].get("cpu_seconds", 0.0)
                    continue
                stats["frames"] += 1
                if keep and not keep & set(row["meta"]["tags"]):
                    stats["not_kept"] += 1
                    continue
                split, key = row["meta"]["split"], row.pop("_key")
                if key in seen[split]:
                    stats["duplicates"] += 1
                    continue
                seen[split].add(key)
                kept[split].append(row)
    return kept, dict(stats)


def token_stats(records: list[dict], settings: PromptSettings) -> dict:
    """Prompt + response tokens per sample with the default tokenizer (or why they were not counted)."""
    from agent.instruct.tokenizer import count_tokens, load_default_tokenizer

    tokenizer, why = load_default_tokenizer()
    if tokenizer is None:
        return {"tokenizer": None, "reason": why}
    texts = [settings.prompt(r["instruction"], r["input"], r["output"]) for r in records]
    counts = np.array(count_tokens(tokenizer, texts)) if texts else np.zeros(0)
    if not len(counts):
        return {"tokenizer": "SmolLM2-135M-Instruct", "samples": 0}
    q = np.percentile(counts, [5, 25, 50, 75, 95]).round(1)
    output_counts = np.array(count_tokens(tokenizer, [r["output"] for r in records]))
    return {"tokenizer": "SmolLM2-135M-Instruct", "samples": int(len(counts)), "mean": round(float(counts.mean()), 1),
            "p5": q[0], "p25": q[1], "median": q[2], "p75": q[3], "p95": q[4], "max": int(counts.max()),
            "min": int(counts.min()), "output_median": float(np.median(output_counts)),
            "instruction": count_tokens(tokenizer, [records[0]["instruction"]])[0]}


def write_splits(job: DatasetJob, kept: dict[str, list[dict]]) -> None:
    for split, records in kept.items():
        tmp = job.out / f"{split}.jsonl.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            for record in records:
                f.write(json.dumps(record) + "\n")
        os.replace(tmp, job.out / f"{split}.jsonl")


def summarize(job: DatasetJob, kept: dict[str, list[dict]], stats: dict, wall: float, driven: int) -> dict:
    settings = load_prompts(job.prompts)
    every = [r for split in SPLITS for r in kept[split]]
    balance = Counter(r["meta"]["final_action"] for r in every)
    total = len(every)
    return {
        "samples": {s: len(kept[s]) for s in SPLITS} | {"total": total},
        "frames": stats.get("frames", 0), "duplicates_dropped": stats.get("duplicates", 0),
        "keep_tags": list(job.keep_tags), "frames_without_kept_tags": stats.get("not_kept", 0),
        "episodes": {k.removeprefix("episodes_"): v for k, v in stats.items() if k.startswith("episodes_")},
        "episodes_driven_now": driven, "wall_seconds": round(wall, 1),
        "samples_per_second": round(total / wall, 1) if wall > 0 and driven else None,
        "episode_cpu_seconds": round(stats.get("cpu_seconds", 0.0), 1),  # in the workers, whatever else runs
        "final_action_balance": {a: balance.get(a, 0) for a in FINAL_ACTIONS},
        "tokens": token_stats(every, settings),
        "options": asdict(job.options), "prompts": str(job.prompts), "duration": job.duration,
        "networks": [n.name for n in job.networks], "seeds": [min(job.seeds), max(job.seeds), len(job.seeds)],
    }


def check_held_out(job: DatasetJob) -> None:
    """A ConfigError when the job would drive a bundled network with a seed of the held-out evaluation suite."""
    from agent.networks import bundled_networks
    from eval.scenarios.suite import HELD_OUT_SUITE, held_out_seeds

    bundled, held = bundled_networks(), held_out_seeds()
    for net in job.networks:
        if net.name in bundled:
            clash = sorted(held.get(net.name, set()) & set(job.seeds))
            if clash:
                raise ConfigError(f"seed {clash[0]} on network '{net.name}' is held out for the {HELD_OUT_SUITE} "
                                  f"suite (its seeds: {', '.join(map(str, sorted(held[net.name])))}); choose others")


def build(job: DatasetJob, progress=None) -> dict:
    """Drive what is missing, merge, write the splits and summary.json; returns the summary."""
    check_held_out(job)
    start = time.perf_counter()
    todo = prepare_out(job)
    drive_episodes(job, todo, progress)
    kept, stats = merge(job)
    write_splits(job, kept)
    summary = summarize(job, kept, stats, time.perf_counter() - start, len(todo))
    (job.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
