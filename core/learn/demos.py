"""Training pairs from recordings of demonstrations: :func:`load_demos`.

A demonstration is an MCAP recording (:mod:`core.record`) of a run in which an operator, or
a scripted expert (:mod:`core.learn.expert`), drove while the navigator computed alongside.
Per control cycle the recording holds what each behaviour network was fed
(``/nav/behaviour_inputs``), the command sent (``/cmd``) and who drove (``/nav/state``:
``overridden`` is true when the command sent was not the navigator's). A cycle becomes a
training pair for behaviour ``B`` when

* it lies in a stretch of the recording marked as a demonstration for ``B`` (``demo``
  events, :meth:`core.record.Recorder.mark_demo`; a recording without marks counts as one
  for the behaviour its ``nfnav`` metadata names as ``demo_for``; one with neither is used
  whole, with a note);
* the operator drove: ``overridden`` (the command sent differs from the navigator's), or
  the next cycle's ``in_control`` is false (the loop marks that after every override, so
  an operator's command that happens to equal the navigator's still counts), and not
  ``goal_reached`` (a stop at the goal also differs from the navigator's command);
* the command moves the robot (a stop says nothing about steering) and, except for the
  forward-and-reverse goal seeking, drives forward (the behaviours never back up);
* every input and target is finite.

Inputs are taken by the network's input names; a ``*_deg`` input is read from the channel's
``*_rad`` field (the recording is in SI) and converted back. Targets are the command in the
network's output units (:mod:`core.learn.targets`), through the low-level controller and
actuator model of the navigator's parameters (``bbfh.json`` unless given; the goal-seeking
network the recording's metadata names, when the run used another) and
the robot the recording attached. Pairs keep their time and file, so
:func:`time_block_split` can hold out whole stretches of time.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.fuzzy import TSNetwork
from core.learn.errors import DemoError
from core.learn.targets import ActuatorModel, CommandInverse, TargetParams
from core.nav.behaviours import BEHAVIOUR_NETWORKS
from core.types import FloatArray

__all__ = ["SKIP_REASONS", "DemoSet", "load_demos", "time_block_split"]

IntArray = npt.NDArray[np.int64]

#: Why a cycle of a demonstration was not used (the keys of :attr:`DemoSet.skipped`).
SKIP_REASONS = {
    "navigator": "the navigator drove",
    "other_demo": "marked as a demo for another behaviour",
    "goal": "at the goal",
    "stopped": "the command was a stop",
    "reverse": "backing up",
    "missing": "no /cmd or /nav/state for the cycle",
    "not_finite": "an input or target was not finite",
}


@dataclass(frozen=True, slots=True)
class DemoSet:
    """The training pairs of one behaviour: ``x`` (N, inputs) and ``y`` (N, outputs) in the
    network's units, each pair's ``time_s`` and ``file`` (index into ``files``);
    ``skipped`` counts the cycles left out by reason (:data:`SKIP_REASONS`), ``notes``
    says what a person should know (a recording without marks, ...)."""

    behaviour: str
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    x: FloatArray
    y: FloatArray
    time_s: FloatArray
    file: IntArray
    files: tuple[str, ...]
    control_period_s: float
    skipped: dict[str, int] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.x.shape[0])

    @property
    def duration_s(self) -> float:
        """The demonstrated time these pairs cover (cycles x control period)."""
        return len(self) * self.control_period_s

    def subset(self, index: IntArray) -> DemoSet:
        """The pairs at ``index`` (same files, behaviour and notes)."""
        return DemoSet(
            self.behaviour,
            self.input_names,
            self.output_names,
            self.x[index],
            self.y[index],
            self.time_s[index],
            self.file[index],
            self.files,
            self.control_period_s,
            dict(self.skipped),
            self.notes,
        )


def _check_behaviour(behaviour: str) -> None:
    if behaviour not in BEHAVIOUR_NETWORKS:
        raise DemoError(
            f"unknown behaviour {behaviour!r}: choose one of {', '.join(BEHAVIOUR_NETWORKS)}"
        )


def _segment_for(segments: list[tuple[float, float, str, str]], t: float) -> str | None:
    for start, end, behaviour, _ in segments:
        if start <= t < end:
            return behaviour
    return None


def _recorded_goal_seeking(
    meta: dict[str, object], default: TSNetwork, path: str, notes: list[str]
) -> TSNetwork:
    """The low-level controller the run used: the goal-seeking network's file a recording
    names in its metadata, else ``default``. ``nfnav run --behaviour-params`` writes the
    files as ``behaviour_params``; a console (``command`` serve) writes the sets' names
    there and their files as ``behaviour_files``."""
    from core.fuzzy import FuzzyConfigError, load_network

    key = "behaviour_files" if meta.get("command") == "serve" else "behaviour_params"
    named = meta.get(key)
    file = named.get("goal_seeking") if isinstance(named, dict) else None
    if not isinstance(file, str):
        return default
    try:
        return load_network(file)
    except (OSError, FuzzyConfigError) as exc:
        notes.append(
            f"{path}: recorded with the goal-seeking network {file}, which cannot be read "
            f"({exc}); its commands are inverted with the hand-tuned one"
        )
        return default


def load_demos(
    paths: Sequence[str | Path],
    behaviour: str,
    network: TSNetwork | None = None,
    *,
    bbfh_params: Any = None,
    target_params: TargetParams | None = None,
) -> DemoSet:
    """The training pairs for ``behaviour`` in the recordings ``paths`` (module docstring).

    ``network`` says which inputs and outputs to take (default: the hand-tuned network of
    ``bbfh_params``, a :class:`~core.nav.params.BBFHParams`, default ``bbfh.json``, which
    also gives the low-level controller and the skid-steer gain). Raises :class:`DemoError`
    naming the file and what to change: not a recording, a recording without the behaviour
    inputs, or no demonstration cycle for ``behaviour`` in any file.
    """
    from core.fuzzy import load_network
    from core.nav.params import load_bbfh_params
    from core.record import RecordingError, behaviour_input_values, demo_segments, read_recording
    from core.record import channels as ch

    _check_behaviour(behaviour)
    if not paths:
        raise DemoError("no demonstration files given: record one with nfnav run --record")
    params = bbfh_params if bbfh_params is not None else load_bbfh_params()
    net = network if network is not None else load_network(params.behaviour_files[behaviour])
    goal_seeking = load_network(params.behaviour_files["goal_seeking"])
    inputs_names = tuple(v.name for v in net.inputs)
    outputs = tuple(net.outputs)
    xs: list[tuple[float, ...]] = []
    ys: list[tuple[float, ...]] = []
    times: list[float] = []
    files: list[int] = []
    skipped: Counter[str] = Counter()
    notes: list[str] = []
    periods: list[float] = []
    why_not: list[str] = []
    for index, path in enumerate(paths):
        try:
            rec = read_recording(path)
        except RecordingError as exc:
            raise DemoError(str(exc)) from None
        if rec.truncated:
            notes.append(f"{path}: cut short ({rec.stopped_at}); using what it holds")
        behaviour_inputs = rec.get(ch.BEHAVIOUR_INPUTS)
        if not behaviour_inputs:
            raise DemoError(
                f"{path}: no {ch.BEHAVIOUR_INPUTS} channel, so the behaviours' inputs are "
                "unknown; record the demonstration with a controller that has behaviour "
                "networks (nfnav run --controller bbfh --record FILE.mcap)"
            )
        robot_json = rec.attachments.get("robot.json")
        if robot_json is None:
            raise DemoError(f"{path}: no robot.json attachment: not an nfnav recording")
        try:
            actuator = ActuatorModel.from_robot_json(
                json.loads(robot_json), params.skid_turn_gain, params.max_steering_deg
            )
        except ValueError as exc:
            raise DemoError(f"{path}: {exc}") from None
        meta = rec.meta
        low_level = _recorded_goal_seeking(meta, goal_seeking, str(path), notes)
        inverse = CommandInverse(low_level, actuator, target_params)
        segments = demo_segments(rec)
        marked_for = str(meta.get("demo_for") or "")
        if not segments and marked_for:
            segments = [(-math.inf, math.inf, marked_for, str(meta.get("demo_driver") or ""))]
        if not segments:
            notes.append(
                f"{path}: not marked as a demonstration (no demo event, no demo_for): "
                "using every cycle in which the navigator was overridden"
            )
        marked = {b for _, _, b, _ in segments}
        if segments and behaviour not in marked:
            why_not.append(f"{path} is a demo for {', '.join(sorted(marked))}")
        state_list = rec.get(ch.NAV_STATE)
        states = dict(state_list)
        # The loop marks the cycle after an override as not in control: who drove cycle k
        # is also in cycle k + 1's state.
        overridden = {
            t: bool(s.get("overridden"))
            or (i + 1 < len(state_list) and state_list[i + 1][1].get("in_control") is False)
            for i, (t, s) in enumerate(state_list)
        }
        commands = dict(rec.get(ch.CMD))
        cycle_times = [t for t, _ in behaviour_inputs]
        if len(cycle_times) > 1:
            periods.append(float(np.median(np.diff(cycle_times))))
        before = len(xs)
        for t, msg in behaviour_inputs:
            if segments and _segment_for(segments, t) != behaviour:
                skipped["other_demo"] += 1
                continue
            state, cmd = states.get(t), commands.get(t)
            if state is None or cmd is None:
                skipped["missing"] += 1
                continue
            if not overridden.get(t, False):
                skipped["navigator"] += 1
                continue
            if state.get("goal_reached"):
                skipped["goal"] += 1
                continue
            if cmd.get("is_stop"):
                skipped["stopped"] += 1
                continue
            speed = float(cmd.get("speed_mps") or 0.0)
            if speed < 0.0 and behaviour != "goal_seeking_fr":
                skipped["reverse"] += 1
                continue
            x = behaviour_input_values(msg, behaviour, inputs_names)
            steering = cmd.get("steering_rad")
            y = inverse.targets(
                behaviour,
                outputs,
                speed,
                float(cmd.get("turn_rate_radps") or 0.0),
                None if steering is None else float(steering),
            )
            if not all(math.isfinite(v) for v in (*x, *y)):
                skipped["not_finite"] += 1
                continue
            xs.append(x)
            ys.append(y)
            times.append(t)
            files.append(index)
        relevant = not segments or behaviour in marked
        if relevant and len(xs) == before and not any(overridden.values()):
            why_not.append(f"{path}: the navigator drove every cycle (nobody overrode it)")
    if not xs:
        counted = ", ".join(f"{SKIP_REASONS[k]}: {n}" for k, n in sorted(skipped.items()))
        detail = "; ".join(why_not) if why_not else counted or "the recordings hold no cycles"
        raise DemoError(
            f"no demonstration cycles for {behaviour} in {', '.join(str(p) for p in paths)} "
            f"({detail}); record one with nfnav run --record FILE.mcap --demo-for {behaviour} "
            "--expert, or in the console: record, mark a demo for it and drive by teleop"
        )
    return DemoSet(
        behaviour=behaviour,
        input_names=inputs_names,
        output_names=outputs,
        x=np.array(xs, dtype=np.float64).reshape(-1, len(inputs_names)),
        y=np.array(ys, dtype=np.float64).reshape(-1, len(outputs)),
        time_s=np.array(times, dtype=np.float64),
        file=np.array(files, dtype=np.int64),
        files=tuple(str(p) for p in paths),
        control_period_s=float(np.median(periods)) if periods else 0.1,
        skipped=dict(skipped),
        notes=tuple(notes),
    )


def time_block_split(
    demos: DemoSet,
    holdout: float,
    seed: int = 0,
    block_s: float = 10.0,
    guard_s: float = 1.0,
    min_blocks: int = 5,
) -> tuple[IntArray, IntArray]:
    """``(train, held_out)`` indices of ``demos``: whole blocks of time held out.

    Each file's pairs are cut into blocks of ``block_s`` seconds (shorter when that gives
    fewer than ``min_blocks`` blocks in all, down to 1 s); a share ``holdout`` of the blocks
    (at least one when ``holdout > 0``), drawn with ``seed``, is held out, and training
    pairs within ``guard_s`` of a held-out pair of the same file are dropped, so
    neighbouring cycles, nearly equal, do not leak the held-out part into training.
    ``holdout == 0`` holds nothing out. DemoError when the pairs span too few blocks.
    """
    if not 0.0 <= holdout < 1.0:
        raise DemoError(f"holdout must be in [0, 1), got {holdout}")
    n = len(demos)
    everything = np.arange(n, dtype=np.int64)
    if holdout == 0.0:
        return everything, np.zeros(0, dtype=np.int64)
    starts = {int(f): float(demos.time_s[demos.file == f].min()) for f in np.unique(demos.file)}
    first = np.array([starts[int(f)] for f in demos.file], dtype=np.float64).reshape(-1)
    offset = demos.time_s - first
    span = sum(
        float(np.ptp(demos.time_s[demos.file == f])) + demos.control_period_s for f in starts
    )
    size = block_s
    if span / size < min_blocks:
        size = max(1.0, span / min_blocks)
    block = np.floor(offset / size).astype(np.int64)
    keys = sorted({(int(f), int(b)) for f, b in zip(demos.file, block, strict=True)})
    if len(keys) < 2:
        raise DemoError(
            f"{demos.duration_s:.1f} s of demonstration make one block of {size:.1f} s: too "
            "short to hold a part out; record longer demonstrations or give --holdout 0"
        )
    n_hold = min(len(keys) - 1, max(1, round(holdout * len(keys))))
    rng = np.random.default_rng(seed)
    chosen = {keys[i] for i in rng.choice(len(keys), size=n_hold, replace=False)}
    held = np.array(
        [(int(f), int(b)) in chosen for f, b in zip(demos.file, block, strict=True)], dtype=bool
    )
    train = ~held
    if guard_s > 0.0:
        for f in starts:
            in_file = demos.file == f
            held_t = np.sort(demos.time_s[held & in_file])
            if held_t.size == 0:
                continue
            t = demos.time_s
            pos = np.searchsorted(held_t, t)
            left = np.abs(t - held_t[np.clip(pos - 1, 0, held_t.size - 1)])
            right = np.abs(t - held_t[np.clip(pos, 0, held_t.size - 1)])
            near = np.minimum(left, right) <= guard_s
            train &= ~(in_file & near)
    return everything[train], everything[held]
