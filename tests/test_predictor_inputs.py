"""Predictors refuse what they cannot judge (issue 31, principle 5): every kind declares the
plausible range of its input in meta.json ``input_range`` and refuses what lies outside, in
the eager module, the ``.ts`` and the ``.pt2``; a ``.pt2`` loaded by ``load_predictor`` says
what it expects of a numpy array. The ranges are checked against a table written out by
hand here, and the refusals against the first out-of-range element found with numpy."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch

from _proprio_factory import write_terrain_recordings
from helpers import DATA
from trav_nets.data_modules import ProprioDataModule
from trav_nets.export import (
    TerrainImagePredictor,
    example_frames,
    example_patches,
    export_predictor,
    load_predictor,
    predictor_meta,
    read_meta,
)
from trav_nets.export.proprio import ProprioWindowPredictor, example_windows
from trav_nets.nets import PatchCNN, PatchCNNExperts
from trav_nets.tasks import (
    HeightmapTraversabilityTask,
    ProprioBaselineTask,
    ProprioClassificationTask,
)

S = 24
CHANNELS = ["imu.ax", "imu.ay", "imu.az", "imu.wx", "imu.wy", "imu.wz",
            "motors.cur_l", "motors.cur_r", "motors.vel_l", "motors.vel_r"]  # fmt: skip
UNITS = ["m/s^2"] * 3 + ["rad/s"] * 3 + ["A"] * 2 + ["m/s"] * 2
T = 170
LAYOUT = {"classes": ["asphalt", "grass", "gravel"], "channels": CHANNELS, "units": UNITS,
          "rate_hz": 100.0, "window_samples": T}  # fmt: skip
#: the bounds chosen (docs/predictors.md), written out by hand: unit -> largest |value|
BOUND = {"m/s^2": 4000.0, "rad/s": 1000.0, "A": 1000.0, "m/s": 100.0}
SCALES = [1e3, 1e6, 1e10, 1e18, 1e19]


def _windows(n: int = 6, seed: int = 3) -> torch.Tensor:
    return example_windows(CHANNELS, UNITS, T, n, seed)


def _proprio_task(kind: str) -> ProprioClassificationTask | ProprioBaselineTask:
    x = _windows(60, seed=1)
    y = torch.arange(60) % 3
    x[:, 2] += torch.sin(torch.arange(T) * (0.3 + y[:, None]))  # classes a boosted learner sees
    if kind == "adaboost":
        task = ProprioBaselineTask(baseline_kwargs={"n_rounds": 10}, **LAYOUT)
        task.fit_baseline([(x, y)])
        return task
    torch.manual_seed(0)
    task = ProprioClassificationTask(**LAYOUT)
    task.net.fit_normalisation(x)
    return task.eval()


def _export(predictor: torch.nn.Module, out, examples: torch.Tensor | None = None) -> dict:
    """The eager predictor, its .ts and .pt2 through load_predictor, and the raw program."""
    report = export_predictor(predictor, out, examples=examples)
    modules = {"eager": predictor}
    modules.update({fmt: load_predictor(report["paths"][fmt])[0] for fmt in ("ts", "pt2")})
    modules["program"] = torch.export.load(report["paths"]["pt2"]).module()
    return {"report": report, "modules": modules}


def _with_meta(build):
    """A predictor carrying its own meta.json, as train.py exports it."""
    return build(json.dumps(predictor_meta(build("{}"))))


@pytest.fixture(scope="module", params=["cnn", "adaboost"])
def proprio(request, tmp_path_factory):
    task = _proprio_task(request.param)
    predictor = _with_meta(task.build_predictor)
    out = tmp_path_factory.mktemp(f"proprio_{request.param}")
    return {"task": task, **_export(predictor, out, _windows(4, seed=2))}


@pytest.fixture(scope="module")
def heightmap(tmp_path_factory):
    torch.manual_seed(0)
    task = HeightmapTraversabilityTask(patch_size=S, resolution_m=0.04).eval()
    predictor = _with_meta(task.build_predictor)
    return {"task": task, **_export(predictor, tmp_path_factory.mktemp("heightmap"))}


def _image_predictor(net: torch.nn.Module) -> TerrainImagePredictor:
    args = dict(net=net.eval(), classes=["a", "b", "c"], cost_mean=1.0, cost_std=2.0,
                cost_unit="m/s^2", speed_normalisation=None, patch_size_px=64,
                patch_size_m=0.3)  # fmt: skip
    return TerrainImagePredictor(
        **args, meta_json=json.dumps(predictor_meta(TerrainImagePredictor(**args)))
    )


@pytest.fixture(scope="module", params=["patch_cnn", "experts"])
def image(request, tmp_path_factory):
    torch.manual_seed(0)
    if request.param == "experts":
        net = PatchCNNExperts(3, experts=[{}, {"local_norm_px": 16.0}], width=8)
    else:
        net = PatchCNN(3, width=8)
    out = tmp_path_factory.mktemp(request.param)
    return _export(_image_predictor(net), out)


# ------------------------------------------------------------------ meta.json input_range
def _entry(low, high, unit):
    return {"min": low, "max": high, "unit": unit}


def _ranges(meta: dict) -> dict:
    """meta.json ``input_range`` without its ``why`` (which must say something)."""
    got = {}
    for name, entry in meta["input_range"].items():
        assert len(entry["why"]) > 20, name
        got[name] = {k: entry[k] for k in ("min", "max", "unit")}
    return got


def _declared(exported: dict) -> dict:
    """The ranges of the .ts and .pt2 meta.json, which must agree."""
    ts, pt2 = (_ranges(read_meta(exported["report"]["paths"][f])) for f in ("ts", "pt2"))
    assert ts == pt2
    return ts


def test_the_proprio_predictor_declares_a_physical_range_per_channel(proprio):
    expected = {c: _entry(-BOUND[u], BOUND[u], u) for c, u in zip(CHANNELS, UNITS)}
    assert _declared(proprio) == expected


def test_the_heightmap_predictor_declares_the_range_of_heights_on_earth(heightmap):
    assert _declared(heightmap) == {"heights": _entry(-20000.0, 20000.0, "m")}


def test_the_image_predictors_declare_the_uint8_range(image):
    assert _declared(image) == {"frames": _entry(0.0, 255.0, "RGB level")}


def test_the_proprio_ranges_hold_every_training_and_test_window(tmp_path):
    """A predictor for the layout of a data module accepts every window of every split."""
    write_terrain_recordings(tmp_path, {"asphalt": 3, "gravel": 3, "grass": 3}, duration_s=6.0)
    dm = ProprioDataModule(str(tmp_path), generate=False, window_s=1.0)
    dm.setup()
    layout = dm.layout()
    assert layout["units"] == UNITS  # imu and motors: the channels the ranges are for
    predictor = ProprioClassificationTask(**layout).build_predictor()
    bounds = torch.tensor([BOUND[u] for u in UNITS])[None, :, None]
    for split, data in dm.datasets.items():
        assert (data.windows.abs() <= bounds).all(), split  # by hand
        with torch.no_grad():
            assert predictor(data.windows).shape == (len(data.windows), 3), split


def test_a_unit_without_a_bound_and_ranges_given_by_hand(proprio):
    """A unit without a physical bound gets +-1e6; ranges passed to the predictor are
    used as given, and ones that are not ranges are refused naming the entry."""
    scorer = proprio["modules"]["eager"].scorer
    args = (scorer, LAYOUT["classes"], CHANNELS, UNITS[:-1] + ["N"], 100.0, T)
    contract = ProprioWindowPredictor(*args).contract()["input_range"]
    assert _entry(-1e6, 1e6, "N").items() <= contract["motors.vel_r"].items()
    given = [dict(min=-20.0, max=20.0, unit=u, why="by hand") for u in UNITS]
    predictor = ProprioWindowPredictor(*args, input_range=given)
    with pytest.raises(
        ValueError,
        match=re.escape("channel imu.ax [m/s^2] outside its plausible range [-20, 20] m/s^2"),
    ):
        predictor(_windows() * 30)
    bad = [*given[:3], dict(given[3], min=1.0, max=-1.0), *given[4:]]
    with pytest.raises(ValueError, match=r"input_range\[3\]: expected a finite range min < max"):
        ProprioWindowPredictor(*args, input_range=bad)
    with pytest.raises(ValueError, match="10 channels but 9 input_range entries"):
        ProprioWindowPredictor(*args, input_range=given[:9])


# ------------------------------------------------------------------ proprio: scaled windows
def _first_outside(x: np.ndarray) -> tuple[int, int, int]:
    """(channel, window, sample) of the first value beyond its unit's bound, channel first."""
    bounds = np.array([BOUND[u] for u in UNITS])[None, :, None]
    bad = ~(np.abs(x) <= bounds)
    c = int(np.flatnonzero(bad.any(axis=(0, 2)))[0])
    n, t = (int(v) for v in np.argwhere(bad[:, c])[0])
    return c, n, t


