"""``trav-nets spectra --sim DIR --real DIR --out DIR``: registered by :mod:`trav_nets.cli`.
Kept apart from ``trav_nets.run`` so that building the parser does not
import Lightning; the command imports ``trav_nets.run.spectra`` when it runs.

A bad input (a missing folder, one without imu recordings, no window at the matched speed)
prints one line ``trav_nets spectra: <message>`` naming the folder, and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from trav_nets.cli.numbers import NON_NEGATIVE, POSITIVE, Number, argument


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``spectra`` command."""
    sp = sub.add_parser(
        "spectra",
        help="simulated vs real vertical-acceleration PSD per class, matched speed",
        description="Reads two folders of recordings with IMU streams; writes spectra.png and "
        "TensorBoard figures into --out.",
    )
    sp.add_argument("--sim", type=Path, required=True, help="folder of simulated recordings")
    sp.add_argument("--real", type=Path, required=True, help="folder of real recordings")
    sp.add_argument("--out", type=Path, required=True, help="folder for spectra.png, tensorboard/")
    sp.add_argument(
        "--half-width",
        type=argument(POSITIVE),
        default=0.1,
        help="m/s around the real median speed",
    )
    sp.add_argument(
        "--speed-band",
        type=argument(NON_NEGATIVE),
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="m/s",
    )
    sp.add_argument(
        "--segment-samples",
        type=argument(Number(whole=True, lo=2)),
        default=64,
        help="Welch segment length",
    )
    sp.add_argument("--window-s", type=argument(POSITIVE), default=1.7)
    sp.set_defaults(func=_spectra)


def _spectra(args: argparse.Namespace) -> int:
    from trav_nets.run.spectra import compare_spectra  # deferred: imports Lightning

    _, png = compare_spectra(
        args.sim,
        args.real,
        args.out,
        half_width_m_s=args.half_width,
        speed_band_m_s=tuple(args.speed_band) if args.speed_band else None,
        segment_samples=args.segment_samples,
        window_s=args.window_s,
    )
    print(f"wrote {png}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the command; a RecordingError or ValueError becomes one line and exit status 2."""
    from trav_nets.recordings import RecordingError

    try:
        return args.func(args)
    except (RecordingError, ValueError, OSError) as e:
        print(f"trav_nets spectra: {e}", file=sys.stderr)
        return 2
