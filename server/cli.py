"""The ``nfnav`` command line: a stable, documented contract (see README).

    nfnav run   --map FILE [--start NAME|x,y,deg] [--goal NAME|x,y] [--robot p3at|car]
                [--controller bbfh] [--noise none|thesis|SPEC] [--seed N] [--max-time S]
                [--plot PNG] [--json] [--size WxH | --resolution M] [--pose truth|estimate]
                [--planner none|grid|map] [--beam-model cone|histogram]
    nfnav run   --backend p3at --port URL [--hub URL [--hard-iron X,Y,Z]] --map FILE ...
    nfnav bench [--maps DIR_OR_FILES...] [--worlds barn:DIR] [--robots ...]
                [--controllers ...] [--planners none,grid,map] [--noise ...] [--seeds N]
                [--workers N | --ray ADDRESS]
                [--max-time S] [--report DIR] [--json]
    nfnav bench --profile [--map FILE] [--json]

Exit status: 0 on success (for ``run``: the goal was reached), 1 when a run failed, 2 on
bad input (with a message on stderr saying what to change).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import cast

from core.bench.barn import BarnWorld, barn_table, default_barn_dir, load_barn
from core.bench.episode import EpisodeConfig, EpisodeResult, PoseSource, run_episode
from core.bench.ray_backend import ray_available
from core.bench.runner import (
    attach_references,
    default_maps_dir,
    make_barn_jobs,
    make_jobs,
    profile,
    run_jobs,
    summarise,
    with_sensors,
)
from core.maps import Goal, Map, StartPose, load_map
from core.maps.scenarios import load_real_scenarios
from core.nav.registry import controller_names
from core.plan.factory import BEAM_MODELS, make_controller
from core.plan.navigator import PLANNER_MODES
from core.robots import load_robot, robot_names
from core.sim import SimConfig, parse_noise
from core.sim.config import SENSOR_SETS, SensorSet
from core.types import Pose2D
from server.commands import COMMAND_MODULES

DEFAULT_MAP = "cluttered"


class UsageError(Exception):
    """Bad command-line input; the message says what to change."""


def _split(values: Sequence[str] | None, default: Sequence[str]) -> list[str]:
    if not values:
        return list(default)
    out: list[str] = []
    for v in values:
        out.extend(p for p in v.split(",") if p)
    return out


def _parse_size(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        w, h = (float(p) for p in text.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size {text!r}: expected WxH in metres, e.g. --size 16x16") from None
    return (w, h)


def resolve_map(
    spec: str, size: tuple[float, float] | None = None, resolution: float | None = None
) -> Map:
    """A map from a file path or the name of a built-in world (``maps/NAME.json``)."""
    path = Path(spec)
    if not path.exists():
        builtin = default_maps_dir() / f"{spec}.json"
        if builtin.exists():
            path = builtin
        else:
            names = sorted(p.stem for p in default_maps_dir().glob("*.json"))
            raise UsageError(
                f"--map {spec!r}: no such file, and not a built-in map "
                f"(built-in: {', '.join(names) or 'none'})"
            )
    try:
        return load_map(path, size_m=size, resolution_m=resolution)
    except (ValueError, OSError) as exc:
        raise UsageError(f"--map {spec}: {exc}") from exc


def _floats(text: str, n: int, flag: str, form: str) -> list[float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{flag} {text!r}: expected a name of the map or {form}")
    return vals


def resolve_start(world_map: Map, spec: str | None) -> StartPose:
    if spec is None:
        pairs = world_map.scenario_pairs()
        if pairs:
            return pairs[0][0]
        if world_map.starts:
            return world_map.starts[0]
        raise UsageError(f"map {world_map.name!r} has no start: give --start x,y,deg")
    if "," in spec:
        x, y, deg = _floats(spec, 3, "--start", "x,y,deg (metres, degrees)")
        return StartPose("cli", x, y, math.radians(deg))
    try:
        return world_map.start(spec)
    except KeyError as exc:
        raise UsageError(f"--start: {exc.args[0]}") from None


def resolve_goal(world_map: Map, spec: str | None, start: StartPose) -> Goal:
    if spec is None:
        for s, g in world_map.scenario_pairs():
            if s.name == start.name:
                return g
        if world_map.goals:
            return world_map.goals[0]
        raise UsageError(f"map {world_map.name!r} has no goal: give --goal x,y")
    if "," in spec:
        x, y = _floats(spec, 2, "--goal", "x,y (metres)")
        return Goal("cli", x, y)
    try:
        return world_map.goal(spec)
    except KeyError as exc:
        raise UsageError(f"--goal: {exc.args[0]}") from None


def _noise(spec: str) -> None:
    try:
        parse_noise(spec)
    except ValueError as exc:
        raise UsageError(f"--noise {spec!r}: {exc}") from None


def _robot(name: str) -> None:
    if name not in robot_names():
        raise UsageError(f"--robot {name!r}: choose one of {', '.join(robot_names())}")


def _controller(name: str) -> None:
    if name not in controller_names():
        raise UsageError(f"--controller {name!r}: choose one of {', '.join(controller_names())}")


def _planner(name: str, flag: str = "--planner") -> None:
    if name not in PLANNER_MODES:
        raise UsageError(f"{flag} {name!r}: choose one of {', '.join(PLANNER_MODES)}")


def _beam_model(name: str) -> None:
    if name not in BEAM_MODELS:
        raise UsageError(f"--beam-model {name!r}: choose one of {', '.join(BEAM_MODELS)}")


def _sim_config(noise: str, seed: int, sensors: str, robot_name: str) -> SimConfig:
    if sensors not in SENSOR_SETS:
        raise UsageError(f"--sensors {sensors!r}: choose one of {', '.join(SENSOR_SETS)}")
    if "laser" in sensors and load_robot(robot_name).laser is None:
        raise UsageError(
            f"--sensors {sensors}: robot {robot_name!r} has no laser (the p3at has one)"
        )
    return SimConfig(noise=parse_noise(noise), seed=seed, sensors=cast(SensorSet, sensors))


def cmd_run(args: argparse.Namespace) -> int:
    if args.backend == "p3at":
        return _run_on_p3at(args)
    if args.backend != "sim":
        raise UsageError(f"--backend {args.backend!r}: choose sim or p3at")
    robot_only = [f for f, v in (("--port", args.port), ("--hub", args.hub)) if v]
    if args.hard_iron is not None:
        robot_only.append("--hard-iron")
    if robot_only:
        raise UsageError(
            f"{', '.join(robot_only)}: for a robot; add --backend p3at (the simulator needs none)"
        )
    world_map = resolve_map(args.map, _parse_size(args.size), args.resolution)
    start = resolve_start(world_map, args.start)
    goal = resolve_goal(world_map, args.goal, start)
    robot_name = args.robot or world_map.robot
    _robot(robot_name)
    _controller(args.controller)
    _noise(args.noise)
    if args.max_time <= 0:
        raise UsageError(f"--max-time {args.max_time}: must be > 0 seconds")
    _planner(args.planner)
    _beam_model(args.beam_model)
    robot = load_robot(robot_name)
    nav = make_controller(args.controller, robot, args.planner, args.beam_model)
    sim_cfg = _sim_config(args.noise, args.seed, args.sensors, robot.name)
    pose: PoseSource = args.pose or ("estimate" if world_map.access_points else "truth")
    if pose == "estimate" and not world_map.access_points:
        print(
            f"nfnav: note: map {world_map.name!r} has no access points: the estimate runs on "
            "encoders and IMU only",
            file=sys.stderr,
        )
    ep_cfg = EpisodeConfig(max_time_s=args.max_time, record=args.plot is not None)
    res = run_episode(
        world_map,
        robot,
        start,
        goal,
        nav,
        sim_cfg,
        ep_cfg,
        noise_label=args.noise,
        pose_source=pose,
    )
    if args.plot:
        from core.bench.plot import plot_episodes

        plot_episodes(world_map, start, goal, [res], args.plot)
    if args.json:
        print(json.dumps(res.to_json()))
    else:
        _print_run(res)
        if args.plot:
            print(f"plot: {args.plot}")
    return 0 if res.success else 1


def _run_on_p3at(args: argparse.Namespace) -> int:
    """``run --backend p3at --port URL``: the same navigator on a real or emulated P3-AT."""
    from core.drivers.backend import P3ATRobot
    from core.drivers.errors import DriverError
    from core.robot_loop import make_hub_localisation, run_on_robot
    from server.settings import SettingsError, parse_vector

    if not args.port:
        raise UsageError(
            "--backend p3at needs --port URL: a device (/dev/ttyUSB0) or "
            "socket://127.0.0.1:8101 (nfnav emulate p3at --tcp 8101, MobileSim, AMRISim)"
        )
    world_map = resolve_map(args.map, _parse_size(args.size), args.resolution)
    start = resolve_start(world_map, args.start)
    goal = resolve_goal(world_map, args.goal, start)
    _controller(args.controller)
    if args.max_time <= 0:
        raise UsageError(f"--max-time {args.max_time}: must be > 0 seconds")
    try:
        hard_iron = parse_vector(args.hard_iron, "--hard-iron")
    except SettingsError as exc:
        raise UsageError(str(exc)) from None
    if args.hard_iron is not None and not args.hub:
        raise UsageError("--hard-iron is the hub magnetometer's offset: give --hub URL too")
    _planner(args.planner)
    _beam_model(args.beam_model)
    robot_spec = load_robot("p3at")
    nav = make_controller(args.controller, robot_spec, args.planner, args.beam_model)
    nav.reset(world_map)
    start_pose = Pose2D(start.x_m, start.y_m, start.heading_rad)
    try:
        robot = P3ATRobot.connect(args.port, hub_url=args.hub)
    except (DriverError, OSError) as exc:
        where = args.port + (f" (hub {args.hub})" if args.hub else "")
        print(f"nfnav: cannot connect to the P3-AT at {where}: {exc}", file=sys.stderr)
        return 1
    localisation = None
    if args.hub:
        localisation = make_hub_localisation(start_pose, world_map.access_points, None, hard_iron)
    try:
        res = run_on_robot(
            robot,
            robot_spec,
            nav,
            start_pose,
            (goal.x_m, goal.y_m),
            args.max_time,
            localisation=localisation,
        )
    finally:
        robot.close()
    out = {
        "success": res.success,
        "collisions": res.stalls,
        "time_s": round(res.time_s, 3),
        "path_length_m": round(res.path_length_m, 3),
        "final_distance_m": round(res.final_distance_m, 3),
        "steps": res.steps,
        "steer_variation_rad": round(res.steer_variation_rad, 4),
        "control_power": round(res.control_power, 4),
        "step_time_us": {k: round(v, 1) for k, v in res.step_time_us.items()},
        "controller": nav.name,
        "robot": "p3at",
        "map": world_map.name,
        "seed": args.seed,
        "escapes": _escapes(nav.explain()),
        "backend": "p3at",
        "port": args.port,
        "hub": args.hub,
        "pose": "estimate" if localisation is not None else "odometry",
        "final_pose": {
            "x_m": round(res.final_pose.x_m, 3),
            "y_m": round(res.final_pose.y_m, 3),
            "heading_deg": round(math.degrees(res.final_pose.heading_rad), 2),
        },
        "stop_reason": res.stop_reason,
    }
    if args.json:
        print(json.dumps(out))
    else:
        status = "reached the goal" if res.success else "did NOT reach the goal"
        print(
            f"{nav.name} on the P3-AT at {args.port}: {status} ({res.stop_reason})\n"
            f"  time {res.time_s:.1f} s, {res.steps} steps, odometry path "
            f"{res.path_length_m:.2f} m, final distance {res.final_distance_m:.2f} m, "
            f"stalls {res.stalls}"
        )
    return 0 if res.success else 1


def _escapes(explain: dict[str, object]) -> int:
    escape = explain.get("escape")
    return int(escape.get("count", 0)) if isinstance(escape, dict) else 0


def _print_run(res: EpisodeResult) -> None:
    status = "reached the goal" if res.success else "did NOT reach the goal"
    print(
        f"{res.controller} on {res.robot}, map {res.map} ({res.start} -> {res.goal}, "
        f"noise {res.noise}, seed {res.seed}): {status}\n"
        f"  time {res.time_s:.1f} s, {res.steps} steps, path {res.path_length_m:.2f} m, "
        f"final distance {res.final_distance_m:.2f} m\n"
        f"  collisions {res.collisions}, escapes {res.escapes}, steering variation "
        f"{res.steer_variation_rad:.2f} rad, control power {res.control_power:.1f}\n"
        f"  navigator step {res.step_time_us['median']:.0f} us median, "
        f"{res.step_time_us['p99']:.0f} us p99\n"
        f"  pose {res.pose}: error {res.pose_rmse_m:.3f} m RMS, heading "
        f"{res.heading_rmse_deg:.2f} deg RMS"
    )


def _real_scenarios(index: Path) -> list[Map]:
    """The scenarios of a ``worlds/scenarios.json`` index, one map per scenario (named by id)."""
    try:
        entries = load_real_scenarios(index.parent.parent)
    except (ValueError, OSError) as exc:
        raise UsageError(f"--maps {index}: {exc}") from exc
    return [replace(m, name=str(entry.get("id", m.name))) for m, _s, _g, entry in entries]


def _collect_maps(specs: Sequence[str]) -> list[Map]:
    maps: list[Map] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir() and (p / "scenarios.json").is_file():
            maps.extend(_real_scenarios(p / "scenarios.json"))
        elif p.name == "scenarios.json" and p.is_file():
            maps.extend(_real_scenarios(p))
        elif p.is_dir():
            files = sorted(p.glob("*.json"))
            if not files:
                raise UsageError(f"--maps {spec}: the folder holds no .json maps")
            maps.extend(resolve_map(str(f)) for f in files)
        else:
            maps.append(resolve_map(spec))
    return maps


def cmd_bench(args: argparse.Namespace) -> int:
    if args.profile:
        world_map = resolve_map(args.map or DEFAULT_MAP)
        start = resolve_start(world_map, None)
        goal = resolve_goal(world_map, None, start)
        planner = _split(args.planners, ["map"])[0]
        _planner(planner, "--planners")
        prof = profile(
            world_map, start, goal, robot_name=(args.robots or ["p3at"])[0], planner=planner
        )
        if planner != "none":
            from core.bench.plan_bench import replan_benchmark

            prof["replan"] = replan_benchmark()
        if args.json:
            print(json.dumps(prof))
        else:
            st = prof["step_time_us"]
            assert isinstance(st, dict)
            print(
                f"BBFH (planner {planner}) on {prof['robot']}, map {prof['map']}: navigator "
                f"step {st['median']} us median, {st['p99']} us p99; closed-loop real-time "
                f"factor {prof['real_time_factor']}x"
            )
            if "replan" in prof:
                print(f"re-plan on a 401 x 401 office: {json.dumps(prof['replan'])}")
        return 0
    if not args.maps and not args.worlds:
        raise UsageError(
            "nfnav bench needs --maps DIR_OR_FILES... or --worlds barn:DIR (or --profile)"
        )
    maps = _collect_maps(args.maps) if args.maps else []
    worlds = _barn_worlds(args.worlds)
    robots = _split(args.robots, ["p3at"])
    controllers = _split(args.controllers, ["bbfh"])
    noises = _split(args.noise, ["none"])
    # Defaults (issue: what the planner knows): the known map where a map is given, the
    # sensed grid under BARN's protocol (BARN is an unknown-map benchmark).
    planners = _split(args.planners, ["map"])
    barn_planners = _split(args.planners, ["grid"])
    for pl in {*planners, *barn_planners}:
        _planner(pl, "--planners")
    sensor_sets = _split(args.sensors, ["sonar"])
    for sen in sensor_sets:
        for r in robots:
            _sim_config("none", 0, sen, r)
    for r in robots:
        _robot(r)
    for c in controllers:
        _controller(c)
    for n in noises:
        _noise(n)
    if args.seeds < 1:
        raise UsageError(f"--seeds {args.seeds}: must be at least 1")
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be at least 1")
    if args.ray is not None and not ray_available():
        raise UsageError("--ray needs Ray installed: pip install '.[cluster]'")
    jobs = make_jobs(maps, robots, controllers, noises, args.seeds, args.max_time, planners)
    jobs += make_barn_jobs(worlds, robots, controllers, noises, args.seeds, barn_planners)
    jobs = with_sensors(jobs, sensor_sets)
    if args.clearance_every < 1:
        raise UsageError(f"--clearance-every {args.clearance_every}: must be at least 1")
    jobs = [replace(j, clearance_every=args.clearance_every) for j in attach_references(jobs)]
    show = not args.json and sys.stderr.isatty()
    t0 = time.perf_counter()
    results = _run_with_progress(jobs, args.workers, show, args.ray)
    wall_s = time.perf_counter() - t0
    summary = summarise(results)
    barn_rows = barn_table(worlds, results) if worlds else []
    if args.report:
        from core.bench.report import write_report

        out = write_report(
            Path(args.report), results, summary, worlds, workers=args.workers, wall_s=wall_s
        )
        if not args.json:
            print(f"report: {out}", file=sys.stderr)
    if args.json:
        doc: dict[str, object] = {"runs": [r.to_json() for r in results], "summary": summary}
        if worlds:
            doc["barn"] = barn_rows
        print(json.dumps(doc))
    else:
        _print_table(results, summary)
    return 0


def _barn_worlds(specs: Sequence[str] | None) -> list[BarnWorld]:
    worlds: list[BarnWorld] = []
    for spec in _split(specs, []):
        kind, _, folder = spec.partition(":")
        if kind != "barn":
            raise UsageError(f"--worlds {spec!r}: expected barn:DIR (or barn for the shipped data)")
        try:
            root = Path(folder) if folder else default_barn_dir()
            worlds.extend(load_barn(root))
        except (FileNotFoundError, ValueError, KeyError) as exc:
            raise UsageError(f"--worlds {spec!r}: {exc}") from None
    return worlds


def _run_with_progress(
    jobs: list,  # type: ignore[type-arg]
    workers: int,
    show: bool,
    ray_address: str | None = None,
) -> list[EpisodeResult]:
    if not show:
        return run_jobs(jobs, workers, ray_address=ray_address)
    from rich.progress import Progress

    with Progress(transient=True) as bar:
        task = bar.add_task("episodes", total=len(jobs))
        return run_jobs(
            jobs, workers, progress=lambda _r: bar.advance(task), ray_address=ray_address
        )


def _print_table(results: list[EpisodeResult], summary: dict[str, object]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="nfnav bench")
    for col in (
        "map",
        "start",
        "goal",
        "robot",
        "controller",
        "noise",
        "seed",
        "ok",
        "coll.",
        "time s",
        "path m",
        "esc.",
        "steer var",
        "power",
        "step us",
    ):
        table.add_column(col)
    for r in results:
        table.add_row(
            r.map,
            r.start,
            r.goal,
            r.robot,
            r.label,
            r.noise,
            str(r.seed),
            "yes" if r.success else "NO",
            str(r.collisions),
            f"{r.time_s:.1f}",
            f"{r.path_length_m:.1f}",
            str(r.escapes),
            f"{r.steer_variation_rad:.1f}",
            f"{r.control_power:.1f}",
            f"{r.step_time_us['median']:.0f}",
        )
    console = Console()
    console.print(table)
    console.print_json(json.dumps(summary))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nfnav", description="nfnav navigation console")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one closed-loop episode on the simulator")
    run.add_argument(
        "--map", default=DEFAULT_MAP, help="map file (.json .png .pgm .yaml .map) or built-in name"
    )
    run.add_argument("--size", help="for bitmaps: world size WxH in metres")
    run.add_argument("--resolution", type=float, help="for bitmaps: metres per pixel")
    run.add_argument("--start", help="start name from the map, or x,y,deg")
    run.add_argument("--goal", help="goal name from the map, or x,y")
    run.add_argument("--robot", help=f"robot: {', '.join(robot_names())} (default: the map's)")
    run.add_argument("--controller", default="bbfh", help=f"one of {', '.join(controller_names())}")
    run.add_argument(
        "--noise",
        default="none",
        help="sonar noise: none, thesis, or SPEC (mult:0.5,dropout:0.02,...)",
    )
    run.add_argument(
        "--backend", default="sim", help="sim (the pymunk simulator) or p3at (a real robot)"
    )
    run.add_argument("--port", help="with --backend p3at: a serial device or socket://host:port")
    run.add_argument(
        "--hub",
        help="with --backend p3at: the sensor hub's device or URL; its IMU and RSSI feed the "
        "fusion localiser and the navigator drives on the estimate",
    )
    run.add_argument(
        "--hard-iron", dest="hard_iron", help="hub magnetometer hard-iron offset x,y,z (µT)"
    )
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--max-time", type=float, default=300.0, help="simulated seconds")
    run.add_argument("--plot", help="write the trajectory to this PNG")
    run.add_argument("--json", action="store_true", help="print exactly one JSON object")
    run.add_argument(
        "--pose",
        choices=("truth", "estimate"),
        help="what the navigator drives on: the true pose, or the localiser's estimate from "
        "simulated encoders, IMU and RSSI (default: estimate when the map has access points)",
    )
    run.add_argument(
        "--sensors",
        default="sonar",
        help="simulated sensors: sonar (default), laser (the SICK LMS200 the P3-AT carries) "
        "or sonar+laser",
    )
    run.add_argument(
        "--planner",
        default="map",
        help="none (the reactive navigator alone, as in the thesis), grid (plan on what the "
        "sensors have seen) or map (the loaded map plus what the sensors see; default)",
    )
    run.add_argument(
        "--beam-model",
        dest="beam_model",
        default="cone",
        help="the planner's sonar model: cone (log-odds over the whole cone; default) or "
        "histogram (the thesis's axis-only grid)",
    )
    run.set_defaults(func=cmd_run)

    bench = sub.add_parser("bench", help="run every scenario of several maps")
    bench.add_argument("--maps", nargs="+", help="map files or folders of .json maps")
    bench.add_argument("--robots", nargs="+", help="robots (comma or space separated)")
    bench.add_argument("--controllers", nargs="+", help="controllers (comma or space separated)")
    bench.add_argument(
        "--planners",
        nargs="+",
        help="planners to sweep: none, grid, map (default: map for --maps, grid for BARN)",
    )
    bench.add_argument("--noise", nargs="+", help="noise models (comma or space separated)")
    bench.add_argument(
        "--sensors",
        nargs="+",
        help="sensor sets to sweep: sonar, laser, sonar+laser (default sonar)",
    )
    bench.add_argument("--seeds", type=int, default=1)
    bench.add_argument("--workers", type=int, default=1, help="processes to use")
    bench.add_argument("--max-time", type=float, default=300.0)
    bench.add_argument(
        "--worlds",
        nargs="+",
        help="benchmark worlds: barn:DIR (barn alone: the shipped sample in data/barn)",
    )
    bench.add_argument(
        "--ray", metavar="ADDRESS", help="run episodes as Ray tasks: auto, or a cluster address"
    )
    bench.add_argument("--report", metavar="DIR", help="write a Markdown report with plots here")
    bench.add_argument(
        "--clearance-every",
        type=int,
        default=5,
        metavar="K",
        help="sample the footprint clearance every K steps (and at every contact)",
    )
    bench.add_argument(
        "--profile", action="store_true", help="measure step time and real-time factor"
    )
    bench.add_argument("--map", help="with --profile: the map to profile on")
    bench.add_argument("--json", action="store_true")
    bench.set_defaults(func=cmd_bench)

    for module_name in COMMAND_MODULES:
        importlib.import_module(f"server.commands.{module_name}").register(sub)
    return parser


_COORDINATE_FLAGS = ("--start", "--goal")


def _join_coordinates(argv: Sequence[str]) -> list[str]:
    """``--start -3,0,0`` -> ``--start=-3,0,0``: argparse would read -3,0,0 as an option."""
    out: list[str] = []
    items = list(argv)
    i = 0
    while i < len(items):
        if items[i] in _COORDINATE_FLAGS and i + 1 < len(items) and items[i + 1][:1] == "-":
            out.append(f"{items[i]}={items[i + 1]}")
            i += 2
            continue
        out.append(items[i])
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_coordinates(sys.argv[1:] if argv is None else argv))
    try:
        code: int = args.func(args)
    except UsageError as exc:
        print(f"nfnav: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
