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


@pytest.mark.slow
def test_libtorch_loads_predictor(tmp_path: Path):
    if shutil.which("g++") is None:
        pytest.skip("no C++ compiler")
    torch.manual_seed(0)
    s = 24
    task = HeightmapTraversabilityTask(patch_size=s, resolution_m=0.04).eval()
    predictor = task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))
    path = export_predictor(predictor, tmp_path, formats=("ts",))["paths"]["ts"]
    tdir = Path(torch.__file__).parent
    src = tmp_path / "loader.cpp"
    src.write_text(LOADER)
    exe = tmp_path / "loader"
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
