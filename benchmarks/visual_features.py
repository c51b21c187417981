"""Visual features: batched torch against per-patch numpy / OpenCV references, one run.

    PYTHONPATH=src .venv/bin/python benchmarks/visual_features.py [--patches 256]
        [--ref-patches 32] [--size 64] [--repeats 3] [--threads 0,1]

Patches are ``--size`` squares cut from the photos bundled with scikit-image (astronaut,
coffee, chelsea, rocket, and the grass / gravel / brick textures as grey RGB).

1. **Sarvadevabhatla's 114 features** (``sarvadevabhatla_visual_features``) on all patches in one call,
   against a per-patch reference: ``np.histogram`` v1-v4, numpy HSI, ``cv2.cvtColor`` HSV,
   scikit-learn ``KMeans(n_init=1)`` for the three k-means spaces, ``cv2.filter2D`` for
   the 30 DOOG filters. Patches per second; the reference runs on ``--ref-patches``.
2. **TNUD's contrast distance maps on a 1080 x 1920 frame** (a photo resized up): the
   time of each scale (resize, L*, block contrast, back to full size) and of the max fusion,
   against TNUD's Table 4 (880, 200, 47, 2.2 ms on an i7-3770) and against a PIL /
   scikit-image / OpenCV reference (PIL's antialiased bicubic on the 8-bit frame,
   ``skimage.color.rgb2lab``, ``cv2.blur`` block means, ``cv2.resize`` bilinear back,
   ``np.maximum``).
3. **SFTA** (n_t = 8, 48 features) per patch: one patch per call and all patches in one
   call, against the paper's 67 ms ("texture extraction") and a numpy reference per patch
   (the same dynamic-programming multi-level Otsu in numpy, ``scipy.ndimage`` erosion for
   the borders, numpy box counting and ``np.polyfit``).

Each time is the best of ``--repeats`` (after a warm-up); torch is timed at each
``--threads`` entry (0 = torch's default). Times are wall clock on whatever machine runs
it: on a shared machine they are upper bounds.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable

import cv2
import numpy as np
import scipy.ndimage
import skimage.color
import skimage.data
import torch
from PIL import Image
from sklearn.cluster import KMeans

from trav_nets.features import (
    contrast_distance_map,
    doog_bank,
    fused_contrast_distance,
    sarvadevabhatla_visual_features,
    sfta_features,
)

PAPER_MS = {"scale 1": 880.0, "scale 2": 200.0, "scale 3": 47.0, "fusion": 2.2}
PAPER_SFTA_MS = 67.0
EDGE_SLACK = 4e-6  # trav_nets.features.visual_colour.EDGE_SLACK


def best_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Best wall time of ``repeats`` calls (after one warm-up call), and the last result."""
    out = fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def photo_patches(n: int, size: int) -> np.ndarray:
    """(n, size, size, 3) uint8 patches from skimage's bundled photos, round robin."""
    ims = []
    for name in ("astronaut", "coffee", "chelsea", "rocket", "grass", "gravel", "brick"):
        im = getattr(skimage.data, name)()
        ims.append(np.repeat(im[..., None], 3, -1) if im.ndim == 2 else im[..., :3])
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        im = ims[i % len(ims)]
        y, x = rng.integers(0, im.shape[0] - size), rng.integers(0, im.shape[1] - size)
        out.append(im[y : y + size, x : x + size])
    return np.stack(out)


# ------------------------------------------------------------------- Sarvadevabhatla reference


def ref_v1_v4(x: np.ndarray) -> np.ndarray:
    # bins as trav_nets defines them: a value a hair below an edge (float32) counts as on it
    counts = np.bincount(
        np.clip(np.floor(10 * x.ravel() + EDGE_SLACK), 0, 9).astype(int), minlength=10
    )
    p = counts / x.size
    c = (np.arange(10) + 0.5) / 10
    v1 = (p * c).sum()
    v2 = math.sqrt((p * (c - v1) ** 2).sum())
    nz = p[p > 0]
    v3 = -(nz * np.log2(nz)).sum()
    lo, hi = x.min(), x.max()
    return np.concatenate([[v1, v2, v3], lo + (hi - lo) * (np.arange(5) + 0.5) / 5])


