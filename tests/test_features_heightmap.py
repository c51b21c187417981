"""The Manta thesis's six statistics against numpy and closed forms."""

import numpy as np
import pytest
import torch

from trav_nets.features import (
    HEIGHTMAP_STAT_NAMES,
    centre_heights,
    heightmap_stats,
    heightmap_stats_dense,
)


def numpy_stats(p: np.ndarray, res: float) -> np.ndarray:
    s = p.shape[0]
    c = p[(s - 1) // 2 : s // 2 + 1, (s - 1) // 2 : s // 2 + 1].mean()
    q = p - c
    gx = np.diff(q, axis=1) / res
    gy = -np.diff(q, axis=0) / res
    return np.array([q.mean(), q.var(), gx.mean(), gx.var(), gy.mean(), gy.var()])


@pytest.mark.parametrize("s", [9, 10])
def test_stats_match_numpy(s):
    rng = np.random.default_rng(0)
    p = rng.normal(size=(5, s, s)).cumsum(1) * 0.01
    got = heightmap_stats(torch.as_tensor(p)[:, None], 0.02).numpy()
    ref = np.stack([numpy_stats(x, 0.02) for x in p])
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    assert len(HEIGHTMAP_STAT_NAMES) == got.shape[1] == 6


def test_plane_closed_form():
    # z = 0.3 x + 0.1 y_left, on the predictor's layout: x along columns, left toward row 0
    s, res = 12, 0.05
    c = np.arange(s) * res
    r = np.arange(s) * res
    z = 0.3 * c[None, :] - 0.1 * r[:, None]  # rising toward row 0 = left
    f = heightmap_stats(torch.as_tensor(z)[None, None], res)[0].numpy()
    assert f[2] == pytest.approx(0.3) and f[3] == pytest.approx(0.0, abs=1e-12)
    assert f[4] == pytest.approx(0.1) and f[5] == pytest.approx(0.0, abs=1e-12)
    assert f[0] == pytest.approx(0.0, abs=1e-12)  # a plane through the centre has mean 0


def test_offset_invariant_and_centre():
    x = torch.randn(3, 1, 8, 8, dtype=torch.float64)
    assert torch.allclose(heightmap_stats(x + 7.0, 0.02), heightmap_stats(x, 0.02))
    assert torch.allclose(centre_heights(x)[:, 0, 0, 0], x[:, 0, 3:5, 3:5].mean(dim=(1, 2)))


@pytest.mark.parametrize("s,stride", [(8, 3), (9, 2)])
def test_dense_equals_patchwise(s, stride):
    h = torch.randn(1, 1, 40, 37).cumsum(-1) * 0.02
    d = heightmap_stats_dense(h, s, 0.02, stride)
    for u, v in [(0, 0), (2, 5), (d.shape[2] - 1, d.shape[3] - 1)]:
        p = h[:, :, stride * u : stride * u + s, stride * v : stride * v + s]
        torch.testing.assert_close(d[0, :, u, v], heightmap_stats(p, 0.02)[0], atol=2e-6, rtol=1e-5)


def test_grey_level_statistics_of_a_hand_built_ramp():
    """Table 4's units on a ramp: the map spans 0..2 m, so 1 m is grey level 127.5."""
    from trav_nets.features.heightmap import heightmap_stats_grey

    s, res, map_res = 4, 0.5, 0.25
    cols = np.arange(s) * 0.1  # rises 0.1 m per 0.5 m cell along the heading (columns)
    h = np.tile(1.0 + cols, (s, 1))  # absolute heights 1.0 .. 1.3 m
    x = torch.tensor(h, dtype=torch.float64)[None, None]
    got = heightmap_stats_grey(
        x, res, torch.tensor([0.0], dtype=torch.float64), torch.tensor([2.0]), map_res
    )[0]
    grey = 127.5 * h
    # forward differences along columns in grey levels, per map pixel (a cell = 2 pixels)
    gx = np.diff(grey, axis=1) / (res / map_res)
    gy = (grey[:-1, :] - grey[1:, :]) / (res / map_res)
    expected = [grey.mean(), grey.var(), gx.mean(), gx.var(), gy.mean(), gy.var()]
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-9, atol=1e-9)
    assert got[0] == pytest.approx(127.5 * 1.15) and got[2] == pytest.approx(12.75 / 2)
