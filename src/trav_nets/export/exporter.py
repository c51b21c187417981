"""Write predictors as TorchScript (``.ts``) and ``torch.export`` (``.pt2``) with checks.

Both artifacts carry ``meta.json`` (``torch.jit.load(path, _extra_files={"meta.json": ""})``
and ``torch.export.load(path, extra_files={"meta.json": ""})``). After writing, each file
is loaded back and compared with the eager predictor on example patches; the largest
absolute difference is reported and an export whose difference exceeds ``tolerance``
(1e-4 by default) fails. The optional ONNX file (when onnxscript is installed) carries no
metadata and is reported as ``unchecked``: no ONNX runtime is a dependency.

Why two formats: TorchScript is what libtorch (C++) and ROS nodes load today and it keeps
the ``dense`` method for whole maps; ``torch.export`` is PyTorch's supported path forward
(AOTInductor, ExecuTorch) now that ``torch.jit.script`` is deprecated upstream.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import logging
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from torch import nn

from trav_nets import __version__

log = logging.getLogger(__name__)

PREDICTOR_KIND = "heightmap_patch_traversability"
META_FORMAT_VERSION = 1


class ExportParityError(RuntimeError):
    """An exported predictor does not reproduce the eager one."""


def predictor_meta(
    patch_size: int, resolution_m: float, stride: int, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The meta.json object of a heightmap patch predictor (fields in docs/predictors.md)."""
    meta = {
        "kind": PREDICTOR_KIND,
        "version": META_FORMAT_VERSION,
        "trav_nets_version": __version__,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "resolution_m": float(resolution_m),
        "patch_size": int(patch_size),
        "dense_stride": int(stride),
        "input": {
            "name": "heights",
            "shape": ["N", 1, int(patch_size), int(patch_size)],
            "dtype": "float32",
            "units": "m",
            "layout": "absolute heights (centred inside), robot at the patch centre, heading "
            "along increasing column index, robot's left toward row 0",
        },
        "output": {
            "shape": ["N"],
            "dtype": "float32",
            "meaning": "probability that the robot gets across the patch driving along its heading "
            "(advancement over the label window at least the label threshold)",
        },
    }
    meta.update(extra or {})
    return meta


@contextlib.contextmanager
def quiet_jit() -> Iterator[None]:
    """Silence torch>=2.10's "`torch.jit.*` is deprecated" FutureWarnings, and only those.

    TorchScript still works and is what libtorch loads; the warning announces a future
    removal, not a problem with this artifact (docs/predictors.md).
    """
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message=r".*torch\.jit\.\w+` is deprecated", category=FutureWarning
        )
        yield


def script_quietly(module: nn.Module) -> torch.jit.ScriptModule:
    """``torch.jit.script`` without its deprecation FutureWarning."""
    with quiet_jit():
        return torch.jit.script(module)


def load_predictor(path: str | Path) -> tuple[nn.Module, dict[str, Any]]:
    """Load a ``.ts`` or ``.pt2`` predictor and its meta.json (no trav_nets code needed)."""
    path = str(path)
    extra = {"meta.json": ""}
    if path.endswith(".pt2"):
        module = torch.export.load(path, extra_files=extra).module()
    else:
        with quiet_jit():
            module = torch.jit.load(path, _extra_files=extra, map_location="cpu")
    return module, json.loads(extra["meta.json"])


def _max_abs(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a.double() - b.double()).abs().max()) if a.numel() else 0.0