def ref_hsi(f: np.ndarray) -> np.ndarray:
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    total = r + g + b
    num = 0.5 * ((r - g) + (r - b))
    den = np.sqrt((r - g) ** 2 + (r - b) * (g - b))
    theta = np.arccos(np.clip(num / np.where(den > 0, den, 1), -1, 1))
    h = np.where(den > 0, np.where(b <= g, theta, 2 * np.pi - theta) / (2 * np.pi), 0.0) % 1.0
    s = np.where(
        total > 0, 1 - 3 * np.minimum(np.minimum(r, g), b) / np.where(total > 0, total, 1), 0
    )
    return np.stack([h, s, total / 3], -1)


def ref_kmeans(points: np.ndarray, k: int) -> np.ndarray:
    km = KMeans(k, n_init=1, random_state=0).fit(points)
    order = np.argsort(-np.bincount(km.labels_, minlength=k), kind="stable")
    return km.cluster_centers_[order].reshape(-1)


def ref_sarvadevabhatla(patch: np.ndarray, kernels: list[np.ndarray]) -> np.ndarray:
    f = patch.astype(np.float32) / 255.0
    hsi = ref_hsi(f)
    hsv = cv2.cvtColor(f, cv2.COLOR_RGB2HSV)
    hsv[..., 0] = (hsv[..., 0] / 360.0) % 1.0
    e = 1.0 / 255.0
    ratio = np.stack([(f[..., 0] + e) / (f[..., 2] + e), (f[..., 1] + e) / (f[..., 2] + e)], -1)
    grey = f.mean(-1)
    doog = [
        np.abs(
            cv2.filter2D(
                grey, -1, k[::-1, ::-1].astype(np.float32), borderType=cv2.BORDER_REPLICATE
            )
        ).mean()
        for k in kernels
    ]
    return np.concatenate(
        [np.concatenate([ref_v1_v4(f[..., c]) for c in range(3)]), ref_kmeans(f.reshape(-1, 3), 3)]
        + [ref_kmeans(ratio.reshape(-1, 2), 9)]
        + [np.concatenate([ref_v1_v4(hsi[..., c]) for c in range(3)])]
        + [ref_kmeans(hsv.reshape(-1, 3), 3), np.array(doog)]
    )


# ------------------------------------------------------------------- contrast reference


def ref_contrast_map(frame: np.ndarray, scale: float, w: int, full: tuple[int, int]) -> np.ndarray:
    if scale != 1.0:
        size = (round(frame.shape[1] * scale), round(frame.shape[0] * scale))
        frame = np.asarray(Image.fromarray(frame).resize(size, Image.BICUBIC))
    f = frame.astype(np.float32) / 255.0
    lab = skimage.color.rgb2lab(f)[..., 0].astype(np.float32)
    c_img = lab.std() / max(float(lab.mean()), 1.0)
    m = cv2.blur(lab, (w, w), borderType=cv2.BORDER_REPLICATE)
    m2 = cv2.blur(lab * lab, (w, w), borderType=cv2.BORDER_REPLICATE)
    cd = np.abs(c_img - np.sqrt(np.maximum(m2 - m * m, 0)) / np.maximum(m, 1))
    if cd.shape != full:
        cd = cv2.resize(cd, (full[1], full[0]), interpolation=cv2.INTER_LINEAR)
    return cd


# ------------------------------------------------------------------- SFTA reference


