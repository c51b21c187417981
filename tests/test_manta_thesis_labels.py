"""The Manta thesis's run labels, path squares and Table 1 CSV (trav_nets.labels.manta_thesis), against
hand-built maps, hand-built segments and hand-written CSV."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from trav_nets.features.heightmap import heightmap_stats_absolute
from trav_nets.labels.manta_thesis import (
    CSV_COLUMNS,
    MantaThesisTrial,
    path_square_patch,
    read_trials_csv,
    trial_from_segment,
    trial_label,
    write_trials_csv,
)
from trav_nets.maps import extract_patches

HEADER = ",".join(f'"{c}"' if "," in c else c for c in CSV_COLUMNS)
RES = 0.1
N = 100  # 10 m x 10 m, cell centres at 0.0 .. 9.9 m (origin (0, 0))


def _map(fn):
    x = np.arange(N) * RES
    return fn(x[None, :], x[:, None]).astype(np.float32)  # heights[i, j] at (x_j, y_i)


def test_the_path_square_holds_what_lies_inside_and_nothing_outside():
    # Start (2, 3) heading north, goal (2, 6): the square is x in [0.5, 3.5], y in [3, 6].
    # A plateau of 1 m covers exactly that square; 5 m walls stand 0.2 m outside each side.
    def fn(x, y):
        inside = (x >= 0.5) & (x <= 3.5) & (y >= 3.0) & (y <= 6.0)
        wall = (np.abs(x - 0.3) < 0.05) | (np.abs(x - 3.7) < 0.05) | (np.abs(y - 2.8) < 0.05)
        return np.where(inside, 1.0, np.where(wall | (np.abs(y - 6.2) < 0.05), 5.0, 0.0))

    heights = _map(fn)
    patch, inside = path_square_patch(heights, RES, (0.0, 0.0), (2.0, 3.0), (2.0, 6.0), 6)
    assert inside
    assert patch.shape == (6, 6) and patch.dtype == np.float32
    np.testing.assert_array_equal(patch, np.ones((6, 6), np.float32))
    # the square 0.3 m wider on each side (3.6 m, cells of 0.2 m from x = 0.3 to 3.7) sees
    # the west and east walls in its first and last rows, the plateau between
    wide, _ = path_square_patch(heights, RES, (0.0, 0.0), (2.0, 2.7), (2.0, 6.3), 18)
    np.testing.assert_array_equal(wide[0, 1:-1], 5.0)
    np.testing.assert_array_equal(wide[-1, 1:-1], 5.0)
    np.testing.assert_array_equal(wide[2:-2, 2:-2], 1.0)


def test_path_square_cells_are_where_the_module_docstring_puts_them():
    # h = 0.2 x + 0.1 y is reproduced exactly by bilinear interpolation. Heading north from
    # (2, 3) to (2, 6), S = 3: cell (r, c) is at u = c + 1/2 along the path and
    # v = 1 - r to its left (west), i.e. x = 1 + r, y = 3.5 + c.
    heights = _map(lambda x, y: 0.2 * x + 0.1 * y)
    patch, _ = path_square_patch(heights, RES, (0.0, 0.0), (2.0, 3.0), (2.0, 6.0), 3)
    r, c = np.mgrid[0:3, 0:3]
    np.testing.assert_allclose(patch, 0.2 * (1 + r) + 0.1 * (3.5 + c), atol=1e-6)


def test_path_square_is_extract_patches_offset_by_half_the_path():
    heights = _map(lambda x, y: np.sin(1.3 * x) * np.cos(0.7 * y) + 0.05 * x * y)
    start, yaw, length, s = np.array([4.1, 3.7]), 0.83, 3.0, 20
    goal = start + length * np.array([np.cos(yaw), np.sin(yaw)])
    patch, inside = path_square_patch(heights, RES, (0.0, 0.0), start, goal, s)
    ref, ref_inside = extract_patches(
        heights,
        RES,
        (0.0, 0.0),
        np.array([start[0]]),
        np.array([start[1]]),
        np.array([yaw]),
        s,
        patch_resolution_m=length / s,
        offset_m=length / 2,
    )
    assert inside and bool(ref_inside[0])
    np.testing.assert_allclose(patch, ref[0, 0].numpy(), atol=1e-5)


def test_a_square_over_the_map_edge_is_not_inside():
    heights = _map(lambda x, y: 0 * x + 0 * y)
    _, inside = path_square_patch(heights, RES, (0.0, 0.0), (8.0, 5.0), (11.0, 5.0), 8)
    assert not inside
    with pytest.raises(ValueError, match="coincide"):
        path_square_patch(heights, RES, (0.0, 0.0), (8.0, 5.0), (8.0, 5.0), 8)


def test_the_six_statistics_of_a_tilted_plane_in_closed_form():
    # h = 0.2 x + 0.1 y, path heading north: forward slope 0.1, slope toward the robot's
    # left (west) -0.2, mean = the height at the square's centre (2, 4.5) = 0.85.
    heights = _map(lambda x, y: 0.2 * x + 0.1 * y)
    s = 30
    patch, _ = path_square_patch(heights, RES, (0.0, 0.0), (2.0, 3.0), (2.0, 6.0), s)
    stats = heightmap_stats_absolute(torch.from_numpy(patch)[None, None], 3.0 / s)[0].double()
    var_h = (0.1**2 + 0.2**2) * (3.0**2 / 12) * (1 - 1 / s**2)  # discrete uniform grid
    np.testing.assert_allclose(
        stats.numpy(), [0.85, var_h, 0.1, 0.0, -0.2, 0.0], atol=2e-5, rtol=1e-4
    )


def _seg(outcome, t_start=1.0, duration=3.2, **kw):
    return {
        "index": 4,
        "driver": "manta_thesis_trials",
        "outcome": outcome,
        "t_start": t_start,
        "t_end": t_start + duration,
        "time_limit_s": 10.0,
        "start_xy": [1.0, 2.0],
        "goal_xy": [4.0, 2.0],
        "end_xy": [3.9, 2.1],
        **kw,
    }


@pytest.mark.parametrize(
    ("outcome", "duration", "expected"),
    [
        ("reached", 3.2, True),
        ("reached", 10.0, True),  # entered the area of interest at the limit
        ("reached", 10.2, False),  # after the limit
        ("timeout", 10.0, False),
        ("stuck", 4.0, False),
        ("capsized", 1.5, False),
        ("unknown", 2.0, None),  # left the map: not judged
    ],
)
def test_the_label_is_reached_within_the_limit(outcome, duration, expected):
    assert trial_label(_seg(outcome, duration=duration)) is expected


def test_the_label_rule_names_a_bad_segment():
    with pytest.raises(ValueError, match="segment 4: outcome 'flipped'"):
        trial_label(_seg("flipped"))
    seg = _seg("reached")
    del seg["time_limit_s"]
    with pytest.raises(ValueError, match="segment 4: no 'time_limit_s'"):
        trial_label(seg)
    assert trial_label(seg, time_limit_s=3.0) is False  # 3.2 s > 3 s
    assert trial_from_segment(_seg("unknown")) is None
    run = trial_from_segment(_seg("reached", duration=2.5))
    assert run == MantaThesisTrial(True, 2.5, (4.0, 2.0), (1.0, 2.0), (3.9, 2.1))


def test_csv_round_trip_in_table_1_form(tmp_path):
    runs = [
        MantaThesisTrial(True, 2.9, (0.61, -0.4), (0.58, -0.1), (0.6, -0.35)),
        MantaThesisTrial(False, 10.0, (1 / 3, -2.0000000001), (-4.123456789, 3e-7), (0.0, -0.0)),
        MantaThesisTrial(True, 3.049999999, (3.1, 4.2), (0.1, 1.2), (3.0, 4.15)),
    ]
    path = write_trials_csv(tmp_path / "runs.csv", runs)
    text = path.read_text()
    assert text.splitlines()[0] == HEADER
    assert text.splitlines()[1] == '1,2.9,"0.61, -0.4","0.58, -0.1","0.6, -0.35"'
    assert read_trials_csv(path) == runs
    assert not [p for p in tmp_path.iterdir() if p.name != "runs.csv"]  # no temporary left
    assert read_trials_csv(write_trials_csv(tmp_path / "empty.csv", [])) == []


def test_csv_reader_reads_table_1_rows_and_names_bad_fields(tmp_path):
    good = tmp_path / "table1.csv"
    good.write_text(
        'TRAVERSED,ELAPSED_TIME(s),"GOAL(x,y)","R_I(x,y)","R_F(x,y)"\n'
        '1,2.90,"0.61, -0.40","0.58, -0.10","0.60, -0.35"\n'
        '0,10.00,"0.38, -0.56","0.64, -0.70","0.55, -0.63"\n'
    )
    first, second = read_trials_csv(good)
    assert first == MantaThesisTrial(True, 2.9, (0.61, -0.4), (0.58, -0.1), (0.6, -0.35))
    assert second.traversed is False and second.elapsed_s == 10.0
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + '\n1,2.9,"0.61","0.58, -0.1","0.6, -0.35"\n')
    with pytest.raises(ValueError, match=r"bad.csv: line 2, column GOAL\(x,y\): expected 'x, y'"):
        read_trials_csv(bad)
    bad.write_text(HEADER + '\nyes,2.9,"1, 2","1, 2","1, 2"\n')
    with pytest.raises(ValueError, match="line 2, column TRAVERSED: expected 0 or 1"):
        read_trials_csv(bad)
    bad.write_text("TRAVERSED,ELAPSED_TIME(s),GOAL(x,y)\n")  # unquoted: 5 fields, wrong names
    with pytest.raises(ValueError, match="line 1: expected the header"):
        read_trials_csv(bad)
