"""Exported predictors: parity, metadata, loading without trav_nets, input checks."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch

from trav_nets.export import (
    ExportParityError,
    example_patches,
    export_predictor,
    load_predictor,
    predictor_meta,
    quiet_jit,
    read_meta,
)
from trav_nets.tasks import BaselineTask, HeightmapTraversabilityTask

S = 24


def cnn_predictor():
    torch.manual_seed(0)
    task = HeightmapTraversabilityTask(patch_size=S, resolution_m=0.04)
    # non-trivial batch-norm statistics, so that eval mode matters
    task.net.train()
    with torch.no_grad():
        task.net(example_patches(S, 32))
    task.eval()
    return task, task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))


def logreg_predictor():
    task = BaselineTask(patch_size=S, resolution_m=0.04)
    x = example_patches(S, 64, seed=1)
    y = (x.flatten(1).amax(1) - x.flatten(1).amin(1) < 0.3).float()
    task.fit_baseline([(x, y)])
    return task, task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))


BUILDERS = {"heightmap_cnn": cnn_predictor, "heightmap_logreg": logreg_predictor}


@pytest.fixture(scope="module", params=sorted(BUILDERS))
def exported(request, tmp_path_factory):
    task, predictor = BUILDERS[request.param]()
    out = tmp_path_factory.mktemp(request.param)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = export_predictor(predictor, out, examples=example_patches(S, 8, seed=2))
    assert not [w for w in caught if "torch.jit" in str(w.message)], (
        "jit FutureWarning leaked to the user"
    )
    report["loaded"] = {fmt: load_predictor(report["paths"][fmt])[0] for fmt in ("ts", "pt2")}
    return request.param, task, predictor, report


def test_parity_with_eager_task(exported):
    name, task, predictor, report = exported
    x = example_patches(S, 16, seed=5)
    with torch.no_grad():
        ref = task.predict_proba(x).double()
    assert torch.allclose(predictor(x).double(), ref, atol=1e-6)
    for fmt in ("ts", "pt2"):
        with torch.no_grad():
            got = report["loaded"][fmt](x).double()
        assert got.shape == (16,)
        assert (got - ref).abs().max() <= 1e-4, fmt
        assert report["max_abs_diff"][fmt] <= 1e-4


def test_meta_json(exported):
    _, _, _, report = exported
    for fmt in ("ts", "pt2"):
        meta = read_meta(report["paths"][fmt])
        for key in ("kind", "version", "resolution_m", "patch_size", "output"):
            assert key in meta
        assert meta["patch_size"] == S and meta["resolution_m"] == 0.04
        assert meta["kind"] == "heightmap_patch_traversability"
        assert "probability" in meta["output"]["meaning"]
    extra = {"meta.json": ""}
    with quiet_jit():
        torch.jit.load(report["paths"]["ts"], _extra_files=extra)
    assert json.loads(extra["meta.json"])["patch_size"] == S


LOAD_WITHOUT_TRAV_NETS = r"""
import sys, json
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "trav_nets" or name.startswith("trav_nets."):
            raise ImportError("trav_nets must not be needed to load a predictor")
sys.meta_path.insert(0, Block())
import warnings; warnings.simplefilter("ignore")
import torch
path = sys.argv[1]
extra = {"meta.json": ""}
if path.endswith(".pt2"):
    m = torch.export.load(path, extra_files=extra).module()
else:
    m = torch.jit.load(path, _extra_files=extra)
meta = json.loads(extra["meta.json"])
s = meta["patch_size"]
x = torch.zeros(3, 1, s, s) + 2.0
p = m(x)
assert "trav_nets" not in sys.modules
print(json.dumps({"p": p.tolist(), "kind": meta["kind"]}))
"""


@pytest.mark.parametrize("fmt", ["ts", "pt2"])
def test_loads_in_a_process_without_trav_nets(exported, fmt):
    _, _, predictor, report = exported
    out = subprocess.run(
        [sys.executable, "-c", LOAD_WITHOUT_TRAV_NETS, report["paths"][fmt]],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    with torch.no_grad():
        ref = predictor(torch.zeros(3, 1, S, S) + 2.0)
    np.testing.assert_allclose(got["p"], ref.numpy(), atol=1e-6)


def test_parity_failure_is_reported(tmp_path):
    _, predictor = cnn_predictor()
    with pytest.raises(ExportParityError, match="differs from the eager model"):
        export_predictor(predictor, tmp_path, formats=("ts",), tolerance=-1.0)


BAD = {
    "rank": (torch.zeros(S, S), "rank-4"),
    "channels": (torch.zeros(2, 3, S, S), "1 channel"),
    "dtype": (torch.zeros(2, 1, S, S, dtype=torch.float64), "float32"),
    "size": (torch.zeros(2, 1, S + 2, S + 2), f"{S}x{S}"),
    "nan": (torch.full((2, 1, S, S), float("nan")), "NaN"),
    "absurd": (torch.full((2, 1, S, S), 1e38), r"implausible heights \(beyond \+-20000 m\)"),
}
# torch.export specialises shapes and dtype: the .pt2 program's own guards fire, naming the
# dimension of ``heights`` they check, or the dtype it expects
BAD_PT2 = {
    "rank": (AssertionError, r"Guard failed: heights\.size\(\)"),
    "channels": (AssertionError, r"Guard failed: heights\.size\(\)\[1\] == 1"),
    "dtype": (RuntimeError, "Tensor dtype mismatch! Expected: Float, Got: double"),
    "size": (AssertionError, rf"Guard failed: heights\.size\(\)\[2\] == {S}"),
    "nan": (RuntimeError, "heights: contains NaN, infinite or implausible heights"),
    "absurd": (RuntimeError, "heights: contains NaN, infinite or implausible heights"),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("fmt", ["eager", "ts"])
def test_bad_inputs_give_clear_errors(exported, case, fmt):
    _, _, predictor, report = exported
    module = predictor if fmt == "eager" else report["loaded"][fmt]
    x, message = BAD[case]
    error = ValueError if fmt == "eager" else torch.jit.Error
    with pytest.raises(error, match=f"heights: .*{message}"):
        module(x)


@pytest.mark.parametrize("case", sorted(BAD_PT2))
def test_bad_inputs_to_the_pt2_program_fail_in_its_guards(exported, case):
    _, _, _, report = exported
    error, message = BAD_PT2[case]
    program = torch.export.load(report["paths"]["pt2"]).module()  # not load_predictor's check
    with pytest.raises(error, match=message):
        program(BAD[case][0])


def test_dense_rejects_map_smaller_than_patch(exported):
    _, _, predictor, report = exported
    module = report["loaded"]["ts"]
    with pytest.raises((ValueError, RuntimeError, torch.jit.Error), match="smaller than one patch"):
        module.dense(torch.zeros(1, 1, S - 1, 40))
