"""How an exported terrain predictor's class calls change when the ground is lit brighter or darker.

    PYTHONPATH=src .venv/bin/python benchmarks/exposure_sweep.py PREDICTOR RECORDINGS
        [--recording NAME] [--class NAME] [--lighting uniform|nonuniform]
        [--gains 1 1.5 2 2.5 3] [--max-recordings N]

``PREDICTOR`` is a ``predictor.ts`` or ``.pt2`` (``kind: terrain_image``, such as a
``train.py`` run's), ``RECORDINGS`` a folder of recordings (``data/patches_park_s5``) or one
recording. The patches are cut as evaluate.py cuts them: the default ``data=patches``
settings with the predictor's own ``margin_px`` (meta.json), read at the centre pixel or as
the mean over the patch as its ``class_pool`` says
(:func:`trav_nets.eval.terrain_image.patch_predictions`). The patches can be narrowed to one
recording, one terrain class (the truth) and one lighting.

For each gain g it multiplies every patch's RGB by g, rounding and saturating at 255 like
a camera (:func:`trav_nets.data_modules.augment.illuminate` with equal gains: the same
ground under g times the light), and prints how many patches the predictor calls each class
and the fraction called their true class. Gravel in a building's shade that a predictor
calls road at g = 1 and gravel at g = 2.5 tells that the call is made on brightness.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from trav_nets.data_modules.augment import illuminate
from trav_nets.data_modules.patches import PatchSettings, build_patch_dataset
from trav_nets.eval.terrain_image import patch_predictions
from trav_nets.export import load_predictor
from trav_nets.recordings import list_recordings


def brighten(patches: torch.Tensor, gain: float) -> torch.Tensor:
    """(N, 3, H, W) uint8 patches under ``gain`` times the light (saturating at 255)."""
    if gain <= 0:
        raise ValueError(f"--gains: each gain must be > 0, got {gain}")
    if gain == 1.0:
        return patches
    return torch.stack([illuminate(p, (gain, gain, gain)) for p in patches])


def select(data: dict, recording: str | None, terrain: str | None, lighting: str | None):
    """(N,) bool of the patches of ``data`` (:func:`build_patch_dataset`) that match, or a
    ValueError naming the filter and the values that exist."""
    keep = torch.ones(data["patches"].shape[0], dtype=torch.bool)
    for what, value, names, column in (
        ("--recording", recording, [Path(r).name for r in data["recordings"]], "recording"),
        ("--class", terrain, list(data["class_names"]), "terrain_class"),
        ("--lighting", lighting, list(data["lighting_names"]), "lighting"),
    ):
        if value is None:
            continue
        if value not in names:
            raise ValueError(f"{what} {value!r}: not in these recordings; they have {names}")
        keep &= torch.as_tensor(data[column]) == names.index(value)
    return keep


def sweep(predict, meta: dict, data: dict, keep: torch.Tensor, gains: list[float]) -> list[dict]:
    """One row per gain: ``gain``, ``n``, ``calls`` {predicted class: count}, ``acc``."""
    classes = list(meta["classes"])
    names = list(data["class_names"])
    truth = torch.as_tensor(data["terrain_class"])[keep]
    # the data set's class ids -> the predictor's (-1: a class the predictor does not know)
    to_pred = torch.tensor([classes.index(n) if n in classes else -1 for n in names])
    truth_pred = torch.where(truth >= 0, to_pred[truth.clamp(min=0)], torch.tensor(-1))
    pool = "centre" if meta.get("class_pool") == "centre" else "mean"
    margin = int(meta.get("margin_px") or 0)
    patches = data["patches"][keep]
    rows = []
    for g in gains:
        probs, _ = patch_predictions(
            predict, brighten(patches, g), class_pool=pool, margin_px=margin
        )
        call = probs.argmax(dim=1)
        counts = torch.bincount(call, minlength=len(classes))
        rows.append(
            {
                "gain": g,
                "n": int(call.numel()),
                "calls": {c: int(k) for c, k in zip(classes, counts)},
                "acc": float((call == truth_pred).float().mean()) if call.numel() else float("nan"),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("predictor", type=Path)
    ap.add_argument("recordings", type=Path)
    ap.add_argument("--recording", default=None)
    ap.add_argument("--class", dest="terrain", default=None)
    ap.add_argument("--lighting", default=None)
    ap.add_argument("--gains", type=float, nargs="+", default=[1.0, 1.5, 2.0, 2.5, 3.0])
    ap.add_argument("--max-recordings", type=int, default=None)
    args = ap.parse_args()
    torch.set_num_threads(2)
    predict, meta = load_predictor(args.predictor)
    if meta.get("kind") != "terrain_image":
        raise SystemExit(f"{args.predictor}: kind {meta.get('kind')!r}, expected 'terrain_image'")
    paths = list_recordings(args.recordings)[: args.max_recordings]
    settings = PatchSettings(margin_px=int(meta.get("margin_px") or 0))
    data = build_patch_dataset(paths, settings, None)
    keep = select(data, args.recording, args.terrain, args.lighting)
    what = ", ".join(
        f"{k} {v}"
        for k, v in (
            ("recording", args.recording),
            ("class", args.terrain),
            ("lighting", args.lighting),
        )
        if v is not None
    )
    print(
        f"{args.predictor} on {args.recordings} ({what or 'all patches'}): {int(keep.sum())} patches"
    )
    classes = list(meta["classes"])
    print("| gain | " + " | ".join(classes) + " | called their class |")
    print("|---|" + "---|" * (len(classes) + 1))
    for row in sweep(predict, meta, data, keep, args.gains):
        calls = " | ".join(str(row["calls"][c]) for c in classes)
        print(f"| {row['gain']:g} | {calls} | {row['acc']:.3f} |")


if __name__ == "__main__":
    main()