def ref_otsu(g: np.ndarray, nt: int) -> np.ndarray:
    p = np.bincount(g.ravel(), minlength=256) / g.size
    w = np.concatenate([[0], np.cumsum(p)])
    m = np.concatenate([[0], np.cumsum(p * np.arange(256))])
    dw = w[None, :] - w[:, None]
    dm = m[None, :] - m[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(dw > 0, dm**2 / dw, 0.0)
    s[np.tril_indices(257)] = -np.inf
    best, back = s[0], []
    for _ in range(nt):
        cand = best[:, None] + s
        back.append(cand.argmax(0))
        best = cand.max(0)
    end, starts = 256, []
    for arg in reversed(back):
        end = arg[end]
        starts.append(end)
    return np.array(starts[::-1]) - 1


def ref_box_dim(b: np.ndarray) -> float:
    side = 2 ** math.ceil(math.log2(max(b.shape)))
    x = np.zeros((side, side), bool)
    x[: b.shape[0], : b.shape[1]] = b
    counts, sizes = [], []
    s = 1
    while s <= side:
        counts.append(x.reshape(side // s, s, side // s, s).any(axis=(1, 3)).sum())
        sizes.append(s)
        s *= 2
    if counts[0] == 0:
        return 0.0
    return float(np.polyfit(-np.log(sizes), np.log(counts), 1)[0])


def ref_sfta(patch: np.ndarray, nt: int = 8) -> np.ndarray:
    q = patch.astype(np.int64)
    g = (299 * q[..., 0] + 587 * q[..., 1] + 114 * q[..., 2] + 500) // 1000
    t = list(ref_otsu(g, nt))
    top = int(g.max())
    out = []
    for lo, hi in [(ti, top) for ti in t] + list(zip(t, t[1:] + [top])):
        region = (g > lo) & (g <= hi)
        border = region & ~scipy.ndimage.binary_erosion(region, np.ones((3, 3)), border_value=1)
        out += [ref_box_dim(border), g[region].mean() if region.any() else 0.0, region.sum()]
    return np.array(out)


# ------------------------------------------------------------------- tables


def max_rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.maximum(np.abs(b), 1e-3 * np.abs(b).max())
    return float(np.max(np.abs(a - b) / scale))


def bench_sarvadevabhatla(
    patches: np.ndarray, n_ref: int, threads: list[int], repeats: int
) -> dict:
    x = torch.from_numpy(np.ascontiguousarray(patches.transpose(0, 3, 1, 2)))
    kernels = [k.numpy() for s in doog_bank() for k in s]
    t_ref, ref = best_time(lambda: [ref_sarvadevabhatla(p, kernels) for p in patches[:n_ref]], 1)
    ref = np.stack(ref)
    print(
        f"\n1. Sarvadevabhatla visual features (114), {len(patches)} patches {patches.shape[1]}x{patches.shape[2]}"
    )
    print(
        f"{'implementation':34s} {'patches/s':>10s} {'ms/patch':>9s} {'vs ref':>8s}  max rel diff (no k-means)"
    )
    print(
        f"{'per-patch numpy/OpenCV/sklearn':34s} {n_ref / t_ref:10.1f} {1e3 * t_ref / n_ref:9.2f} {1:7.1f}x"
    )
    no_km = np.r_[0:24, 51:75, 84:114]
    summary: dict = {}
    for t in threads:
        torch.set_num_threads(t)
        with torch.no_grad():
            t_ours, ours = best_time(lambda: sarvadevabhatla_visual_features(x), repeats)
        diff = max_rel_diff(ours.numpy()[:n_ref, no_km], ref[:, no_km])
        rate = len(patches) / t_ours
        print(
            f"{f'torch batched, {t} thread(s)':34s} {rate:10.1f} {1e3 / rate:9.2f} "
            f"{rate / (n_ref / t_ref):7.1f}x  {diff:.1e}"
        )
        summary = summary or {
            "figure": f"Sarvadevabhatla features (114), {t} thread(s)", "value": rate,
            "unit": "patches/s", "reference": "per-patch numpy/OpenCV/sklearn",
            "ratio": rate / (n_ref / t_ref),
        }  # fmt: skip
    return summary


def bench_contrast(threads: list[int], repeats: int, w: int) -> dict:
    im = skimage.data.coffee()
    frame = cv2.resize(im, (1920, 1080), interpolation=cv2.INTER_CUBIC)
    x = torch.from_numpy(np.ascontiguousarray(frame.transpose(2, 0, 1)))[None]
    full = (1080, 1920)
    rows = {}
    ref_maps = []
    for name, s in (("scale 1", 1.0), ("scale 2", 0.5), ("scale 3", 0.25)):
        t, m = best_time(lambda s=s: ref_contrast_map(frame, s, w, full), repeats)
        rows[name] = [t]
        ref_maps.append(m)
    t, ref_fused = best_time(lambda: np.maximum.reduce(ref_maps), repeats)
    rows["fusion"] = [t]
    diffs = []
    for t_count in threads:
        torch.set_num_threads(t_count)
        maps = []
        with torch.no_grad():
            for name, s in (("scale 1", 1.0), ("scale 2", 0.5), ("scale 3", 0.25)):

                def one(s=s):
                    m = contrast_distance_map(x, s, w)
                    if m.shape[-2:] != full:
                        m = torch.nn.functional.interpolate(
                            m, size=full, mode="bilinear", align_corners=False
                        )
                    return m

                t, m = best_time(one, repeats)
                rows[name].append(t)
                maps.append(m)
            stack = torch.cat(maps, dim=1)
            t, fused = best_time(lambda st=stack: fused_contrast_distance(st), repeats)
            rows["fusion"].append(t)
        diffs.append(float(np.abs(fused[0].numpy() - ref_fused).max()))
    print(f"\n2. TNUD contrast distance maps, one 1080x1920 frame, block {w} px")
    head = f"{'step':10s} {'paper ms':>9s} {'ref ms':>8s} " + " ".join(
        f"{f'torch {t}thr ms':>13s}" for t in threads
    )
    print(
        head
        + "  "
        + " ".join(f"{f'vs paper {t}thr':>13s} {f'vs ref {t}thr':>11s}" for t in threads)
    )
    total = ["total", sum(PAPER_MS.values())] + [
        sum(r[i] for r in rows.values()) for i in range(len(threads) + 1)
    ]
    for name, times in list(rows.items()) + [(total[0], total[2:])]:
        paper = PAPER_MS.get(name, total[1])
        cells = " ".join(f"{1e3 * t:13.1f}" for t in times[1:])
        ratios = " ".join(f"{paper / (1e3 * t):12.1f}x {times[0] / t:10.1f}x" for t in times[1:])
        print(f"{name:10s} {paper:9.1f} {1e3 * times[0]:8.1f} {cells}  {ratios}")
    print(f"(max |torch - reference| of the fused map: {max(diffs):.1e}; 8-bit resizes round)")
    ours, ref = total[3], total[2]
    return {
        "figure": f"TNUD contrast maps, 1080x1920, {threads[0]} thread(s)",
        "value": 1e3 * ours, "unit": "ms", "reference": "PIL/skimage/OpenCV",
        "ratio": ours / ref,
    }  # fmt: skip


def bench_sfta(patches: np.ndarray, n_ref: int, threads: list[int], repeats: int) -> dict:
    x = torch.from_numpy(np.ascontiguousarray(patches.transpose(0, 3, 1, 2)))
    t_ref, ref = best_time(lambda: np.stack([ref_sfta(p) for p in patches[:n_ref]]), 1)
    print(f"\n3. SFTA (n_t = 8, 48 features) per {patches.shape[1]}x{patches.shape[2]} patch")
    print(f"{'implementation':34s} {'ms/patch':>9s} {'vs paper':>9s} {'vs ref':>8s}  max rel diff")
    ms_ref = 1e3 * t_ref / n_ref
    print(f"{'per-patch numpy/scipy':34s} {ms_ref:9.2f} {PAPER_SFTA_MS / ms_ref:8.1f}x {1:7.1f}x")
    summary: dict = {}
    for t in threads:
        torch.set_num_threads(t)
        with torch.no_grad():
            t_one, _ = best_time(lambda: sfta_features(x[:1]), repeats)
            t_all, ours = best_time(lambda: sfta_features(x), repeats)
        diff = max_rel_diff(ours.numpy()[:n_ref], ref)
        for label, ms in (
            ("single patch", 1e3 * t_one),
            (f"batched ({len(x)})", 1e3 * t_all / len(x)),
        ):
            print(
                f"{f'torch {label}, {t} thread(s)':34s} {ms:9.2f} {PAPER_SFTA_MS / ms:8.1f}x "
                f"{ms_ref / ms:7.1f}x  {diff:.1e}"
            )
        summary = summary or {
            "figure": f"SFTA batched ({len(x)}), {t} thread(s)", "value": ms,
            "unit": "ms/patch", "reference": "per-patch numpy/scipy", "ratio": ms / ms_ref,
        }  # fmt: skip
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--patches", type=int, default=256)
    ap.add_argument("--ref-patches", type=int, default=32)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--block", type=int, default=15, help="contrast block side, px")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="0,1", help="torch thread counts, 0 = default")
    args = ap.parse_args()
    default_threads = torch.get_num_threads()
    threads = [int(t) or default_threads for t in args.threads.split(",")]
    patches = photo_patches(args.patches, args.size)
    n_ref = min(args.ref_patches, args.patches)
    print(f"torch {torch.__version__}, default threads {default_threads}; best of {args.repeats}")
    summary = [
        bench_sarvadevabhatla(patches, n_ref, threads, args.repeats),
        bench_contrast(threads, args.repeats, args.block),
        bench_sfta(patches, n_ref, threads, args.repeats),
    ]
    torch.set_num_threads(default_threads)
    for row in summary:  # one line each for benchmarks/run_all.py
        print("SUMMARY " + json.dumps(row))


if __name__ == "__main__":
    main()
