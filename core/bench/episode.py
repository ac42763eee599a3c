"""One closed-loop episode: simulator + navigator, the cycle of architecture.md.

Metrics (JSON keys of ``nfnav run --json``):
- ``success``: the navigator stopped at the goal and the true distance is within
  ``success_radius_m``; ``collisions``: contact episodes counted by the simulator;
- ``time_s``, ``steps``, ``path_length_m`` (sum of true displacements), ``final_distance_m``;
- ``steer_variation_rad``: sum over steps of |change of steering|, where steering is the
  commanded steering angle for car-like robots and the commanded yaw rate times 1 s for
  skid-steer robots (so controllers on the same robot compare like with like);
- ``control_power``: the thesis's cumulative "power" with voltage proportional to the
  control action: sum over steps of (u_v^2 + u_s^2) * dt, with u_v = speed / cruise speed
  and u_s = steering / maximum steering (car) or yaw rate / maximum yaw rate (skid); in s;
- ``step_time_us``: median and 99th percentile of the navigator's step (wall clock);
- ``pose``: what the navigator drove on, ``"truth"`` (the simulator's pose) or ``"estimate"``
  (the localiser fed by the simulated encoders, IMU and RSSI: :mod:`core.sim.sensors`);
- ``pose_rmse_m`` and ``heading_rmse_deg``: RMS over the control cycles of the distance between
  the pose the navigator saw and the true pose at that moment, and of the wrapped heading
  difference. Always present: exactly 0 when the navigator drives on the truth.
- ``min_clearance_m``: the smallest footprint-to-obstacle distance seen over the run
  (:meth:`core.sim.Simulator.clearance_m`, 0 while touching), sampled at the start, after
  every ``clearance_every`` steps (5 by default; 0 never samples and gives ``null``) and at
  every step in contact (a query costs about 160 us, some 60 % of a P3-AT step on BARN, hence
  the option);
- ``spl``: success weighted by path length, ``success * L / max(path, L)`` with ``L`` the
  reference (shortest) path length; ``null`` unless the caller supplies ``L``;
- ``barn_score``: BARN's per-run score (:mod:`core.bench.barn`), only in BARN runs;
- ``planner`` (``none`` / ``grid`` / ``map``), ``replans`` (plans made, 0 without a
  planner), ``plan_length_m`` (the length of the last plan, ``null`` without one),
  ``recoveries`` and ``plan_status`` (the planner's last state and, when it gave up, why:
  ``plan_reason``).

``end_within_m`` and ``end_on_collision`` (for protocols such as BARN's) end the episode as
soon as the true distance to the goal is within that radius (a success, whatever the
navigator thinks) or at the first contact.

An ``observer`` (:class:`CycleObserver`, e.g. :class:`core.record.EpisodeRecorder`) sees the
loop at the start, every cycle before its command is sent, and the reason the episode ended
(``goal reached``, ``within radius``, ``collision``, ``time limit``); it only reads, so
results are the same with or without one. A ``driver`` (:class:`Driver`: an operator's
stand-in, e.g. the scripted experts of :mod:`core.learn.expert`) drives instead of the
navigator: its command is the loop's override every cycle it gives one, while the navigator
still steps (its grid, forces and mode keep up, and a recording marks the cycles as
overridden), the way teleoperation works in the console.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol

import numpy as np

from core.loc.localiser import LocaliserParams
from core.loop import ControlLoop, Cycle, make_onboard_localisation
from core.maps.model import Goal, Map, StartPose
from core.nav.base import Navigator
from core.robots import RobotSpec
from core.sim import SimConfig, Simulator
from core.types import Command, FloatArray, Pose2D, wrap_angle

PoseSource = Literal["truth", "estimate"]
POSE_SOURCES: tuple[PoseSource, ...] = ("truth", "estimate")


class CycleObserver(Protocol):
    """Watches an episode (a recorder); must not change the loop, the simulator or the
    navigator."""

    def on_start(self, loop: ControlLoop) -> None: ...

    def on_cycle(self, loop: ControlLoop, cycle: Cycle) -> None: ...

    def on_end(self, loop: ControlLoop, reason: str) -> None: ...


class Driver(Protocol):
    """Drives in the navigator's place: ``command`` is called once per cycle before the
    navigator steps; a command overrides the navigator's, None lets the navigator drive."""

    def command(self, loop: ControlLoop) -> Command | None: ...


@dataclass(frozen=True, slots=True)
class EpisodeConfig:
    control_period_s: float = 0.1
    max_time_s: float = 300.0
    success_radius_m: float = 0.5
    record: bool = False
    record_explain: bool = False
    end_within_m: float | None = None
    end_on_collision: bool = False
    clearance_every: int = 5


@dataclass(slots=True)
class Trace:
    """Per-step records of an episode (when ``EpisodeConfig.record``)."""

    time_s: list[float] = field(default_factory=list)
    x_m: list[float] = field(default_factory=list)
    y_m: list[float] = field(default_factory=list)
    heading_rad: list[float] = field(default_factory=list)
    speed_mps: list[float] = field(default_factory=list)
    turn_rate_radps: list[float] = field(default_factory=list)
    steering: list[float] = field(default_factory=list)
    step_time_us: list[float] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    power: list[float] = field(default_factory=list)


