"""What the ground patches look like, per class and lighting: brightness, colour, fine texture.

    PYTHONPATH=src .venv/bin/python benchmarks/patch_looks.py REFERENCE [OTHER ...]
        [--max-recordings N] [--sigma-px 6]

Each argument is a folder of recordings, such as the default ``data/patches_park`` and a
held-out ``data/patches_park_s5``, or one recording (e.g. one where every model errs). The patches are cut with the
default ``data=patches`` settings (64 px, 0.3 m, no margin) and, for each, three statistics
are computed from its RGB values in [0, 1]:

* ``bright``: the mean of the three channels over the patch;
* ``r/g`` and ``b/g``: the natural logs of the ratios of the channels' means (the colour of
  ground and light together; 0 for a neutral grey);
* ``tex``: the fine texture, the standard deviation over the patch of ``L - blur(L)``,
  where ``L = log(grey + 1/255)`` and ``blur`` a Gaussian of ``--sigma-px`` (OpenCV,
  borders reflected): the relative contrast of detail finer than about ``2 pi sigma``
  pixels, which a shadow that only scales the light leaves unchanged.

For every data set, class and lighting, it prints the number of patches and each
statistic's median and 5-95 % range. For every data set after the first, it then prints,
for each of its class and lighting groups, the fraction of its patches that lie inside the
first data set's 5-95 % box (all four statistics) of each class under the same lighting:
how often a held-out patch looks like the training patches of its own class, and how
often like another's. ``--max-recordings N`` reads the first N recordings of each.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np

from trav_nets.data_modules.patches import PatchSettings, build_patch_dataset
from trav_nets.recordings import list_recordings

STATS = ("bright", "r/g", "b/g", "tex")


def patch_statistics(patches: np.ndarray, sigma_px: float = 6.0) -> dict[str, np.ndarray]:
    """The four statistics of the module docstring for (N, 3, H, W) uint8 RGB patches.

    Returns:
        {name: (N,) float64} for the names of :data:`STATS`.
    """
    if patches.ndim != 4 or patches.shape[1] != 3 or patches.dtype != np.uint8:
        raise ValueError(
            f"patch_statistics: expected (N, 3, H, W) uint8 RGB patches, got "
            f"{patches.dtype} {patches.shape}"
        )
    if not sigma_px > 0:
        raise ValueError(f"patch_statistics: sigma_px must be > 0, got {sigma_px}")
    x = patches.astype(np.float64) / 255.0
    means = x.mean(axis=(2, 3))  # (N, 3)
    eps = 1.0 / 255.0
    k = 2 * math.ceil(3.0 * sigma_px) + 1
    tex = np.empty(len(x))
    for i, p in enumerate(x):
        log_grey = np.log(p.mean(axis=0) + eps)
        blurred = cv2.GaussianBlur(
            log_grey, (k, k), sigmaX=sigma_px, sigmaY=sigma_px, borderType=cv2.BORDER_REFLECT_101
        )
        tex[i] = float((log_grey - blurred).std())
    return {
        "bright": means.mean(axis=1),
        "r/g": np.log((means[:, 0] + eps) / (means[:, 1] + eps)),
        "b/g": np.log((means[:, 2] + eps) / (means[:, 1] + eps)),
        "tex": tex,
    }


def boxes(stats: dict[str, np.ndarray], lo: float = 5.0, hi: float = 95.0) -> np.ndarray:
    """(len(STATS), 2) percentiles ``lo`` and ``hi`` of each statistic."""
    return np.array([np.percentile(stats[s], [lo, hi]) for s in STATS])


def inside(stats: dict[str, np.ndarray], box: np.ndarray) -> np.ndarray:
    """(N,) bool: the patches whose four statistics all lie inside ``box`` (:func:`boxes`)."""
    ok = np.ones(len(stats[STATS[0]]), dtype=bool)
    for j, s in enumerate(STATS):
        ok &= (stats[s] >= box[j, 0]) & (stats[s] <= box[j, 1])
    return ok


def _load(folder: Path, max_recordings: int | None) -> dict:
    paths = list_recordings(folder)
    if max_recordings:
        paths = paths[:max_recordings]
    data = build_patch_dataset(paths, PatchSettings(), None)
    return {
        "patches": np.asarray(data["patches"]),
        "cls": np.asarray(data["terrain_class"]),
        "light": np.asarray(data["lighting"]),
        "class_names": list(data["class_names"]),
        "lighting_names": list(data["lighting_names"]),
    }


def _groups(d: dict) -> dict[tuple[str, str], np.ndarray]:
    out = {}
    for c, cname in enumerate(d["class_names"]):
        for li, lname in enumerate(d["lighting_names"]):
            m = (d["cls"] == c) & (d["light"] == li)
            if m.any():
                out[(cname, lname)] = m
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--max-recordings", type=int, default=None)
    ap.add_argument("--sigma-px", type=float, default=6.0)
    args = ap.parse_args()
    sets = []
    for folder in args.folders:
        d = _load(folder, args.max_recordings)
        d["stats"] = patch_statistics(d["patches"], args.sigma_px)
        sets.append((folder, d))

    print("| data set | class | lighting | patches | " + " | ".join(STATS) + " |")
    print("|---|---|---|---|" + "---|" * len(STATS))
    for folder, d in sets:
        for (cname, lname), m in _groups(d).items():
            cells = []
            for s in STATS:
                v = d["stats"][s][m]
                p5, p50, p95 = np.percentile(v, [5, 50, 95])
                cells.append(f"{p50:.3f} [{p5:.3f}, {p95:.3f}]")
            print(
                f"| {folder.name} | {cname} | {lname} | {int(m.sum())} | "
                + " | ".join(cells)
                + " |"
            )

    ref_folder, ref = sets[0]
    ref_boxes = {
        key: boxes({s: ref["stats"][s][m] for s in STATS}) for key, m in _groups(ref).items()
    }
    for folder, d in sets[1:]:
        print(
            f"\nfraction of {folder.name}'s patches inside {ref_folder.name}'s 5-95 % box of each class"
        )
        names = sorted({c for c, _ in ref_boxes})
        print("| class | lighting | patches | " + " | ".join(names) + " |")
        print("|---|---|---|" + "---|" * len(names))
        for (cname, lname), m in _groups(d).items():
            sub = {s: d["stats"][s][m] for s in STATS}
            cells = [
                f"{inside(sub, ref_boxes[(c, lname)]).mean():.2f}"
                if (c, lname) in ref_boxes
                else "-"
                for c in names
            ]
            print(f"| {cname} | {lname} | {int(m.sum())} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
