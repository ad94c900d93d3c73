"""The compiled RRT backend samples the same distribution as OMPL's RRT (issue 10, item 3).

Two-sample tests (``scripts/rrt_equivalence.py``) per start/goal pair, 6 landmark pairs on
Bremen and 2 on the hand-made ``two_city``: KS on the raw RRT length, the iterations to solve
and the walked length, chi-square on the route signature (which side of each building), at the
Bonferroni-corrected level alpha / (4 x 8) with alpha = 0.01.  Fixed seeds: deterministic.  The
same tests reject a backend whose goal bias differs (they can fail).  Also: the compiled
backend's random numbers are xoshiro256** (checked against a pure-Python reference).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planners.compile_notice import COMPILE_NOTICE
from planners.experiments.equivalence import (
    BREMEN_PAIRS,
    TWO_CITY_PAIRS,
    compare,
    route_signatures,
)
from planners.paths.rng import next_u64, seed_stream, uniform01
from planners.paths.rrt_kernel import RRTParams, rrt_query
from planners.rrt import PathSampler, RRTConfig
from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import city_arrays
from pursuit_env.geometry import any_blocked


def _pairs(two_city: City) -> dict:
    return {"bremen": (load_city("bremen"), BREMEN_PAIRS), "two": (two_city, TWO_CITY_PAIRS)}


def _assert_same(result: dict) -> None:
    assert len(result["rows"]) == 8
    assert {"A->I", "E->I", "J->B"} <= {r["pair"] for r in result["rows"]}
    bad = [
        (r["city"], r["pair"], k, r[f"{k}_p"])
        for r in result["rows"]
        for k in ("raw_length", "iterations", "walk_length", "routes")
        if r[f"{k}_p"] < result["bonferroni_level"]
    ]
    assert not bad, bad
    assert result["same_distribution"]


def test_backends_sample_the_same_distribution(two_city: City) -> None:
    """Small N (200 plans per backend per pair): large differences would show here already."""
    _assert_same(compare(200, seed=0, pairs=_pairs(two_city)))


@pytest.mark.slow
def test_backends_sample_the_same_distribution_large_n(two_city: City) -> None:
    """N = 1,500 plans per backend per pair."""
    _assert_same(compare(1500, seed=1, pairs=_pairs(two_city)))


def test_the_comparison_detects_a_different_goal_bias(two_city: City) -> None:
    """Power: the compiled backend at goal bias 0.5 against OMPL at 0.25 (the paper's) is
    rejected by the same tests at the same N (more goal samples, fewer iterations)."""
    configs = {"compiled": RRTConfig(goal_bias=0.5), "ompl": RRTConfig()}
    pairs = {"bremen": (load_city("bremen"), BREMEN_PAIRS[:2])}
    result = compare(200, seed=0, configs=configs, pairs=pairs)
    assert not result["same_distribution"]
    assert all(r["iterations_p"] < result["bonferroni_level"] for r in result["rows"])


def test_route_signature_tells_the_sides_of_a_building(square_city: City) -> None:
    """Around the central square: over vs under (W -> E), left vs right (S -> N)."""
    over = np.array([[0.1, 0.5], [0.3, 0.7], [0.7, 0.7], [0.9, 0.5]])
    over2 = np.array([[0.1, 0.5], [0.5, 0.8], [0.9, 0.5]])
    under = np.array([[0.1, 0.5], [0.3, 0.3], [0.7, 0.3], [0.9, 0.5]])
    left = np.array([[0.5, 0.1], [0.3, 0.3], [0.3, 0.7], [0.5, 0.9]])
    right = np.array([[0.5, 0.1], [0.7, 0.3], [0.7, 0.7], [0.5, 0.9]])
    sig = route_signatures(square_city, [over, over2, under, left, right])
    assert sig[0] == sig[1] != sig[2]
    assert sig[3] != sig[4]
    assert all(len(s) == 1 for s in sig)


# -- the random number generator ---------------------------------------------------------------
def _xoshiro_reference(state: list[int], n: int) -> list[int]:
    """xoshiro256** (Blackman & Vigna) in pure Python."""
    mask = (1 << 64) - 1
    s = list(state)
    out = []

    def rotl(x: int, k: int) -> int:
        return ((x << k) | (x >> (64 - k))) & mask

    for _ in range(n):
        out.append((rotl((s[1] * 5) & mask, 7) * 9) & mask)
        t = (s[1] << 17) & mask
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
    return out


def test_xoshiro_matches_the_reference_and_streams_differ() -> None:
    state = np.empty(4, dtype=np.uint64)
    seed_stream(state, np.uint64(12345), 0)
    start = [int(v) for v in state]
    got = [int(next_u64(state)) for _ in range(20)]
    assert got == _xoshiro_reference(start, 20)
    other = np.empty(4, dtype=np.uint64)
    seed_stream(other, np.uint64(12345), 1)
    assert [int(v) for v in other] != start
    u = np.array([uniform01(state) for _ in range(20_000)])
    assert ((u >= 0.0) & (u < 1.0)).all()
    assert abs(u.mean() - 0.5) < 5 * (1 / 12 / len(u)) ** 0.5  # 5 sd


def test_plan_raw_is_the_rrt_path_behind_the_walk(two_city: City) -> None:
    """Compiled backend: with shortcut and smoothing off, the walk follows plan_raw's path
    (same stream per plan); plan_raw's contract holds for both backends."""
    for backend in ("compiled", "ompl"):
        sampler = PathSampler(two_city, backend=backend)  # type: ignore[arg-type]
        raw = sampler.plan_raw("W", ["E", "N", "W"], 3)
        assert len(raw.paths) == 3 and raw.iterations.shape == (3,)
        for p, goal in zip(raw.paths, ["E", "N", "W"], strict=True):
            np.testing.assert_array_equal(p[0], two_city.landmark("W"))
            np.testing.assert_array_equal(p[-1], two_city.landmark(goal))
        assert raw.iterations[2] == 0 and len(raw.paths[2]) == 1  # start == goal
        for k in range(2):  # one iteration per tree node after the root; the goal appended
            assert raw.iterations[k] >= len(raw.paths[k]) - 2
    plain = PathSampler(two_city, RRTConfig(shortcut=False, smooth_iterations=0))
    raw = plain.plan_raw("W", ["E"] * 5, 4)
    walks = plain.sample_many("W", ["E"] * 5, None, 4)
    for p, w in zip(raw.paths, walks, strict=True):
        # the walk ends where the raw path ends and is about as long (chords cut corners)
        np.testing.assert_array_equal(w[-1], p[-1])
        length = np.hypot(*np.diff(p, axis=0).T).sum()
        assert len(w) - 1 <= length / plain.config.speed + 2


# -- first-call compile notice -----------------------------------------------------------------
@pytest.mark.slow
def test_compile_notice_once_on_a_cold_cache_and_never_when_warm(tmp_path: Path) -> None:
    code = "from planners.rrt import PathSampler\nPathSampler('bremen').sample('A', 'B', rng=0)\n"
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    for expect in (1, 0):  # cold cache, then warm
        res = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
        )
        assert res.returncode == 0, res.stderr
        assert res.stderr.count(COMPILE_NOTICE) == expect, res.stderr
        assert res.stdout == ""


