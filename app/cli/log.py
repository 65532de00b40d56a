"""`cuffguard log ...`: session logs (MCAP)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from app.cli.common import UsageError
from controller.control.guidance_metrics import describe
from controller.control.log_reader import read_log, summarize
from controller.control.registration_summary import describe as describe_registration
from controller.logs import LogCutBeforeChunkError

# a repaired copy holds what the log has up to its last complete chunk (controller.logs.repair)
NOTHING_TO_REPAIR = "`cuffguard log repair` cannot recover it: it copies the complete chunks, and there is none"


def cmd_log_summary(args: argparse.Namespace) -> int:
    try:
        s = summarize(read_log(args.file))
    except LogCutBeforeChunkError as exc:
        raise UsageError(f"{exc}; {NOTHING_TO_REPAIR}") from exc
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    cut = "CUT SHORT (not closed: `cuffguard log repair` writes a complete copy)"
    print(f"{s['file']}: {'complete' if s['complete'] else cut}")
    print(f"  profile {s['profile']}, scenario {s['scenario']}, threshold {s['threshold']} %")
    print(f"  duration {s['duration_s']:.2f} s, {s['ticks']} ticks, {s['deadline_misses']} deadline misses")
    print(f"  time in unsafe zones {s['time_unsafe_s']:.2f} s ({100 * s['fraction_unsafe']:.1f} %)")
    if "registration" in s:  # mode transparent: nothing was guided, the figures only say when it was in a zone
        n = s["guidance"]["entries"]
        print(f"  no guidance (a shoulder registration): {n} zone {'entry' if n == 1 else 'entries'}, none guided")
    else:
        print(f"  {describe(s['guidance'])}")
    print(f"  maximum strain {s['max_strain_percent']:.2f} %")
    tau = s["max_shoulder_torque_nm"]
    print("  maximum guiding torques: " + ", ".join(f"{k} {v:.2f} Nm" for k, v in tau.items()))
    rom = s["range_of_motion_deg"]
    print("  range of motion: " + ", ".join(f"{k} {v[0]:.1f}..{v[1]:.1f} deg" for k, v in rom.items() if v))
    if s["safe_state_entries"]:
        print(f"  safe-state entries: {'; '.join(s['safe_state_entries'])}")
    print(f"  ended: {s['stop_reason']}")
    if "registration" in s:  # a registration session (mode transparent)
        print("\n".join(f"  {line}" for line in describe_registration(s["registration"])))
    return 0


def cmd_log_plot(args: argparse.Namespace) -> int:
    from app.log_figure import plot_session

    if not args.out.parent.is_dir():  # before the log is read (seconds for a long session)
        raise UsageError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    out = plot_session(read_log(args.file), args.out)
    print(f"wrote {out}")
    return 0


def cmd_log_export(args: argparse.Namespace) -> int:
    from controller.logs import export_csv, open_log

    written = export_csv(open_log(args.file), args.csv)
    print(f"wrote {len(written)} files to {args.csv}")
    return 0


def cmd_log_topics(args: argparse.Namespace) -> int:
    from controller.logs import open_log

    log = open_log(args.file)
    for topic, info in log.topics.items():
        print(f"{topic:24s} {info.messages:8d}  {info.encoding:8s} {info.schema}")
    return 0


def cmd_log_repair(args: argparse.Namespace) -> int:
    from controller.logs import repair_log

    out = args.out or args.file.with_name(args.file.stem + ".repaired.mcap")
    if out.exists():
        raise UsageError(f"{out} exists: a log is never overwritten")
    try:
        r = repair_log(args.file, out)
    except LogCutBeforeChunkError as exc:
        raise UsageError(
            f"{exc}; nothing to recover (a repaired copy keeps the complete chunks, and there is none)"
        ) from exc
    state = "it was complete already" if r.was_complete else "up to its last complete chunk"
    print(f"wrote {r.out}: {r.messages} messages, {r.attachments} attachments ({state})")
    return 0


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the `log` group."""
    log = sub.add_parser("log", help="session logs (MCAP): summary, figure, topics, CSV export, repair")
    log_sub = log.add_subparsers(dest="log_command", required=True, metavar="SUBCOMMAND")
    summary = log_sub.add_parser("summary", help="duration, ticks, misses, time unsafe, strain, torques, range")
    summary.add_argument("file", type=Path, help="a session log (.mcap)")
    summary.add_argument("--json", action="store_true", help="print JSON")
    summary.set_defaults(func=cmd_log_summary)
    plot = log_sub.add_parser("plot", help="the thesis-style figure of a session")
    plot.add_argument("file", type=Path, help="a session log (.mcap)")
    plot.add_argument("--out", type=Path, required=True, help="the PNG to write")
    plot.set_defaults(func=cmd_log_plot)
    topics = log_sub.add_parser("topics", help="the log's topics: messages, encoding, schema")
    topics.add_argument("file", type=Path, help="a session log (.mcap)")
    topics.set_defaults(func=cmd_log_topics)
    export = log_sub.add_parser("export", help="every topic as a CSV file (spreadsheets, MATLAB)")
    export.add_argument("file", type=Path, help="a session log (.mcap)")
    export.add_argument("--csv", type=Path, required=True, metavar="DIR", help="the folder to write (created)")
    export.set_defaults(func=cmd_log_export)
    repair = log_sub.add_parser("repair", help="a complete copy of a log cut short (killed writer, full disk)")
    repair.add_argument("file", type=Path, help="a session log (.mcap)")
    repair.add_argument("--out", type=Path, help="the copy to write (default FILE.repaired.mcap; must not exist)")
    repair.set_defaults(func=cmd_log_repair)