def example_patches(patch_size: int, n: int = 16, seed: int = 0) -> torch.Tensor:
    """(n, 1, S, S) smooth random terrain patches with steps, metres (for parity checks)."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, 1, patch_size, patch_size, generator=g).cumsum(-1).cumsum(-2)
    x = x / x.flatten(1).abs().amax(1)[:, None, None, None] * 0.2
    step = (torch.arange(patch_size) > patch_size // 2).float() * 0.15
    x[n // 2 :] += step
    return (x + 1.5).float()


def export_predictor(
    predictor: nn.Module,
    out_dir: str | Path,
    name: str = "predictor",
    examples: torch.Tensor | None = None,
    formats: tuple[str, ...] = ("ts", "pt2"),
    tolerance: float = 1e-4,
) -> dict[str, Any]:
    """Script/export ``predictor`` into ``out_dir`` and check parity with it.

    Args:
        predictor: an eager :class:`~trav_nets.export.predictor.HeightmapPatchPredictor`.
        out_dir: folder for ``<name>.ts`` / ``<name>.pt2``.
        examples: (N, 1, S, S) float32 input patches for the parity check (N >= 2);
            default :func:`example_patches`.
        formats: any of "ts", "pt2", "onnx".
        tolerance: largest allowed absolute difference of probabilities.

    Returns:
        {"paths": {fmt: str}, "max_abs_diff": {fmt: float}, "skipped": {fmt: reason}}.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    predictor = predictor.eval().cpu()
    meta_json = predictor.meta_json
    s = predictor.patch_size
    x = example_patches(s) if examples is None else examples.detach().float().cpu()
    with torch.no_grad():
        ref = predictor(x)
        big = x[:1].repeat(1, 1, 2, 2) if x.shape[0] else example_patches(s, 1).repeat(1, 1, 2, 2)
        ref_dense = predictor.dense(big)
    report: dict[str, Any] = {"paths": {}, "max_abs_diff": {}, "skipped": {}}
    # Each file is written under a temporary name, loaded back and checked; only predictors
    # within tolerance are renamed into place, so a failed export never leaves a wrong file.
    if "ts" in formats:
        path = out_dir / f".tmp-{name}.ts"
        scripted = script_quietly(predictor)
        with quiet_jit():
            torch.jit.save(scripted, str(path), _extra_files={"meta.json": meta_json})
            loaded = torch.jit.load(str(path))
        with torch.no_grad():
            d = max(_max_abs(loaded(x), ref), _max_abs(loaded.dense(big), ref_dense))
        report["paths"]["ts"], report["max_abs_diff"]["ts"] = str(path), d
    if "pt2" in formats:
        path = out_dir / f".tmp-{name}.pt2"
        try:
            batch = torch.export.Dim("batch", min=1, max=1 << 20)
            with torch.no_grad():
                ep = torch.export.export(predictor, (x,), dynamic_shapes=({0: batch},))
            torch.export.save(ep, str(path), extra_files={"meta.json": meta_json})
            loaded = torch.export.load(str(path)).module()
            with torch.no_grad():
                d = _max_abs(loaded(x), ref)
            report["paths"]["pt2"], report["max_abs_diff"]["pt2"] = str(path), d
        except Exception as e:  # a learner that only exists as TorchScript cannot be exported
            if isinstance(predictor.scorer, torch.jit.ScriptModule) or any(
                isinstance(m, torch.jit.ScriptModule) for m in predictor.modules()
            ):
                report["skipped"]["pt2"] = f"holds a TorchScript-only learner ({type(e).__name__})"
                log.warning("predictor.pt2 not written: %s", report["skipped"]["pt2"])
            else:
                raise
    if "onnx" in formats:
        path = out_dir / f"{name}.onnx"
        try:
            torch.onnx.export(
                predictor,
                (x,),
                str(path),
                input_names=["heights"],
                output_names=["probability"],
                dynamic_axes={"heights": {0: "N"}},
            )
            report["paths"]["onnx"] = str(path)
            report["unchecked"] = ["onnx"]  # no onnxruntime here to load it back
        except ImportError as e:  # onnx / onnxscript are optional dependencies
            report["skipped"]["onnx"] = f"{type(e).__name__}: {e}"[:200]
    for fmt, d in report["max_abs_diff"].items():
        log.info("export %s: max abs difference to eager %.3g", fmt, d)
        if not d <= tolerance:
            for tmp in report["max_abs_diff"]:
                Path(report["paths"][tmp]).unlink(missing_ok=True)
            raise ExportParityError(
                f"{out_dir / (name + '.' + fmt)}: exported predictor differs from the eager model by {d:.3g} "
                f"(tolerance {tolerance:g}); nothing was written"
            )
    for fmt in report["max_abs_diff"]:
        final = out_dir / f"{name}.{fmt}"
        os.replace(report["paths"][fmt], final)
        report["paths"][fmt] = str(final)
    return report


def read_meta(path: str | Path) -> dict[str, Any]:
    """The meta.json of a ``.ts`` or ``.pt2`` predictor."""
    return load_predictor(path)[1]
