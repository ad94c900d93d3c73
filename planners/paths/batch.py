"""The compiled backend's whole-batch pipeline: steps 1-4 of :mod:`planners.rrt` for N
start/goal pairs in one call (:func:`sample_batch`; :func:`sample_padded` spreads the plans over
threads, each running :func:`sample_rows` with the GIL released), step 1 alone
(:func:`raw_batch`), steps 2-3 and 4 alone for the benchmark's stage breakdown
(:func:`smooth_batch`, :func:`walk_batch`), and :func:`pad_paths`.

The batch kernels take ``params`` = float64 (range, goal_bias, goal_tolerance, speed,
shortcut_range_ratio, smooth_fraction) and ``iparams`` = int64 (max_iterations, shortcut,
smooth_iterations), as :class:`planners.rrt.PathSampler` builds them, the map's
``bounds = (x0, y0, x1, y1)`` and its :class:`~pursuit_env.city_arrays.CityArrays`.  Plan k of
a batch draws its random numbers from stream k of the batch's seed (:mod:`planners.paths.rng`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np

from planners.paths.polyline import copy_rows
from planners.paths.rng import seed_stream, uniform01
from planners.paths.rrt_kernel import RRTParams, plan_path
from planners.paths.simplify import smooth_path
from planners.paths.walk import MAX_REPLANS, escape_move, walk_on_path, walk_path
from pursuit_env.city_arrays import CityArrays, with_scratch
from pursuit_env.threads import run_blocks

__all__ = [
    "RowSeeds",
    "pad_paths",
    "raw_batch",
    "sample_batch",
    "sample_padded",
    "sample_rows",
    "smooth_batch",
    "walk_batch",
]


# inline="always" (here, on _one_path, plan_path and smooth_path): numba compiles each kernel
# into a library holding a copy of every kernel it calls, optimized and turned into machine code
# again. Glue called once per plan is typed into its caller instead: a first plan compiles less
# (measured in results/README.md, "Compiling"), and the machine code does the same work.
@numba.njit(cache=True, inline="always")
def _walk_some_plan(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """Up to ``1 + MAX_REPLANS`` plans until one can be walked (the OMPL backend's
    ``_walk_some_plan``): (walk or empty, last smoothed polyline, rejected plans, found)."""
    step, goal_bias, tolerance, speed, ratio, fraction = (
        params[0], params[1], params[2], params[3], params[4], params[5],
    )  # fmt: skip
    max_iterations, shortcut, smooth_iterations = iparams[0], iparams[1] != 0, iparams[2]
    rrt = RRTParams(step, goal_bias, tolerance)
    rejected = 0
    poly = np.empty((0, 2))
    for _ in range(MAX_REPLANS + 1):
        raw, _, found = plan_path(sx, sy, gx, gy, max_iterations, bounds, rrt, ca, state)
        if not found:
            return np.empty((0, 2)), poly, rejected, False
        u = np.empty(4 * raw.shape[0])
        for i in range(u.shape[0]):
            u[i] = uniform01(state)
        poly = smooth_path(raw, u, shortcut, ratio, smooth_iterations, fraction, ca)
        w = walk_path(poly, speed, bounds, ca)
        if w.shape[0] > 0:
            return w, poly, rejected, True
        rejected += 1
    return np.empty((0, 2)), poly, rejected, True


@numba.njit(cache=True, inline="always")
def _one_path(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, int, int, bool]:
    """Plan, shortcut, smooth and walk one path (the OMPL backend's ``_one_path``):
    (walk, rejected plans, irregular steps, found).

    The walk from the start, then (when no plan from there could be walked) one from the
    escape move's end, then the fallback walk along the first attempt's last polyline.  One
    call site of the inlined :func:`_walk_some_plan` in a loop of two attempts: numba types an
    inlined function once per call site."""
    px, py = sx, sy
    first_poly = np.empty((0, 2))
    rejected = 0
    for attempt in range(2):
        w, poly, rej, found = _walk_some_plan(px, py, gx, gy, params, iparams, bounds, ca, state)
        rejected += rej
        if not found:
            return w, rejected, 0, False
        if attempt == 0:
            first_poly = poly
            if w.shape[0] > 0:
                return w, rejected, 0, True
            ok, px, py = escape_move(sx, sy, gx, gy, params[3], bounds, ca)
            if not ok:
                break
        elif w.shape[0] > 0:
            out = np.empty((w.shape[0] + 1, 2))
            out[0, 0], out[0, 1] = sx, sy
            copy_rows(out, 1, w, 0, w.shape[0])
            return out, rejected, 0, True
    w, irregular = walk_on_path(first_poly, params[3], ca)
    return w, rejected, irregular, True


@numba.njit(cache=True)
def _append(flat: np.ndarray, used: int, path: np.ndarray) -> np.ndarray:
    """``flat`` with ``path`` written at row ``used`` (grown by doubling when full)."""
    need = used + path.shape[0]
    if need > flat.shape[0]:
        grown = np.empty((max(2 * flat.shape[0], need), 2))
        copy_rows(grown, 0, flat, 0, used)
        flat = grown
    copy_rows(flat, used, path, 0, path.shape[0])
    return flat


@numba.njit(cache=True)
def sample_batch(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray, int, int, int]:
    """The compiled backend's whole pipeline for N start/goal pairs in one call.

    ``params`` = (range, goal_bias, goal_tolerance, speed, shortcut_range_ratio,
    smooth_fraction), ``iparams`` = (max_iterations, shortcut, smooth_iterations).  Plan k draws
    its random numbers from stream k of ``seed``.  Returns (positions of all walks stacked,
    offsets (N + 1), rejected plans, irregular steps, index of the first pair without a path
    or -1); the walks stop at that pair.
    """
    n = a.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    flat = np.empty((max(32 * n, 32), 2))
    state = np.empty(4, dtype=np.uint64)
    rejected = 0
    irregular = 0
    for k in range(n):
        seed_stream(state, seed, k)
        w, rej, irr, found = _one_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], params, iparams, bounds, ca, state,
        )  # fmt: skip
        rejected += rej
        irregular += irr
        if not found:
            return flat[: offsets[k]], offsets[: k + 1], rejected, irregular, k
        flat = _append(flat, offsets[k], w)
        offsets[k + 1] = offsets[k] + w.shape[0]
    return flat[: offsets[n]], offsets, rejected, irregular, -1


class PaddedPlans(NamedTuple):
    """The output of :func:`sample_rows`, one row per plan: ``paths`` ``(N, n_steps, 2)``, and
    per plan the ``rejected`` plans (int64), the ``irregular`` steps (int64) and whether a path
    was ``found`` (bool)."""

    paths: np.ndarray
    rejected: np.ndarray
    irregular: np.ndarray
    found: np.ndarray


class RowSeeds(NamedTuple):
    """Per-plan random streams for :func:`sample_padded`: plan k draws from stream
    ``streams[k]`` (int64) of ``seeds[k]`` (uint64).  One seed with streams ``0 .. N-1`` is a
    plain batch; the rows of several batches stacked, each with its own seed and streams from 0,
    plan exactly as those batches would."""

    seeds: np.ndarray
    streams: np.ndarray


@numba.njit(cache=True, nogil=True)
def sample_rows(
    a: np.ndarray,
    b: np.ndarray,
    seeds: RowSeeds,
    lo: int,
    hi: int,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
    out: PaddedPlans,
) -> None:
    """Plans ``lo`` to ``hi - 1`` of :func:`sample_padded` into rows ``lo:hi`` of ``out``
    (with scratch of its own, the GIL released: several threads may fill disjoint rows of one
    ``out`` at once).  Plan k draws from stream ``seeds.streams[k]`` of ``seeds.seeds[k]``
    (with one seed and streams ``0 .. N-1``, as in :func:`sample_batch`)."""
    n_steps = out.paths.shape[1]
    state = np.empty(4, dtype=np.uint64)
    own = with_scratch(ca)  # the segment test's scratch, one per call (thread-safe)
    for k in range(lo, hi):
        seed_stream(state, seeds.seeds[k], seeds.streams[k])
        w, r, i, ok = _one_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], params, iparams, bounds, own, state,
        )  # fmt: skip
        out.rejected[k] = r
        out.irregular[k] = i
        out.found[k] = ok
        if ok:
            m = min(w.shape[0], n_steps)
            for t in range(m):
                out.paths[k, t, 0], out.paths[k, t, 1] = w[t, 0], w[t, 1]
            for t in range(m, n_steps):
                last = w.shape[0] - 1
                out.paths[k, t, 0], out.paths[k, t, 1] = w[last, 0], w[last, 1]


_BLOCK = 8  # plans a thread takes at a time (the plans' costs vary a lot: small blocks balance)


def sample_padded(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any | RowSeeds,
    n_steps: int,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, int, int, int]:
    """:func:`sample_batch` followed by :func:`pad_paths` to ``n_steps`` rows, with the plans
    spread over ``numba.get_num_threads()`` threads (blocks of plans, each in one compiled
    call with the GIL released, :func:`sample_rows`).

    Threads rather than numba's ``prange``: the same parallelism, without a ``parallel=True``
    compile of the whole pipeline.  Plan k draws from
    stream k of ``seed`` (or, given :class:`RowSeeds`, from its own seed and stream) and writes
    only row k, so the result is the same, bit for bit, for any number of threads, and equal to
    ``pad_paths(*sample_batch(...)[:2], n_steps)``.  Returns
    (paths ``(N, n_steps, 2)``, rejected plans, irregular steps, index of the first pair without
    a path or -1); the counts cover the pairs up to and including that one, as
    :func:`sample_batch`'s.
    """
    n = a.shape[0]
    if isinstance(seed, RowSeeds):
        rows = seed
        if rows.seeds.shape != (n,) or rows.streams.shape != (n,):
            raise ValueError(f"RowSeeds must hold {n} seeds and {n} streams")
    else:
        rows = RowSeeds(np.full(n, seed, dtype=np.uint64), np.arange(n, dtype=np.int64))
    out = PaddedPlans(
        np.empty((n, n_steps, 2)),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.bool_),
    )

    def work(lo: int, hi: int) -> None:
        sample_rows(a, b, rows, lo, hi, params, iparams, bounds, ca, out)

    run_blocks(work, n, _BLOCK)
    missing = np.flatnonzero(~out.found)
    failed = int(missing[0]) if missing.size else -1
    last = n if failed < 0 else failed + 1
    return out.paths, int(out.rejected[:last].sum()), int(out.irregular[:last].sum()), failed


@numba.njit(cache=True)
def raw_batch(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Step 1 only (raw RRT paths ending exactly at the goal) for N pairs, with the same
    seeding as :func:`sample_batch` (so plan k's path is the first RRT path behind
    ``sample_batch``'s walk k).  Returns (paths stacked, offsets, motion checks per plan, index
    of the first pair without a path or -1)."""
    n = a.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    iterations = np.zeros(n, dtype=np.int64)
    flat = np.empty((max(32 * n, 32), 2))
    state = np.empty(4, dtype=np.uint64)
    rrt = RRTParams(params[0], params[1], params[2])
    for k in range(n):
        seed_stream(state, seed, k)
        raw, used, found = plan_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], iparams[0], bounds, rrt, ca, state
        )
        iterations[k] = used
        if not found:
            return flat[: offsets[k]], offsets[: k + 1], iterations[:k], k
        flat = _append(flat, offsets[k], raw)
        offsets[k + 1] = offsets[k] + raw.shape[0]
    return flat[: offsets[n]], offsets, iterations, -1


