"""How Sarvadevabhatla's experiments report: the paper's transcribed tables, confusion matrices in
the paper's markdown form beside its numbers, confusion figures, and the sections
(markdown, JSON, figures) written to ``out/sarvadevabhatla/``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.atomic import write_json, write_text
from trav_nets.eval.metrics import confusion_metrics, confusion_percent

#: the paper's classes in its tables' order, and our class names for them
PAPER_CLASSES = ("road", "grass", "concrete", "gravel")
PAPER_CODES = {"road": "RD", "grass": "GR", "concrete": "CO", "gravel": "GV"}

#: Sarvadevabhatla's Tables 3-5 (rows = true class, % of the row, in PAPER_CLASSES order)
PAPER_TABLES: dict[str, dict[str, list[list[float]]]] = {
    "table3": {
        "visual": [
            [99.9401, 0.0599, 0, 0],
            [0, 99.3674, 0, 0.6326],
            [0, 0, 98.5877, 1.4123],
            [0.0155, 0, 0.1864, 99.7980],
        ],
        "accelerometric": [
            [100.0, 0, 0, 0],
            [0, 99.0438, 4.0972, 3.2873],
            [25.6610, 0.3629, 73.5614, 0.4147],
            [1.4043, 0.1404, 0, 98.4553],
        ],
    },
    "table4": {
        "visual": [
            [85.5211, 0.0597, 2.1281, 12.2912],
            [0.0541, 96.6619, 0.0, 3.2840],
            [3.6736, 0.0, 76.3621, 19.9642],
            [1.4651, 4.2135, 0.4630, 93.8584],
        ],
        "accelerometric": [
            [91.1392, 0.6426, 6.5044, 1.7137],
            [1.0640, 93.8683, 0.5771, 4.4905],
            [2.4167, 0.4306, 96.5833, 0.5694],
            [0.6345, 4.0125, 0.1116, 95.2415],
        ],
        "combined": [
            [91.6956, 0.0771, 5.0867, 3.1407],
            [0.0, 99.0952, 0.0, 0.9048],
            [0.8591, 0.0, 98.7391, 0.4018],
            [0.1355, 4.3845, 0.0236, 95.4564],
        ],
    },
    "table5": {
        "combined with prior": [
            [93.2370, 0.1156, 4.2389, 2.4085],
            [0.0362, 99.4752, 0.0, 0.4886],
            [0.8729, 0.0, 99.0439, 0.0831],
            [0.2770, 4.7616, 0.0648, 94.8966],
        ],
    },
}


# ---------------------------------------------------------------------- tables


def _fmt_pct(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:.2f}"


def confusion_block(matrices: Mapping[str, torch.Tensor], classes: Sequence[str]) -> str:
    """Markdown in Sarvadevabhatla's form: per classifier, row = true class, % of the row, and the
    patches of the row."""
    head = "| classifier | true \\ predicted | " + " | ".join(classes) + " | patches |"
    lines = [head, "|---|---|" + "---|" * (len(classes) + 1)]
    for name, cm in matrices.items():
        pct = confusion_percent(cm)
        rows = torch.as_tensor(cm).sum(1)
        for i, c in enumerate(classes):
            cells = " | ".join(_fmt_pct(v) for v in pct[i].tolist())
            lines.append(f"| {name if i == 0 else ''} | {c} | {cells} | {int(rows[i])} |")
    return "\n".join(lines) + "\n"


def paper_block(table: str) -> str:
    """The paper's matrices of ``table`` (``"table3"``...) in the same form."""
    codes = [PAPER_CODES[c] for c in PAPER_CLASSES]
    head = "| classifier | true \\ predicted | " + " | ".join(codes) + " |"
    lines = [head, "|---|---|" + "---|" * len(codes)]
    for name, rows in PAPER_TABLES[table].items():
        for i, r in enumerate(rows):
            cells = " | ".join(f"{v:.2f}" for v in r)
            lines.append(f"| {name if i == 0 else ''} | {codes[i]} | {cells} |")
    return "\n".join(lines) + "\n"


def paper_recall(table: str, name: str, cls: str) -> float:
    """The paper's diagonal (% of the class's patches classified right), NaN if it lacks
    the class or the classifier."""
    rows = PAPER_TABLES.get(table, {}).get(name)
    if rows is None or cls not in PAPER_CLASSES:
        return float("nan")
    i = PAPER_CLASSES.index(cls)
    return float(rows[i][i])


