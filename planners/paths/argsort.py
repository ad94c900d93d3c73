"""An argsort that orders every input as numba's ``np.argsort`` does, as a leaf kernel.

The walk's corner search (:func:`planners.paths.walk._alternatives`) orders its candidates by
progress with an argsort.  numba's ``np.argsort`` (kind ``"quicksort"``) compiles its generic
quicksort (``numba/misc/quicksort.py``) with every first use, which costs about a second of a
cold start.  :func:`quick_argsort` is the same algorithm written for float64 keys: an
insertion sort below 15 elements; above, a partition around the median of the first, middle
and last keys, the larger side pushed on a stack and the smaller one partitioned further; the
comparison of numba's float sorts (``a < b``, NaN last).  It makes the same swaps in the same
order, so it gives the same permutation for every input, ties and NaNs included
(``tests/test_argsort.py`` compares the two).  It allocates nothing: the caller passes the
output and the stack.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = ["STACK_ROWS", "quick_argsort"]

_SMALL = 15  # below this many elements: insertion sort (numba's SMALL_QUICKSORT)
STACK_ROWS = 64  # (low, high) rows of the stack: enough for 2**64 elements (smaller side first)


@numba.njit(**LEAF)
def _lt(a: float, b: float) -> bool:
    """numba's float order: ``a < b``, NaN after every number."""
    return a < b or (math.isnan(b) and not math.isnan(a))


@numba.njit(**LEAF)
def _insertion(keys: np.ndarray, order: np.ndarray, low: int, high: int) -> None:
    """Insertion sort of ``order[low:high + 1]`` by ``keys`` (inclusive bounds)."""
    if high <= low:
        return
    for i in range(low + 1, high + 1):
        k = order[i]
        v = keys[k]
        j = i
        while j > low and _lt(v, keys[order[j - 1]]):
            order[j] = order[j - 1]
            j -= 1
        order[j] = k


@numba.njit(**LEAF)
def _partition(keys: np.ndarray, order: np.ndarray, low: int, high: int) -> int:
    """Partition ``order[low:high + 1]`` around the median of its first, middle and last keys;
    returns the pivot's final index."""
    mid = (low + high) >> 1
    if _lt(keys[order[mid]], keys[order[low]]):
        order[low], order[mid] = order[mid], order[low]
    if _lt(keys[order[high]], keys[order[mid]]):
        order[high], order[mid] = order[mid], order[high]
    if _lt(keys[order[mid]], keys[order[low]]):
        order[low], order[mid] = order[mid], order[low]
    pivot = keys[order[mid]]
    order[high], order[mid] = order[mid], order[high]
    i = low
    j = high - 1
    while True:
        while i < high and _lt(keys[order[i]], pivot):
            i += 1
        while j >= low and _lt(pivot, keys[order[j]]):
            j -= 1
        if i >= j:
            break
        order[i], order[j] = order[j], order[i]
        i += 1
        j -= 1
    order[i], order[high] = order[high], order[i]
    return i


@numba.njit(**LEAF)
def quick_argsort(keys: np.ndarray, n: int, order: np.ndarray, stack: np.ndarray) -> None:
    """Write into ``order[:n]`` the permutation that ``np.argsort(keys[:n])`` gives in numba.
    ``stack``: int64 scratch of :data:`STACK_ROWS` x 2."""
    for i in range(n):
        order[i] = i
    if n < 2:
        return
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top > 0:
        top -= 1
        low, high = stack[top, 0], stack[top, 1]
        while high - low >= _SMALL:
            i = _partition(keys, order, low, high)
            if high - i > i - low:  # the right side is larger: pushed
                if high > i:
                    stack[top, 0], stack[top, 1] = i + 1, high
                    top += 1
                high = i - 1
            else:
                if i > low:
                    stack[top, 0], stack[top, 1] = low, i - 1
                    top += 1
                low = i + 1
        _insertion(keys, order, low, high)
