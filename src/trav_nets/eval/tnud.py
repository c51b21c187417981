"""TNUD's experiments (Tables 2-4) on the patch data: GP cost regression with and
without terrain non-uniformity detection (TNUD), its failed cases, and its timings.

:func:`tnud_experiments` takes a set-up patch data module (duck-typed, as
:mod:`trav_nets.eval.sarvadevabhatla`): the GPs are fitted on its training split and evaluated on
its test split (split by world; the paper splits its 2582 samples at random, 90/10, which
puts neighbouring samples of one drive on both sides).

- **features and target**: TNUD's SFTA vector, the 2 n_t fractal dimensions
  (:func:`trav_nets.features.sfta_features`, ``fractal_only``; n_t = 8), standardised by
  the training patches; the target is the patch's cost (amplitude distance of the vertical
  acceleration, eq. 10, normalised for speed, m/s^2).
- **Table 2**: TNUD (:func:`trav_nets.features.tnud_is_uniform`, threshold 0.5) routes each
  patch to the GP of its class (eq. 15-23, :class:`trav_nets.baselines.GaussianProcess`,
  squared-exponential kernel, hyperparameters by marginal likelihood), each GP fitted on
  its class's training patches only (a class with fewer than ``min_per_class`` falls back
  to the GP of all patches); against one GP for all patches (without TNUD). RMSE (eq. 24)
  per uniformity class and overall, also of the GP without TNUD on each class's patches
  (like for like), of the lead's CNN where ``model_cost`` is given, and of the training
  mean. Units: the paper's accelerations are in g (its Table 1: 1.03 at rest, the gravity
  reading), so beside m/s^2 we give the RMSE in g (/ 9.80665), and the RMSE relative to the
  standard deviation of the test costs. Our costs are normalised to the speed fit's
  reference speed; the paper's robot drove at a constant 0.2 m/s.
- **Table 3, failed cases**: the paper shows the RMSE of the cases where its predictor
  fails without saying how they were picked. Ours: the test patches among the worst
  ``1 - fail_quantile`` (10 %) absolute errors of either predictor (with or without TNUD,
  so that the pick favours neither); their RMSE per TNUD class and without TNUD, and how
  many predictions are negative (the paper's remark on its Figure 14).
- **Table 4, timings**: in this process, best of ``timing_repeats``: the contrast distance
  map of a 1080 x 1920 frame at each scale (resize, L*, block contrast, back to full size)
  and the max fusion; SFTA of one patch; the motion feature (eq. 10) of one window; the
  prediction of one patch by each GP; beside the paper's (Intel i7-3770).

Everything goes to ``out/tnud/``: ``table2.md``, ``table3.md``, ``table4.md`` (also
printed), one ``table.json``, ``table2.png`` (predicted against true cost, as its Figures
13-14), ``table4.png``; with a TensorBoard writer also ``add_figure("tnud/<name>")``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch
import torch.nn.functional as F

from trav_nets.baselines.gaussian_process import GaussianProcess
from trav_nets.eval.sarvadevabhatla import _options
from trav_nets.eval.sarvadevabhatla_report import _Section, _skipped, write_sections
from trav_nets.features.vibration import amplitude_distance
from trav_nets.features.visual_contrast import (
    TNUD_SCALES,
    contrast_distance_map,
    fused_contrast_distance,
    tnud_is_uniform,
)
from trav_nets.features.visual_sfta import sfta_features

log = logging.getLogger(__name__)

#: standard gravity, m/s^2 (the paper's accelerations are in g)
G_M_S2 = 9.80665

#: TNUD's Table 2 and Table 3 RMSE (its cost in g)
PAPER_TABLE2 = {"uniform": 0.2373, "non_uniform": 0.268, "without_tnud": 0.3567}
PAPER_TABLE3 = {"uniform": 0.4640, "non_uniform": 0.4419, "without_tnud": 0.6048}
#: TNUD's Table 4 (Intel Core i7-3770 3.4 GHz): step -> (what, ms)
PAPER_TABLE4_MS = {
    "scale1": ("contrast distance map, scale 1 (1080 x 1920)", 880.0),
    "scale2": ("contrast distance map, scale 2 (540 x 960)", 200.0),
    "scale3": ("contrast distance map, scale 3 (270 x 480)", 47.0),
    "fusion": ("fusion (refined map; ours: scales 2, 3 resized back + max)", 2.2),
    "sfta": ("texture extraction (SFTA, one patch)", 67.0),
    "sfta_batched": ("texture extraction (SFTA, per patch of the test batch)", 67.0),
    "motion_feature": ("motion feature (amplitude distance, one window)", 0.047),
    "predict_uniform": ("prediction, uniform GP (one patch)", 22.0),
    "predict_non_uniform": ("prediction, non-uniform GP (one patch)", 100.0),
}

#: the settings of :func:`tnud_experiments` (``options["tnud"]`` overrides them)
DEFAULTS: dict[str, Any] = {
    "max_train": 2000,  # training patches at most (a seeded random subset)
    "seed": 0,
    "n_thresholds": 8,  # SFTA n_t
    "tnud_threshold": 0.5,
    "min_per_class": 20,
    "fail_quantile": 0.9,
    "gp": {},  # GaussianProcess arguments
    "timings": True,
    "timing_repeats": 3,
}

GROUPS = ("uniform", "non_uniform")


# ---------------------------------------------------------------------- TNUD and the GPs


def rmse(pred: torch.Tensor, target: torch.Tensor) -> float:
    """Eq. 24 of (N,) predictions and targets (NaN when empty)."""
    p, t = torch.as_tensor(pred).double(), torch.as_tensor(target).double()
    return float(torch.sqrt(torch.mean((p - t) ** 2))) if p.numel() else float("nan")


def fit_tnud_gps(
    x: torch.Tensor,
    y: torch.Tensor,
    uniform: torch.Tensor,
    min_per_class: int = 20,
    gp_kwargs: Mapping[str, Any] | None = None,
    make: Callable[..., Any] = GaussianProcess,
) -> dict[str, Any]:
    """One GP for all patches (``"all"``) and one per TNUD class (``"uniform"``,
    ``"non_uniform"``) fitted on that class's patches only; a class with fewer than
    ``min_per_class`` patches gets none (:func:`predict_tnud` falls back to ``"all"``).

    Args:
        x: (N, D) features. y: (N,) targets. uniform: (N,) bool, TNUD's decision.
        make: the regressor's class (``GaussianProcess``), called with ``gp_kwargs``.
    """
    uniform = torch.as_tensor(uniform, dtype=torch.bool)
    if uniform.shape != (x.shape[0],) or y.shape[0] != x.shape[0]:
        raise ValueError(
            f"fit_tnud_gps: x {tuple(x.shape)}, y {tuple(y.shape)} and uniform "
            f"{tuple(uniform.shape)} must have one row per patch"
        )
    kw = dict(gp_kwargs or {})
    gps = {"all": make(**kw).fit(x, y)}
    for name, m in (("uniform", uniform), ("non_uniform", ~uniform)):
        if int(m.sum()) >= max(int(min_per_class), 2):
            gps[name] = make(**kw).fit(x[m], y[m])
    return gps


def predict_tnud(gps: Mapping[str, Any], x: torch.Tensor, uniform: torch.Tensor) -> torch.Tensor:
    """(N,) float64 predictions: each patch by the GP of its TNUD class (or ``"all"``)."""
    out = torch.full((x.shape[0],), float("nan"), dtype=torch.float64)
    for name, m in (("uniform", uniform), ("non_uniform", ~uniform)):
        if bool(m.any()):
            out[m] = _predict(gps.get(name, gps["all"]), x[m])
    return out


def _predict(gp: Any, x: torch.Tensor) -> torch.Tensor:
    mean = gp.predict(x)
    mean = mean[0] if isinstance(mean, tuple) else mean
    return torch.as_tensor(mean, dtype=torch.float64)


# ---------------------------------------------------------------------- data


@dataclass
class _Split:
    patches: torch.Tensor
    x: torch.Tensor  # standardised SFTA features
    cost: torch.Tensor  # float64
    uniform: torch.Tensor
    index: torch.Tensor  # rows of the data module's split


def _split(
    datamodule: Any, split: str, o: Mapping[str, Any], limit: int | None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    ds = datamodule.datasets.get(split)
    if ds is None or len(ds.patches) == 0:
        raise ValueError(f"tnud_experiments: the data module's {split} split holds no patches")
    cost = torch.as_tensor(ds.cost).double()
    idx = torch.nonzero(torch.isfinite(cost)).flatten()
    if limit is not None and idx.numel() > int(limit):
        g = torch.Generator().manual_seed(int(o["seed"]))
        idx = torch.sort(idx[torch.randperm(idx.numel(), generator=g)[: int(limit)]]).values
    if idx.numel() < 2:
        raise ValueError(f"tnud_experiments: fewer than 2 {split} patches with a cost")
    return ds.patches[idx], cost[idx], idx


def _features(patches: torch.Tensor, o: Mapping[str, Any]) -> torch.Tensor:
    return sfta_features(patches, int(o["n_thresholds"]), fractal_only=True).double()


def _load(datamodule: Any, o: Mapping[str, Any]) -> tuple[_Split, _Split]:
    parts = []
    for split, limit in (("train", o["max_train"]), ("test", None)):
        p, c, idx = _split(datamodule, split, o, limit)
        u = tnud_is_uniform(p, float(o["tnud_threshold"]))
        parts.append((p, _features(p, o), c, u, idx))
    mean = parts[0][1].mean(0)
    std = parts[0][1].std(0).clamp_min(1e-9)
    return tuple(_Split(p, (f - mean) / std, c, u, i) for p, f, c, u, i in parts)  # type: ignore[return-value]


# ---------------------------------------------------------------------- Table 2


@dataclass
class _Predictions:
    tnud: torch.Tensor
    all: torch.Tensor
    model: torch.Tensor | None
    mean: torch.Tensor


def _row(
    name: str, pred: torch.Tensor, te: _Split, mask: torch.Tensor, n_train: int, paper: float
) -> dict:
    err = rmse(pred[mask], te.cost[mask])
    std = float(te.cost.std()) if te.cost.numel() > 1 else float("nan")
    return {
        "method": name,
        "train_patches": int(n_train),
        "test_patches": int(mask.sum()),
        "rmse_m_s2": err,
        "rmse_g": err / G_M_S2,
        "rmse_over_std": err / std if std > 0 else float("nan"),
        "paper_rmse": paper,
    }


def _table2_rows(pr: _Predictions, tr: _Split, te: _Split, gps: Mapping[str, Any]) -> list[dict]:
    u, nu, every = te.uniform, ~te.uniform, torch.ones_like(te.uniform)
    n_u, n_nu = int(tr.uniform.sum()), int((~tr.uniform).sum())
    n_all = tr.cost.numel()
    own = {g: (n if g in gps else n_all) for g, n in (("uniform", n_u), ("non_uniform", n_nu))}
    rows = [
        _row("TNUD, uniform terrains", pr.tnud, te, u, own["uniform"], PAPER_TABLE2["uniform"]),
        _row(
            "TNUD, non-uniform terrains",
            pr.tnud,
            te,
            nu,
            own["non_uniform"],
            PAPER_TABLE2["non_uniform"],
        ),
        _row("TNUD, all test patches", pr.tnud, te, every, n_all, float("nan")),
        _row("without TNUD", pr.all, te, every, n_all, PAPER_TABLE2["without_tnud"]),
        _row("without TNUD, uniform test patches", pr.all, te, u, n_all, float("nan")),
        _row("without TNUD, non-uniform test patches", pr.all, te, nu, n_all, float("nan")),
        _row("training mean (reference)", pr.mean, te, every, n_all, float("nan")),
    ]
    if pr.model is not None:
        for name, m in (("", every), (", uniform", u), (", non-uniform", nu)):
            rows.append(_row(f"CNN (model){name}", pr.model, te, m, n_all, float("nan")))
    return rows


def _fmt(v: float, digits: int = 4) -> str:
    return "-" if not np.isfinite(v) else f"{v:.{digits}f}"


def _rows_markdown(rows: list[dict], train: bool = True) -> str:
    head = "| method |" + (" train patches |" if train else "")
    lines = [
        head + " test patches | RMSE m/s^2 | RMSE g | RMSE / std | paper RMSE (g) |",
        "|---|" + ("---|" if train else "") + "---|---|---|---|---|",
    ]
    for r in rows:
        cell = f" {r['train_patches']} |" if train else ""
        lines.append(
            f"| {r['method']} |{cell} {r['test_patches']} | {_fmt(r['rmse_m_s2'])} "
            f"| {_fmt(r['rmse_g'])} | {_fmt(r['rmse_over_std'], 3)} | {_fmt(r['paper_rmse'])} |"
        )
    return "\n".join(lines) + "\n"


ROW_KEYS = {
    "TNUD, uniform terrains": "tnud/uniform",
    "TNUD, non-uniform terrains": "tnud/non_uniform",
    "TNUD, all test patches": "tnud/all",
    "without TNUD": "without_tnud/all",
    "without TNUD, uniform test patches": "without_tnud/uniform",
    "without TNUD, non-uniform test patches": "without_tnud/non_uniform",
    "training mean (reference)": "train_mean/all",
    "CNN (model)": "cnn/all",
    "CNN (model), uniform": "cnn/uniform",
    "CNN (model), non-uniform": "cnn/non_uniform",
}


def _results(prefix: str, rows: list[dict]) -> dict[str, float]:
    out = {}
    for r in rows:
        key = ROW_KEYS.get(r["method"], r["method"])
        out[f"{prefix}/{key}/rmse"] = r["rmse_m_s2"]
        out[f"{prefix}/{key}/rmse_over_std"] = r["rmse_over_std"]
    return out


def _table2(pr: _Predictions, tr: _Split, te: _Split, gps: Mapping[str, Any]) -> _Section:
    rows = _table2_rows(pr, tr, te, gps)
    fallback = [g for g in GROUPS if g not in gps]
    note = (
        f"TNUD (threshold 0.5): {int(tr.uniform.sum())} uniform / {int((~tr.uniform).sum())} "
        f"non-uniform training patches, {int(te.uniform.sum())} / {int((~te.uniform).sum())} test "
        "patches (the paper: 1956 / 368 and 220 / 38)."
    )
    if fallback:
        note += f" Too few training patches for a GP of its own: {fallback} (the GP of all used)."
    text = (
        "## Table 2: GP prediction error with and without TNUD (test split)\n\n"
        + note
        + "\n\n"
        + _rows_markdown(rows)
        + "\nRMSE g = RMSE m/s^2 / 9.80665 (the paper's accelerations are in g); RMSE / std: "
        "relative to the standard deviation of all test costs "
        f"({float(te.cost.std()):.3f} m/s^2).\n"
    )
    fig = _scatter_figure(pr, te)
    return _Section("table2", text, {"rows": rows, "note": note}, _results("tnud/table2", rows),
                    [("table2", fig)])  # fmt: skip


def _scatter_figure(pr: _Predictions, te: _Split, failed: torch.Tensor | None = None) -> plt.Figure:
    panels = [
        ("TNUD, uniform", pr.tnud, te.uniform),
        ("TNUD, non-uniform", pr.tnud, ~te.uniform),
        ("without TNUD", pr.all, torch.ones_like(te.uniform)),
    ]
    if pr.model is not None:
        panels.append(("CNN (model)", pr.model, torch.ones_like(te.uniform)))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.4), squeeze=False)
    hi = float(te.cost.max()) if te.cost.numel() else 1.0
    for ax, (name, pred, m) in zip(axes[0], panels):
        ax.scatter(te.cost[m], pred[m], s=6, alpha=0.5)
        ax.plot([0, hi], [0, hi], "k:", lw=1)
        ax.set_xlabel("true cost, m/s^2")
        ax.set_ylabel("predicted cost, m/s^2")
        ax.set_title(f"{name} (RMSE {rmse(pred[m], te.cost[m]):.3f})", fontsize=8)
    fig.suptitle("TNUD: predicted against true cost, test patches", fontsize=9)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------- Table 3


def failed_cases(errors: list[torch.Tensor], quantile: float) -> torch.Tensor:
    """(N,) bool: the samples among the worst ``1 - quantile`` absolute errors of any of the
    (N,) error vectors (each predictor's own quantile)."""
    if not 0 < float(quantile) < 1:
        raise ValueError(f"tnud.fail_quantile={quantile}: expected a fraction in (0, 1)")
    out = torch.zeros(errors[0].numel(), dtype=torch.bool)
    for e in errors:
        a = torch.as_tensor(e).double().abs()
        out |= a > torch.quantile(a, float(quantile))
    return out


def _table3(pr: _Predictions, te: _Split, o: Mapping[str, Any]) -> _Section:
    failed = failed_cases([pr.tnud - te.cost, pr.all - te.cost], float(o["fail_quantile"]))
    fu, fnu = failed & te.uniform, failed & ~te.uniform
    rows = [
        _row("TNUD, uniform terrains", pr.tnud, te, fu, 0, PAPER_TABLE3["uniform"]),
        _row("TNUD, non-uniform terrains", pr.tnud, te, fnu, 0, PAPER_TABLE3["non_uniform"]),
        _row("TNUD, all test patches", pr.tnud, te, failed, 0, float("nan")),
        _row("without TNUD", pr.all, te, failed, 0, PAPER_TABLE3["without_tnud"]),
    ]
    if pr.model is not None:
        rows.append(_row("CNN (model)", pr.model, te, failed, 0, float("nan")))
    negative = {
        "tnud": int((pr.tnud[failed] < 0).sum()),
        "without_tnud": int((pr.all[failed] < 0).sum()),
    }
    q = float(o["fail_quantile"])
    text = (
        "## Table 3: prediction error for failed cases\n\n"
        f"Failed cases: the {int(failed.sum())} test patches among the worst {1 - q:.0%} absolute "
        "errors of either GP (with or without TNUD); the paper does not say how it picked its "
        f"cases. Negative predictions among them: {negative['tnud']} with TNUD, "
        f"{negative['without_tnud']} without (the paper notes negative predictions on "
        "non-uniform terrains).\n\n" + _rows_markdown(rows, train=False)
    )
    js = {"rows": rows, "failed_patches": int(failed.sum()), "negative_predictions": negative}
    results = _results("tnud/table3", rows)
    results["tnud/table3/failed_patches"] = float(failed.sum())
    return _Section("table3", text, js, results, [])


# ---------------------------------------------------------------------- Table 4


def best_time_s(fn: Callable[[], object], repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn`` after one warm-up, s."""
    fn()
    best = float("inf")
    for _ in range(max(int(repeats), 1)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def timing_frame(datamodule: Any) -> torch.Tensor:
    """(1, 3, 1080, 1920) uint8: a test frame resized up (bicubic), or a tiling of a test
    patch without frames."""
    frames = datamodule.example_frames("test", 1) if hasattr(datamodule, "example_frames") else []
    if frames:
        x = torch.from_numpy(np.ascontiguousarray(np.asarray(frames[0]["rgb"]).transpose(2, 0, 1)))
    else:
        x = datamodule.datasets["test"].patches[0]
    x = x[None].float()
    big = F.interpolate(x, size=(1080, 1920), mode="bicubic", align_corners=False)
    return big.clamp(0, 255).round().to(torch.uint8)


def measure_timings(
    frame: torch.Tensor,
    patches: torch.Tensor,
    window: torch.Tensor,
    gps: Mapping[str, Any],
    x_one: torch.Tensor,
    repeats: int = 3,
    n_thresholds: int = 8,
) -> dict[str, float]:
    """TNUD's Table 4 steps in this process, ms (best of ``repeats``; keys of
    :data:`PAPER_TABLE4_MS`). Each scale's map is timed at its own size, as the paper's
    rows; bringing scales 2 and 3 back to the frame's size is part of the fusion.

    Args:
        frame: (1, 3, 1080, 1920) uint8. patches: (B, 3, S, S) uint8 (the first is timed
            alone). window: (1, 1, T) vertical acceleration. gps: :func:`fit_tnud_gps`'s.
        x_one: (1, D) features.
    """
    full = frame.shape[-2:]
    out: dict[str, float] = {}
    with torch.no_grad():
        maps = []
        for key, s in zip(("scale1", "scale2", "scale3"), TNUD_SCALES):
            out[key] = 1e3 * best_time_s(lambda s=s: contrast_distance_map(frame, s), repeats)
            maps.append(contrast_distance_map(frame, s))

        def fuse() -> torch.Tensor:
            up = [m if m.shape[-2:] == full else
                  F.interpolate(m, size=full, mode="bilinear", align_corners=False) for m in maps]  # fmt: skip
            return fused_contrast_distance(torch.cat(up, dim=1))

        out["fusion"] = 1e3 * best_time_s(fuse, repeats)
        one = patches[:1]
        out["sfta"] = 1e3 * best_time_s(lambda: sfta_features(one, n_thresholds, fractal_only=True), repeats)  # fmt: skip
        batch_s = best_time_s(lambda: sfta_features(patches, n_thresholds, fractal_only=True), 1)
        out["sfta_batched"] = 1e3 * batch_s / patches.shape[0]
        out["motion_feature"] = 1e3 * best_time_s(lambda: amplitude_distance(window), repeats)
        for key, g in (("predict_uniform", "uniform"), ("predict_non_uniform", "non_uniform")):
            gp = gps.get(g, gps["all"])
            out[key] = 1e3 * best_time_s(lambda gp=gp: _predict(gp, x_one), repeats)
    return out


def _table4(datamodule: Any, te: _Split, gps: Mapping[str, Any], o: Mapping[str, Any]) -> _Section:
    title = "Table 4: computation time"
    if not o["timings"]:
        return _skipped("table4", title, "tnud.timings=false")
    frame = timing_frame(datamodule)
    window = torch.as_tensor(datamodule.split_field("test", "accel"))[te.index[:1], 2:3].double()
    ms = measure_timings(frame, te.patches[:256], window, gps, te.x[:1], int(o["timing_repeats"]),
                         int(o["n_thresholds"]))  # fmt: skip
    lines = [
        f"## {title}",
        "",
        f"This process, {torch.get_num_threads()} torch thread(s), best of "
        f"{o['timing_repeats']}; the paper: Intel Core i7-3770 3.4 GHz. The motion feature is "
        "timed on the patch's accelerometer z axis (the cost itself is computed on the "
        "gravity-removed vertical acceleration, the same operation).",
        "",
        "| step | ours ms | paper ms | paper / ours |",
        "|---|---|---|---|",
    ]
    for key, t in ms.items():
        name, paper = PAPER_TABLE4_MS[key]
        lines.append(f"| {name} | {t:.3f} | {paper:g} | {paper / t:.1f}x |")
    fig, ax = plt.subplots(figsize=(7, 3.2))
    y = np.arange(len(ms))
    ax.barh(y - 0.2, list(ms.values()), 0.4, label="ours")
    ax.barh(y + 0.2, [PAPER_TABLE4_MS[k][1] for k in ms], 0.4, label="paper")
    ax.set_yticks(y, [PAPER_TABLE4_MS[k][0] for k in ms], fontsize=6)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("ms")
    ax.legend(fontsize=7)
    ax.set_title("TNUD Table 4: computation time", fontsize=9)
    fig.tight_layout()
    results = {f"tnud/table4/{n}_ms": t for n, t in ms.items()}
    return _Section("table4", "\n".join(lines) + "\n", {"ms": ms, "paper_ms": {k: v[1] for k, v in PAPER_TABLE4_MS.items()}},
                    results, [("table4", fig)])  # fmt: skip


# ---------------------------------------------------------------------- the experiments


def tnud_experiments(
    datamodule: Any,
    options: Mapping[str, Any] | None,
    out: str | Path,
    writer: Any = None,
    model_cost: torch.Tensor | None = None,
) -> dict[str, float]:
    """TNUD's Tables 2-4 on the patch data (module docstring).

    Args:
        datamodule: a set-up patch data module (or an object with its attributes).
        options: the evaluate config; ``options["tnud"]`` overrides :data:`DEFAULTS`.
        out: folder; everything is written to ``out/tnud/``.
        writer: a ``torch.utils.tensorboard.SummaryWriter`` or None.
        model_cost: the lead's CNN's cost of every test patch, (N_test,) in the order of
            ``datamodule.datasets["test"]``, m/s^2; or None.

    Returns:
        flat figures ``tnud/table2|table3/<method>/<subset>/rmse|rmse_over_std`` (m/s^2)
        and ``tnud/table4/<step>_ms``.
    """
    o = _options(options, "tnud", DEFAULTS)
    tr, te = _load(datamodule, o)
    log.info("TNUD: fitting GPs on %d training patches", tr.cost.numel())
    gps = fit_tnud_gps(tr.x, tr.cost, tr.uniform, int(o["min_per_class"]), o["gp"])
    model = None
    if model_cost is not None:
        mc = torch.as_tensor(model_cost, dtype=torch.float64).flatten()
        n = len(datamodule.datasets["test"].patches)
        if mc.numel() != n:
            raise ValueError(f"model_cost: expected {n} test-patch costs, got {mc.numel()}")
        model = mc[te.index]
    pr = _Predictions(
        tnud=predict_tnud(gps, te.x, te.uniform),
        all=_predict(gps["all"], te.x),
        model=model,
        mean=torch.full_like(te.cost, float(tr.cost.mean())),
    )
    sections = [_table2(pr, tr, te, gps), _table3(pr, te, o), _table4(datamodule, te, gps, o)]
    header = (
        f"TNUD on {getattr(datamodule, 'recordings_dir', 'the patch data')}: "
        f"{tr.cost.numel()} training and {te.cost.numel()} test patches (the data module's "
        "train and test splits, by world)"
    )
    return write_sections(sections, Path(out) / "tnud", writer, "tnud", header)
