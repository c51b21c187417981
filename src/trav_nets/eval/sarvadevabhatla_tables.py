"""Sarvadevabhatla's Tables 3-5: confusion matrices of the visual, accelerometric and fused
classifiers (and the lead's CNN) under uniform and all lightings, and the prior fusion
with its confusion matrices from the test or from cross-validation on the training worlds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch

from trav_nets.eval.metrics import confusion_counts
from trav_nets.eval.sarvadevabhatla_classifiers import (
    Classifier,
    fit_classifier,
    prior_fusion,
    product_fusion,
)
from trav_nets.eval.sarvadevabhatla_data import SPLITS, PooledPatches, _Context
from trav_nets.eval.sarvadevabhatla_report import (
    _accuracy_figures,
    _fmt_pct,
    _Section,
    _skipped,
    confusion_block,
    confusion_grid_figure,
    paper_block,
    recall_comparison,
)


@dataclass
class _Setting:
    """A training / test selection and its fitted classifiers' test probabilities."""

    vis: Classifier
    acc: Classifier
    p_vis: torch.Tensor
    p_acc: torch.Tensor
    y: torch.Tensor
    test_rows: torch.Tensor  # indices into the pool


def _fit_setting(
    pool: PooledPatches, train: torch.Tensor, test: torch.Tensor, k: int, o: Mapping[str, Any]
) -> _Setting:
    rounds, sk = int(o["n_rounds"]), float(o["softmax_k"])
    vis = fit_classifier(pool.vis[train], pool.y[train], k, rounds, sk)
    acc = fit_classifier(pool.acc[train], pool.y[train], k, rounds, sk)
    rows = torch.nonzero(test).flatten()
    return _Setting(
        vis, acc, vis.proba(pool.vis[rows]), acc.proba(pool.acc[rows]), pool.y[rows], rows
    )


