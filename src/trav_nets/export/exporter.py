"""Write predictors as TorchScript (``.ts``) and ``torch.export`` (``.pt2``) with checks.

The exporter works on any predictor of :data:`trav_nets.export.PREDICTORS`: it asks the
predictor for its example inputs and for the inputs of each scripted method to compare
(``example_inputs()``, ``parity_inputs(examples)``), and for the names of its input and
output (ONNX). Optional attributes widen this for a predictor that needs it: ``input_dtype``
(the dtype examples are cast to; float32 otherwise), ``dynamic_shapes()`` (the
``torch.export`` dimensions of the input; a dynamic batch otherwise), ``output_names`` and
``onnx_dynamic_axes()`` (a predictor returning a tuple of tensors). Outputs may be tuples
of tensors; parity is the largest difference over all of them. Both artifacts carry ``meta.json`` (``torch.jit.load(path, _extra_files={"meta.json": ""})``
and ``torch.export.load(path, extra_files={"meta.json": ""})``). After writing, each file
is loaded back and compared with the eager predictor on example inputs; the largest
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
from trav_nets.export.heightmap import HeightmapPatchPredictor
from trav_nets.export.program import CheckedProgram
from trav_nets.export.proprio import ProprioWindowPredictor
from trav_nets.export.terrain_image import TerrainImagePredictor

log = logging.getLogger(__name__)

#: meta.json ``kind`` -> predictor class: one entry per model family
PREDICTORS: dict[str, type[nn.Module]] = {
    HeightmapPatchPredictor.kind: HeightmapPatchPredictor,
    ProprioWindowPredictor.kind: ProprioWindowPredictor,
    TerrainImagePredictor.kind: TerrainImagePredictor,
}

#: version of the meta.json layout (the fields common to every kind)
META_FORMAT_VERSION = 1


class ExportParityError(RuntimeError):
    """An exported predictor does not reproduce the eager one."""


class PredictorFormatError(ValueError):
    """A file is not a predictor this version of trav_nets can read."""


def predictor_meta(predictor: nn.Module, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The meta.json object of ``predictor``: common fields, its contract, then ``extra``."""
    meta: dict[str, Any] = {
        "version": META_FORMAT_VERSION,
        "trav_nets_version": __version__,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    meta.update(predictor.contract())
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


def _check_meta(path: str, meta: dict[str, Any]) -> None:
    """Refuse predictors of an unknown kind or a newer meta format, naming who wrote them."""
    wrote = meta.get("trav_nets_version", "an unknown version")
    version = meta.get("version")
    missing = [k for k in ("version", "kind") if k not in meta]
    if missing:
        raise PredictorFormatError(
            f"{path}: meta.json lacks {missing}: not a predictor written by trav_nets' exporter"
        )
    if not isinstance(version, int) or version > META_FORMAT_VERSION:
        raise PredictorFormatError(
            f"{path}: meta.json version {version!r} (written by trav_nets {wrote}) is newer "
            f"than this trav_nets {__version__} reads ({META_FORMAT_VERSION}); upgrade trav_nets"
        )
    if meta.get("kind") not in PREDICTORS:
        raise PredictorFormatError(
            f"{path}: predictor kind {meta.get('kind')!r} (written by trav_nets {wrote}) is not "
            f"one of {sorted(PREDICTORS)}"
        )


def load_predictor(path: str | Path) -> tuple[nn.Module, dict[str, Any]]:
    """Load a ``.ts`` or ``.pt2`` predictor and its meta.json (no trav_nets code needed).

    A ``.pt2`` comes as a :class:`trav_nets.export.program.CheckedProgram`: its input's
    type, dtype and shape are checked against meta.json ``input`` in words (a numpy array
    says what is expected) before the program runs.

    Raises:
        FileNotFoundError: no such file.
        PredictorFormatError: not a predictor, or one of an unknown kind or newer format.
    """
    path = str(path)
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: no such predictor file")
    extra = {"meta.json": ""}
    try:
        if path.endswith(".pt2"):
            module = torch.export.load(path, extra_files=extra).module()
        else:
            with quiet_jit():
                module = torch.jit.load(path, _extra_files=extra, map_location="cpu")
        meta = json.loads(extra["meta.json"])
    except (RuntimeError, ValueError) as e:  # torch's zip reader and json both say little
        raise PredictorFormatError(
            f"{path}: not a trav_nets predictor (.ts or .pt2 with meta.json): "
            f"{str(e).splitlines()[0][:200]}"
        ) from e
    _check_meta(path, meta)
    if path.endswith(".pt2"):
        module = CheckedProgram(module, meta, path)
    return module, meta


def _max_abs(a: Any, b: Any) -> float:
    """Largest absolute difference of two outputs: tensors or tuples/lists of tensors."""
    if isinstance(a, (tuple, list)):
        if not isinstance(b, (tuple, list)) or len(a) != len(b):
            return float("inf")
        return max((_max_abs(x, y) for x, y in zip(a, b)), default=0.0)
    if a.shape != b.shape:
        return float("inf")
    return float((a.double() - b.double()).abs().max()) if a.numel() else 0.0


def _dynamic_shapes(predictor: nn.Module) -> dict[int, Any]:
    """torch.export dimensions of the input: the predictor's own, or a dynamic batch."""
    if hasattr(predictor, "dynamic_shapes"):
        return predictor.dynamic_shapes()
    return {0: torch.export.Dim("batch", min=1, max=1 << 20)}


def _holds_torchscript(predictor: nn.Module) -> bool:
    return any(isinstance(m, torch.jit.ScriptModule) for m in predictor.modules())


def _write_ts(
    predictor: nn.Module, path: Path, checks: dict[str, torch.Tensor], refs: dict[str, Any]
) -> float:
    """Script and save ``predictor``; largest difference of every checked method."""
    with quiet_jit():
        torch.jit.save(
            script_quietly(predictor), str(path), _extra_files={"meta.json": predictor.meta_json}
        )
        loaded = torch.jit.load(str(path))
    with torch.no_grad():
        return max(_max_abs(getattr(loaded, m)(x), refs[m]) for m, x in checks.items())


def _write_pt2(predictor: nn.Module, path: Path, x: torch.Tensor, ref: Any) -> float:
    """torch.export ``forward`` with dynamic dimensions (at least the batch); its largest
    difference."""
    with torch.no_grad():
        ep = torch.export.export(predictor, (x,), dynamic_shapes=(_dynamic_shapes(predictor),))
    torch.export.save(ep, str(path), extra_files={"meta.json": predictor.meta_json})
    loaded = torch.export.load(str(path)).module()
    with torch.no_grad():
        return _max_abs(loaded(x), ref)


def _write_onnx(predictor: nn.Module, path: Path, x: torch.Tensor) -> None:
    outputs = list(getattr(predictor, "output_names", [predictor.output_name]))
    if hasattr(predictor, "onnx_dynamic_axes"):
        axes = predictor.onnx_dynamic_axes()
    else:
        axes = {predictor.input_name: {0: "N"}}
    torch.onnx.export(
        predictor,
        (x,),
        str(path),
        input_names=[predictor.input_name],
        output_names=outputs,
        dynamic_axes=axes,
    )


#: the formats a predictor is exported in
FORMATS = ("ts", "pt2", "onnx")


def check_formats(formats: object, key: str = "formats") -> tuple[str, ...]:
    """``formats`` as a tuple if it is a non-empty list of known formats, else a ValueError
    naming ``key`` (an unknown name once gave an empty folder with exit status 0)."""
    items = [formats] if isinstance(formats, str) else list(formats or [])
    unknown = [f for f in items if f not in FORMATS]
    if not items or unknown:
        raise ValueError(
            f"{key}={items}: expected one or more of {list(FORMATS)}"
            + (f"; unknown: {unknown}" if unknown else "")
        )
    return tuple(items)


def _write_formats(
    predictor: nn.Module, out_dir: Path, name: str, x: torch.Tensor, formats: tuple[str, ...]
) -> dict[str, Any]:
    """Each format under a temporary name, with its parity figure (see export_predictor)."""
    checks = predictor.parity_inputs(x)
    with torch.no_grad():
        refs = {m: getattr(predictor, m)(inp) for m, inp in checks.items()}
    report: dict[str, Any] = {"paths": {}, "max_abs_diff": {}, "skipped": {}}
    if "ts" in formats:
        path = out_dir / f".tmp-{name}.ts"
        report["max_abs_diff"]["ts"] = _write_ts(predictor, path, checks, refs)
        report["paths"]["ts"] = str(path)
    if "pt2" in formats:
        path = out_dir / f".tmp-{name}.pt2"
        try:
            report["max_abs_diff"]["pt2"] = _write_pt2(predictor, path, x, refs["forward"])
            report["paths"]["pt2"] = str(path)
        except Exception as e:  # a learner that only exists as TorchScript cannot be exported
            if not _holds_torchscript(predictor):
                raise
            report["skipped"]["pt2"] = f"holds a TorchScript-only learner ({type(e).__name__})"
            log.warning("%s.pt2 not written: %s", name, report["skipped"]["pt2"])
    if "onnx" in formats:
        path = out_dir / f"{name}.onnx"
        try:
            _write_onnx(predictor, path, x)
            report["paths"]["onnx"] = str(path)
            report["unchecked"] = ["onnx"]  # no onnxruntime here to load it back
        except ImportError as e:  # onnx / onnxscript are optional dependencies
            report["skipped"]["onnx"] = f"{type(e).__name__}: {e}"[:200]
    return report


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
        predictor: an eager predictor of :data:`PREDICTORS` (its ``meta_json`` is stored).
        out_dir: folder for ``<name>.ts`` / ``<name>.pt2``.
        examples: a batch of inputs for the parity check (N >= 2), cast to the
            predictor's ``input_dtype`` (float32 unless it says otherwise); default: the
            predictor's ``example_inputs()``.
        formats: any of "ts", "pt2", "onnx".
        tolerance: largest allowed absolute difference of outputs.

    Returns:
        {"paths": {fmt: str}, "max_abs_diff": {fmt: float}, "skipped": {fmt: reason}}.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    predictor = predictor.eval().cpu()
    dtype = getattr(predictor, "input_dtype", torch.float32)
    x = predictor.example_inputs() if examples is None else examples.detach().to(dtype).cpu()
    # Each file is written under a temporary name, loaded back and checked; only predictors
    # within tolerance are renamed into place, so a failed export never leaves a wrong file.
    report = _write_formats(predictor, out_dir, name, x, check_formats(formats))
    for fmt, d in report["max_abs_diff"].items():
        log.info("export %s: max abs difference to eager %.3g", fmt, d)
        if not d <= tolerance:
            for tmp in report["max_abs_diff"]:
                Path(report["paths"][tmp]).unlink(missing_ok=True)
            raise ExportParityError(
                f"{out_dir / (name + '.' + fmt)}: exported predictor differs from the eager "
                f"model by {d:.3g} (tolerance {tolerance:g}); nothing was written"
            )
    for fmt in report["max_abs_diff"]:
        final = out_dir / f"{name}.{fmt}"
        os.replace(report["paths"][fmt], final)
        report["paths"][fmt] = str(final)
    return report


def read_meta(path: str | Path) -> dict[str, Any]:
    """The meta.json of a ``.ts`` or ``.pt2`` predictor."""
    return load_predictor(path)[1]
