"""``planners.paths.argsort.quick_argsort`` gives numba's ``np.argsort`` permutation for every
input: random keys, many ties, sorted and reversed runs, NaNs and signed zeros, sizes across the
insertion-sort threshold."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from planners.paths.argsort import STACK_ROWS, quick_argsort


@numba.njit(cache=True)
def _numba_argsort(keys: np.ndarray) -> np.ndarray:
    return np.argsort(keys)


def _keys(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "random":
        return rng.random(n)
    if kind == "ties":
        return rng.integers(0, 4, n).astype(np.float64)
    if kind == "descending":
        return np.sort(rng.integers(0, 20, n).astype(np.float64))[::-1].copy()
    if kind == "ascending":
        return np.sort(rng.random(n))
    keys = rng.integers(-2, 3, n).astype(np.float64)  # "special": NaN, -0.0, 0.0, inf
    keys[rng.random(n) < 0.2] = np.nan
    keys[rng.random(n) < 0.1] = -0.0
    keys[rng.random(n) < 0.05] = -np.inf
    return keys


@pytest.mark.parametrize("kind", ["random", "ties", "descending", "ascending", "special"])
def test_quick_argsort_is_numbas_argsort(kind: str) -> None:
    rng = np.random.default_rng(len(kind))
    stack = np.empty((STACK_ROWS, 2), dtype=np.int64)
    sizes = [*range(0, 40), *rng.integers(40, 400, 160).tolist()]
    for n in sizes:
        keys = _keys(rng, n, kind)
        order = np.full(n, -1, dtype=np.int64)
        quick_argsort(keys, n, order, stack)
        np.testing.assert_array_equal(order, _numba_argsort(keys), err_msg=f"{kind}, n = {n}")


def test_quick_argsort_reads_only_the_first_n_keys() -> None:
    keys = np.array([3.0, 1.0, 2.0, -5.0, -9.0])
    order = np.full(5, -1, dtype=np.int64)
    quick_argsort(keys, 3, order, np.empty((STACK_ROWS, 2), dtype=np.int64))
    assert order.tolist() == [1, 2, 0, -1, -1]
