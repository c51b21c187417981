"""Command-line commands for recordings: ``bag export|import``, ``import borealtc``, ``inspect``,
``validate``, ``repair``. Registered by :mod:`trav_nets.cli`.

A bad input (a missing path, a file where a folder is expected, a folder that is not a bag or
not a recording, an unknown robot) prints one line ``trav_nets <command>: <message>`` naming
the argument or file, and exits with status 2; a list of problems follows on indented lines.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from trav_nets.cli.numbers import FRACTION, NON_NEGATIVE, POSITIVE, argument
from trav_nets.recordings.bag import export_bag, import_bag, load_robot_config
from trav_nets.recordings.borealtc import ACCEL_UNITS, GYRO_UNITS, TIME_UNITS, import_borealtc
from trav_nets.recordings.format import (
    RECORDING_JSON,
    RecordingError,
)
from trav_nets.recordings.reader import list_recordings
from trav_nets.recordings.summary import format_summary, inspect_path
from trav_nets.recordings.validate import repair_recording, validate_recording


def _key_value(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def _robot_arg(text: str) -> str:
    name = text.split("=", 1)[1] if text.startswith("robot=") else text
    if not name or "/" in name:
        raise argparse.ArgumentTypeError(
            f"expected robot=<name> (a file conf/robot/<name>.yaml), got {text!r}"
        )
    return name


def register(sub: argparse._SubParsersAction) -> None:
    """Add this package's commands to the top-level parser's subparsers."""
    _register_bag(sub)
    _register_import(sub)
    _register_inspect(sub)
    _register_validate(sub)
    _register_repair(sub)


def _register_bag(sub: argparse._SubParsersAction) -> None:
    """``bag export`` and ``bag import``."""
    bag = sub.add_parser(
        "bag",
        help="export a recording to a ROS 2 bag, or import a ROS 1/2 bag",
        description="Convert between recordings (docs/recordings.md) and ROS bags.",
    )
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, metavar="{export,import}")
    _register_bag_export(bag_sub)
    _register_bag_import(bag_sub)


def _register_bag_export(bag_sub: argparse._SubParsersAction) -> None:
    ex = bag_sub.add_parser(
        "export",
        help="recording -> ROS 2 bag (MCAP)",
        description="Reads a recording folder; writes one ROS 2 bag (OUT.mcap, or a bag folder "
        "for sqlite3 / a .bag for ros1) with its streams, frames, calibration and /tf_static.",
    )
    ex.add_argument("recording", type=Path, help="recording folder")
    ex.add_argument(
        "out", type=Path, help="output: OUT.mcap (one file) or a folder name (ROS 2 bag folder)"
    )
    ex.add_argument("--storage", choices=["mcap", "sqlite3", "ros1"], default="mcap")
    ex.add_argument(
        "--topic",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=TOPIC",
        help="override a topic, e.g. imu=/imu/raw",
    )
    ex.add_argument("--overwrite", action="store_true", help="replace an existing output")
    ex.add_argument(
        "--compress-rgb",
        action="store_true",
        help="PNG recordings: put the PNG files on <rgb>/compressed instead of raw Images (smaller bag)",
    )
    ex.set_defaults(func=_bag_export)


def _register_bag_import(bag_sub: argparse._SubParsersAction) -> None:
    im = bag_sub.add_parser(
        "import",
        help="ROS bag (.bag, ROS 2 folder, .mcap, .db3) -> recording",
        description="Reads a ROS 1 or ROS 2 bag and the robot config's topics; writes one "
        "recording folder into OUT_DIR (written to a temporary folder, then renamed).",
    )
    im.add_argument("bag", type=Path)
    im.add_argument("out_dir", type=Path, help="folder that receives the recording folder")
    im.add_argument(
        "robot",
        type=_robot_arg,
        metavar="robot=<name>",
        help="robot config conf/robot/<name>.yaml (topics, frames, wheel joints)",
    )
    im.add_argument(
        "--conf-dir",
        type=Path,
        default=None,
        help="config folder holding robot/<name>.yaml (default: the repository's conf/)",
    )
    im.add_argument("--name", default=None, help="recording name (default: from the bag)")
    im.add_argument("--topic", type=_key_value, action="append", default=[], metavar="KEY=TOPIC")
    im.add_argument("--overwrite", action="store_true")
    im.add_argument(
        "--repair",
        action="store_true",
        help="remove NaN/inf and non-increasing samples, with a count",
    )
    im.add_argument("--max-removed-fraction", type=argument(FRACTION), default=0.01)
    im.add_argument("--depth-tolerance-s", type=argument(POSITIVE), default=0.02)
    im.set_defaults(func=_bag_import)


def _register_import(sub: argparse._SubParsersAction) -> None:
    """``import borealtc``."""
    imp = sub.add_parser("import", help="import a dataset in another format")
    imp_sub = imp.add_subparsers(dest="import_command", required=True, metavar="{borealtc}")
    bt = imp_sub.add_parser(
        "borealtc",
        help="BorealTC CSV folders -> one recording per drive",
        description="Reads BorealTC's CSV folders (imu_*.csv, pro_*.csv per drive, a folder per "
        "terrain); writes one recording per drive into OUT_DIR.",
    )
    bt.add_argument("src_dir", type=Path)
    bt.add_argument("out_dir", type=Path)
    bt.add_argument("--overwrite", action="store_true")
    bt.add_argument("--repair", action="store_true")
    bt.add_argument("--max-removed-fraction", type=argument(FRACTION), default=0.01)
    bt.add_argument(
        "--time-unit",
        choices=["auto", *TIME_UNITS],
        default="auto",
        help="unit of every file's time column; auto (default): detected per file from the "
        "median step and the first timestamp, and a note says which",
    )
    bt.add_argument(
        "--accel-unit",
        choices=list(ACCEL_UNITS),
        default="m/s^2",
        help="unit of ax, ay, az (g: multiplied by 9.80665); a file in another unit is refused",
    )
    bt.add_argument(
        "--gyro-unit",
        choices=list(GYRO_UNITS),
        default="rad/s",
        help="unit of wx, wy, wz (deg/s: multiplied by pi/180); a file in another unit is refused",
    )
    bt.set_defaults(func=_import_borealtc)


def _register_inspect(sub: argparse._SubParsersAction) -> None:
    ins = sub.add_parser(
        "inspect",
        help="summarise a recording or a folder of recordings",
        description="Reads a recording or a folder of them; prints streams, rates, duration, "
        "distance driven and terrain (or JSON). Writes nothing.",
    )
    ins.add_argument("path", type=Path)
    ins.add_argument(
        "--json", action="store_true", help="print a JSON list, one object per recording"
    )
    ins.add_argument(
        "--min-speed",
        type=argument(NON_NEGATIVE),
        default=0.05,
        help="m/s; samples slower than this are not 'driving'",
    )
    ins.set_defaults(func=_inspect)


def _register_validate(sub: argparse._SubParsersAction) -> None:
    val = sub.add_parser(
        "validate",
        help="check recordings; exit status 1 when any is invalid",
        description="Reads a recording or a folder of them and checks them against the format "
        "(docs/recordings.md); prints each problem. Writes nothing.",
    )
    val.add_argument("path", type=Path)
    val.add_argument(
        "--decode-frames",
        action="store_true",
        help="decode every frame (slow) instead of checking signatures",
    )
    val.set_defaults(func=_validate)


def _register_repair(sub: argparse._SubParsersAction) -> None:
    rep = sub.add_parser(
        "repair",
        help="remove bad stream samples (NaN/inf, non-increasing time) with a count",
        description="Reads a recording; rewrites its bad streams in place (each written to a "
        "temporary file, then renamed) and prints what it removed and what remains wrong.",
    )
    rep.add_argument("recording", type=Path)
    rep.add_argument(
        "--stream", action="append", default=None, help="stream to repair (repeatable; default all)"
    )
    rep.add_argument("--max-removed-fraction", type=argument(FRACTION), default=0.01)
    rep.add_argument("--dry-run", action="store_true", help="only count")
    rep.set_defaults(func=_repair)


def _folder_arg(path: Path, what: str) -> Path:
    """``path`` if it is an existing folder, else RecordingError naming the argument ``what``."""
    if not path.exists():
        raise RecordingError(f"{what} {str(path)!r} does not exist")
    if not path.is_dir():
        raise RecordingError(f"{what} {str(path)!r} is a file, expected a folder")
    return path


def _recording_arg(path: Path, what: str = "RECORDING") -> Path:
    """``path`` if it is a recording folder (it has recording.json), else RecordingError."""
    _folder_arg(path, what)
    if not (path / RECORDING_JSON).is_file():
        raise RecordingError(
            f"{what} {str(path)!r} is a folder without {RECORDING_JSON}, not a recording"
        )
    return path


def _bag_export(args: argparse.Namespace) -> int:
    _recording_arg(args.recording)
    out = export_bag(
        args.recording,
        args.out,
        topics=dict(args.topic),
        storage=args.storage,
        overwrite=args.overwrite,
        compress_rgb=args.compress_rgb,
    )
    print(f"wrote {out}")
    return 0


def _bag_import(args: argparse.Namespace) -> int:
    robot = load_robot_config(args.robot, args.conf_dir)
    result = import_bag(
        args.bag,
        args.out_dir,
        robot,
        name=args.name,
        topics=dict(args.topic),
        overwrite=args.overwrite,
        repair=args.repair,
        max_removed_fraction=args.max_removed_fraction,
        depth_tolerance_s=args.depth_tolerance_s,
    )
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {result.path}")
    return 0


def _import_borealtc(args: argparse.Namespace) -> int:
    _folder_arg(args.src_dir, "SRC_DIR")
    result = import_borealtc(
        args.src_dir,
        args.out_dir,
        overwrite=args.overwrite,
        repair=args.repair,
        max_removed_fraction=args.max_removed_fraction,
        time_unit=args.time_unit,
        accel_unit=args.accel_unit,
        gyro_unit=args.gyro_unit,
    )
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    for s in result.skipped:
        print(f"skipped: {s}", file=sys.stderr)
    for s in result.ignored:
        print(f"ignored: {s}", file=sys.stderr)
    print(
        f"wrote {len(result.paths)} recording(s) to {args.out_dir}; skipped "
        f"{len(result.skipped)} run(s) without IMU data; ignored {len(result.ignored)} other "
        "file(s) or folder(s)"
    )
    return 0


def _inspect(args: argparse.Namespace) -> int:
    _folder_arg(args.path, "PATH")
    summaries, stray = inspect_path(args.path, min_speed_m_s=args.min_speed)
    for s in stray:
        print(f"warning: {s}", file=sys.stderr)
    if args.json:
        print(json.dumps(summaries, indent=2))
    else:
        print("\n".join(format_summary(s) for s in summaries))
    return 0 if all(s["valid"] for s in summaries) and not stray else 1


def _validate(args: argparse.Namespace) -> int:
    _folder_arg(args.path, "PATH")
    stray: list[str] = []
    paths = list_recordings(args.path, stray)
    if not paths and not stray:
        raise RecordingError(f"{args.path}: no recordings found")
    bad = len(stray)
    for s in stray:
        print(f"INVALID {s}")
    for p in paths:
        try:
            problems = validate_recording(p, decode_frames=args.decode_frames, raise_on_error=False)
        except (RecordingError, OSError) as e:  # one unreadable recording does not stop the rest
            problems = getattr(e, "problems", None) or [str(e)]
        bad += bool(problems)
        print(f"{'ok     ' if not problems else 'INVALID'} {p}")
        for pr in problems:
            print(f"  {pr}")
    print(f"{len(paths) + len(stray) - bad} valid, {bad} invalid")
    return 1 if bad else 0


def _repair(args: argparse.Namespace) -> int:
    _recording_arg(args.recording)
    report = repair_recording(
        args.recording, args.stream, args.max_removed_fraction, dry_run=args.dry_run
    )
    verb = "would remove" if args.dry_run else "removed"
    for s, c in report.items():
        print(
            f"{s}: {verb} {c['nonfinite']} NaN/inf and {c['nonincreasing']} non-increasing sample(s), kept {c['kept']}"
        )
    if not report:
        print("nothing to repair")
    # what the repair does not fix (missing files, bad frames, calibration, ...) is still wrong
    remaining = validate_recording(
        args.recording,
        decode_frames=False,
        raise_on_error=False,
        assume_repaired=list(report) if args.dry_run else (),
    )
    if remaining:
        state = "would remain" if args.dry_run else "remain"
        print(f"{len(remaining)} problem(s) {state} that repair does not fix:")
        for pr in remaining:
            print(f"  {pr}")
        return 1
    return 0


def command_name(args: argparse.Namespace) -> str:
    """The command as typed: "bag export", "import borealtc", "validate", ..."""
    parts = [args.command]
    for sub in ("bag_command", "import_command"):
        if getattr(args, sub, None):
            parts.append(getattr(args, sub))
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Run a parsed command; a RecordingError or OSError becomes one line
    ``trav_nets <command>: <message>`` on stderr and exit status 2."""
    try:
        return args.func(args)
    except RecordingError as e:
        message = str(e)
    except OSError as e:  # a file system error that no check above anticipated
        message = f"{e.strerror or e}: {e.filename}" if e.filename else str(e)
    cmd = command_name(args)
    message = message.removeprefix(f"{cmd}: ")  # the library's own label of the command
    print(f"trav_nets {cmd}: {message}", file=sys.stderr)
    return 2
