"""Speed and quality of trav_nets.baselines against scikit-learn, measured in one run.

Sizes follow the papers: AdaBoost on 10,000 x 112 features (Sarvadevabhatla's visual feature
count), 4 classes, 100 rounds; GP regression on 2,582 x 24 (TNUD's sample count),
fitted with 3 starts, predicting 258 points with their standard deviation; k-means on
50,000 x 3 pixels (about one frame in Howard et al. (JPL)), K = 4, n_init = 10.

Usage::

    .venv/bin/python benchmarks/baselines.py [--threads 0] [--repeats 3] [--only gp,kmeans]
        [--load both|quiet|loaded] [--quick]

``--quick`` (``make bench``) takes a fifth of the samples (and of AdaBoost's rounds). Each
time is the best of ``--repeats`` runs. ``--threads 0`` (default) leaves both
libraries at their defaults (torch: one intra-op thread per core, then whatever
trav_nets.baselines picks for the work size; scikit-learn: its OpenMP/BLAS defaults);
``--threads N`` caps both (torch.set_num_threads and threadpoolctl). ``--load loaded``
runs every timed call while a competing busy process (started and stopped here around
the call, one pure-Python spin loop, at most ``--load-max-s`` seconds) holds one core;
``both`` (default) alternates quiet and loaded calls, so that both see the same
background. Prints a timing table (our time, sklearn's, ratio, quiet and
loaded side by side, with the threads each fit kept busy) and a quality table.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from trav_nets.baselines import AdaBoost, GaussianProcess, KMeans


class Timing(float):
    """A best-of time in seconds that also carries how many threads the calls kept busy."""

    threads: str = "?"


MODES = ["quiet"]  # set by main(): the conditions every timed call is repeated under
LOAD_MAX_S = 1800.0


def _thread_cpu_s() -> dict[int, float]:
    """CPU seconds (user + system) of every thread of this process, by thread id (Linux)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for task in Path("/proc/self/task").iterdir():
        try:
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended meanwhile
            continue
        out[int(task.name)] = (int(fields[11]) + int(fields[12])) / tick
    return out


def best_time(fn: Callable[[], object], repeats: int) -> tuple[dict[str, Timing], object]:
    """Best of ``repeats`` calls in every mode of ``MODES``, the modes interleaved (quiet
    call, loaded call, quiet call, ...) so that both see the same background load; with
    each, the threads of this process busy at least 20% of that mode's timed calls."""
    have_proc = Path("/proc/self/task").is_dir()
    best = dict.fromkeys(MODES, float("inf"))
    wall = dict.fromkeys(MODES, 0.0)
    busy: dict[str, dict[int, float]] = {m: {} for m in MODES}
    out = None
    for _ in range(repeats):
        for mode in MODES:
            with BusyProcess(LOAD_MAX_S) if mode == "loaded" else contextlib.nullcontext():
                cpu0 = _thread_cpu_s() if have_proc else {}
                t = time.perf_counter()
                out = fn()
                dt = time.perf_counter() - t
                cpu1 = _thread_cpu_s() if have_proc else {}
            best[mode] = min(best[mode], dt)
            wall[mode] += dt
            for tid, c in cpu1.items():
                busy[mode][tid] = busy[mode].get(tid, 0.0) + c - cpu0.get(tid, 0.0)
    times = {}
    for mode in MODES:
        times[mode] = Timing(best[mode])
        if have_proc:
            n = sum(b >= 0.2 * wall[mode] for b in busy[mode].values())
            times[mode].threads = str(max(1, n))
    return times, out


def _spin(stop: mp.synchronize.Event, deadline: float) -> None:
    """A competing busy process: one core's worth of pure-Python work until told to stop."""
    x = 0
    while not stop.is_set() and time.monotonic() < deadline:
        for _ in range(10_000):
            x += 1


