"""Speed and quality of trav_nets.baselines against scikit-learn, measured in one run.

Sizes follow the papers: AdaBoost on 10,000 x 112 features (seed 000's visual feature
count), 4 classes, 100 rounds; GP regression on 2,582 x 24 (seed 001's sample count),
fitted with 3 starts, predicting 258 points with their standard deviation; k-means on
50,000 x 3 pixels (about one frame in seed 003), K = 4, n_init = 10.

Usage::

    .venv/bin/python benchmarks/baselines.py [--threads 1] [--repeats 3] [--only gp,kmeans]

Each time is the best of ``--repeats`` runs; torch and scikit-learn get the same thread
count (torch.set_num_threads and threadpoolctl). Prints one table: our time, sklearn's
time, their ratio, and the quality figures of both.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from trav_nets.baselines import AdaBoost, GaussianProcess, KMeans


def best_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench_adaboost(repeats: int) -> list[tuple]:
    from sklearn.datasets import make_classification
    from sklearn.ensemble import AdaBoostClassifier
    from sklearn.tree import DecisionTreeClassifier

    x, y = make_classification(
        12_000, 112, n_informative=24, n_redundant=16, n_classes=4, random_state=0
    )
    x = x.astype(np.float32)
    xtr, ytr, xte, yte = x[:10_000], y[:10_000], x[10_000:], y[10_000:]

    def sk():
        return AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=1), n_estimators=100, random_state=0
        ).fit(xtr, ytr)

    t_sk, ref = best_time(sk, repeats)
    t_samme, samme = best_time(lambda: AdaBoost(100, scheme="samme").fit(xtr, ytr), repeats)
    t_ova, ova = best_time(lambda: AdaBoost(100, scheme="one_vs_all").fit(xtr, ytr), repeats)
    acc_sk = (ref.predict(xte) == yte).mean()
    acc_samme = (samme.predict(xte) == yte).mean()
    acc_ova = (ova.predict(xte) == yte).mean()
    return [
        (
            "AdaBoost SAMME fit 10000x112 K=4 T=100",
            t_samme,
            t_sk,
            f"test acc {acc_samme:.4f}",
            f"{acc_sk:.4f}",
        ),
        (
            "AdaBoost one-vs-all fit (seed 000)",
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


def bench_gp(repeats: int, all_starts: bool = False) -> list[tuple]:
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel
    from sklearn.gaussian_process.kernels import ConstantKernel as C

    x, y = _gp_data(2582 + 258, 24, 0)
    xtr, ytr, xte, yte = x[:2582], y[:2582], x[2582:], y[2582:]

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
            "GP fit 2582x24 (3 starts) + predict 258 w/ std",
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
    for m in (256, 512):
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
                float("nan"),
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


def bench_kmeans(repeats: int) -> list[tuple]:
    from sklearn.cluster import KMeans as SkKMeans

    x = _pixels(50_000, 0)
    repeats = max(repeats, 5)  # sub-second timings: more repeats against the noise
    t_sk, ref = best_time(lambda: SkKMeans(4, n_init=10, random_state=0).fit(x), repeats)
    t_us, ours = best_time(lambda: KMeans(4, n_init=10).fit(x), repeats)
    t_mb, mb = best_time(lambda: KMeans(4, n_init=10, batch_size=4096).fit(x), repeats)
    rows = [
        (
            "k-means 50000x3 K=4 n_init=10 (Lloyd)",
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


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=1, help="k-means uses at least 5")
    parser.add_argument("--only", default="adaboost,gp,kmeans")
    parser.add_argument(
        "--gp-all-starts", action="store_true", help="also time GP without screening"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    benches = {
        "adaboost": bench_adaboost,
        "gp": lambda r: bench_gp(r, args.gp_all_starts),
        "kmeans": bench_kmeans,
    }
    rows = []
    with threadpool_limits(args.threads):
        for name in args.only.split(","):
            rows += benches[name](args.repeats)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"\nthreads={args.threads} repeats={args.repeats} (best of) load_avg_1min={load:.2f} torch={torch.__version__}"
    )
    head = f"| {'case':48s} | {'ours s':>8s} | {'sklearn s':>9s} | {'ratio':>6s} | {'ours quality':48s} | {'sklearn quality':28s} |"
    print(head)
    print("|" + "|".join("-" * (len(c)) for c in head.split("|")[1:-1]) + "|")
    for case, t_us, t_sk, q_us, q_sk in rows:
        ratio = t_us / t_sk if np.isfinite(t_sk) else float("nan")
        sk = f"{t_sk:9.3f}" if np.isfinite(t_sk) else f"{'-':>9s}"
        rt = f"{ratio:6.2f}" if np.isfinite(ratio) else f"{'-':>6s}"
        print(f"| {case:48s} | {t_us:8.3f} | {sk} | {rt} | {q_us:48s} | {q_sk:28s} |")


if __name__ == "__main__":
    main()
