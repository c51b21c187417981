"""The Manta thesis's worlds (thesis section 3.2, Figures 12 and 14): the ``poisson_blur`` relief
against the thesis's MatLab recipe written out with scipy, its power spectrum, and the
X-shaped walls at hand-computed points."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy import ndimage, sparse
from scipy.sparse import linalg as sparse_linalg

from trav_nets.sim.terrain import WorldConfigError, generate_world, load_world_config

N = 512  # the thesis's resolution
SEED = 7


def _noise(seed: int) -> np.ndarray:
    """The normal random matrix the world draws: relief stream 1, item 0 (sim/_random.py)."""
    return np.random.default_rng([seed, 1, 0]).standard_normal((N, N))


def _tridiag(n: int) -> sparse.csc_matrix:
    """MATLAB's gallery('tridiag', n): 2 on the diagonal, -1 beside it (thesis Figure 10)."""
    one = np.ones(n)
    return sparse.diags([-one[1:], 2 * one, -one[1:]], [-1, 0, 1], format="csc")


def _thesis_recipe(field: np.ndarray, height_m: float) -> np.ndarray:
    """mat2gray, then imgaussfilt(I, 3): 13-tap kernel, replicated borders; grey 1 = height_m."""
    grey = (field - field.min()) / (field.max() - field.min())
    return height_m * ndimage.gaussian_filter(grey, 3.0, mode="nearest", truncate=2.0)


def _world(recipe: str, seed: int = SEED):
    cfg = load_world_config("manta_thesis_poisson")
    cfg["relief"][0]["recipe"] = recipe
    return generate_world(cfg, seed)


#: the configured relief height (conf/world/manta_thesis_poisson.yaml)
RANGE_M = float(load_world_config("manta_thesis_poisson")["relief"][0]["height_range_m"])


def test_manta_thesis_poisson_is_512_cells_over_10_m_and_only_the_relief():
    w = _world("solve_2d")
    assert w.shape == (N, N)
    assert w.resolution_m * N == 10.0
    assert w.size_m == (10.0, 10.0)
    np.testing.assert_array_equal(w.heights, w.heights_macro)  # no roughness, stones, obstacles
    assert len(w.obstacles) == 0 and np.unique(w.class_map).size == 1


def test_solve_2d_matches_a_sparse_solve_of_the_2d_poisson_equation():
    # A = kron(I, T) + kron(T, I): 4 on the diagonal, -1 for the four neighbours, 512^2 unknowns
    t = _tridiag(N)
    eye = sparse.identity(N, format="csc")
    a = (sparse.kron(eye, t) + sparse.kron(t, eye)).tocsc()
    field = sparse_linalg.spsolve(a, _noise(SEED).ravel()).reshape(N, N)
    expected = _thesis_recipe(field, RANGE_M)
    w = _world("solve_2d")
    np.testing.assert_allclose(w.heights_macro, expected - expected.mean(), atol=2e-6)


@pytest.mark.parametrize("recipe", ["solve_1d", "elementwise"])
def test_the_other_readings_match_the_dense_matlab_expressions(recipe):
    t = _tridiag(N).toarray()
    r = _noise(SEED)
    field = np.linalg.solve(t, r) if recipe == "solve_1d" else t / r  # T \ R or T ./ R
    expected = _thesis_recipe(field, RANGE_M)
    w = _world(recipe)
    np.testing.assert_allclose(w.heights_macro, expected - expected.mean(), atol=2e-6)