class BusyProcess:
    """Context manager: a spinning process (one core) for the duration, at most ``max_s``."""

    def __init__(self, max_s: float) -> None:
        self.max_s = max_s

    def __enter__(self) -> BusyProcess:
        self.stop = mp.Event()
        self.proc = mp.Process(target=_spin, args=(self.stop, time.monotonic() + self.max_s))
        self.proc.start()
        time.sleep(0.2)  # let it start spinning before the timed call
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join()


def bench_adaboost(repeats: int, n: int = 10_000, rounds: int = 100) -> list[tuple]:
    from sklearn.datasets import make_classification
    from sklearn.ensemble import AdaBoostClassifier
    from sklearn.tree import DecisionTreeClassifier

    x, y = make_classification(
        n + 2_000, 112, n_informative=24, n_redundant=16, n_classes=4, random_state=0
    )
    x = x.astype(np.float32)
    xtr, ytr, xte, yte = x[:n], y[:n], x[n:], y[n:]

    def sk():
        return AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=1), n_estimators=rounds, random_state=0
        ).fit(xtr, ytr)

    t_sk, ref = best_time(sk, repeats)
    t_samme, samme = best_time(lambda: AdaBoost(rounds, scheme="samme").fit(xtr, ytr), repeats)
    t_ova, ova = best_time(lambda: AdaBoost(rounds, scheme="one_vs_all").fit(xtr, ytr), repeats)
    acc_sk = (ref.predict(xte) == yte).mean()
    acc_samme = (samme.predict(xte) == yte).mean()
    acc_ova = (ova.predict(xte) == yte).mean()
    return [
        (
            f"AdaBoost SAMME fit {n}x112 K=4 T={rounds}",
            t_samme,
            t_sk,
            f"test acc {acc_samme:.4f}",
            f"{acc_sk:.4f}",
        ),
        (
            "AdaBoost one-vs-all fit (Sarvadevabhatla)",
            t_ova,
            t_sk,
            f"test acc {acc_ova:.4f}",
            f"{acc_sk:.4f}",
        ),
    ]


def _gp_data(n: int, d: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, d))
    # a smooth cost of a few texture features plus noise (SFTA features -> vibration cost)
    f = np.sin(2 * x[:, 0]) + 0.5 * np.cos(3 * x[:, 1]) * x[:, 2] + 0.3 * x[:, 3:8].sum(1)
    return x, f + 0.1 * rng.normal(size=n)


