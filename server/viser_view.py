"""The 3D view: a viser scene beside the console, fed from the session's published state.

Scene nodes (world frame, metres, z up): ``/obstacles/<id>`` (meshes, or
``/obstacles/<id>/<k>`` wall boxes, ``wall_height_m`` high; ``boundary`` for the map's
outer walls), ``/robot`` (a box of the robot's footprint at the shown attitude: the
estimate when the localiser runs, else the truth), ``/sonar`` (one segment per echo),
``/trail/true`` and ``/trail/est``.

Threads: an asyncio task on the server's event loop takes the session's newest state at
``rate_hz`` (a cached dict; taking it costs the control loop nothing) and drops it into
a one-slot mailbox; a worker thread turns mailbox contents into viser calls. A slow
scene therefore only skips frames; it never holds up a cycle. :meth:`ViserView.close`
stops the task, the thread and the viser server.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import queue
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from core.maps.model import Map
from server.scene3d import WallBox, map_solids, quat_wxyz

if TYPE_CHECKING:
    from server.session import RobotSession

__all__ = ["ViewParams", "ViserView"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ViewParams:
    """How the 3D view looks and how often it follows the session."""

    host: str = "127.0.0.1"
    port: int = 8080  # viser moves to the next free port when this one is taken; 0: any
    rate_hz: float = 10.0
    wall_height_m: float = 0.5
    robot_height_m: float = 0.28
    trail_points: int = 3000
    trail_min_step_m: float = 0.01  # a trail point only after the robot moved this far


@dataclass(frozen=True, slots=True)
class _Frame:
    map_version: int
    world_map: Map
    state: dict[str, object]


class ViserView:
    """See the module docstring. ``start`` needs a running event loop."""

    def __init__(self, session: RobotSession, params: ViewParams) -> None:
        self.session = session
        self.params = params
        self.server: viser.ViserServer | None = None
        self.frames_shown = 0
        self._mailbox: queue.Queue[_Frame | None] = queue.Queue(maxsize=1)
        self._thread: threading.Thread | None = None
        self._task: asyncio.Task[None] | None = None
        self._shown_map_version = -1
        self._obstacles: dict[str, Any] = {}
        self._robot: Any = None
        self._trails: dict[str, list[tuple[float, float]]] = {"true": [], "est": []}
        self._last_time_s = 0.0
        self._lock = threading.Lock()

    # -- lifetime -------------------------------------------------------------------------
    @property
    def url(self) -> str | None:
        if self.server is None:
            return None
        host = self.server.get_host()
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.server.get_port()}/"

    def start(self) -> None:
        self.server = viser.ViserServer(host=self.params.host, port=self.params.port, verbose=False)
        self.server.scene.set_up_direction("+z")
        # The panel is small: keep viser's controls folded away and the share button off.
        self.server.gui.configure_theme(control_width="small", show_share_button=False)
        self.server.gui.main_panel.minimize()
        self._aim_camera(self.session.map)
        r = self.session.robot
        h = self.params.robot_height_m
        self._robot = self.server.scene.add_box(
            "/robot", color=(230, 120, 30), dimensions=(r.length_m, r.width_m, h)
        )
        self._thread = threading.Thread(target=self._work, name="viser-view", daemon=True)
        self._thread.start()
        self._task = asyncio.get_running_loop().create_task(self._pump(), name="viser-pump")

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        if self._thread is not None:
            self._post(None)
            await asyncio.to_thread(self._thread.join, 5.0)
            self._thread = None
        if self.server is not None:
            server, self.server = self.server, None
            await asyncio.to_thread(server.stop)

    # -- what tests and the REST layer may read --------------------------------------------
    def node_names(self) -> set[str]:
        with self._lock:
            names = set(self._obstacles)
            if self._robot is not None:
                names.add("/robot")
            return names

    def robot_pose(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The robot node's (position, wxyz) as the scene holds them."""
        handle = self._robot
        assert handle is not None, "the 3D view is not started"
        return tuple(float(v) for v in handle.position), tuple(float(v) for v in handle.wxyz)

    # -- the pump (event loop thread) -------------------------------------------------------
    def _post(self, frame: _Frame | None) -> None:
        # One slot: a newer frame replaces one the worker has not taken yet.
        with contextlib.suppress(queue.Empty):
            self._mailbox.get_nowait()
        with contextlib.suppress(queue.Full):
            self._mailbox.put_nowait(frame)

    async def _pump(self) -> None:
        period = 1.0 / self.params.rate_hz
        last_seq = -1
        while True:
            s = self.session
            if s.seq != last_seq or s.map_version != self._shown_map_version:
                last_seq = s.seq
                self._post(_Frame(s.map_version, s.map, s.state()))
            await asyncio.sleep(period)

    # -- the worker thread --------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            frame = self._mailbox.get()
            if frame is None or self.server is None:
                return
            try:
                if frame.map_version != self._shown_map_version:
                    self._show_map(frame.world_map)
                    self._aim_camera(frame.world_map)
                    self._shown_map_version = frame.map_version
                self._show_state(frame.state)
            except Exception:  # one bad frame must not end the view for the session
                _log.exception("3D view: frame %s not shown", frame.state.get("seq"))
                continue
            self.frames_shown += 1

    def _show_map(self, world_map: Map) -> None:
        assert self.server is not None
        scene = self.server.scene
        with self._lock:
            for handle in self._obstacles.values():
                handle.remove()
            self._obstacles = {}
            h = self.params.wall_height_m
            grey = (150, 150, 160)
            for key, solid in map_solids(world_map, h).items():
                name = f"/obstacles/{key}"
                if isinstance(solid, list):
                    self._obstacles[name] = scene.add_frame(name, show_axes=False)
                    for k, wall in enumerate(solid):
                        self._add_wall(f"{name}/{k}", wall, h, grey)
                else:
                    verts, faces = solid
                    self._obstacles[name] = scene.add_mesh_simple(
                        name, verts, faces, color=grey, side="double", flat_shading=True
                    )

    def _aim_camera(self, world_map: Map) -> None:
        """New viewers look at the map's centre from the south, above, seeing all of it."""
        assert self.server is not None
        b = world_map.bounds
        cx, cy = 0.5 * (b.xmin_m + b.xmax_m), 0.5 * (b.ymin_m + b.ymax_m)
        size = max(b.width_m, b.height_m)
        cam = self.server.initial_camera
        cam.look_at = (cx, cy, 0.0)
        cam.position = (cx, cy - 0.9 * size, 0.9 * size)

    def _add_wall(
        self, name: str, wall: WallBox, height_m: float, color: tuple[int, int, int]
    ) -> None:
        assert self.server is not None
        self.server.scene.add_box(
            name,
            color=color,
            dimensions=(wall.length_m, wall.thickness_m, height_m),
            position=(wall.centre_xy_m[0], wall.centre_xy_m[1], 0.5 * height_m),
            wxyz=quat_wxyz(0.0, 0.0, wall.yaw_rad),
        )

    def _show_state(self, state: dict[str, Any]) -> None:
        assert self.server is not None and self._robot is not None
        scene = self.server.scene
        true, est = state.get("pose_true"), state.get("pose_est")
        time_s = state.get("time_s") or 0.0
        if time_s < self._last_time_s:  # a reset or a new map: start new trails
            for trail in self._trails.values():
                trail.clear()
        self._last_time_s = time_s
        att = state.get("attitude_est") or state.get("attitude_true") or {}
        shown = est or true
        if shown is not None:
            roll, pitch = att.get("roll_rad") or 0.0, att.get("pitch_rad") or 0.0
            yaw = att.get("yaw_rad")
            yaw = shown["heading_rad"] if yaw is None else yaw
            self._robot.position = (shown["x_m"], shown["y_m"], 0.5 * self.params.robot_height_m)
            self._robot.wxyz = quat_wxyz(roll, pitch, yaw)
        segs = self._sonar_segments(state.get("sonar") or {})
        if len(segs):
            scene.add_line_segments("/sonar", segs, colors=(40, 180, 90), thickness=0.01)
        for key, pose, colour in (("true", true, (30, 90, 220)), ("est", est, (220, 40, 40))):
            if pose is not None and self._extend(self._trails[key], pose):
                self._draw_trail(key, colour)

    def _sonar_segments(self, sonar: dict[str, Any]) -> np.ndarray:
        z = 0.6 * self.params.robot_height_m
        segs = []
        for r, o, th in zip(
            sonar.get("ranges_m", []),
            sonar.get("origins_xy_m", []),
            sonar.get("headings_rad", []),
            strict=False,
        ):
            if r is None or o is None or th is None or not math.isfinite(r):
                continue  # no echo: nothing to draw
            end = (o[0] + r * math.cos(th), o[1] + r * math.sin(th), z)
            segs.append(((o[0], o[1], z), end))
        return np.asarray(segs, dtype=np.float32).reshape(-1, 2, 3)

    def _extend(self, trail: list[tuple[float, float]], pose: dict[str, float]) -> bool:
        p = (pose["x_m"], pose["y_m"])
        if trail and math.dist(trail[-1], p) < self.params.trail_min_step_m:
            return False
        trail.append(p)
        del trail[: max(0, len(trail) - self.params.trail_points)]
        return len(trail) >= 2

    def _draw_trail(self, key: str, colour: tuple[int, int, int]) -> None:
        assert self.server is not None
        pts = np.array([(x, y, 0.02) for x, y in self._trails[key]], dtype=np.float32)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        self.server.scene.add_line_segments(f"/trail/{key}", segs, colors=colour, thickness=0.02)
