"""``nfnav export``: a recording as CSV files and plots.

    nfnav export FILE.mcap [--csv DIR] [--plot DIR]

``--csv DIR`` writes one CSV per channel (``robot_pose_true.csv``, ``cmd.csv``, ...): one row
per message, ``time_s`` first, SI units in the column names. ``--plot DIR`` writes the
trajectory over the map and time series (speed, turn rate, mode, closest echo, step time,
pose error). A file cut short by a crash is read up to its last complete chunk (a note
says so). Exit status: 0 on success, 2 on bad input (a missing or non-MCAP file).
"""

from __future__ import annotations

import argparse
import sys

from cli.args import UsageError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    export = subparsers.add_parser(
        "export", help="write a recording (nfnav run --record) as CSV files and plots"
    )
    export.add_argument("file", metavar="FILE.mcap", help="the recording")
    export.add_argument("--csv", metavar="DIR", help="one CSV per channel into this folder")
    export.add_argument("--plot", metavar="DIR", help="trajectory and time-series PNGs here")
    export.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    if not args.csv and not args.plot:
        raise UsageError("give --csv DIR and/or --plot DIR: what to write from the recording")
    from core.record import RecordingError, read_recording
    from core.record.export import export_csv, export_plots

    try:
        recording = read_recording(args.file)
    except RecordingError as exc:
        raise UsageError(str(exc)) from None
    state = "complete"
    if recording.truncated:
        state = f"cut short, read up to its last complete chunk ({recording.stopped_at})"
        print(f"nfnav: note: {args.file} was {state}", file=sys.stderr)
    print(
        f"{args.file}: {len(recording.messages)} channels, {recording.message_count} messages, "
        f"{recording.end_time_s:.1f} s, {recording.chunks} chunks ({state.split(',')[0]})"
    )
    if args.csv:
        files = export_csv(recording, args.csv)
        print(f"csv: {args.csv} ({len(files)} files)")
    if args.plot:
        plots = export_plots(recording, args.plot)
        print(f"plots: {args.plot} ({', '.join(p.name for p in plots)})")
    return 0
