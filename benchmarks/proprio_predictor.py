"""Proprio predictors: latency for one window on one thread; proprio_cnn training on BorealTC.

    python benchmarks/proprio_predictor.py [--predictor RUN/predictor.ts ...] [--threads 1]
        [--borealtc ../shared/data/borealtc] [--epochs 30] [--skip-train]

**Latency.** For each predictor (default: a freshly initialised spectrogram CNN and a fitted
AdaBoost, BorealTC's layout: 10 channels x 170 samples at 100 Hz; timings do not depend on
the weights), the wall time of one call on one (1, C, T) window, eager, TorchScript (.ts) and
torch.export (.pt2) copies: median and 95th percentile of --calls calls after a warm-up, and
the median against the reference measured in the same run (the eager predictor a fresh one was
exported from, else the ``.ts``). The goal is under 2 ms (online use at 100 Hz). The input
checks are part of the timed call.

**Training.** When the BorealTC folder exists (and not --skip-train): imports it into a
temporary folder and runs ``train(experiment=proprio_cnn, data.split=windows)`` for
--epochs epochs, printing the wall time of the import, of the whole run (windows, fit,
test, export) and of the fit alone, with the test accuracy.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
CHANNELS = ["imu.ax", "imu.ay", "imu.az", "imu.wx", "imu.wy", "imu.wz"]
CHANNELS += ["motors.cur_l", "motors.cur_r", "motors.vel_l", "motors.vel_r"]
UNITS = ["m/s^2"] * 3 + ["rad/s"] * 3 + ["A", "A", "m/s", "m/s"]
LAYOUT = {"classes": ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"], "channels": CHANNELS,
          "units": UNITS, "rate_hz": 100.0, "window_samples": 170}  # fmt: skip


def fresh_predictors(out: Path) -> tuple[dict[str, Path], dict[str, torch.nn.Module]]:
    """A CNN and an AdaBoost predictor of BorealTC's layout, exported into ``out``; the
    exported files and the eager predictors they were exported from."""
    from trav_nets.export import example_windows, export_predictor, predictor_meta
    from trav_nets.tasks import ProprioBaselineTask, ProprioClassificationTask

    torch.manual_seed(0)
    cnn = ProprioClassificationTask(**LAYOUT).eval()
    boost = ProprioBaselineTask(**LAYOUT)
    x = example_windows(CHANNELS, UNITS, 170, 250, seed=1)
    boost.fit_baseline([(x, torch.arange(250) % 5)])
    paths, eager = {}, {}
    for name, task in (("proprio_cnn", cnn), ("proprio_adaboost", boost)):
        meta = json.dumps(predictor_meta(task.build_predictor()))
        eager[name] = task.build_predictor(meta).eval()
        report = export_predictor(eager[name], out / name)
        paths[name] = Path(report["paths"]["ts"])
    return paths, eager


def latency_ms(module, x: torch.Tensor, calls: int) -> tuple[float, float]:
    """(median, 95th percentile) of one call, milliseconds."""
    with torch.no_grad():
        for _ in range(20):
            module(x)
        times = []
        for _ in range(calls):
            t0 = time.perf_counter()
            module(x)
            times.append(1e3 * (time.perf_counter() - t0))
    times.sort()
    return statistics.median(times), times[int(0.95 * (len(times) - 1))]


def latency_table(
    paths: dict[str, Path], calls: int, eager: dict[str, torch.nn.Module] | None = None
) -> list[dict]:
    """Print each predictor's latency per format against its reference measured here: the
    eager predictor it was exported from (fresh predictors), else its ``.ts``. Returns one
    summary row per predictor (its ``.ts``)."""
    from trav_nets.export import example_windows, load_predictor

    print("| predictor | format | median ms | p95 ms | median / reference |")
    print("|---|---|---|---|---|")
    summary = []
    for name, ts in paths.items():
        _, meta = load_predictor(ts)
        names = [c["name"] for c in meta["channels"]]
        units = [c["unit"] for c in meta["channels"]]
        x = example_windows(names, units, int(meta["window_samples"]), 1, seed=3)
        forms = {"eager": eager[name]} if eager and name in eager else {}
        forms |= {
            fmt: load_predictor(ts.with_suffix(f".{fmt}"))[0]
            for fmt in ("ts", "pt2")
            if ts.with_suffix(f".{fmt}").is_file()
        }
        ref_name = next(iter(forms))
        medians = {}
        for fmt, module in forms.items():
            med, p95 = latency_ms(module, x, calls)
            medians[fmt] = med
            print(f"| {name} | {fmt} | {med:.3f} | {p95:.3f} | {med / medians[ref_name]:.2f} |")
        summary.append({
            "figure": f"{name} .ts, one window", "value": medians["ts"], "unit": "ms",
            "reference": f"{ref_name} predictor", "ratio": medians["ts"] / medians[ref_name],
        })  # fmt: skip
    return summary


def train_on_borealtc(src: Path, epochs: int) -> None:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.utils import instantiate
    from omegaconf import open_dict

    from trav_nets.recordings.borealtc import import_borealtc
    from trav_nets.run import train

    work = Path(tempfile.mkdtemp())
    t0 = time.perf_counter()
    import_borealtc(src, work / "recs")
    t_import = time.perf_counter() - t0
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[
                "experiment=proprio_cnn",
                f"data.recordings_dir={work / 'recs'}",
                f"data.cache_dir={work / 'cache'}",
                "data.split=windows",
                f"trainer.max_epochs={epochs}",
                "trainer.enable_progress_bar=false",
            ],
        )
    GlobalHydra.instance().clear()
    with open_dict(cfg):
        cfg.paths.root_dir = str(work)
        cfg.paths.output_dir = str(work / "run")
    t0 = time.perf_counter()
    dm = instantiate(cfg.data)
    dm.setup()  # builds the windows into the cache that train() then loads
    t_windows = time.perf_counter() - t0
    t0 = time.perf_counter()
    results = train(cfg)
    total = time.perf_counter() - t0
    n_train = results["data"]["train"]["windows"]
    print(f"BorealTC import: {t_import:.1f} s; windows built: {t_windows:.1f} s")
    print(
        f"proprio_cnn, split=windows fold 0, {epochs} epochs, {n_train} training windows, "
        f"{torch.get_num_threads()} threads: train + test + export {total:.0f} s "
        f"({total / epochs:.1f} s per epoch at most); test/acc {results['test/acc']:.4f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--predictor", type=Path, nargs="*", default=None)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--calls", type=int, default=500)
    ap.add_argument("--borealtc", type=Path, default=ROOT.parent / "shared/data/borealtc")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--train-threads", type=int, default=2)
    ap.add_argument("--skip-train", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    eager = None
    if args.predictor:
        from trav_nets.export import read_meta

        paths = {f"{read_meta(p).get('model', p.stem)} ({p})": p for p in args.predictor}
    else:
        paths, eager = fresh_predictors(Path(tempfile.mkdtemp()))
    print(f"latency of one window, {args.threads} thread(s), {args.calls} calls:")
    for row in latency_table(paths, args.calls, eager):  # one line each for run_all.py
        print("SUMMARY " + json.dumps(row))
    if args.skip_train:
        return
    if not args.borealtc.is_dir():
        print(f"{args.borealtc}: not present, no training benchmark")
        return
    torch.set_num_threads(args.train_threads)
    train_on_borealtc(args.borealtc, args.epochs)


if __name__ == "__main__":
    main()
