"""Every speed benchmark at quick sizes, one after the other, and one summary table (``make bench``).

    python benchmarks/run_all.py [--only sim,augment] [--timeout 300] [--full]

Each benchmark runs as its own process (so that one's threads and caches do not colour the
next), with the sizes of :data:`QUICK` (``--full``: its own defaults, which take far longer),
and its output is printed as it ends. Every benchmark measures its reference in the same
run and ends with ``SUMMARY {json}`` lines (figure, value, unit, reference, ratio = value /
the reference's value in the same unit); the table at the end gathers them. Quick sizes
keep the whole run to a few minutes on 2 cores; their figures are noisier than a full run's.
The exit status is 1 when a benchmark fails or prints no summary.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: benchmark -> its arguments at quick sizes
QUICK = {
    "sim": ["--quick"],
    "train": ["--steps", "10", "--batch-size", "64"],
    "predictor": ["--size-m", "4", "--repeats", "1"],
    "dense_predictor": ["--seconds", "0.5", "--threads", "2", "--no-sliding"],
    "proprio_predictor": ["--skip-train", "--calls", "100"],
    "patch_dataset": ["--simulate-s", "6", "--recordings", "1", "--sample-frames", "10"],
    "augment": ["--patches", "128", "--repeats", "1"],
    "vibration_features": ["--windows", "256", "--repeats", "2", "--threads", "0"],
    "visual_features": [
        "--patches",
        "32",
        "--ref-patches",
        "8",
        "--repeats",
        "1",
        "--threads",
        "0",
    ],
    "tnud_timings": ["--train", "50", "--repeats", "1", "--threads", "0,1"],
    "baselines": ["--quick", "--load", "quiet"],
}


def run_one(name: str, args: list[str], timeout_s: float) -> tuple[list[dict], float, str]:
    """(summary rows, wall seconds, error or "") of one benchmark, its output printed."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [sys.executable, str(HERE / f"{name}.py"), *args]
    print(f"\n## {name}: {' '.join(cmd[1:])}", flush=True)
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        return [], time.perf_counter() - t0, f"timed out after {timeout_s:g} s"
    wall = time.perf_counter() - t0
    rows = []
    for line in done.stdout.splitlines():
        if line.startswith("SUMMARY "):
            rows.append(json.loads(line.removeprefix("SUMMARY ")))
        else:
            print(line)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        return rows, wall, f"exit status {done.returncode}: {last}"
    return rows, wall, "" if rows else "no SUMMARY line"


def _number(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:,.0f}"


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--only", default=None, help="comma-separated benchmarks (default: all)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per benchmark")
    ap.add_argument("--full", action="store_true", help="each benchmark's own default sizes")
    args = ap.parse_args()
    names = list(QUICK) if args.only is None else args.only.split(",")
    unknown = [n for n in names if n not in QUICK]
    if unknown:
        ap.error(f"--only: unknown benchmarks {unknown}; known: {list(QUICK)}")
    table, failed, t_all = [], [], time.perf_counter()
    for name in names:
        rows, wall, error = run_one(name, [] if args.full else QUICK[name], args.timeout)
        table += [(name, r, wall) for r in rows]
        if error:
            failed.append(name)
            table.append((name, {"figure": f"FAILED: {error}"}, wall))
    total = time.perf_counter() - t_all
    print(f"\n# Summary ({'full' if args.full else 'quick'} sizes, {total:.0f} s in all)\n")
    print("| benchmark | figure | value | unit | reference (same run) | ratio | wall s |")
    print("|---|---|---|---|---|---|---|")
    for name, r, wall in table:
        value = _number(r["value"]) if "value" in r else "-"
        ratio = f"{r['ratio']:.2f}" if "ratio" in r else "-"
        print(
            f"| {name} | {r['figure']} | {value} | {r.get('unit', '')} | "
            f"{r.get('reference', '')} | {ratio} | {wall:.0f} |"
        )
    print("(ratio: the value over the reference's value, in the same unit)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