def _band_power(a: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Power |FFT|^2 and its frequency mask for lo <= |f| < hi cycles/cell."""
    power = np.abs(np.fft.fft2(a - a.mean())) ** 2
    fy, fx = np.meshgrid(np.fft.fftfreq(a.shape[0]), np.fft.fftfreq(a.shape[1]), indexing="ij")
    f = np.hypot(fx, fy)
    return power, (f >= lo) & (f < hi)


def test_blur_removes_the_power_a_3_px_gaussian_removes():
    # Same seed without and with the blur: the power ratio is the blur's transfer squared,
    # H(fx) H(fy), H(f) = sum_k w_k cos(2 pi f k) over the 13 taps of sigma = 3.
    cfg = load_world_config("manta_thesis_poisson")
    cfg["relief"][0]["sigma_px"] = 0.0
    sharp = generate_world(cfg, SEED).heights_macro.astype(np.float64)
    blurred = _world("solve_2d").heights_macro.astype(np.float64)
    k = np.arange(-6, 7)
    taps = np.exp(-0.5 * (k / 3.0) ** 2)
    taps /= taps.sum()
    fy, fx = np.meshgrid(np.fft.fftfreq(N), np.fft.fftfreq(N), indexing="ij")

    def transfer(f):
        return (taps * np.cos(2 * np.pi * f[..., None] * k)).sum(-1)

    expected = (transfer(fx) * transfer(fy)) ** 2
    p_sharp, _ = _band_power(sharp, 0, 1)
    p_blur, _ = _band_power(blurred, 0, 1)
    for lo in (0.02, 0.04, 0.06, 0.08):  # the ratio falls from 0.85 to 0.06 over these
        _, band = _band_power(sharp, lo, 1.25 * lo)
        ratio = np.median(p_blur[band] / p_sharp[band] / expected[band])
        assert ratio == pytest.approx(1.0, abs=0.1), lo


def test_poisson_relief_has_the_f_minus_4_spectrum_of_the_2d_poisson_equation():
    # Solving A h = white noise divides its flat spectrum by (2 pi f)^4: slope -4 on a log-log
    # plot. The other readings are near flat (elementwise: one streak) or anisotropic (solve_1d).
    cfg = load_world_config("manta_thesis_poisson")
    cfg["relief"][0]["sigma_px"] = 0.0
    freqs = np.array([0.01, 0.02, 0.04, 0.08])
    slopes = {}
    for recipe in ("solve_2d", "solve_1d", "elementwise"):
        cfg["relief"][0]["recipe"] = recipe
        h = generate_world(cfg, SEED).heights_macro.astype(np.float64)
        power = [p[band].mean() for p, band in (_band_power(h, f, 1.25 * f) for f in freqs)]
        slopes[recipe] = np.polyfit(np.log(freqs), np.log(power), 1)[0]
    assert -4.5 < slopes["solve_2d"] < -3.3
    assert slopes["solve_1d"] > -1.5 and slopes["elementwise"] > -1.0


def test_poisson_relief_is_deterministic_per_seed_and_spans_the_height_range():
    a, b, c = _world("solve_2d", 3), _world("solve_2d", 3), _world("solve_2d", 4)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert np.abs(a.heights - c.heights).mean() > 0.05
    span = float(a.heights.max() - a.heights.min())
    # grey 0..1 = 0..RANGE_M before the blur, which narrows it a little
    assert 0.85 * RANGE_M < span <= RANGE_M


def test_poisson_recipe_and_height_errors_name_the_key():
    cfg = load_world_config("manta_thesis_poisson")
    cfg["relief"][0]["recipe"] = "divide"
    with pytest.raises(WorldConfigError, match=re.escape("relief[0] (poisson_blur)") + ".*recipe"):
        generate_world(cfg, 0)
    cfg["relief"][0].update(recipe="solve_2d", height_range_m=-1.0)
    with pytest.raises(WorldConfigError, match="height_range_m"):
        generate_world(cfg, 0)


# ----------------------------------------------------------------------------- X-shaped walls


@pytest.fixture(scope="module")
def xwall():
    return generate_world(load_world_config("manta_thesis_xwall"), 0)


@pytest.mark.parametrize(
    "x, y, expected",
    [
        (0.0, 0.0, 0.2),  # the crossing: as high as one wall, not two
        (2.0, 2.0, 0.2),  # on the 45 deg wall
        (-3.0, 3.0, 0.2),  # on the 135 deg wall
        (3.4, 3.4, 0.2),  # 4.81 m along the wall: inside its 5 m half length
        (3.7, 3.7, 0.0),  # 5.23 m along: beyond the end
        (2.0, 2.2, 0.0),  # 0.14 m across the wall axis: beyond its 0.05 m half width
        (0.0, 2.0, 0.0),
        (4.5, -4.5, 0.0),  # the free corner
    ],
)
def test_xwall_heights_at_hand_computed_points(xwall, x, expected, y):
    assert float(xwall.height_at(x, y)) == pytest.approx(expected, abs=1e-6)


def test_xwall_covers_the_area_of_two_crossing_walls(xwall):
    assert xwall.shape == (N, N) and float(xwall.heights.min()) == 0.0
    # Cell (i, j) is (i - j) res / sqrt(2) across the 45 deg wall (the centre is between
    # cells), so the 0.1 m wall holds the 7 diagonals |i - j| <= 3: it is 7 res / sqrt(2) =
    # 0.0967 m wide on the grid. Two 10 m walls less their square crossing:
    width = 7 * xwall.resolution_m / np.sqrt(2)
    area = 2 * 10.0 * width - width**2
    measured = np.count_nonzero(xwall.heights > 0.1) * xwall.resolution_m**2
    assert measured == pytest.approx(area, rel=0.01)