def bench_gp(repeats: int, all_starts: bool = False, n: int = 2582) -> list[tuple]:
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel
    from sklearn.gaussian_process.kernels import ConstantKernel as C

    x, y = _gp_data(n + 258, 24, 0)
    xtr, ytr, xte, yte = x[:n], y[:n], x[n:], y[n:]

    def sk():
        gp = GaussianProcessRegressor(
            C(1.0) * RBF(1.0) + WhiteKernel(1.0),
            n_restarts_optimizer=2,
            alpha=0.0,
            normalize_y=True,
            random_state=0,
        ).fit(xtr, ytr)
        return gp, gp.predict(xte, return_std=True)

    def ours():
        gp = GaussianProcess("rbf", restarts=3).fit(xtr, ytr)
        return gp, gp.predict(xte, return_std=True, include_noise=True)

    t_sk, (ref, (m_ref, _)) = best_time(sk, repeats)
    t_us, (gp, (m_us, _)) = best_time(ours, repeats)
    rmse_ref = float(np.sqrt(np.mean((m_ref - yte) ** 2)))
    rmse_us = float(np.sqrt(np.mean((m_us - yte) ** 2)))
    rows = [
        (
            f"GP fit {n}x24 (3 starts) + predict 258 w/ std",
            t_us,
            t_sk,
            f"LML {gp.log_marginal_likelihood_:.2f}, RMSE {rmse_us:.4f}",
            f"LML {ref.log_marginal_likelihood_value_:.2f}, RMSE {rmse_ref:.4f}",
        )
    ]
    if all_starts:  # every start optimised on all samples (no subset screening)
        t_all, gp_all = best_time(
            lambda: GaussianProcess("rbf", restarts=3, screen_size=0).fit(xtr, ytr), repeats
        )
        m_all = gp_all.predict(xte)
        rows.append(
            (
                "GP as above, all 3 starts on all samples",
                t_all,
                t_sk,
                f"LML {gp_all.log_marginal_likelihood_:.2f}, RMSE {np.sqrt(np.mean((m_all - yte) ** 2)):.4f}",
                f"LML {ref.log_marginal_likelihood_value_:.2f}, RMSE {rmse_ref:.4f}",
            )
        )
    # the sparse predictor against the exact GP with the same hyperparameters
    fixed = {"optimize": False, "lengthscale": float(gp.lengthscale_[0])}
    fixed |= {"signal_var": gp.signal_var_, "noise_var": gp.noise_var_}
    for m in (256, 512) if n > 1000 else ():
        t_sp, sp = best_time(
            lambda m=m: GaussianProcess(max_exact=1000, n_inducing=m, **fixed).fit(xtr, ytr), 1
        )
        m_sp, s_sp = sp.predict(xte, return_std=True, include_noise=True)
        _, s_ex = gp.predict(xte, return_std=True, include_noise=True)
        rmse_sp = float(np.sqrt(np.mean((m_sp - yte) ** 2)))
        diff = float(np.sqrt(np.mean((m_sp - m_us) ** 2)))
        rows.append(
            (
                f"GP sparse (SGPR, M={m}) vs exact, same data",
                t_sp,
                {},
                f"RMSE {rmse_sp:.4f}; |mean-exact| rms {diff:.4f}, max|std diff| {np.abs(s_sp - s_ex).max():.4f}",
                "-",
            )
        )
    return rows


def _pixels(n: int, seed: int) -> np.ndarray:
    # four terrain colours (grass, soil, gravel, sky-lit rock) with lighting spread
    rng = np.random.default_rng(seed)
    base = np.array([[0.25, 0.45, 0.2], [0.45, 0.35, 0.25], [0.55, 0.55, 0.5], [0.7, 0.7, 0.75]])
    lab = rng.integers(0, 4, n)
    light = rng.uniform(0.7, 1.3, (n, 1))
    return np.clip(base[lab] * light + 0.04 * rng.normal(size=(n, 3)), 0, 1).astype(np.float32)


def bench_kmeans(repeats: int, n: int = 50_000) -> list[tuple]:
    from sklearn.cluster import KMeans as SkKMeans

    x = _pixels(n, 0)
    repeats = max(repeats, 5)  # sub-second timings: more repeats against the noise
    t_sk, ref = best_time(lambda: SkKMeans(4, n_init=10, random_state=0).fit(x), repeats)
    t_us, ours = best_time(lambda: KMeans(4, n_init=10).fit(x), repeats)
    t_mb, mb = best_time(lambda: KMeans(4, n_init=10, batch_size=4096).fit(x), repeats)
    rows = [
        (
            f"k-means {n}x3 K=4 n_init=10 (Lloyd)",
            t_us,
            t_sk,
            f"inertia {ours.inertia_:.3f}",
            f"{ref.inertia_:.3f}",
        ),
        (
            "k-means mini-batch (4096) vs sklearn Lloyd",
            t_mb,
            t_sk,
            f"inertia {mb.inertia_:.3f}",
            f"{ref.inertia_:.3f}",
        ),
    ]
    return rows


def run_benches(names: list[str], args: argparse.Namespace) -> list[tuple]:
    q = args.quick  # a fifth of the samples (AdaBoost: and of the rounds)
    benches = {
        "adaboost": lambda r: bench_adaboost(r, 2_000, 20) if q else bench_adaboost(r),
        "gp": lambda r: bench_gp(r, args.gp_all_starts, 500 if q else 2582),
        "kmeans": lambda r: bench_kmeans(r, 10_000 if q else 50_000),
    }
    rows = []
    for name in names:
        rows += benches[name](args.repeats)
    return rows


