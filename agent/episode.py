"""One closed-loop episode: SUMO warms the ego up (the expert), then the planner drives it through moveToXY."""
from __future__ import annotations

import json
import math
import random
import time as wallclock
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from agent import geometry
from agent.follower import TrajectoryFollower
from agent.monitors import default_monitors, summarize
from agent.networks import EgoRoute, Network
from agent.planners.base import Planner
from agent.scene import EgoTrack, RouteTracker, SceneBuilder, category_of
from agent.sim import STEP_LENGTH, BackgroundRecord, RemoteSumo, Simulation, SimulationEnded, SimulationError
from agent.types import Event, Neighbors, Plan, Pose, Scene, SpeedHold, StepFrame

INSERT_TIMEOUT = 120.0  # s of sim time to wait for SUMO to insert the ego
ROUTE_END_MARGIN = 10.0  # m before the end of the route at which the episode ends (the route is done)
AUTO_DEPART_DELAY = 20.0  # s after the scenario's begin at which an auto-routed ego departs
MIN_AUTO_ROUTE = 300.0  # m
BACKGROUND_LEAD = 3.0  # s before start_time from which a replayed background is placed (before that it is absent)


@dataclass(frozen=True)
class EpisodeConfig:
    """What to drive: a network, a route (None = auto), a seed and the durations."""

    network: Network
    route: EgoRoute | None
    seed: int = 0
    duration: float = 60.0  # s of planner control
    warmup: float = 3.0  # s SUMO drives the ego after insertion (gives the planner a history)
    replan_period: float = 0.5  # s between planner calls
    gui: bool = False
    start_time: float | None = None  # sim time (s) of take-over; SUMO drives the ego until then (replaces warmup)
    replay: Mapping[int, list[BackgroundRecord]] | None = None  # step -> recorded vehicles and persons, placed as
    # recorded (none from the demand) from BACKGROUND_LEAD before start_time on (earlier they would only cost time:
    # nothing is measured before the start); the ego follows its record until start_time, and all along when the
    # planner does not drive (the expert replays its own log)
    record_background: bool = False  # keep every step's vehicles and persons in Episode.background_log (for a replay)
    expert_speed_factor: float = 1.0  # SUMO's driver of the ego aims at this fraction of the lane limit
    sumo_output: Path | None = None  # where SUMO's log and the scenario's own outputs go (default: nowhere kept)
    verbose: bool = False  # SUMO's console text on the console too
    ego_vehicle: str | None = None  # a vehicle of the scenario's demand to take over once it departs (its route
    # becomes the ego's; `route` is then unused)
    ego_depart: float | None = None  # when that vehicle departs, if known (the wait for it counts from there)
    remote: RemoteSumo | None = None  # drive inside a SUMO another program runs (TraCI) instead of starting one
    expert_holds: tuple[SpeedHold, ...] = ()  # when the planner does not drive and nothing is replayed: slow-downs
    # of SUMO's driver (the dataset's recoveries from low speed)


@dataclass
class EpisodeResult:
    """Outcome of one episode: metrics (deterministic for a seed), timing (wall clock) and events."""

    status: str  # 'completed', 'route_complete', 'ego_lost', 'sumo_ended', 'interrupted', 'error'
    reason: str
    metrics: dict[str, Any]
    timing: dict[str, Any]
    events: list[Event] = field(default_factory=list)


def pick_auto_route(sim: Simulation, seed: int) -> EgoRoute:
    """A drivable ego route from the scenario's own demand, else a random valid route of useful length."""
    rng = random.Random(seed)
    drivable_edges = {ln.edge_id for ln in sim.roadmap.lanes.values() if ln.drivable and not ln.internal}

    def usable(edges: list[str]) -> bool:
        return (len(edges) >= 2 and all(e in drivable_edges for e in edges)
                and sum(sim.edge_length(e) for e in edges) >= MIN_AUTO_ROUTE)

    candidates = [r for r in sim.demand_routes() if usable(r)]
    if not candidates:
        edges = sorted(drivable_edges)
        for _ in range(300):
            route = sim.find_route(rng.choice(edges), rng.choice(edges))
            if usable(route):
                candidates = [route]
                break
    if not candidates:
        raise SimulationError(f"no drivable route of at least {MIN_AUTO_ROUTE:.0f} m found in the scenario")
    edges = rng.choice(candidates[:10])
    return EgoRoute("auto", tuple(edges), sim.time + AUTO_DEPART_DELAY, "picked from the scenario's demand")