def _range_message(c: int) -> str:
    b, u = f"{BOUND[UNITS[c]]:g}", UNITS[c]
    return re.escape(
        f"windows: channel {CHANNELS[c]} [{u}] outside its plausible range [-{b}, {b}] {u}"
    )


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("fmt", ["eager", "ts"])
def test_scaled_windows_are_refused_naming_channel_range_and_value(proprio, fmt, scale):
    x = _windows() * scale
    c, n, t = _first_outside(x.numpy())
    with pytest.raises((ValueError, torch.jit.Error), match=_range_message(c)) as caught:
        proprio["modules"][fmt](x)
    found = re.search(r"found (\S+) at window (\d+), sample (\d+)", str(caught.value))
    assert (int(found[2]), int(found[3])) == (n, t)
    assert float(found[1].rstrip(".")) == pytest.approx(float(x[n, c, t]), rel=1e-6)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("fmt", ["pt2", "program"])
def test_scaled_windows_are_refused_by_the_pt2_program_naming_channel_and_range(
    proprio, fmt, scale
):
    """torch.export keeps the check as one assertion per channel, whose message is fixed
    when exporting: no value found."""
    x = _windows() * scale
    c, _, _ = _first_outside(x.numpy())
    with pytest.raises(RuntimeError, match=_range_message(c) + r".*\(meta.json input_range\)"):
        proprio["modules"][fmt](x)


