"""Photometric augmentation of training patches: patches per second, four recipes, one run.

    PYTHONPATH=src .venv/bin/python benchmarks/augment.py [--patches 512] [--size 64]
        [--repeats 3] [--threads 1]

The data module applies the augmentation to each training patch in ``__getitem__``, so its
cost is paid once per patch per epoch on the loader's thread. This times
``photometric_augmentation`` one patch per call (as the data module calls it) on uint8
patches cut from scikit-image's photos, for:

* **default**: the present recipe (``conf/data/terrain_image.yaml``: zoom, colour jitter,
  illuminant colour, tinted half-plane or stripe shadows up to 90 % dark), and
* **reference**: the recipe before 2026-12-20 (no illuminant, grey half-plane shadows of
  30-70 %), with everything else equal, and
* **shade**: the default with 30 % of the half-plane shadows covering the whole patch and
  every shadow fading 20-70 % of the fine shading detail under it
  (``shadow_whole_p=0.3 shadow_flatten=[0.2, 0.7]``: a Gaussian blur in log intensity), and
* **exposure**: the default with a gain common to R, G and B uniform in -1 to +1 stops
  (``exposure_stops=[-1, 1]``, :class:`~trav_nets.data_modules.augment.RandomExposure`),

and prints patches per second for each and their ratios to the default. Each figure is the best of
``--repeats`` passes over the patches (after a warm-up pass); wall clock on a shared
machine: upper bounds of the cost.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from skimage import data as skdata

from trav_nets.data_modules.augment import photometric_augmentation

RECIPES = {
    "default": {},
    "reference": {
        "illuminant": 0.0,
        "shadow_strength": (0.3, 0.7),
        "shadow_tint": 0.0,
        "shadow_stripe_p": 0.0,
    },
    "shade": {"shadow_whole_p": 0.3, "shadow_flatten": (0.2, 0.7)},
    "exposure": {"exposure_stops": (-1.0, 1.0)},
}


def photo_patches(n: int, size: int, seed: int = 0) -> list[torch.Tensor]:
    """``n`` uint8 RGB (3, size, size) patches cut at random from scikit-image's photos."""
    rng = np.random.default_rng(seed)
    photos = [skdata.astronaut(), skdata.coffee(), skdata.chelsea(), skdata.rocket()]
    out = []
    for i in range(n):
        img = photos[i % len(photos)]
        y = int(rng.integers(0, img.shape[0] - size))
        x = int(rng.integers(0, img.shape[1] - size))
        out.append(
            torch.from_numpy(np.ascontiguousarray(img[y : y + size, x : x + size])).permute(2, 0, 1)
        )
    return out


def patches_per_s(transform, patches: list[torch.Tensor], repeats: int) -> float:
    for p in patches[:32]:
        transform(p)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for p in patches:
            transform(p)
        best = min(best, time.perf_counter() - t0)
    return len(patches) / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--patches", type=int, default=512)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    patches = photo_patches(args.patches, args.size)
    rates = {
        name: patches_per_s(photometric_augmentation(**kw), patches, args.repeats)
        for name, kw in RECIPES.items()
    }
    print(
        f"{args.patches} uint8 patches of {args.size} px, {args.threads} thread(s), best of {args.repeats}"
    )
    for name, rate in rates.items():
        print(f"  {name:<10} {rate:8.0f} patches/s  ({1e3 / rate:.3f} ms per patch)")
    print(f"  default / reference time: {rates['reference'] / rates['default']:.2f}x")
    print(f"  shade / default time: {rates['default'] / rates['shade']:.2f}x")
    print(f"  exposure / default time: {rates['default'] / rates['exposure']:.2f}x")
    for name, ref in (("default", "reference"), ("shade", "default"), ("exposure", "default")):
        print("SUMMARY " + json.dumps({  # one line each for benchmarks/run_all.py
            "figure": f"{name} recipe", "value": rates[name], "unit": "patches/s",
            "reference": f"{ref} recipe", "ratio": rates[name] / rates[ref],
        }))  # fmt: skip


if __name__ == "__main__":
    main()