@numba.njit(cache=True)
def smooth_batch(
    flat: np.ndarray,
    offsets: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2-3 alone (shortcut and smoothing) for the raw paths ``flat[offsets[k]:offsets[k +
    1]]`` (as :func:`raw_batch` returns them), uniforms from stream k of ``seed``: the smoothed
    polylines stacked, and their offsets.  For the benchmark's stage breakdown."""
    n = offsets.shape[0] - 1
    out_off = np.zeros(n + 1, dtype=np.int64)
    out = np.empty((max(flat.shape[0], 32), 2))
    state = np.empty(4, dtype=np.uint64)
    for k in range(n):
        seed_stream(state, seed, k)
        raw = flat[offsets[k] : offsets[k + 1]]
        u = np.empty(4 * raw.shape[0])
        for i in range(u.shape[0]):
            u[i] = uniform01(state)
        poly = smooth_path(raw, u, iparams[1] != 0, params[4], iparams[2], params[5], ca)
        out = _append(out, out_off[k], poly)
        out_off[k + 1] = out_off[k] + poly.shape[0]
    return out[: out_off[n]], out_off


@numba.njit(cache=True)
def walk_batch(
    flat: np.ndarray,
    offsets: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> int:
    """Step 4 alone (the constant-speed walk) of the polylines ``flat[offsets[k]:offsets[k +
    1]]``; returns how many could be walked.  For the benchmark's stage breakdown."""
    walked = 0
    for k in range(offsets.shape[0] - 1):
        w = walk_path(flat[offsets[k] : offsets[k + 1]], speed, bounds, ca)
        walked += w.shape[0] > 0
    return walked


@numba.njit(cache=True)
def pad_paths(flat: np.ndarray, offsets: np.ndarray, n_steps: int) -> np.ndarray:
    """(N, n_steps, 2): path k = ``flat[offsets[k]:offsets[k + 1]]`` cut to n_steps rows or
    held at its last row."""
    n = offsets.shape[0] - 1
    out = np.empty((n, n_steps, 2))
    for k in range(n):
        lo, hi = offsets[k], offsets[k + 1]
        m = min(hi - lo, n_steps)
        for t in range(m):
            out[k, t, 0], out[k, t, 1] = flat[lo + t, 0], flat[lo + t, 1]
        for t in range(m, n_steps):
            out[k, t, 0], out[k, t, 1] = flat[hi - 1, 0], flat[hi - 1, 1]
    return out