@pytest.mark.parametrize("fmt", ["eager", "ts", "pt2", "program"])
def test_unscaled_windows_and_the_range_edges_give_the_eager_models_output(proprio, fmt):
    x = _windows()
    x[0, 2, 5], x[1, 6, 0], x[2, 9, -1] = 4000.0, -1000.0, 100.0  # on the bounds: inside
    with torch.no_grad():
        ref = proprio["task"].predict_proba(x)
        got = proprio["modules"][fmt](x)
    assert torch.isfinite(ref).all()
    assert (got - ref).abs().max() <= 1e-4


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("fmt", ["eager", "ts", "pt2", "program"])
def test_nan_and_infinite_samples_are_refused_naming_where(proprio, fmt, value):
    x = _windows()
    x[1, 3, 5] = value
    message = "windows: contains NaN or infinite values"
    if fmt in ("eager", "ts"):
        message += rf".*found {value} at window 1, channel 3, sample 5"
    with pytest.raises((ValueError, RuntimeError, torch.jit.Error), match=message):
        proprio["modules"][fmt](x)


# ------------------------------------------------------------------ heightmap
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 3e4, -1e38])
@pytest.mark.parametrize("fmt", ["eager", "ts", "pt2", "program"])
def test_heights_outside_the_range_are_refused_naming_where(heightmap, fmt, value):
    x = example_patches(S, 3)
    x[1, 0, 2, 3] = value
    message = re.escape("heights: contains NaN, infinite or implausible heights (beyond +-20000 m)")
    if fmt in ("eager", "ts"):
        message += r".*found \S+ at patch 1, channel 0, row 2, column 3"
    with pytest.raises((ValueError, RuntimeError, torch.jit.Error), match=message):
        heightmap["modules"][fmt](x)


def test_dense_names_the_map_cell_outside_the_range(heightmap):
    heights = example_patches(S, 1).repeat(1, 1, 2, 2)
    heights[0, 0, 30, 7] = -2e4 - 1
    for module in (heightmap["modules"]["eager"], heightmap["modules"]["ts"]):
        with pytest.raises(
            (ValueError, torch.jit.Error), match="at map 0, channel 0, row 30, column 7"
        ):
            module.dense(heights)


@pytest.mark.parametrize("fmt", ["eager", "ts", "pt2"])
def test_heights_on_the_range_edges_give_the_tasks_output(heightmap, fmt):
    x = example_patches(S, 3)
    x[0] += 20000.0 - float(x[0].max())  # a mountain top at the bound, still inside
    with torch.no_grad():
        ref = heightmap["task"].predict_proba(x)
        got = heightmap["modules"][fmt](x)
    assert (got - ref).abs().max() <= 1e-4


# ------------------------------------------------------------------ images
FLOATS = {
    "float_0_1": example_frames(2, 64, 64).float() / 255.0,
    "float_0_255": example_frames(2, 64, 64).float(),
    "float_nan": torch.full((2, 3, 64, 64), float("nan")),
}