def _in(times: dict[str, Timing], mode: str) -> float:
    return times.get(mode, float("nan"))


def _secs(t: float) -> str:
    return f"{t:8.3f}" if np.isfinite(t) else f"{'-':>8s}"


def _ratio(a: float, b: float) -> str:
    return f"{a / b:6.2f}" if np.isfinite(a) and np.isfinite(b) else f"{'-':>6s}"


def _threads(t: float) -> str:
    return getattr(t, "threads", "-") if np.isfinite(t) else "-"


def print_tables(rows: list[tuple], names: list[str]) -> None:
    """Times side by side for every mode (quiet, loaded), then the quality figures."""
    head = f"| {'case':48s} |"
    for m in names:
        head += f" {m} ours s (thr) | sklearn s (thr) | {'ratio':>6s} |"
    if len(names) == 2:
        head += f" ours {names[1]}/{names[0]} | sklearn {names[1]}/{names[0]} |"
    print(head)
    print("|" + "|".join("-" * len(c) for c in head.split("|")[1:-1]) + "|")
    for case, t_us, t_sk, _, _ in rows:
        line = f"| {case:48s} |"
        for m in names:
            us = f"{_secs(_in(t_us, m))} ({_threads(_in(t_us, m))})"
            sk = f"{_secs(_in(t_sk, m))} ({_threads(_in(t_sk, m))})"
            line += f" {us:>{len(m) + 13}s} | {sk:>15s} | {_ratio(_in(t_us, m), _in(t_sk, m))} |"
        if len(names) == 2:
            slow_us = _ratio(_in(t_us, names[1]), _in(t_us, names[0]))
            slow_sk = _ratio(_in(t_sk, names[1]), _in(t_sk, names[0]))
            line += f" {slow_us:>17s} | {slow_sk:>20s} |"
        print(line)
    print()
    head = f"| {'case':48s} | {'ours quality':60s} | {'sklearn quality':36s} |"
    print(head)
    print("|" + "|".join("-" * len(c) for c in head.split("|")[1:-1]) + "|")
    for case, _, _, q_us, q_sk in rows:
        print(f"| {case:48s} | {q_us:60s} | {q_sk:36s} |")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--threads", type=int, default=0, help="cap for torch and scikit-learn; 0: defaults"
    )
    parser.add_argument("--repeats", type=int, default=1, help="k-means uses at least 5")
    parser.add_argument("--only", default="adaboost,gp,kmeans")
    parser.add_argument("--load", choices=("both", "quiet", "loaded"), default="both")
    parser.add_argument(
        "--load-max-s", type=float, default=1800.0, help="the busy process stops by then"
    )
    parser.add_argument(
        "--gp-all-starts", action="store_true", help="also time GP without screening"
    )
    parser.add_argument("--quick", action="store_true", help="small sizes (make bench)")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    global LOAD_MAX_S
    LOAD_MAX_S = args.load_max_s
    MODES[:] = ["quiet", "loaded"] if args.load == "both" else [args.load]
    with threadpool_limits(args.threads if args.threads > 0 else None):
        rows = run_benches(args.only.split(","), args)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"\nthreads={args.threads or 'default'} (torch.get_num_threads()={torch.get_num_threads()}, "
        f"{os.cpu_count()} cores) repeats={args.repeats} (best of) "
        f"load_avg_1min={load:.2f} torch={torch.__version__}; "
        "(thr) = threads of this process busy >= 20% of the timed calls"
    )
    print_tables(rows, MODES)
    for case, t_us, t_sk, _, _ in rows:  # one line each for benchmarks/run_all.py
        us, sk = _in(t_us, MODES[0]), _in(t_sk, MODES[0])
        if np.isfinite(sk):
            print("SUMMARY " + json.dumps({
                "figure": f"{case} ({MODES[0]})", "value": us, "unit": "s",
                "reference": "scikit-learn", "ratio": us / sk,
            }))  # fmt: skip


if __name__ == "__main__":
    main()
