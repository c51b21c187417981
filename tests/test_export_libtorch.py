"""The TorchScript predictor loads and runs in C++ (libtorch shipped with the torch wheel)."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import torch

from trav_nets.export import export_predictor, predictor_meta
from trav_nets.tasks import HeightmapTraversabilityTask

LOADER = r"""
#include <torch/script.h>
#include <iostream>
int main(int argc, char** argv) {
  std::unordered_map<std::string, std::string> extra{{"meta.json", ""}};
  torch::jit::Module m = torch::jit::load(argv[1], torch::kCPU, extra);
  int s = std::stoi(argv[2]);
  auto x = torch::full({3, 1, s, s}, 2.0f);
  x.index_put_({1, 0, torch::indexing::Slice(), torch::indexing::Slice(s / 2 + 5, s / 2 + 9)}, 2.3f);
  auto p = m.forward({x}).toTensor();
  std::cout << (extra["meta.json"].find("heightmap_patch_traversability") != std::string::npos) << std::endl;
  for (int i = 0; i < 3; ++i) std::cout << p[i].item<float>() << std::endl;
  try {
    m.forward({torch::zeros({2, 2})});
    std::cout << "no error" << std::endl;
  } catch (const std::exception& e) {
    std::cout << (std::string(e.what()).find("rank-4") != std::string::npos ? "rank error" : "other error") << std::endl;
  }
}
"""


FRAME_LOADER = r"""
#include <torch/script.h>
#include <iostream>
// frame_predictor.ts: forward on a calibrated H x W frame, unscaled on a 64 x 96 one, and
// forward on the wrong size; prints sums a test compares with the Python module
torch::Tensor frame(int h, int w) {
  auto v = torch::arange(h).view({1, 1, h, 1}), u = torch::arange(w).view({1, 1, 1, w});
  auto c = torch::arange(3).view({1, 3, 1, 1});
  return ((v * 7 + u * 3 + c * 50) % 256).to(torch::kUInt8);
}
int main(int argc, char** argv) {
  std::unordered_map<std::string, std::string> extra{{"meta.json", ""}};
  torch::jit::Module m = torch::jit::load(argv[1], torch::kCPU, extra);
  int h = std::stoi(argv[2]), w = std::stoi(argv[3]);
  auto out = m.forward({frame(h, w)}).toTuple();
  auto probs = out->elements()[0].toTensor(), cost = out->elements()[1].toTensor();
  std::cout.precision(9);
  std::cout << probs.select(1, 0).sum().item<double>() << " " << cost.sum().item<double>() << std::endl;
  auto plain = m.get_method("unscaled")({frame(64, 96)}).toTuple();
  std::cout << plain->elements()[0].toTensor().select(1, 0).sum().item<double>() << std::endl;
  try {
    m.forward({frame(64, 96)});
    std::cout << "no error" << std::endl;
  } catch (const std::exception& e) {
    std::cout << (std::string(e.what()).find("distance-matched") != std::string::npos ? "size-error" : "other-error") << std::endl;
  }
}
"""


PROPRIO_LOADER = r"""
#include <torch/script.h>
#include <iostream>
// predictor.ts of a proprio model: forward on plausible windows (the probabilities), then on
// the same windows scaled by 1e3 (the refusal's message, after a line "refused")
int main(int argc, char** argv) {
  torch::jit::Module m = torch::jit::load(argv[1]);
  int c = std::stoi(argv[2]), t = std::stoi(argv[3]);
  auto x = torch::zeros({2, c, t});
  x.select(1, 0).copy_(torch::sin(torch::arange(t) * 0.3).expand({2, t}));
  x.select(1, 2).fill_(9.81);
  std::cout.precision(9);
  auto p = m.forward({x}).toTensor();
  for (int i = 0; i < p.numel(); ++i) std::cout << p.flatten()[i].item<float>() << std::endl;
  try {
    m.forward({x * 1000.0});
    std::cout << "accepted" << std::endl;
  } catch (const std::exception& e) {
    std::cout << "refused" << std::endl << e.what() << std::endl;
  }
}
"""


def _build(tmp_path: Path, source: str, name: str) -> Path:
    """Compile ``source`` against the libtorch of the torch wheel (skips without g++ or
    headers)."""
    if shutil.which("g++") is None:
        pytest.skip("no C++ compiler")
    tdir = Path(torch.__file__).parent
    src = tmp_path / f"{name}.cpp"
    src.write_text(source)
    exe = tmp_path / name
    cmd = [
        "g++",
        "-std=c++20",
        "-O1",
        str(src),
        f"-I{tdir / 'include'}",
        f"-I{tdir / 'include' / 'torch' / 'csrc' / 'api' / 'include'}",
        f"-L{tdir / 'lib'}",
        "-ltorch",
        "-ltorch_cpu",
        "-lc10",
        f"-Wl,-rpath,{tdir / 'lib'}",
        "-o",
        str(exe),
    ]
    build = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    if build.returncode != 0:
        pytest.skip(f"cannot build against libtorch here: {build.stderr[-500:]}")
    return exe


@pytest.mark.slow
def test_libtorch_runs_the_distance_matched_frame_predictor_and_its_unscaled_method(
    tmp_path: Path,
):
    from trav_nets.export import TerrainImagePredictor
    from trav_nets.nets import PatchCNN

    torch.manual_seed(0)
    calibration = tmp_path / "calibration.json"
    K = [[120.0, 0, 79.5], [0, 120.0, 59.5], [0, 0, 1]]
    T = [[0, -0.2588, 0.9659, 0.2], [-1, 0, 0, 0], [0, -0.9659, -0.2588, 0.55], [0, 0, 0, 1]]
    calibration.write_text(json.dumps({"camera": {"width": 160, "height": 120, "K": K,
                                                  "T_base_cam": T}}))  # fmt: skip
    plain = TerrainImagePredictor(PatchCNN(3, width=8).eval(), ["a", "b", "c"], 1.0, 2.0,
                                  "m/s^2", None, 64, 0.3)  # fmt: skip
    matched = plain.matched_to(calibration)
    matched.meta_json = json.dumps(predictor_meta(matched))
    path = export_predictor(matched, tmp_path, "frame_predictor", formats=("ts",))["paths"]["ts"]
    exe = _build(tmp_path, FRAME_LOADER, "frame_loader")
    out = subprocess.run([str(exe), path, "120", "160"], capture_output=True, text=True,
                         timeout=120, check=True)  # fmt: skip
    lines = out.stdout.split()

    def frame(h, w):  # the C++ frame(h, w)
        v, u = torch.arange(h).view(1, 1, h, 1), torch.arange(w).view(1, 1, 1, w)
        return ((v * 7 + u * 3 + torch.arange(3).view(1, 3, 1, 1) * 50) % 256).to(torch.uint8)

    with torch.no_grad():
        probs, cost = matched(frame(120, 160))
        small = plain(frame(64, 96))[0]
    got = [float(v) for v in lines[:3]]
    want = [float(probs[:, 0].sum()), float(cost.sum()), float(small[:, 0].sum())]
    assert got == pytest.approx(want, rel=1e-5)
    assert lines[3] == "size-error"


@pytest.mark.slow
def test_libtorch_loads_predictor(tmp_path: Path):
    torch.manual_seed(0)
    s = 24
    task = HeightmapTraversabilityTask(patch_size=s, resolution_m=0.04).eval()
    predictor = task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))
    path = export_predictor(predictor, tmp_path, formats=("ts",))["paths"]["ts"]
    exe = _build(tmp_path, LOADER, "loader")
    out = subprocess.run(
        [str(exe), path, str(s)], capture_output=True, text=True, timeout=120, check=True
    )
    lines = out.stdout.split()
    assert lines[0] == "1"
    x = torch.full((3, 1, s, s), 2.0)
    x[1, 0, :, s // 2 + 5 : s // 2 + 9] = 2.3
    with torch.no_grad():
        ref = predictor(x)
    got = torch.tensor([float(v) for v in lines[1:4]])
    assert torch.allclose(got, ref, atol=1e-5)
    assert lines[4:6] == ["rank", "error"]


@pytest.mark.slow
def test_libtorch_refuses_proprio_windows_outside_their_range(tmp_path: Path):
    """The range check runs inside the .ts: a C++ loader gets the message, the channel,
    the range and the value found; plausible windows give the Python module's output."""
    from trav_nets.export.proprio import example_windows
    from trav_nets.tasks import ProprioClassificationTask

    channels, units, t = ["imu.ax", "imu.ay", "imu.az", "motors.cur_l"], ["m/s^2"] * 3 + ["A"], 170
    torch.manual_seed(0)
    task = ProprioClassificationTask(classes=["a", "b"], channels=channels, units=units,
                                     rate_hz=100.0, window_samples=t)  # fmt: skip
    task.net.fit_normalisation(example_windows(channels, units, t, 8))
    predictor = task.eval().build_predictor()
    path = export_predictor(predictor, tmp_path, formats=("ts",))["paths"]["ts"]
    exe = _build(tmp_path, PROPRIO_LOADER, "proprio_loader")
    out = subprocess.run([str(exe), path, "4", str(t)], capture_output=True, text=True,
                         timeout=120, check=True)  # fmt: skip
    lines = out.stdout.splitlines()
    x = torch.zeros(2, 4, t)
    x[:, 0] = torch.sin(torch.arange(t) * 0.3)
    x[:, 2] = 9.81
    with torch.no_grad():
        ref = predictor(x).flatten()
    assert torch.allclose(torch.tensor([float(v) for v in lines[:4]]), ref, atol=1e-5)
    assert lines[4] == "refused"
    message = "\n".join(lines[5:])
    assert (
        "windows: channel imu.az [m/s^2] outside its plausible range [-4000, 4000] m/s^2" in message
    )
    assert "found 9810." in message and "at window 0, sample 0" in message
