"""Waiting for a run to end, and one goal as one run.

A run ends when the session leaves ``running``: ``finished`` (the goal was reached in auto
mode) or ``paused``/``idle`` (a stop, an e-stop, a failed cycle, another client's reset).
The server sets no time limit of its own, so an unreachable goal runs until someone stops
it: ``sim_time_limit_s`` stops it after that much simulated time (``ended="time_limit"``),
and ``timeout_s`` of wall time raises :class:`client.errors.RunTimeoutError`.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from client.errors import RunTimeoutError
from client.models import RunResult, StateOut, path_length_m

if TYPE_CHECKING:
    from client.http import Client

__all__ = ["run_to_goal", "wait_for_result"]


def _result(
    client: Client, state: StateOut, ended: str, wall_time_s: float, since_time_s: float | None
) -> RunResult:
    traj = client.get_trajectory()
    if since_time_s is not None:
        keep = [i for i, t in enumerate(traj.time_s) if t >= since_time_s - 1e-9]
        traj = traj.model_copy(
            update={
                "time_s": [traj.time_s[i] for i in keep],
                "x_m": [traj.x_m[i] for i in keep],
                "y_m": [traj.y_m[i] for i in keep],
                "heading_rad": [traj.heading_rad[i] for i in keep],
            }
        )
    goal = None if state.goal_xy_m is None else (state.goal_xy_m[0], state.goal_xy_m[1])
    return RunResult(
        reached=state.goal_reached and state.run_state == "finished",
        ended=ended,
        run_state=state.run_state,
        stop_reason=state.stop_reason,
        time_s=state.time_s,
        wall_time_s=wall_time_s,
        path_length_m=path_length_m(traj),
        collisions=state.collisions,
        final_pose=state.pose_true,
        goal_xy_m=goal,
    )


def wait_for_result(
    client: Client,
    *,
    timeout_s: float = 60.0,
    poll_s: float = 0.05,
    sim_time_limit_s: float | None = None,
    since_time_s: float | None = None,
) -> RunResult:
    """Poll ``GET /api/state`` every ``poll_s`` until the run leaves ``running``.

    ``sim_time_limit_s``: simulated seconds (from ``since_time_s``, else from the first
    poll) after which the client
    pauses the run and stops the robot, and returns ``ended="time_limit"``.
    ``since_time_s``: the simulated time the run started at; the path length counts the
    trajectory from there (default: since the last reset). ``time_s`` and ``collisions``
    are the server's counts since the last reset. Raises :class:`RunTimeoutError` when the
    run has not ended after ``timeout_s`` of wall time (the robot is left as it is).
    """
    t0 = time.monotonic()
    deadline = t0 + timeout_s
    state = client.get_state()
    sim_t0 = state.time_s if since_time_s is None else since_time_s
    while True:
        if state.run_state != "running":
            ended = "finished" if state.run_state == "finished" else "stopped"
            return _result(client, state, ended, time.monotonic() - t0, since_time_s)
        if sim_time_limit_s is not None and state.time_s - sim_t0 >= sim_time_limit_s:
            client.pause_run()
            client.stop()
            final = client.get_state()
            return _result(client, final, "time_limit", time.monotonic() - t0, since_time_s)
        if time.monotonic() >= deadline:
            p = state.pose_true
            raise RunTimeoutError(
                f"the run at {client.base_url} did not end within {timeout_s:g} s of wall time "
                f"(run_state {state.run_state}, mode {state.mode}, simulated time "
                f"{state.time_s:.1f} s, pose ({p.x_m:.2f}, {p.y_m:.2f}) m); give a longer "
                "timeout_s, or sim_time_limit_s to stop it, and stop it with Client.stop()"
            )
        time.sleep(poll_s)
        state = client.get_state()


def run_to_goal(
    client: Client,
    x_m: float,
    y_m: float,
    *,
    timeout_s: float = 60.0,
    sim_time_limit_s: float | None = None,
    reset: bool = True,
    name: str = "goal",
) -> RunResult:
    """One goal, one run: reset (back to the start, trajectory and counters cleared), set
    the goal, start in auto and wait (:func:`wait_for_result`)."""
    if reset:
        client.reset_run()
    client.set_goal(x_m, y_m, name=name)
    started = client.start_run()
    return wait_for_result(
        client,
        timeout_s=timeout_s,
        sim_time_limit_s=sim_time_limit_s,
        since_time_s=started.time_s,
    )