@dataclass(slots=True)
class EpisodeResult:
    success: bool
    collisions: int
    time_s: float
    path_length_m: float
    final_distance_m: float
    steps: int
    steer_variation_rad: float
    control_power: float
    step_time_us: dict[str, float]
    controller: str
    robot: str
    map: str
    seed: int
    escapes: int
    start: str = ""
    goal: str = ""
    noise: str = "none"
    trace: Trace | None = None
    pose: PoseSource = "truth"
    pose_rmse_m: float = 0.0
    heading_rmse_deg: float = 0.0
    min_clearance_m: float = math.inf
    spl: float | None = None
    barn_score: float | None = None
    planner: str = "none"
    replans: int = 0
    plan_length_m: float | None = None
    recoveries: int = 0
    plan_status: str = ""
    plan_reason: str = ""
    sensors: str = "sonar"

    @property
    def label(self) -> str:
        """The controller, with ``+planner`` under a planner (``bbfh+map``) and ``/sensors``
        beyond the sonar (``bbfh+grid/laser``): the summaries' and tables' group."""
        name = self.controller if self.planner == "none" else f"{self.controller}+{self.planner}"
        return name if self.sensors == "sonar" else f"{name}/{self.sensors}"

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "success": self.success,
            "collisions": self.collisions,
            "time_s": round(self.time_s, 3),
            "path_length_m": round(self.path_length_m, 3),
            "final_distance_m": round(self.final_distance_m, 3),
            "steps": self.steps,
            "steer_variation_rad": round(self.steer_variation_rad, 4),
            "control_power": round(self.control_power, 4),
            "step_time_us": {k: round(v, 1) for k, v in self.step_time_us.items()},
            "controller": self.controller,
            "robot": self.robot,
            "map": self.map,
            "seed": self.seed,
            "escapes": self.escapes,
            "start": self.start,
            "goal": self.goal,
            "noise": self.noise,
            "pose": self.pose,
            "pose_rmse_m": round(self.pose_rmse_m, 4),
            "heading_rmse_deg": round(self.heading_rmse_deg, 4),
            "min_clearance_m": (
                round(self.min_clearance_m, 4) if math.isfinite(self.min_clearance_m) else None
            ),
            "spl": None if self.spl is None else round(self.spl, 4),
            "planner": self.planner,
            "replans": self.replans,
            "plan_length_m": None if self.plan_length_m is None else round(self.plan_length_m, 3),
            "recoveries": self.recoveries,
            "plan_status": self.plan_status,
            "plan_reason": self.plan_reason,
            "sensors": self.sensors,
        }
        if self.barn_score is not None:
            out["barn_score"] = round(self.barn_score, 4)
        return out

    def with_reference(self, reference_m: float | None) -> EpisodeResult:
        """This result with ``spl`` set from a reference path length (m), or left ``None``."""
        if reference_m is None:
            return self
        spl = reference_m / max(self.path_length_m, reference_m) if self.success else 0.0
        return replace(self, spl=spl)


def steering_measure(command: Command, robot: RobotSpec) -> tuple[float, float]:
    """(steering for the variation metric, normalised steering for the power metric)."""
    if robot.drive == "ackermann":
        if command.steering_rad is not None:
            gamma = command.steering_rad
        elif abs(command.speed_mps) > 1e-6:
            gamma = math.atan(command.turn_rate_radps * robot.wheelbase_m / command.speed_mps)
        else:
            gamma = 0.0
        return gamma, gamma / robot.max_steering_rad
    w = command.turn_rate_radps
    return w * 1.0, w / robot.max_turn_rate_radps


