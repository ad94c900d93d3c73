"""The buildings by grid cell (pursuit_env.building_grid): every building is listed in the cells
its box meets, and the segment test that looks only at the buildings of a segment's cells
gives the scan of every building's booleans, bit for bit, on random, grazing, touching and
collinear segments in four cities, also for segments that leave the bounds."""

from __future__ import annotations

import numpy as np
import pytest
from test_clearance import _city, _segments

from pursuit_env.building_grid import (
    CELLS,
    building_grid,
    cell_of,
    empty_building_grid,
)
from pursuit_env.city import load_city
from pursuit_env.city_arrays import city_arrays, scan_only
from pursuit_env.clearance import empty_clearance
from pursuit_env.geometry import _blocked_kernel


@pytest.mark.parametrize("name", ["bremen", "two", "holed", "far"])
def test_the_cells_give_the_scan_s_booleans(name, two_city):
    """1.2e5 segments per city, and the same segments stretched 3 times about the bounds'
    centre (many leave the bounds): the test through the cells (clearance grid off, so that
    the cells decide every segment) equals the scan of every building."""
    city = _city(name, two_city)
    ca = city_arrays(city)
    clear, frame = empty_clearance()
    cells_only = ca._replace(clear=clear, frame=frame)
    a, b = _segments(city, np.random.default_rng(5), 20_000)
    x0, y0, x1, y1 = city.bounds
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    for aa, bb in ((a, b), (mid + 3 * (a - mid), mid + 3 * (b - mid))):
        aa, bb = np.ascontiguousarray(aa), np.ascontiguousarray(bb)
        got = _blocked_kernel(aa, bb, cells_only)
        scan = _blocked_kernel(aa, bb, scan_only(ca))
        assert np.array_equal(got, scan)
        assert 0 < scan.sum() < len(scan)


def test_non_finite_segments_take_the_scan():
    """A segment with a NaN or infinite end is not located in the cells: the scan decides it,
    as without the grid."""
    ca = city_arrays(load_city("bremen"))
    clear, frame = empty_clearance()
    cells_only = ca._replace(clear=clear, frame=frame)
    a = np.array([[0.1, 0.1], [np.nan, 0.2], [0.3, np.inf], [-np.inf, 0.5]])
    b = np.array([[0.9, 0.9], [0.5, 0.5], [0.3, 0.4], [0.6, 0.5]])
    np.testing.assert_array_equal(
        _blocked_kernel(a, b, cells_only), _blocked_kernel(a, b, scan_only(ca))
    )


def test_every_building_is_listed_in_the_cells_its_box_meets():
    """Each building's cell range is that of its box's corners, it is listed in exactly those
    cells (each once), and the cell of a coordinate never decreases as it grows."""
    city = load_city("bremen")
    g = building_grid(city.building_bboxes, city.bounds)
    x0, y0, inv, nx, ny = g.frame
    nx, ny = int(nx), int(ny)
    assert max(nx, ny) == CELLS
    for k, (bx0, by0, bx1, by1) in enumerate(city.building_bboxes):
        cx0, cy0, cx1, cy1 = g.cells[k]
        assert (cx0, cy0) == (cell_of(bx0, x0, inv, nx), cell_of(by0, y0, inv, ny))
        assert (cx1, cy1) == (cell_of(bx1, x0, inv, nx), cell_of(by1, y0, inv, ny))
        listed = {c for c in range(nx * ny) if k in g.items[g.start[c] : g.start[c + 1]]}
        want = {cy * nx + cx for cy in range(cy0, cy1 + 1) for cx in range(cx0, cx1 + 1)}
        assert listed == want
    for c in range(nx * ny):
        cell = list(g.items[g.start[c] : g.start[c + 1]])
        assert cell == sorted(set(cell))
    xs = np.sort(np.random.default_rng(1).uniform(-0.5, 1.5, 5000))
    got = [cell_of(float(v), x0, inv, nx) for v in xs]
    assert got == sorted(got) and got[0] == 0 and got[-1] == nx - 1


def test_no_grid_and_bad_cells():
    g = empty_building_grid()
    assert g.frame[3] == 0 and not g.frame.flags.writeable
    with pytest.raises(ValueError, match="cells must be >= 1"):
        building_grid(np.zeros((1, 4)), (0.0, 0.0, 1.0, 1.0), cells=0)


def test_the_grid_is_small():
    """Bremen's grid holds a few hundred building entries (the index's memory is reported by
    the RRT benchmark beside the clearance grid's)."""
    g = city_arrays(load_city("bremen")).blocks
    assert sum(a.nbytes for a in g) < 20_000
