"""``trav-nets experts RUN RUN [...] --out DIR``: a product of experts from patch
CNN runs trained apart (:mod:`trav_nets.run.experts`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``experts`` command."""
    sp = sub.add_parser(
        "experts",
        help="one product-of-experts run (and predictor) from patch CNN runs trained apart",
        description="Reads two or more patch CNN run directories; writes a new run directory "
        "(config.yaml, checkpoints/best.ckpt, metrics.json, predictor.ts/.pt2) into --out.",
    )
    sp.add_argument("runs", type=Path, nargs="+", help="run directories (or checkpoints)")
    sp.add_argument("--out", type=Path, required=True, help="the new run directory")
    sp.add_argument("--formats", default="ts,pt2", help="predictor formats (ts, pt2, onnx)")
    sp.set_defaults(func=_experts)


def _experts(args: argparse.Namespace) -> int:
    from trav_nets.run.experts import combine_runs, experts_report  # deferred: Lightning

    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    print(experts_report(combine_runs(args.runs, args.out, formats)))
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the command; a ValueError, a missing run or a load error becomes one line and
    exit status 2."""
    try:
        return args.func(args)
    except (ValueError, OSError) as e:
        print(f"trav_nets experts: {e}", file=sys.stderr)
        return 2