def recall_comparison(
    table: str,
    matrices: Mapping[str, torch.Tensor],
    classes: Sequence[str],
    paper_names: Mapping[str, str],
) -> tuple[str, dict[str, dict[str, float]]]:
    """Markdown and numbers: per class (ours matched to the paper's by name), the recall %
    of each of our classifiers beside the paper's, and the mean over the shared classes."""
    shared = [c for c in classes if c in PAPER_CLASSES]
    lines = [
        "| classifier | class | ours % | paper % |",
        "|---|---|---|---|",
    ]
    figures: dict[str, dict[str, float]] = {}
    for name, cm in matrices.items():
        pct = confusion_percent(cm)
        paper_name = paper_names.get(name)
        ours_all, paper_all = [], []
        for i, c in enumerate(classes):
            ours = float(pct[i, i])
            paper = paper_recall(table, paper_name, c) if paper_name else float("nan")
            lines.append(f"| {name} | {c} | {_fmt_pct(ours)} | {_fmt_pct(paper)} |")
            if c in shared and np.isfinite(ours):
                ours_all.append(ours)
                paper_all.append(paper)
        mean_ours = float(np.mean(ours_all)) if ours_all else float("nan")
        mean_paper = float(np.mean(paper_all)) if paper_all else float("nan")
        lines.append(
            f"| {name} | mean of shared classes | {_fmt_pct(mean_ours)} | {_fmt_pct(mean_paper)} |"
        )
        figures[name] = {"mean_recall": mean_ours, "paper_mean_recall": mean_paper}
    return "\n".join(lines) + "\n", figures


def _accuracy_figures(cm: torch.Tensor, classes: Sequence[str]) -> dict[str, float]:
    f = confusion_metrics(cm, list(classes))
    return {"acc": f["acc"], "bacc": f["bacc"], "patches": float(torch.as_tensor(cm).sum())}


# ---------------------------------------------------------------------- figures


def confusion_grid_figure(
    matrices: Mapping[str, torch.Tensor], classes: Sequence[str], title: str
) -> plt.Figure:
    """One panel per classifier: the confusion matrix in Sarvadevabhatla's form (% of the row)."""
    n = max(len(matrices), 1)
    k = len(classes)
    side = 1.0 + 0.6 * k
    fig, axes = plt.subplots(1, n, figsize=(side * n + 0.5, side + 0.6), squeeze=False)
    for ax, (name, cm) in zip(axes[0], matrices.items()):
        pct = np.nan_to_num(confusion_percent(cm).numpy())
        ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
        for i in range(k):
            for j in range(k):
                ax.text(j, i, f"{pct[i, j]:.1f}", ha="center", va="center", fontsize=7,
                        color="white" if pct[i, j] > 50 else "black")  # fmt: skip
        ax.set_xticks(range(k), classes, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(k), classes, fontsize=7)
        acc = float(torch.as_tensor(cm).double().trace() / max(float(torch.as_tensor(cm).sum()), 1))
        ax.set_title(f"{name}\n(acc {acc:.1%})", fontsize=8)
    for ax in axes[0][len(matrices) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig: plt.Figure, out: Path, name: str, writer: Any, tag: str) -> None:
    """``out/<name>.png`` and, with a TensorBoard writer, ``add_figure(tag, fig)``."""
    fig.savefig(out / f"{name}.png", dpi=110)
    if writer is not None:
        writer.add_figure(tag, fig)
    plt.close(fig)


# ---------------------------------------------------------------------- sections


@dataclass
class _Section:
    name: str
    text: str
    json: dict[str, Any]
    results: dict[str, float]
    figures: list[tuple[str, plt.Figure]]


def _skipped(name: str, title: str, why: str) -> _Section:
    text = f"## {title}\n\nnot run: {why}\n"
    return _Section(name, text, {"skipped": why}, {}, [])


def write_sections(
    sections: Sequence[Any], out: Path, writer: Any, prefix: str, header: str
) -> dict[str, Any]:
    """Print and write each section's markdown (``<name>.md``), its figures (PNG and
    TensorBoard ``<prefix>/<figure>``) and one ``table.json``; the merged results."""
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {}
    js: dict[str, Any] = {}
    for sec in sections:
        text = f"# {header}\n\n{sec.text}"
        print(text)
        write_text(out / f"{sec.name}.md", text)
        js[sec.name] = sec.json
        results.update(sec.results)
        for name, fig in sec.figures:
            save_figure(fig, out, name, writer, f"{prefix}/{name}")
    write_json(out / "table.json", js)
    return results