@pytest.mark.parametrize("case", sorted(FLOATS))
def test_float_frames_are_refused_by_every_format(image, case):
    """Frames are uint8: floats in [0, 1] or [0, 255] (or NaN) are refused, not read."""
    m, x = image["modules"], FLOATS[case]
    for fmt in ("eager", "ts"):
        with pytest.raises(
            (ValueError, torch.jit.Error), match=r"frames: expected uint8 RGB in \[0, 255\]"
        ):
            m[fmt](x)
    with pytest.raises(
        ValueError, match=r"frames: expected .* dtype uint8, .*got a tensor .* dtype float32"
    ):
        m["pt2"](x)
    with pytest.raises(RuntimeError, match="Tensor dtype mismatch! Expected: Byte, Got: float"):
        m["program"](x)


@pytest.mark.parametrize("level", [0, 255])
def test_frames_at_the_range_edges_are_read(image, level):
    frames = torch.full((1, 3, 64, 80), level, dtype=torch.uint8)
    ref = image["modules"]["eager"](frames)
    for fmt in ("ts", "pt2"):
        with torch.no_grad():
            probs, cost = image["modules"][fmt](frames)
        assert torch.isfinite(probs).all() and torch.isfinite(cost).all()
        assert (probs - ref[0]).abs().max() <= 1e-4 and (cost - ref[1]).abs().max() <= 1e-4


# ------------------------------------------------------------------ .pt2 given numpy
EXPECTS = {
    "proprio": ("windows", rf"\(N, 10, {T}\), dtype float32", "float32"),
    "heightmap": ("heights", rf"\(N, 1, {S}, {S}\), dtype float32", "float32"),
    "image": ("frames", r"\(N, 3, H, W\), dtype uint8, H and W >= 64", "uint8"),
}


def _inputs(kind: str) -> torch.Tensor:
    return {"proprio": _windows(2), "heightmap": example_patches(S, 2),
            "image": example_frames(2, 64, 64)}[kind]  # fmt: skip


def _refuses_what_it_cannot_take(exported: dict, kind: str) -> None:
    """A numpy array, a list, another dtype or rank: errors naming what the .pt2 expects."""
    name, shape, dtype = EXPECTS[kind]
    x = _inputs(kind)
    path = re.escape(exported["report"]["paths"]["pt2"])
    message = (
        rf"{path}: {name}: expected a torch\.Tensor of shape {shape} \(meta\.json input\), got "
        rf"a numpy\.ndarray of shape \({', '.join(map(str, x.shape))}\), dtype {dtype}; convert "
        rf"it with torch\.from_numpy\(array\)\.to\(torch\.{dtype}\)"
    )
    module = exported["modules"]["pt2"]
    with pytest.raises(TypeError, match=message):
        module(x.numpy())
    with pytest.raises(TypeError, match=r"expected a torch\.Tensor .* got a builtins\.list"):
        module(x.tolist())
    with pytest.raises(ValueError, match=r"got a tensor of shape .*, dtype float64"):
        module(x.double())
    with pytest.raises(
        ValueError, match=rf"{name}: expected .*, got a tensor of shape \({x.shape[1]}, "
    ):
        module(x[0])
    with torch.no_grad():  # what fits runs the program unchanged
        got, ref = module(x), exported["modules"]["program"](x)
    for a, b in zip(
        got if isinstance(got, tuple) else (got,), ref if isinstance(ref, tuple) else (ref,)
    ):
        assert torch.equal(a, b)


def test_a_proprio_pt2_given_a_numpy_array_says_what_it_expects(proprio):
    _refuses_what_it_cannot_take(proprio, "proprio")


def test_a_heightmap_pt2_given_a_numpy_array_says_what_it_expects(heightmap):
    _refuses_what_it_cannot_take(heightmap, "heightmap")


def test_an_image_pt2_given_a_numpy_array_says_what_it_expects(image):
    _refuses_what_it_cannot_take(image, "image")


def test_a_ts_given_a_numpy_array_names_the_argument_and_tensor(proprio):
    with pytest.raises(
        RuntimeError, match="Expected a value of type 'Tensor' for argument 'windows'"
    ):
        proprio["modules"]["ts"](_windows(2).numpy())


def test_a_pt2_of_trav_nets_0_1_0_without_input_range_loads_and_says_what_it_expects():
    module, meta = load_predictor(DATA / "runs_v0.1.0" / "heightmap_cnn" / "predictor.pt2")
    assert "input_range" not in meta
    x = example_patches(S, 2)
    assert module(x).shape == (2,)
    with pytest.raises(
        TypeError, match=r"heights: expected a torch\.Tensor of shape \(N, 1, 24, 24\)"
    ):
        module(x.numpy())