# -- the compiled RRT against a line-by-line Python transcription of OMPL's RRT::solve ----------
def _reference_rrt(city: City, start, goal, budget: int, cfg: RRTConfig, state: np.ndarray):
    """OMPL's loop in plain Python: brute-force nearest node, same random numbers."""
    lox, loy, hix, hiy = city.bounds
    edges, starts, bboxes = city.edges, city.building_edge_start, city.building_bboxes
    touches = np.empty(edges.shape[0] + 2)
    nodes, parent = [tuple(start)], [-1]
    for it in range(1, budget + 1):
        if uniform01(state) < cfg.goal_bias:
            r = (goal[0], goal[1])
        else:
            r = ((hix - lox) * uniform01(state) + lox, 0.0)
            r = (r[0], (hiy - loy) * uniform01(state) + loy)
        d2 = [(x - r[0]) ** 2 + (y - r[1]) ** 2 for x, y in nodes]
        k = int(np.argmin(d2))  # first of equal distances
        nx, ny = nodes[k]
        d = np.sqrt((nx - r[0]) * (nx - r[0]) + (ny - r[1]) * (ny - r[1]))
        if d > cfg.range:
            t = cfg.range / d
            new = (nx + (r[0] - nx) * t, ny + (r[1] - ny) * t)
        else:
            new = r
        if any_blocked(nx, ny, new[0], new[1], edges, starts, bboxes, touches):  # brute force
            continue
        nodes.append(new)
        parent.append(k)
        gx, gy = goal
        if (
            np.sqrt((new[0] - gx) * (new[0] - gx) + (new[1] - gy) * (new[1] - gy))
            <= cfg.goal_tolerance
        ):
            chain, j = [], len(nodes) - 1
            while j >= 0:
                chain.append(nodes[j])
                j = parent[j]
            return np.array(chain[::-1]), it
    return np.empty((0, 2)), budget


def test_compiled_rrt_is_the_ompl_loop_step_by_step() -> None:
    """Bit for bit against the Python transcription, on queries large enough for the grid
    nearest-node search (trees of hundreds of nodes) and on one that runs out of budget."""
    city = load_city("bremen")
    cfg = RRTConfig()
    bounds = np.array(city.bounds, dtype=np.float64)
    index = city_arrays(city)
    big = 0
    queries = [("A", "I", 40)] + [
        (("F", "A", "E", "J")[k % 4], ("A", "I", "I", "B")[k % 4], 5000) for k in range(60)
    ]
    for k, (s, g, budget) in enumerate(queries):
        if big >= 3:
            break
        start, goal = city.landmark(s), city.landmark(g)
        st1 = np.empty(4, dtype=np.uint64)
        seed_stream(st1, np.uint64(77), k)
        st2 = st1.copy()
        got, it = rrt_query(
            start[0], start[1], goal[0], goal[1], budget, bounds,
            RRTParams(cfg.range, cfg.goal_bias, cfg.goal_tolerance), index, st1,
        )  # fmt: skip
        ref, ref_it = _reference_rrt(city, start, goal, budget, cfg, st2)
        assert it == ref_it
        np.testing.assert_array_equal(got, ref)
        np.testing.assert_array_equal(st1, st2)  # the same random numbers were drawn
        big += it > 1000
    assert big >= 3  # the grid search was exercised (trees of well over 64 nodes)
