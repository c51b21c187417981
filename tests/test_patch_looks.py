"""benchmarks/patch_looks.py: per-patch brightness, colour and fine log-texture statistics."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location(
        "patch_looks", ROOT / "benchmarks" / "patch_looks.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(x * 255.0), 0, 255).astype(np.uint8)


def test_a_constant_patch_has_its_own_brightness_and_colour_and_no_texture():
    rgb = np.array([0.6, 0.4, 0.2])
    p = _u8(np.broadcast_to(rgb[None, :, None, None], (1, 3, 32, 40)))
    s = _script().patch_statistics(p)
    v = p[0, :, 0, 0] / 255.0  # the levels the patch holds
    e = 1 / 255
    assert s["bright"][0] == pytest.approx(v.mean())
    assert s["r/g"][0] == pytest.approx(np.log((v[0] + e) / (v[1] + e)))
    assert s["b/g"][0] == pytest.approx(np.log((v[2] + e) / (v[1] + e)))
    assert s["tex"][0] == pytest.approx(0.0, abs=1e-12)


def test_the_texture_of_a_fine_log_sinusoid_is_its_rms_amplitude():
    # grey = exp(log 0.3 + A sin(2 pi x / 4)) - e: a period of 4 px, which a Gaussian of
    # 6 px removes wholly (gain exp(-sigma^2 omega^2 / 2) ~ 1e-39), so L - blur(L) is the
    # sinusoid itself and its standard deviation A / sqrt(2) (quantised to 8 bits)
    a = 0.25
    x = np.arange(64)
    grey = np.exp(np.log(0.3) + a * np.sin(2 * np.pi * x / 4 + 0.4)) - 1 / 255
    p = _u8(np.broadcast_to(grey[None, None, None, :], (1, 3, 48, 64)))
    tex = _script().patch_statistics(p, sigma_px=6.0)["tex"][0]
    assert tex == pytest.approx(a / np.sqrt(2), rel=0.03)


def test_halving_the_light_halves_the_brightness_and_keeps_colour_and_texture():
    rng = np.random.default_rng(0)
    base = 0.5 + 0.4 * rng.random((4, 3, 40, 40))
    full, half = _u8(base), _u8(base / 2)
    m = _script()
    a, b = m.patch_statistics(full), m.patch_statistics(half)
    np.testing.assert_allclose(b["bright"], a["bright"] / 2, rtol=0.01)
    np.testing.assert_allclose(b["r/g"], a["r/g"], atol=0.01)
    np.testing.assert_allclose(b["tex"], a["tex"], rtol=0.05)


def test_inside_counts_the_patches_within_every_statistics_range():
    m = _script()
    stats = {s: np.array([0.0, 1.0, 2.0, 3.0]) for s in m.STATS}
    stats["tex"] = np.array([0.0, 1.0, 9.0, 3.0])  # the third out on one statistic
    box = np.array([[0.5, 3.0]] * len(m.STATS))
    assert m.inside(stats, box).tolist() == [False, True, False, True]


def test_patch_statistics_refuses_what_is_not_uint8_rgb():
    m = _script()
    with pytest.raises(ValueError, match=r"\(N, 3, H, W\) uint8"):
        m.patch_statistics(np.zeros((2, 4, 8, 8), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        m.patch_statistics(np.zeros((2, 3, 8, 8), np.float32))
    with pytest.raises(ValueError, match="sigma_px"):
        m.patch_statistics(np.zeros((2, 3, 8, 8), np.uint8), sigma_px=0)
