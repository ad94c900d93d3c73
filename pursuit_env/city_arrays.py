"""One city's arrays for compiled code, bundled: :class:`CityArrays`.

Kernels take one :class:`CityArrays` instead of the loose ``edges, starts, bboxes, touches``
(the city's edge list, the first edge of each building, the buildings' bounding boxes and the
segment test's scratch), with the city's spatial index, its signed clearance grid
(:mod:`pursuit_env.clearance`, built once per city and process).  It is a ``NamedTuple``, so
numba passes it as one value and reads its fields at no cost.  Its scratch is per thread:
:func:`with_scratch` gives a copy with scratch of its own (the city's read-only arrays shared).

The geometry on it (the exact segment test :func:`pursuit_env.geometry.segment_blocked`, the
point tests) lives in :mod:`pursuit_env.geometry`, which imports this module.
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numba
import numpy as np

from pursuit_env.city import City, CityError
from pursuit_env.clearance import clearance_grid, empty_clearance

__all__ = ["CityArrays", "city_arrays", "clearance_of", "scan_only", "with_scratch"]


class CityArrays(NamedTuple):
    """``edges`` (E, 4), ``starts`` (n_buildings + 1,), ``bboxes`` (n_buildings, 4): the city's
    ``edges``, ``building_edge_start`` and ``building_bboxes`` (read-only, float64 / int64);
    ``touches`` (E + 2,): the segment test's scratch (writable, one per thread); ``clear`` and
    ``frame``: the clearance grid's values and frame (:func:`pursuit_env.clearance.clearance_grid`,
    read-only; :func:`pursuit_env.clearance.empty_clearance` for none)."""

    edges: np.ndarray
    starts: np.ndarray
    bboxes: np.ndarray
    touches: np.ndarray
    clear: np.ndarray
    frame: np.ndarray


# one grid per city object and process (a City compares by identity)
_GRIDS: weakref.WeakKeyDictionary[City, tuple[np.ndarray, np.ndarray]] = weakref.WeakKeyDictionary()


def clearance_of(city: City) -> tuple[np.ndarray, np.ndarray]:
    """``city``'s clearance grid (values, frame), built on first use and kept while the city
    lives.  Raises :class:`~pursuit_env.city.CityError` as :func:`city_arrays` does."""
    grid = _GRIDS.get(city)
    if grid is None:
        _check(city)
        grid = clearance_grid(city.edges, city.building_edge_start, city.bounds)
        _GRIDS[city] = grid
    return grid


def city_arrays(city: City) -> CityArrays:
    """The :class:`CityArrays` of ``city``, with fresh scratch.

    Raises :class:`~pursuit_env.city.CityError`, naming the city, for arrays no kernel can use:
    bounds of zero or non-finite area, non-finite building edges.  (A zero-length edge, from a
    repeated vertex, is harmless: the exact tests ignore it.)
    """
    clear, frame = clearance_of(city)
    edges = city.edges
    return CityArrays(
        edges,
        city.building_edge_start,
        city.building_bboxes,
        np.empty(edges.shape[0] + 2),
        clear,
        frame,
    )


def scan_only(ca: CityArrays) -> CityArrays:
    """``ca`` without its clearance grid: every segment test scans the buildings (the brute
    force the grid's answers must equal; benchmarks and tests compare the two)."""
    clear, frame = empty_clearance()
    return ca._replace(clear=clear, frame=frame)


def _check(city: City) -> None:
    x0, y0, x1, y1 = (float(v) for v in city.bounds)
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or not (x1 > x0 and y1 > y0):
        raise CityError(f"city {city.name!r}: bounds {city.bounds} have zero or non-finite area")
    if not np.isfinite(city.edges).all():
        raise CityError(f"city {city.name!r}: non-finite building edges")


@numba.njit(cache=True)
def with_scratch(ca: CityArrays) -> CityArrays:
    """``ca`` with scratch of its own (for one thread); the city's arrays are shared."""
    return CityArrays(
        ca.edges, ca.starts, ca.bboxes, np.empty(ca.touches.shape[0]), ca.clear, ca.frame
    )