def _model_rows(
    pool: PooledPatches, rows: torch.Tensor, model_probs: Mapping[str, torch.Tensor] | None
) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(positions into ``rows``, (M, K) probabilities) of the test patches the model has
    probabilities for (from a data-module split other than train), or None."""
    if not model_probs:
        return None
    pos, probs = [], []
    for s, name in enumerate(SPLITS):
        if name == "train" or name not in model_probs or model_probs[name] is None:
            continue
        p = torch.as_tensor(model_probs[name], dtype=torch.float64)
        m = torch.nonzero(pool.split[rows] == s).flatten()
        if m.numel():
            pos.append(m)
            probs.append(p[pool.index[rows[m]]])
    if not pos:
        return None
    return torch.cat(pos), torch.cat(probs)


def _matrices(
    st: _Setting,
    subset: torch.Tensor,
    k: int,
    model: tuple[torch.Tensor, torch.Tensor] | None,
) -> dict[str, torch.Tensor]:
    y = st.y[subset]
    out = {
        "visual": confusion_counts(st.p_vis[subset].argmax(1), y, k),
        "accelerometric": confusion_counts(st.p_acc[subset].argmax(1), y, k),
        "combined": confusion_counts(product_fusion(st.p_vis, st.p_acc)[subset].argmax(1), y, k),
    }
    if model is not None:
        pos, p = model
        keep = torch.isin(pos, torch.nonzero(subset).flatten())
        if bool(keep.any()):
            out["CNN (model)"] = confusion_counts(p[keep].argmax(1), st.y[pos[keep]], k)
    return out


PAPER_NAMES = {
    "visual": "visual",
    "accelerometric": "accelerometric",
    "combined": "combined",
    "combined with prior (test confusion, as paper)": "combined with prior",
    "combined with prior (training CV)": "combined with prior",
}


def _table_section(
    title: str,
    table: str,
    matrices: Mapping[str, torch.Tensor],
    classes: Sequence[str],
    note: str = "",
) -> tuple[str, dict[str, dict[str, float]]]:
    comparison, recall = recall_comparison(table, matrices, classes, PAPER_NAMES)
    figures = {n: {**_accuracy_figures(cm, classes), **recall[n]} for n, cm in matrices.items()}
    lines = [f"## {title}", ""]
    if note:
        lines += [note, ""]
    lines += ["| classifier | accuracy % | balanced accuracy % | patches |", "|---|---|---|---|"]
    for n, f in figures.items():
        lines.append(
            f"| {n} | {_fmt_pct(100 * f['acc'])} | {_fmt_pct(100 * f['bacc'])} | {int(f['patches'])} |"
        )
    text = "\n".join(lines) + "\n\n" + confusion_block(matrices, classes)
    text += "\nPer-class recall beside the paper's (its diagonal):\n\n" + comparison
    return text, figures


#: short keys of the classifiers in the returned figures
SHORT = {
    "visual": "visual",
    "accelerometric": "accelerometric",
    "combined": "combined",
    "CNN (model)": "cnn",
    "combined with prior (test confusion, as paper)": "prior_test",
    "combined with prior (training CV)": "prior_cv",
}


def _headline(prefix: str, figures: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    out = {}
    for name, f in figures.items():
        key = SHORT.get(name, name.replace(" ", "_"))
        out[f"{prefix}/{key}/acc"] = f["acc"]
        out[f"{prefix}/{key}/bacc"] = f["bacc"]
    return out


def _table3(ctx: _Context) -> _Section:
    title = "Table 3: uniform lighting (trained and tested on uniformly lit patches)"
    if ctx.uniform is None:
        return _skipped("table3", title, "the data has no 'uniform' lighting")
    light = ctx.pool.lighting == ctx.uniform
    train, test = ~ctx.test & light, ctx.test & light
    if not bool(train.any()) or not bool(test.any()):
        return _skipped("table3", title, "no uniformly lit patches in the training or test worlds")
    st = _fit_setting(ctx.pool, train, test, ctx.k, ctx.o)
    model = _model_rows(ctx.pool, st.test_rows, ctx.model_probs)
    mats = _matrices(st, torch.ones(st.y.numel(), dtype=torch.bool), ctx.k, model)
    text, figs = _table_section(title, "table3", mats, ctx.classes)
    text += "\nThe paper's Table 3:\n\n" + paper_block("table3")
    fig = confusion_grid_figure(
        mats, ctx.classes, "Sarvadevabhatla Table 3 (uniform lighting), test"
    )
    js = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
    return _Section(
        "table3", text, js, _headline("sarvadevabhatla/table3", figs), [("table3", fig)]
    )


def _table4_settings(ctx: _Context) -> tuple[_Setting, dict[str, torch.Tensor]]:
    st = _fit_setting(ctx.pool, ~ctx.test, ctx.test, ctx.k, ctx.o)
    subsets = {"all lightings": torch.ones(st.y.numel(), dtype=torch.bool)}
    if ctx.nonuniform is not None:
        nonuni = ctx.pool.lighting[st.test_rows] == ctx.nonuniform
        if bool(nonuni.any()):
            subsets["non-uniform lighting"] = nonuni
    return st, subsets


def _subset_key(name: str) -> str:
    return "all" if name == "all lightings" else "nonuniform"


def _table4(ctx: _Context, st: _Setting, subsets: Mapping[str, torch.Tensor]) -> _Section:
    model = _model_rows(ctx.pool, st.test_rows, ctx.model_probs)
    text, js, results, figures = "", {}, {}, []
    for sub, mask in subsets.items():
        mats = _matrices(st, mask, ctx.k, model)
        title = f"Table 4: trained on all lightings, tested on {sub}"
        t, figs = _table_section(title, "table4", mats, ctx.classes)
        text += t + "\n"
        js[sub] = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
        results.update(_headline(f"sarvadevabhatla/table4/{_subset_key(sub)}", figs))
        fig = confusion_grid_figure(mats, ctx.classes, f"Sarvadevabhatla Table 4, test ({sub})")
        figures.append((f"table4_{_subset_key(sub)}", fig))
    text += "The paper's Table 4 (caption: non-uniform lighting; text: no lighting constraint):\n\n"
    text += paper_block("table4")
    return _Section("table4", text, js, results, figures)


def cv_confusions(
    pool: PooledPatches, train: torch.Tensor, k: int, o: Mapping[str, Any]
) -> tuple[torch.Tensor, torch.Tensor, str] | None:
    """Out-of-fold (K, K) confusion counts of the visual and accelerometric classifiers on
    the training patches (``cv_folds`` folds by world, or by recording with one world), and
    what the folds were; None with fewer than two groups."""
    rows = torch.nonzero(train).flatten()
    groups, what = pool.world[rows], "world"
    if torch.unique(groups).numel() < 2:
        groups, what = pool.recording[rows], "recording"
    ids = torch.unique(groups)
    if ids.numel() < 2:
        return None
    folds = min(int(o["cv_folds"]), ids.numel())
    g = torch.Generator().manual_seed(int(o["split_seed"]) + 1)
    fold_of_id = torch.empty(ids.numel(), dtype=torch.int64)
    fold_of_id[torch.randperm(ids.numel(), generator=g)] = torch.arange(ids.numel()) % folds
    fold = fold_of_id[torch.searchsorted(ids, groups)]
    cm_vis = torch.zeros(k, k, dtype=torch.int64)
    cm_acc = torch.zeros(k, k, dtype=torch.int64)
    for f in range(folds):
        tr, te = rows[fold != f], rows[fold == f]
        st = _fit_setting(pool, _mask_of(tr, pool), _mask_of(te, pool), k, o)
        cm_vis += confusion_counts(st.p_vis.argmax(1), st.y, k)
        cm_acc += confusion_counts(st.p_acc.argmax(1), st.y, k)
    return cm_vis, cm_acc, f"{folds} folds by {what}"


def _mask_of(rows: torch.Tensor, pool: PooledPatches) -> torch.Tensor:
    m = torch.zeros(pool.y.numel(), dtype=torch.bool)
    m[rows] = True
    return m


def _table5(ctx: _Context, st: _Setting, subsets: Mapping[str, torch.Tensor]) -> _Section:
    k = ctx.k
    probs = {"combined": product_fusion(st.p_vis, st.p_acc)}
    test_cm = (
        confusion_counts(st.p_vis.argmax(1), st.y, k),
        confusion_counts(st.p_acc.argmax(1), st.y, k),
    )
    probs["combined with prior (test confusion, as paper)"] = prior_fusion(
        st.p_vis, st.p_acc, *test_cm
    )
    cv = cv_confusions(ctx.pool, ~ctx.test, k, ctx.o)
    note = "training CV prior: not run (fewer than two training worlds or recordings)"
    if cv is not None:
        probs["combined with prior (training CV)"] = prior_fusion(st.p_vis, st.p_acc, cv[0], cv[1])
        note = f"training CV prior: out-of-fold confusion counts of the training patches, {cv[2]}"
    note += (
        "; test-confusion prior: the test matrices of Table 4 (all lightings) themselves, as "
        "the paper, so it has seen the test labels"
    )
    text, js, results, figures = "", {"note": note}, {}, []
    for sub, mask in subsets.items():
        mats = {n: confusion_counts(p[mask].argmax(1), st.y[mask], k) for n, p in probs.items()}
        t, figs = _table_section(f"Table 5: prior fusion (eq. 10-14), tested on {sub}", "table5",
                                 mats, ctx.classes, note)  # fmt: skip
        text += t + "\n"
        js[sub] = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
        results.update(_headline(f"sarvadevabhatla/table5/{_subset_key(sub)}", figs))
        fig = confusion_grid_figure(mats, ctx.classes, f"Sarvadevabhatla Table 5, test ({sub})")
        figures.append((f"table5_{_subset_key(sub)}", fig))
    text += "The paper's Table 5:\n\n" + paper_block("table5")
    return _Section("table5", text, js, results, figures)
