"""``trav-nets calibrate speed RECORDINGS... --robot NAME [--out PATH]``: a robot's speed
normalisation of the vibration cost, fitted on its own drives. Registered by
:mod:`trav_nets.cli`; the fit is :func:`trav_nets.data_modules.vibration.fit_speed_normalisation`.

The file goes to ``vibration/<robot>.yaml`` in the user's config folder (the first folder of
``TRAV_NETS_CONFIG_PATH``), where ``data.speed_normalisation=auto`` finds it, or to ``--out``;
it is written through a temporary file and a rename, and an existing file is replaced only
with ``--overwrite``. The package's own ``conf/`` is written only when ``--out`` names it.

A bad input (no recordings, an unknown robot, recordings of another robot, an existing file,
no config folder, too few windows) prints one line ``trav_nets calibrate speed: <message>``
naming the argument, and exits with status 2.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from trav_nets.cli.numbers import NON_NEGATIVE, POSITIVE, argument


class CalibrationError(ValueError):
    """A bad argument of ``calibrate``, named in the message."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` group."""
    cal = sub.add_parser(
        "calibrate",
        help="fit a robot's own calibrations from its recordings",
        description="Fit what trav_nets needs to know about a robot from its own drives.",
    )
    cal_sub = cal.add_subparsers(dest="calibrate_command", required=True, metavar="{speed}")
    sp = cal_sub.add_parser(
        "speed",
        help="the speed normalisation of the vibration cost (cost = a speed^b)",
        description="Reads folders of recordings (or recordings) of one robot driving one "
        "terrain class at several speeds; fits cost = a speed^b on their windows for both cost "
        "kinds and writes the YAML that data.speed_normalisation=auto reads: "
        "vibration/<robot>.yaml in the first folder of TRAV_NETS_CONFIG_PATH, or --out "
        "(through a temporary file; an existing file only with --overwrite).",
    )
    sp.add_argument("recordings", type=Path, nargs="+", help="folders of recordings, or recordings")
    sp.add_argument(
        "--robot", required=True, help="robot config name (robot/<name>.yaml on the config path)"
    )
    sp.add_argument("--out", type=Path, default=None, help="the YAML file to write")
    sp.add_argument("--overwrite", action="store_true", help="replace an existing file")
    sp.add_argument(
        "--terrain-class", default=None, help="the class to fit on (default: the only one)"
    )
    sp.add_argument("--cost", default="amplitude_distance", help="amplitude_distance or band_power")
    sp.add_argument("--window-s", type=argument(POSITIVE), default=1.7, help="window length, s")
    sp.add_argument(
        "--min-speed",
        type=argument(NON_NEGATIVE),
        default=0.05,
        help="m/s; slower windows left out",
    )
    sp.add_argument(
        "--reference-speed",
        type=argument(POSITIVE),
        default=None,
        help="m/s the cost is normalised to (default: the median speed of the windows)",
    )
    sp.set_defaults(func=_speed)


def _target(robot: str, out: Path | None, overwrite: bool) -> Path:
    """Where the file goes: ``out``, else ``vibration/<robot>.yaml`` in the user's folder."""
    from trav_nets.configs import CONFIG_PATH_ENV, conf_dir, user_config_dirs

    if out is None:
        folders = user_config_dirs()
        if not folders:
            raise CalibrationError(
                f"--out: not given and {CONFIG_PATH_ENV} names no config folder; set "
                f"{CONFIG_PATH_ENV}=DIR (the file goes to DIR/vibration/{robot}.yaml) or give "
                "--out PATH"
            )
        ours = conf_dir() / "vibration" / f"{robot}.yaml"
        if ours.is_file():
            raise CalibrationError(
                f"--robot {robot}: trav_nets has its own {ours}, so a vibration/{robot}.yaml "
                "in your config folder would be refused; give --out PATH and train with "
                "data.speed_normalisation=PATH"
            )
        out = folders[0] / "vibration" / f"{robot}.yaml"
    if out.suffix not in (".yaml", ".yml"):
        raise CalibrationError(f"--out {str(out)!r}: expected a .yaml file")
    if out.exists() and not overwrite:
        raise CalibrationError(f"--out {str(out)!r} exists; give --overwrite to replace it")
    if out.is_dir():
        raise CalibrationError(f"--out {str(out)!r} is a folder, expected a .yaml file")
    return out