def run_episode(
    world_map: Map,
    robot: RobotSpec,
    start: StartPose,
    goal: Goal,
    navigator: Navigator,
    sim_config: SimConfig | None = None,
    config: EpisodeConfig | None = None,
    noise_label: str = "none",
    pose_source: PoseSource = "truth",
    observer: CycleObserver | None = None,
    driver: Driver | None = None,
    localiser_params: LocaliserParams | None = None,
) -> EpisodeResult:
    """Run until the navigator reports the goal or ``max_time_s``; see the module docstring.

    With ``pose_source="estimate"`` the sensors' noise is seeded from the simulator's seed,
    and the localiser runs on ``localiser_params`` (default: the onboard rig's).
    """
    if pose_source not in POSE_SOURCES:
        raise ValueError(f"pose_source must be one of {POSE_SOURCES}, got {pose_source!r}")
    cfg = config or EpisodeConfig()
    sim_cfg = sim_config or SimConfig()
    start_pose = Pose2D(start.x_m, start.y_m, start.heading_rad)
    sim = Simulator(world_map, robot, start_pose, sim_cfg)
    navigator.reset(world_map)
    localisation = None
    if pose_source == "estimate":
        # A stream of its own so the sensors never disturb the simulator's sonar noise.
        rng = np.random.default_rng(np.random.SeedSequence([sim_cfg.seed, 0x10C]))
        localisation = make_onboard_localisation(
            world_map, robot, start_pose, rng, localiser_params=localiser_params
        )
    loop = ControlLoop(sim, navigator, (goal.x_m, goal.y_m), cfg.control_period_s, localisation)
    sq_pos = 0.0
    sq_heading = 0.0
    n_cycles = 0
    trace = Trace() if cfg.record else None
    step_times: list[float] = []
    path = 0.0
    steer_var = 0.0
    power = 0.0
    last_steer: float | None = None
    prev = sim.pose
    steps = 0
    # clearance_every = 0: never sampled (profiling the loop itself); min_clearance_m is null.
    every = cfg.clearance_every
    min_clear = sim.clearance_m() if every > 0 else math.inf
    ended_within = False
    end_reason = "time limit"
    if observer is not None:
        observer.on_start(loop)
    for _ in range(math.ceil(cfg.max_time_s / cfg.control_period_s)):
        # A cycle that finds the goal reached sends nothing: the episode ends there.
        override = driver.command(loop) if driver is not None else None
        cycle = loop.cycle(override, act=False)
        if observer is not None:
            observer.on_cycle(loop, cycle)
        step_times.append(cycle.step_time_us)
        seen, true = cycle.observation.pose, cycle.true_pose
        sq_pos += (seen.x_m - true.x_m) ** 2 + (seen.y_m - true.y_m) ** 2
        sq_heading += wrap_angle(seen.heading_rad - true.heading_rad) ** 2
        n_cycles += 1
        if cycle.goal_reached:
            end_reason = "goal reached"
            break
        command = cycle.command
        loop.act(command)
        steps += 1
        steer, steer_norm = steering_measure(command, robot)
        u_v = command.speed_mps / robot.cruise_speed_mps
        power += (u_v * u_v + steer_norm * steer_norm) * cfg.control_period_s
        if last_steer is not None:
            steer_var += abs(steer - last_steer)
        last_steer = steer
        pose = sim.pose
        path += math.hypot(pose.x_m - prev.x_m, pose.y_m - prev.y_m)
        prev = pose
        # A contact always samples (clearance 0), so sparse sampling never hides a collision.
        if every > 0 and (steps % every == 0 or sim.in_contact):
            min_clear = min(min_clear, sim.clearance_m())
        if trace is not None:
            trace.time_s.append(sim.time_s)
            trace.x_m.append(pose.x_m)
            trace.y_m.append(pose.y_m)
            trace.heading_rad.append(pose.heading_rad)
            trace.speed_mps.append(command.speed_mps)
            trace.turn_rate_radps.append(command.turn_rate_radps)
            trace.steering.append(steer)
            trace.step_time_us.append(cycle.step_time_us)
            trace.power.append(power)
            if cfg.record_explain:
                trace.mode.append(str(navigator.explain().get("mode", "")))
        if cfg.end_on_collision and sim.collisions > 0:
            end_reason = "collision"
            break
        if cfg.end_within_m is not None and (
            pose.distance_to(goal.x_m, goal.y_m) <= cfg.end_within_m
        ):
            ended_within = True
            end_reason = "within radius"
            break
    if observer is not None:
        observer.on_end(loop, end_reason)
    final = sim.pose.distance_to(goal.x_m, goal.y_m)
    times: FloatArray = np.asarray(step_times) if step_times else np.zeros(1)
    explain = navigator.explain()
    escape = explain.get("escape")
    escapes = int(escape.get("count", 0)) if isinstance(escape, dict) else 0
    plan = explain.get("plan")
    plan = plan if isinstance(plan, dict) else {}
    plan_length = plan.get("plan_length_m")
    return EpisodeResult(
        success=bool((ended_within or navigator.goal_reached) and final <= cfg.success_radius_m),
        collisions=sim.collisions,
        time_s=sim.time_s,
        path_length_m=path,
        final_distance_m=final,
        steps=steps,
        steer_variation_rad=steer_var,
        control_power=power,
        step_time_us={
            "median": float(np.median(times)),
            "p99": float(np.percentile(times, 99)),
        },
        controller=navigator.name,
        robot=robot.name,
        map=world_map.name,
        seed=sim_cfg.seed,
        escapes=escapes,
        start=start.name,
        goal=goal.name,
        noise=noise_label,
        trace=trace,
        pose=pose_source,
        pose_rmse_m=math.sqrt(sq_pos / max(n_cycles, 1)),
        heading_rmse_deg=math.degrees(math.sqrt(sq_heading / max(n_cycles, 1))),
        min_clearance_m=min_clear,
        planner=str(plan.get("planner", "none")),
        replans=int(plan.get("replans", 0)),
        plan_length_m=float(plan_length) if isinstance(plan_length, int | float) else None,
        recoveries=int(plan.get("recoveries", 0)),
        plan_status=str(plan.get("status", "")),
        plan_reason=str(plan.get("reason", "")),
    )
