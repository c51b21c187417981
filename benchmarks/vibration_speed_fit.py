"""Speed normalisation of the vibration cost, measured on the simulator (issue 10, section 1).

    python benchmarks/vibration_speed_fit.py                        # simulate into a temp folder
    python benchmarks/vibration_speed_fit.py --out-dir /tmp/speedfit --write conf/vibration/pioneer3at.yaml

Simulates the robot (default ``pioneer3at``, physics of ``conf/simulate.yaml``, no camera)
on one terrain class (the world ``conf/world/gravel_field.yaml``: the park's gravel over the
whole map) with the ``random_goals`` driver at each commanded speed of ``--speeds`` (``--recordings``
recordings of ``--duration-s`` per speed, a seed per speed), cuts the recordings into
``--window-s`` windows (``trav_nets.data_modules.vibration.vibration_windows``, channel
``a_vertical``, windows of the class only), and fits ``cost = a speed^b`` on the windows'
mean speed (``trav_nets.labels.fit_class_speed_normalisation``) for both cost kinds
(``trav_nets.features.vibration_cost``: amplitude distance, m/s^2; band power 1-30 Hz,
(m/s^2)^2). Prints the fits (a, b, RMS residual of log cost, speed range) and, per commanded
speed, the windows' mean speed with the median raw and speed-normalised costs (flat in
speed when the normalisation works). ``--write PATH`` stores the fits as the robot's
default normalisation (``load_speed_normalisation``).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from trav_nets.configs import conf_dir, load_yaml  # noqa: E402
from trav_nets.data_modules.vibration import (  # noqa: E402
    speed_normalisation_yaml,
    vibration_windows,
)
from trav_nets.features import CMU_BAND_HZ, VIBRATION_COST_KINDS, vibration_cost  # noqa: E402
from trav_nets.labels import (  # noqa: E402
    VERTICAL_CHANNEL,
    fit_class_speed_normalisation,
    speed_normalised_cost,
)
from trav_nets.sim import load_world_config, simulate_recordings  # noqa: E402
from trav_nets.sim.drivers import driver_defaults  # noqa: E402

CLASS = "gravel"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--out-dir", type=Path, default=None, help="recordings (default: a temp folder)"
    )
    ap.add_argument("--speeds", default="0.1,0.2,0.3,0.4,0.5,0.6,0.7", help="m/s, commanded")
    ap.add_argument("--recordings", type=int, default=2, help="per commanded speed")
    ap.add_argument("--duration-s", type=float, default=40.0)
    ap.add_argument("--robot", default="pioneer3at")
    ap.add_argument("--world", default="gravel_field")
    ap.add_argument("--window-s", type=float, default=1.7)
    ap.add_argument("--reference-speed", type=float, default=0.4, help="m/s (random_goals' speed)")
    ap.add_argument("--min-speed", type=float, default=0.05, help="m/s; slower windows left out")
    ap.add_argument("--cost", choices=VIBRATION_COST_KINDS, default="amplitude_distance")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--write", type=Path, default=None, help="store the fits in this YAML file")
    args = ap.parse_args(argv)
    speeds = [float(s) for s in args.speeds.split(",")]

    with tempfile.TemporaryDirectory() as tmp:
        root = args.out_dir or Path(tmp)
        physics = load_yaml(conf_dir() / "simulate.yaml")["physics"]
        world = load_world_config(args.world)
        t0 = time.perf_counter()
        paths = []
        for i, v in enumerate(speeds):
            driver = {**driver_defaults("random_goals"), "speed_m_s": v}
            paths += simulate_recordings(
                root / f"v{v:.2f}",
                recordings=args.recordings,
                seed=i,
                world=world,
                robot=args.robot,
                driver=driver,
                duration_s=args.duration_s,
                camera=False,
                physics=physics,
                workers=args.workers,
                progress=False,
                summary=False,
            )
        sim_s = time.perf_counter() - t0
        w = vibration_windows(paths, window_s=args.window_s, channels=(VERTICAL_CHANNEL,))
    a_v = torch.from_numpy(w.channel(VERTICAL_CHANNEL).astype(np.float64))
    mine = w.labels == w.class_names.index(CLASS)
    command_of = np.asarray([speeds[r // args.recordings] for r in w.recording])
    print(
        f"{args.robot} on {args.world} ({CLASS}): {args.recordings} x {len(speeds)} recordings of "
        f"{args.duration_s:g} s at {speeds} m/s commanded, simulated in {sim_s:.0f} s; "
        f"{mine.sum()} {args.window_s:g} s windows of {CLASS} (of {len(w)}; dropped {w.dropped})"
    )
    fits, ranges = {}, {}
    print(
        "\n| cost | a | b | RMS residual of ln cost | windows used / left out | speed range, m/s |"
    )
    print("|---|---|---|---|---|---|")
    for kind in VIBRATION_COST_KINDS:
        cost = vibration_cost(a_v, w.rate_hz, kind).numpy()
        fit = fit_class_speed_normalisation(
            w, cost, CLASS, min_speed_m_s=args.min_speed, reference_speed_m_s=args.reference_speed
        )
        used = mine & (w.speed_m_s >= args.min_speed) & (cost > 0)
        fits[kind], ranges[kind] = (
            fit,
            (float(w.speed_m_s[used].min()), float(w.speed_m_s[used].max())),
        )
        print(
            f"| {kind} | {fit.a:.4g} | {fit.b:.3f} | {fit.rms_log_residual:.3f} | "
            f"{fit.n_used} / {fit.n_excluded} | {ranges[kind][0]:.3f}-{ranges[kind][1]:.3f} |"
        )
        normed = speed_normalised_cost(cost, w.speed_m_s, fit)
        print(f"\n{kind}: per commanded speed (normalised to {fit.reference_speed_m_s:g} m/s)")
        print("| command, m/s | windows | mean speed, m/s | median cost | median normalised |")
        print("|---|---|---|---|---|")
        for v in speeds:
            sel = mine & (command_of == v)
            ok = sel & np.isfinite(normed)
            print(
                f"| {v:.2f} | {sel.sum()} | {w.speed_m_s[sel].mean():.3f} | "
                f"{np.median(cost[sel]):.4g} | "
                f"{np.median(normed[ok]) if ok.any() else float('nan'):.4g} |"
            )
        print()
    if args.write is not None:
        command = "python benchmarks/vibration_speed_fit.py " + shlex.join(
            sys.argv[1:] if argv is None else argv
        )
        header = (
            f"Speed normalisation of the vibration cost of the {args.robot}, measured on the\n"
            f"simulator: cost = a speed^b fitted on {args.window_s:g} s windows of {CLASS}\n"
            f"(world {args.world}, random_goals at {speeds} m/s commanded, {args.duration_s:g} s\n"
            "each). Read by trav_nets.data_modules.vibration.load_speed_normalisation;\n"
            "docs/simulation.md, 'Speed normalisation of the vibration cost'."
        )
        text = speed_normalisation_yaml(
            robot=args.robot,
            terrain_class=CLASS,
            cost=args.cost,
            fits=fits,
            speed_range_m_s=ranges,
            band_hz=CMU_BAND_HZ,
            window_s=w.window_s,
            command=command,
            header=header,
        )
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text(text)
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