def _recordings(folders: list[Path], robot: str) -> list[Path]:
    """The recordings of RECORDINGS, all of ``robot`` where they name theirs."""
    from trav_nets.recordings import list_recordings, open_recording

    paths = []
    for path in folders:
        if not path.is_dir():
            raise CalibrationError(f"RECORDINGS {str(path)!r} is not a folder")
        found = list_recordings(path, [])
        if not found:
            raise CalibrationError(f"RECORDINGS {str(path)!r} holds no recordings")
        paths += found
    for p in paths:
        theirs = open_recording(p).robot.get("name")
        if theirs and theirs != robot:
            raise CalibrationError(
                f"--robot {robot}: recording {p.name!r} of RECORDINGS was driven by {theirs!r}"
            )
    return paths


def _command(args: argparse.Namespace) -> str:
    """The command line that makes the file, as stored in it."""
    words = ["trav-nets", "calibrate", "speed", *map(str, args.recordings), "--robot", args.robot]
    for flag, value, default in (
        ("--terrain-class", args.terrain_class, None),
        ("--cost", args.cost, "amplitude_distance"),
        ("--window-s", args.window_s, 1.7),
        ("--min-speed", args.min_speed, 0.05),
        ("--reference-speed", args.reference_speed, None),
        ("--out", args.out, None),
    ):
        if value != default:
            words += [flag, str(value)]
    return shlex.join(words)


def _speed(args: argparse.Namespace) -> int:
    from trav_nets.atomic import write_text
    from trav_nets.configs import find_config, group_names
    from trav_nets.data_modules.vibration import (  # deferred: torch
        fit_speed_normalisation,
        speed_normalisation_yaml,
    )

    if find_config("robot", args.robot) is None:
        raise CalibrationError(
            f"--robot {args.robot!r}: no robot config of that name; known: {group_names('robot')}"
        )
    target = _target(args.robot, args.out, args.overwrite)
    paths = _recordings(args.recordings, args.robot)
    norm = fit_speed_normalisation(
        paths,
        robot=args.robot,
        terrain_class=args.terrain_class,
        cost=args.cost,
        window_s=args.window_s,
        min_speed_m_s=args.min_speed,
        reference_speed_m_s=args.reference_speed,
        command=_command(args),
        path=target,
    )
    header = (
        f"Speed normalisation of the vibration cost of the {norm.robot}: cost = a speed^b\n"
        f"fitted on {norm.window_s:g} s windows of {norm.terrain_class} from {len(paths)} "
        f"recording(s) of {', '.join(map(str, args.recordings))}.\n"
        "Read by trav_nets.data_modules.vibration.load_speed_normalisation."
    )
    text = speed_normalisation_yaml(
        robot=norm.robot,
        terrain_class=norm.terrain_class,
        cost=norm.cost,
        fits=norm.fits,
        speed_range_m_s=norm.speed_range_m_s,
        band_hz=norm.band_hz,
        window_s=norm.window_s,
        command=norm.command,
        header=header,
    )
    print(f"{norm.robot} on {norm.terrain_class}, {len(paths)} recording(s):")
    print("| cost | a | b | RMS residual of ln cost | windows used / left out | speed range, m/s |")
    print("|---|---|---|---|---|---|")
    for kind, fit in norm.fits.items():
        lo, hi = norm.speed_range_m_s[kind]
        print(
            f"| {kind} | {fit.a:.4g} | {fit.b:.3f} | {fit.rms_log_residual:.3f} | "
            f"{fit.n_used} / {fit.n_excluded} | {lo:.3f}-{hi:.3f} |"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    write_text(target, text)
    print(f"wrote {target}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the command; a bad argument, recording or fit becomes one line and exit status 2."""
    from trav_nets.recordings import RecordingError

    try:
        return args.func(args)
    except (RecordingError, ValueError, OSError) as e:
        print(f"trav_nets calibrate {args.calibrate_command}: {e}", file=sys.stderr)
        return 2
