"""Sarvadevabhatla's re-training (section 4.2.2, eq. 15): the visual classifier refitted on the
patches it got wrong by the accelerometric classifier's labels on the traversed stretch
of each non-uniformly lit test recording, evaluated on the stretch ahead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.eval.metrics import confusion_counts
from trav_nets.eval.sarvadevabhatla_classifiers import Classifier, fit_classifier, retrain_weights
from trav_nets.eval.sarvadevabhatla_data import _Context
from trav_nets.eval.sarvadevabhatla_report import (
    _accuracy_figures,
    _fmt_pct,
    _Section,
    _skipped,
    confusion_block,
)


def traversed_split(recording: torch.Tensor, frame: torch.Tensor, fraction: float) -> torch.Tensor:
    """(N,) bool: True for the patches of the first ``fraction`` of each recording's frames
    (the stretch the robot has driven), False for the rest (the stretch ahead).

    Args:
        recording, frame: (N,) int64 recording and frame index of each patch.
    """
    if not 0 < float(fraction) < 1:
        raise ValueError(
            f"sarvadevabhatla.adapt_fraction={fraction}: expected a fraction in (0, 1)"
        )
    out = torch.zeros(recording.numel(), dtype=torch.bool)
    for r in torch.unique(recording):
        m = recording == r
        frames = torch.unique(frame[m])
        cut = frames[min(int(len(frames) * float(fraction)), len(frames) - 1)]
        out |= m & (frame < cut)
    return out


def retrain_visual(
    x_old: torch.Tensor,
    y_old: torch.Tensor,
    x_new: torch.Tensor,
    y_new: torch.Tensor,
    k: int,
    o: Mapping[str, Any],
    old_factor: float | None = None,
) -> Classifier:
    """The visual classifier refitted on D^old + D^re-train with eq. 15's weights
    (``old_factor`` for D^old relative to D^re-train; default ``o["retrain_old_factor"]``)."""
    factor = float(o["retrain_old_factor"] if old_factor is None else old_factor)
    w = retrain_weights(len(y_old), len(y_new), 1.0, factor)
    return fit_classifier(
        torch.cat([x_old, x_new]),
        torch.cat([y_old, y_new]),
        k,
        int(o["n_rounds"]),
        float(o["softmax_k"]),
        sample_weight=w,
    )


def _retrain_variant(
    ctx: _Context, old: torch.Tensor, adapt: torch.Tensor, ahead: torch.Tensor
) -> tuple[dict[str, torch.Tensor], dict[str, float]]:
    p, k, o = ctx.pool, ctx.k, ctx.o
    rounds, sk = int(o["n_rounds"]), float(o["softmax_k"])
    vis = fit_classifier(p.vis[old], p.y[old], k, rounds, sk)
    acc = fit_classifier(p.acc[old], p.y[old], k, rounds, sk)
    acc_label = acc.proba(p.acc[adapt]).argmax(1)
    wrong = vis.proba(p.vis[adapt]).argmax(1) != acc_label
    x_re = p.vis[adapt][wrong]
    y_re, y_true = acc_label[wrong], p.y[adapt][wrong]
    models = {"visual (true labels, before re-training)": vis}
    if y_re.numel():
        x_old, y_old = p.vis[old], p.y[old]
        models["re-trained, eq. 15 (alpha, alpha/100)"] = retrain_visual(
            x_old, y_old, x_re, y_re, k, o
        )
        models["re-trained, equal weights"] = retrain_visual(x_old, y_old, x_re, y_re, k, o, 1.0)
        models["re-trained, eq. 15, true labels (oracle)"] = retrain_visual(
            x_old, y_old, x_re, y_true, k, o
        )
    y_ahead = p.y[ahead]
    mats = {
        n: confusion_counts(m.proba(p.vis[ahead]).argmax(1), y_ahead, k) for n, m in models.items()
    }
    mats["accelerometric (reference)"] = confusion_counts(
        acc.proba(p.acc[ahead]).argmax(1), y_ahead, k
    )
    stats = {
        "old_patches": int(old.sum()),
        "traversed_patches": int(adapt.sum()),
        "retrain_patches": int(y_re.numel()),
        "retrain_label_accuracy": float((y_re == y_true).double().mean())
        if y_re.numel()
        else float("nan"),
        "ahead_patches": int(ahead.sum()),
    }
    return mats, stats


RETRAIN_SHORT = {
    "visual (true labels, before re-training)": "before",
    "re-trained, eq. 15 (alpha, alpha/100)": "eq15",
    "re-trained, equal weights": "equal_weights",
    "re-trained, eq. 15, true labels (oracle)": "oracle",
    "accelerometric (reference)": "accelerometric",
}


def _retrain(ctx: _Context) -> _Section:
    title = "Re-training the visual classifier from accelerometric labels (eq. 15)"
    p = ctx.pool
    if ctx.nonuniform is None:
        return _skipped("retrain", title, "the data has no 'nonuniform' lighting")
    nonuni = ctx.test & (p.lighting == ctx.nonuniform)
    traversed = traversed_split(p.recording, p.frame, float(ctx.o["adapt_fraction"]))
    adapt, ahead = nonuni & traversed, nonuni & ~traversed
    if not bool(adapt.any()) or not bool(ahead.any()):
        return _skipped("retrain", title, "too few non-uniformly lit test patches to split")
    olds = {"all training patches": ~ctx.test}
    if ctx.uniform is not None and bool((~ctx.test & (p.lighting == ctx.uniform)).any()):
        olds["uniformly lit training patches"] = ~ctx.test & (p.lighting == ctx.uniform)
    text = f"## {title}\n\n" + (
        f"Test recordings under non-uniform light: the first {ctx.o['adapt_fraction']:.0%} of each "
        "recording's frames are traversed (the accelerometric classifier labels their patches; "
        "those the visual classifier gets wrong by those labels are D^re-train), the patches "
        "of the rest are evaluated. D^old keeps its true labels.\n\n"
    )
    js, results, figures = {}, {}, []
    for name, old in olds.items():
        if not bool(old.any()):
            continue
        mats, stats = _retrain_variant(ctx, old, adapt, ahead)
        figs = {n: _accuracy_figures(m, ctx.classes) for n, m in mats.items()}
        key = "all" if name.startswith("all") else "uniform"
        text += _retrain_text(name, stats, figs, mats, ctx.classes)
        js[name] = {
            "stats": stats,
            "figures": figs,
            "confusion_counts": {n: m.tolist() for n, m in mats.items()},
        }
        for n, f in figs.items():
            results[f"sarvadevabhatla/retrain/{key}/{RETRAIN_SHORT[n]}/acc"] = f["acc"]
            results[f"sarvadevabhatla/retrain/{key}/{RETRAIN_SHORT[n]}/bacc"] = f["bacc"]
        figures.append(
            (f"retrain_{key}", _bars_figure(figs, f"Sarvadevabhatla re-training, D^old = {name}"))
        )
    text += (
        "The paper reports this experiment only as images (its Figure 7: the re-trained visual "
        "predictions agree with accelerometry); it gives no numbers to set beside ours.\n"
    )
    return _Section("retrain", text, js, results, figures)


def _retrain_text(
    name: str,
    stats: Mapping[str, float],
    figs: Mapping[str, Mapping[str, float]],
    mats: Mapping[str, torch.Tensor],
    classes: Sequence[str],
) -> str:
    lines = [
        f"### D^old = {name}",
        "",
        f"D^old {stats['old_patches']} patches; traversed {stats['traversed_patches']}; "
        f"D^re-train {stats['retrain_patches']} (accelerometric labels right on "
        f"{_fmt_pct(100 * stats['retrain_label_accuracy'])} %); evaluated ahead "
        f"{stats['ahead_patches']}.",
        "",
        "| visual classifier | accuracy % | balanced accuracy % |",
        "|---|---|---|",
    ]
    for n, f in figs.items():
        lines.append(f"| {n} | {_fmt_pct(100 * f['acc'])} | {_fmt_pct(100 * f['bacc'])} |")
    return "\n".join(lines) + "\n\n" + confusion_block(mats, classes) + "\n"


def _bars_figure(figs: Mapping[str, Mapping[str, float]], title: str) -> plt.Figure:
    names = list(figs)
    fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * len(names)))
    y = np.arange(len(names))
    ax.barh(y - 0.18, [100 * figs[n]["acc"] for n in names], 0.36, label="accuracy")
    ax.barh(y + 0.18, [100 * figs[n]["bacc"] for n in names], 0.36, label="balanced accuracy")
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of the patches ahead")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