class EpisodeObserver(Protocol):
    """Receives what happens in an episode (logs, dataset builders, renderers). Every method is optional."""

    def on_plan(self, scene: Scene, plan: Plan | None, origin: tuple[float, float, float]) -> None:
        """At each planning instant (every replan period; for the expert too, with plan None)."""

    def on_step(self, frame: StepFrame, events: list[Event]) -> None:
        """After each simulation step."""


class SceneRecorder:
    """An episode observer that keeps every Scene it is shown (one per planning instant)."""

    def __init__(self) -> None:
        self.scenes: list[Scene] = []

    def on_plan(self, scene: Scene, plan: Plan | None, origin: tuple[float, float, float]) -> None:
        self.scenes.append(scene)

    def on_step(self, frame: StepFrame, events: list[Event]) -> None:
        pass


class Episode:
    """Runs one episode and tells its observers about every plan and step."""

    def __init__(self, config: EpisodeConfig, planner: Planner, observers: tuple[EpisodeObserver, ...] = (),
                 should_stop: Callable[[], bool] | None = None):
        """`should_stop` is asked after every step; True ends the episode as 'interrupted' (with what it measured)."""
        self.config = config
        self.planner = planner
        self.observers = observers
        self.should_stop = should_stop or (lambda: False)
        self._monitors: list = []
        self._events: list[Event] = []
        self.latencies: list[float] = []  # s per planner call so far
        self._steps = 0
        self._net_file = None
        self.background_log: list[tuple[int, list[BackgroundRecord]]] = []

    def run(self) -> EpisodeResult:
        cfg = self.config
        start_wall = wallclock.perf_counter()
        try:
            sim = Simulation.attach(cfg.remote) if cfg.remote is not None else \
                Simulation(cfg.network.sumocfg, cfg.seed, gui=cfg.gui, demand_vehicles=cfg.replay is None,
                           output_dir=cfg.sumo_output, verbose=cfg.verbose)
        except SimulationError as exc:
            return self._result("error", str(exc), {}, [], [], start_wall, 0)
        self._net_file = sim.net_file
        try:
            return self._drive(sim, start_wall)
        except SimulationEnded as exc:  # attached: SUMO ended, so did the episode
            return self._result("sumo_ended", str(exc), self._metrics_so_far(), self._events, self.latencies,
                                start_wall, self._steps)
        except Exception as exc:  # SUMO, a planner or a bug: this episode ends with what it measured so far
            reason = str(exc) if isinstance(exc, SimulationError) else f"{type(exc).__name__}: {exc}"
            return self._result("error", reason, self._metrics_so_far(), self._events, self.latencies, start_wall,
                                self._steps)
        finally:
            sim.close()

    def _metrics_so_far(self) -> dict[str, Any]:
        metrics = summarize(self._monitors) if self._monitors else {}
        stats = getattr(self.planner, "stats", None)
        if self._monitors and stats is not None:
            metrics["planner_stats"] = stats()
        return metrics

    def _step(self, sim: Simulation, replay_ego: bool = False) -> None:
        """One simulation step, with the background (and during the warm-up the ego) replayed into it or recorded
        after it."""
        cfg = self.config
        if cfg.replay is not None:
            records = cfg.replay.get(round(sim.time / STEP_LENGTH) + 1, [])
            if cfg.start_time is None or sim.time >= cfg.start_time - BACKGROUND_LEAD - 1e-6:
                sim.replay_background(records)
            if replay_ego:
                sim.replay_ego(records)
        sim.step()
        if cfg.record_background:
            self.background_log.append((round(sim.time / STEP_LENGTH), sim.record_background()))

    # ------------------------------------------------------------ the loop
    def _drive(self, sim: Simulation, start_wall: float) -> EpisodeResult:
        cfg, planner = self.config, self.planner
        if cfg.ego_vehicle is not None:
            deadline = max(sim.time, cfg.ego_depart or 0.0) + INSERT_TIMEOUT
            missing = f"vehicle '{cfg.ego_vehicle}' did not appear within {INSERT_TIMEOUT:.0f} s"
            present = lambda: sim.adopt_ego(cfg.ego_vehicle)  # noqa: E731
        else:
            route = cfg.route or pick_auto_route(sim, cfg.seed)
            self.route = route
            sim.add_ego(list(route.edges), route.depart, cfg.expert_speed_factor)
            deadline, missing, present = route.depart + INSERT_TIMEOUT, \
                f"SUMO did not insert the ego within {INSERT_TIMEOUT:.0f} s", sim.ego_present
        while not present():
            if sim.time > deadline:
                return self._result("error", f"{missing} (t={sim.time:.1f}s)", {}, [], [], start_wall, 0)
            if self.should_stop():
                return self._result("interrupted", f"stopped at t={sim.time:.1f}s before the ego appeared", {}, [],
                                    [], start_wall, 0)
            self._step(sim)
        if cfg.ego_vehicle is not None:
            route = self.route = EgoRoute(cfg.ego_vehicle, sim.ego_route_ahead(), sim.time,
                                          "a vehicle of the scenario's demand")

        dt = STEP_LENGTH
        track = EgoTrack(dt)
        tracker = RouteTracker(sim.roadmap, list(route.edges), [sim.edge_length(e) for e in route.edges])
        builder = SceneBuilder(sim.roadmap)
        reading = sim.read_ego()
        track.append(reading.x, reading.y, reading.yaw, reading.speed)
        if cfg.start_time is not None and sim.time > cfg.start_time + 1e-6:
            return self._result("error", f"the ego entered at t={sim.time:.1f}s, after the start time "
                                         f"{cfg.start_time:.1f}s", {}, [], [], start_wall, 0)
        warmup = cfg.warmup if cfg.start_time is None else cfg.start_time - sim.time
        for _ in range(int(round(warmup / dt))):
            self._step(sim, replay_ego=True)
            if not sim.ego_present():
                return self._result("error", "the ego left the simulation during warm-up", {}, [], [], start_wall, 0)
            if self.should_stop():
                return self._result("interrupted", f"stopped at t={sim.time:.1f}s in the warm-up", {}, [], [],
                                    start_wall, 0)
            reading = sim.read_ego()
            track.append(reading.x, reading.y, reading.yaw, reading.speed)
            tracker.update(reading)

        drives = planner.drives_ego
        reset = getattr(planner, "reset", None)
        if reset is not None:
            reset()
        if drives:
            sim.take_over()
        sim.subscribe_ego()
        monitors = self._monitors = default_monitors(sim.roadmap)
        follower = TrajectoryFollower()
        progress_start = tracker.progress
        expected_route = tuple(route.edges)
        events, latencies = self._events, self.latencies
        status, reason = "completed", f"drove {cfg.duration:.0f} s"
        next_plan_time = takeover_time = sim.time
        holds = cfg.expert_holds if not drives and cfg.replay is None else ()
        held = None
        steps = 0
        for _ in range(int(round(cfg.duration / dt))):
            now = sim.time
            prev = track.last
            if holds:
                wanted = next((h.speed for h in holds if h.start <= now - takeover_time + 1e-6 < h.end), None)
                if wanted != held:
                    sim.hold_ego_speed(wanted)
                    held = wanted
            if (drives or self.observers) and now >= next_plan_time - 1e-6:
                scene = builder.build(now, reading, track, sim.read_neighbors(), tracker, sim.next_signal_timed(),
                                      sim.all_signal_states())
                origin = (reading.x, reading.y, reading.yaw)
                plan = None
                if drives:
                    t0 = wallclock.perf_counter()
                    plan = planner.plan(scene)
                    latencies.append(wallclock.perf_counter() - t0)
                    follower.set_plan(plan, origin, now, track.speed(), track.yaw_rate())
                next_plan_time = now + cfg.replan_period
                for obs in self.observers:
                    obs.on_plan(scene, plan, origin)
            if drives:
                x, y, yaw = follower.pose_at(now + dt)
                sim.move_ego(x, y, yaw, reading.length)
            self._step(sim, replay_ego=not drives)
            steps = self._steps = steps + 1
            if not sim.ego_present() or sim.teleported_or_removed():
                status, reason = "ego_lost", f"SUMO removed or teleported the ego at t={sim.time:.1f}s"
                break
            reading = sim.read_ego()
            if drives:
                speed = math.hypot(x - prev[0], y - prev[1]) / dt
                reading_xyyaw = (x, y, yaw)
            else:
                speed = reading.speed
                reading_xyyaw = (reading.x, reading.y, reading.yaw)
            track.append(*reading_xyyaw, speed)
            tracker.update(reading)
            if drives:
                expected_route = self._keep_route(sim, reading, tracker, expected_route)
            frame = self._frame(sim, builder, reading, reading_xyyaw, prev, speed, tracker, progress_start)
            step_events = [e for m in monitors for e in m.update(frame)]
            events += step_events
            for obs in self.observers:
                obs.on_step(frame, step_events)
            if tracker.remaining() < ROUTE_END_MARGIN:
                status, reason = "route_complete", f"reached the end of route '{route.name}'"
                break
            if self.should_stop():
                status, reason = "interrupted", f"stopped at t={sim.time:.1f}s"
                break
        return self._result(status, reason, self._metrics_so_far(), events, latencies, start_wall, steps)

    @staticmethod
    def _keep_route(sim: Simulation, reading, tracker: RouteTracker, expected: tuple[str, ...]) -> tuple[str, ...]:
        """Undo SUMO's route rewrites after off-route moves, so getNextTLS keeps seeing the route's signals."""
        current = sim.ego_route()
        if current == expected or reading.road_id != tracker.route[tracker.index]:
            return expected
        wanted = tuple(tracker.route[tracker.index:])
        sim.set_ego_route(list(wanted))
        return sim.ego_route()

    @staticmethod
    def _frame(sim: Simulation, builder: SceneBuilder, reading, pose, prev, speed: float,
               tracker: RouteTracker, progress_start: float) -> StepFrame:
        x, y, yaw = pose
        neighbors = sim.read_neighbors()
        if neighbors:
            arr = np.array([(n.x, n.y, n.yaw, n.speed, n.length, n.width) for n in neighbors])
            nb = Neighbors(tuple(n.id for n in neighbors), tuple(category_of(n.vclass) for n in neighbors),
                           *(arr[:, i] for i in range(6)))
        else:
            nb = Neighbors.empty()
        front_prev = geometry.center_to_front_bumper(prev[0], prev[1], prev[2], reading.length)
        front = geometry.center_to_front_bumper(x, y, yaw, reading.length)
        return StepFrame(
            time=sim.time, dt=STEP_LENGTH, ego=Pose(float(x), float(y), float(yaw)), ego_length=reading.length,
            ego_width=reading.width, ego_speed=speed, ego_front_prev=front_prev, ego_front=front,
            speed_limit=tracker.approach_limit, route_progress=tracker.progress - progress_start, neighbors=nb,
            stop_lines=builder.stop_line_candidates(reading, tracker, sim.signal_states),
            sumo_collisions=sim.collisions_with_ego(), signal_ahead=builder.signal_ahead(sim.next_signal()))

    def _result(self, status: str, reason: str, metrics: dict, events: list[Event], latencies: list[float],
                start_wall: float, steps: int) -> EpisodeResult:
        cfg = self.config
        route = getattr(self, "route", cfg.route)
        info = {"network": cfg.network.name, "route": route.name if route else "auto",
                "net_file": None if self._net_file is None else str(self._net_file),
                "route_edges": list(route.edges) if route else [], "seed": cfg.seed, "planner": self.planner.name,
                "status": status, "reason": reason, "steps": steps, "sim_seconds": round(steps * STEP_LENGTH, 2)}
        wall = wallclock.perf_counter() - start_wall
        lat = np.array(latencies) * 1000.0
        timing = {"wall_seconds": round(wall, 3), "steps_per_second": round(steps / wall, 1) if wall > 0 else 0.0,
                  "planner_calls": len(lat), "planner_ms": [round(float(v), 2) for v in lat],
                  "planner_ms_median": round(float(np.median(lat)), 3) if len(lat) else None,
                  "planner_ms_p95": round(float(np.percentile(lat, 95)), 3) if len(lat) else None,
                  "planner_ms_max": round(float(lat.max()), 3) if len(lat) else None}
        return EpisodeResult(status, reason, {**info, **metrics}, timing, events)


def write_outputs(result: EpisodeResult, out_dir: Path) -> None:
    """metrics.json (deterministic for a seed) and timing.json (wall clock) into out_dir."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
    (out_dir / "timing.json").write_text(json.dumps(result.timing, indent=2, sort_keys=True) + "\n")
