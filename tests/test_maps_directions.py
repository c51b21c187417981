"""The Manta thesis's direction experiments: the grid of runs across 1 m cells in 8 directions."""

import json

import numpy as np
import pytest
import torch

from trav_nets.eval.directions import directions_worlds, evaluate_directions
from trav_nets.maps.directions import cell_centres, direction_grid

RES = 0.02  # map cells
N = 500  # 10 m x 10 m map
WALL_X = 0.3  # a wall along y at x = 0.3 m, 0.1 m wide


class RangeJudge(torch.nn.Module):
    """A path-square predictor that calls a patch traversable when its height range < 5 cm."""

    patch_size = 30
    resolution_m = 0.1  # 3 m squares
    patch_offset_m = 1.5  # the path square of a 3 m run
    stride = 1

    def forward(self, h):
        flat = h.flatten(1)
        return ((flat.amax(1) - flat.amin(1)) < 0.05).float()


def wall_map():
    x = -5.0 + RES / 2 + np.arange(N) * RES  # cell centres from -4.99 to 4.99
    h = np.zeros((N, N), np.float32)
    h[:, np.abs(x - WALL_X) <= 0.05] = 0.3
    return h, (float(x[0]), float(x[0]))


def test_cell_centres_tile_the_map_symmetrically():
    c = cell_centres(10, 10.0, -5.0, 1.0)
    np.testing.assert_allclose(c, np.arange(-4.5, 5.0, 1.0))


def test_direction_grid_marks_runs_crossing_a_wall_and_runs_along_it():
    h, origin = wall_map()
    g = direction_grid(RangeJudge(), h, RES, origin, cell_m=1.0, headings=8)
    assert g.probability.shape == (8, 10, 10)
    assert g.run_m == pytest.approx(3.0)
    centres = np.arange(-4.5, 5.0, 1.0)
    np.testing.assert_allclose(g.centres_x, centres)
    # Independent geometry for heading 0 (+x): the square is centred on the cell; its 30
    # samples per side lie 1.45 m either side of the centre. It stays on the map when
    # |x|, |y| + 1.45 <= 4.99 (the outermost map cell centres) and meets the wall when its
    # samples reach [0.25, 0.35].
    half = 1.45
    on_map = np.abs(centres) + half <= 4.99 + 1e-9
    crosses = (centres + half >= WALL_X - 0.05) & (centres - half <= WALL_X + 0.05)
    for i, cy in enumerate(centres):
        for j, cx in enumerate(centres):
            known = on_map[i] and on_map[j]
            for k in (0, 4):  # east and west: across the wall
                p = g.probability[k, i, j]
                if not known:
                    assert np.isnan(p), (k, cx, cy)
                else:
                    assert p == (0.0 if crosses[j] else 1.0), (k, cx, cy)
            for k in (2, 6):  # north and south: along the wall, same squares, same answer
                assert np.isnan(g.probability[k, i, j]) == (not known)
                if known:
                    assert g.probability[k, i, j] == (0.0 if crosses[j] else 1.0)
    assert np.isfinite(g.probability[0]).sum() == on_map.sum() ** 2 == 64


def test_direction_grid_reads_geometry_from_meta_for_modules_without_attributes():
    class Bare(torch.nn.Module):
        def forward(self, h):
            return RangeJudge.forward(self, h)

    h, origin = wall_map()
    meta = {"patch_size": 30, "resolution_m": 0.1, "patch_offset_m": 1.5}
    a = direction_grid(Bare(), h, RES, origin, meta=meta)
    b = direction_grid(RangeJudge(), h, RES, origin)
    np.testing.assert_array_equal(a.probability, b.probability)
    with pytest.raises(ValueError, match="patch_size and resolution_m"):
        direction_grid(Bare(), h, RES, origin)


def test_direction_grid_rejects_bad_maps_and_cells():
    h, origin = wall_map()
    with pytest.raises(ValueError, match="heights"):
        direction_grid(RangeJudge(), h[None], RES, origin)
    bad = h.copy()
    bad[3, 3] = np.nan
    with pytest.raises(ValueError, match="heights"):
        direction_grid(RangeJudge(), bad, RES, origin)
    with pytest.raises(ValueError, match="cell_m"):
        direction_grid(RangeJudge(), h, RES, origin, cell_m=0.0)


def test_directions_auto_runs_the_thesis_maps_only_for_manta_thesis_models():
    manta_thesis = {"labels": {"definition": "manta_thesis_reached"}}
    assert directions_worlds({"worlds": "auto"}, manta_thesis) == [
        "manta_thesis_xwall",
        "manta_thesis_poisson",
    ]
    assert directions_worlds({"worlds": "auto"}, {"labels": {"definition": "advancement"}}) == []
    assert directions_worlds({"worlds": "manta_thesis_xwall"}, None) == ["manta_thesis_xwall"]
    assert directions_worlds({"worlds": []}, manta_thesis) == []


def test_evaluate_directions_writes_figure_grid_and_tensorboard(tmp_path):
    found = evaluate_directions(RangeJudge(), {"worlds": ["manta_thesis_xwall"]}, tmp_path)
    info = found["manta_thesis_xwall"]
    png, npz = (tmp_path / "directions" / f"manta_thesis_xwall.{e}" for e in ("png", "npz"))
    assert png.stat().st_size > 10_000 and info["files"] == [str(png), str(npz)]
    with np.load(npz) as z:
        p = z["probability"]
        assert p.shape == (8, 10, 10) and z["patch_m"].item() == pytest.approx(3.0)
    # the X wall of Figure 12 runs along the diagonals: a run along a diagonal beside the
    # wall is traversable, a run across the centre is not
    assert np.nanmin(p[:, 4:6, 4:6]) == 0.0
    assert info["known_cells"] == int(np.isfinite(p[0]).sum())
    events = list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    assert events, "no TensorBoard event file"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tmp_path / "tensorboard"))
    acc.Reload()
    assert "directions/manta_thesis_xwall" in acc.Tags()["images"]
    json.dumps(found)  # the summary goes into metrics.json
