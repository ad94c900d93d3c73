"""Contract tests of the RRT path sampler (planners.rrt): exact, constant-speed, seeded paths.

Every contract test runs on both backends (``compiled``, the default, and ``ompl``).

Paths are checked independently of the project's compiled kernels, with shapely: a move is
"inside a building" when its segment intersects the buildings' union shrunk by 1e-9
(``footprint.buffer(-1e-9)``); running along a wall or grazing a corner is allowed (the
planner's exact rule), and 1e-9 leaves room for floating-point rounding of such contacts.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from helpers import run_script
from shapely.geometry import Point, Polygon

from planners.paths.rng import seed_stream
from planners.paths.rrt_kernel import RRTParams, rrt_query
from planners.rrt import BACKENDS, PathSampler, PlanningError, RRTConfig
from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import city_arrays

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
SPEED = RRTConfig().speed


# -- helpers -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bremen() -> City:
    return load_city("bremen")


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="module")
def sampler(bremen: City, backend: str) -> PathSampler:
    """A Bremen sampler, warmed up: numba compiles (or loads from its cache) here, once."""
    s = PathSampler(bremen, backend=backend)  # type: ignore[arg-type]
    s.sample("A", "B", rng=0)
    return s


def interior(city: City) -> shapely.Geometry:
    inner = city.footprint.buffer(-1e-9)
    shapely.prepare(inner)
    return inner


def moves_inside(inner: shapely.Geometry, path: np.ndarray) -> np.ndarray:
    """Per move of ``path``: does its segment enter a building (deeper than 1e-9)?"""
    if len(path) < 2:
        return np.zeros(0, dtype=bool)
    lines = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
    return shapely.intersects(lines, inner)


def assert_walkable(
    city: City, inner: shapely.Geometry, path: np.ndarray, start, goal, speed: float = SPEED
) -> None:
    """The contract of one ``n_steps=None`` path."""
    assert path.dtype == np.float64 and path.ndim == 2 and path.shape[1] == 2
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], goal)
    steps = np.hypot(*np.diff(path, axis=0).T)
    if len(steps):
        np.testing.assert_allclose(steps[:-1], speed, rtol=0, atol=1e-9)
        assert 0.0 < steps[-1] <= speed + 1e-12
    assert not moves_inside(inner, path).any()
    assert city.in_bounds(path).all()


def encloses(path: np.ndarray, point: Point) -> bool:
    """Does the loop path + straight line back to the start wind around ``point``?"""
    loop = Polygon(np.vstack([path, path[:1]]))
    return bool(shapely.make_valid(loop).covers(point))


def write_city(tmp_path: Path, buildings: list[list[tuple[float, float]]], landmarks: dict) -> Path:
    features = [
        {
            "type": "Feature",
            "properties": {"kind": "building"},
            "geometry": {"type": "Polygon", "coordinates": [ring]},
        }
        for ring in buildings
    ]
    features += [
        {
            "type": "Feature",
            "properties": {"kind": "landmark", "name": name},
            "geometry": {"type": "Point", "coordinates": list(xy)},
        }
        for name, xy in landmarks.items()
    ]
    path = tmp_path / "city.geojson"
    path.write_text(
        json.dumps({"type": "FeatureCollection", "bbox": [0, 0, 1, 1], "features": features})
    )
    return path


def box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]


# -- the main contract on Bremen -----------------------------------------------------------------
def test_thousand_landmark_pairs_are_exact_constant_speed_and_collision_free(
    bremen: City, sampler: PathSampler
) -> None:
    rng = np.random.default_rng(2024)
    n = len(bremen.landmark_names)
    i = rng.integers(0, n, 1000)
    j = (i + rng.integers(1, n, 1000)) % n
    xy = bremen.landmark_xy
    paths = sampler.sample_many(xy[i], xy[j], None, rng)
    assert len(paths) == 1000
    inner = interior(bremen)
    for k, path in enumerate(paths):
        assert_walkable(bremen, inner, path, xy[i[k]], xy[j[k]])
    assert sampler.irregular_steps == 0


def total_turning(path: np.ndarray) -> float:
    """Sum of absolute heading changes along a path (radians): its wiggliness."""
    d = np.diff(path, axis=0)
    turn = np.diff(np.arctan2(d[:, 1], d[:, 0]))
    return float(np.abs((turn + np.pi) % (2 * np.pi) - np.pi).sum())


def test_paths_are_smoothed_not_raw_rrt(sampler: PathSampler, bremen: City) -> None:
    """Shortcutting and smoothing remove raw RRT's wiggles: over 100 samples A -> I, the median
    path is longer than the chord but shorter than raw RRT's, and turns less than 3/4 as much."""
    raw = PathSampler(bremen, RRTConfig(shortcut=False, smooth_iterations=0), sampler.backend)
    smooth_paths = sampler.sample_many("A", ["I"] * 100, None, 1)
    raw_paths = raw.sample_many("A", ["I"] * 100, None, 1)
    chord = np.hypot(*(bremen.landmark("I") - bremen.landmark("A")))
    lengths = [np.hypot(*np.diff(p, axis=0).T).sum() for p in smooth_paths]
    raw_lengths = [np.hypot(*np.diff(p, axis=0).T).sum() for p in raw_paths]
    assert chord < np.median(lengths) < np.median(raw_lengths)
    turning = np.median([total_turning(p) for p in smooth_paths])
    raw_turning = np.median([total_turning(p) for p in raw_paths])
    assert turning < 0.75 * raw_turning


def test_start_equal_to_goal_is_a_single_position(sampler: PathSampler, bremen: City) -> None:
    path = sampler.sample("C", "C", rng=0)
    np.testing.assert_array_equal(path, bremen.landmark("C")[None, :])
    held = sampler.sample("C", "C", n_steps=4, rng=0)
    np.testing.assert_array_equal(held, np.repeat(bremen.landmark("C")[None, :], 4, axis=0))


def test_free_points_other_than_landmarks(sampler: PathSampler, bremen: City) -> None:
    rng = np.random.default_rng(7)
    pts = rng.random((400, 2))
    pts = pts[bremen.is_free(pts)][:100]
    paths = sampler.sample_many(pts[:50], pts[50:], None, rng)
    inner = interior(bremen)
    for a, b, path in zip(pts[:50], pts[50:], paths, strict=True):
        assert_walkable(bremen, inner, path, a, b)


@pytest.mark.slow
def test_many_random_free_point_pairs(sampler: PathSampler, bremen: City) -> None:
    """3,000 pairs of random free points (harder than landmarks: narrow slots, pockets)."""
    rng = np.random.default_rng(31)
    pts = rng.random((12_000, 2))
    pts = pts[bremen.is_free(pts)][:6000]
    paths = sampler.sample_many(pts[:3000], pts[3000:], None, rng)
    inner = interior(bremen)
    for a, b, path in zip(pts[:3000], pts[3000:], paths, strict=True):
        assert_walkable(bremen, inner, path, a, b)
    assert sampler.irregular_steps == 0


# -- a second, hand-made city ----------------------------------------------------------------------
def test_wall_with_a_gap_forces_the_route_through_the_gap(tmp_path: Path, backend: str) -> None:
    """A wall x in [0.45, 0.55] from y = 0 to 0.8; the only way from W to E is over its top."""
    path = write_city(tmp_path, [box(0.45, 0.0, 0.55, 0.8)], {"W": (0.2, 0.2), "E": (0.8, 0.2)})
    city = load_city(path)
    sampler = PathSampler(city, backend=backend)  # type: ignore[arg-type]
    paths = sampler.sample_many("W", ["E"] * 40, None, 0)
    inner = interior(city)
    for p in paths:
        assert_walkable(city, inner, p, (0.2, 0.2), (0.8, 0.2))
        # the route over the wall: some position is above it, none is inside the wall's x-range
        # below its top
        assert p[:, 1].max() > 0.8
        in_wall_x = (p[:, 0] > 0.45) & (p[:, 0] < 0.55)
        assert (p[in_wall_x, 1] >= 0.8).all()
    # about (0.2, 0.2) -> (0.5, 0.8) -> (0.8, 0.2): 2 * sqrt(0.3^2 + 0.6^2) = 1.342 / speed steps
    assert min(len(p) for p in paths) >= int(1.34 / SPEED)


def test_narrow_alley_with_a_sharp_turn_is_walked_exactly(tmp_path: Path, backend: str) -> None:
    """An alley 0.02 wide (about a third of a step) entered at a right angle."""
    buildings = [
        box(0.1, 0.1, 0.49, 0.6),  # left block
        box(0.51, 0.1, 0.9, 0.6),  # right block; the alley is x in [0.49, 0.51]
    ]
    city = load_city(write_city(tmp_path, buildings, {"S": (0.5, 0.05), "N": (0.3, 0.7)}))
    sampler = PathSampler(city, backend=backend)  # type: ignore[arg-type]
    paths = sampler.sample_many("S", ["N"] * 30, None, 3)
    inner = interior(city)
    for p in paths:
        assert_walkable(city, inner, p, (0.5, 0.05), (0.3, 0.7))
    assert sampler.irregular_steps == 0
    through_alley = sum(bool(((p[:, 1] > 0.2) & (p[:, 1] < 0.5)).any()) for p in paths)
    assert through_alley > 0  # some paths take the alley (others go round the blocks)


# -- determinism -----------------------------------------------------------------------------------
def test_same_seed_same_paths_and_different_seeds_differ(sampler: PathSampler) -> None:
    a = sampler.sample_many("A", ["I", "H", "C"], 30, 11)
    b = sampler.sample_many("A", ["I", "H", "C"], 30, np.random.default_rng(11))
    c = sampler.sample_many("A", ["I", "H", "C"], 30, 12)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # a Generator is advanced: two draws in a row differ, the same state repeats them
    rng = np.random.default_rng(5)
    first, second = sampler.sample("E", "H", rng=rng), sampler.sample("E", "H", rng=rng)
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(first, sampler.sample("E", "H", rng=np.random.default_rng(5)))
    # another sampler on the same city gives the same paths
    np.testing.assert_array_equal(
        a, PathSampler("bremen", backend=sampler.backend).sample_many("A", ["I", "H", "C"], 30, 11)
    )


def _sample_in_worker(blob: bytes) -> np.ndarray:
    sampler = pickle.loads(blob)
    return sampler.sample_many("A", ["I", "H", "C", "J"], 30, 99)


def test_same_seed_same_paths_in_a_spawned_process(sampler: PathSampler) -> None:
    here = sampler.sample_many("A", ["I", "H", "C", "J"], 30, 99)
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        there = pool.apply(_sample_in_worker, (pickle.dumps(sampler),))
    np.testing.assert_array_equal(here, there)


def test_pickle_round_trip_keeps_no_backend_state(sampler: PathSampler) -> None:
    before = sampler.sample("B", "J", 25, 4)  # builds the OMPL objects (OMPL backend)
    blob = pickle.dumps(sampler)
    assert b"ompl_backend" not in blob and b"Ompl" not in blob and b"numba" not in blob
    clone = pickle.loads(blob)
    assert clone.config == sampler.config and clone.backend == sampler.backend
    assert clone._ompl.backend is None  # rebuilt on first use
    np.testing.assert_array_equal(clone.sample("B", "J", 25, 4), before)


@pytest.mark.parametrize("backend", BACKENDS)
def test_quiet_and_no_leak_report_at_exit(tmp_path: Path, backend: str) -> None:
    """Nothing printed (OMPL also on re-seeding; no compile notice once numba's cache is
    warm), nanobind reports no leaks at interpreter exit; the compiled backend never imports
    OMPL."""
    code = (
        "import sys\n"
        "from planners.rrt import PathSampler\n"
        f"s = PathSampler('bremen', backend={backend!r})\n"
        "s.sample('A', 'B', rng=0)\n"
        "s.sample_many('A', ['C', 'D'], 10, 1)\n"
        "s.plan_raw('A', ['C', 'D'], 1)\n"
        f"assert ('ompl' in sys.modules) == ({backend!r} == 'ompl'), 'ompl imported'\n"
    )
    warm = PathSampler("bremen", backend=backend)  # type: ignore[arg-type]
    warm.sample("A", "B", rng=0)  # the child's calls, so that every kernel it runs is cached
    warm.sample_many("A", ["C", "D"], 10, 1)
    warm.plan_raw("A", ["C", "D"], 1)
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""


# -- the distribution is a distribution ------------------------------------------------------------
def test_samples_take_more_than_one_route_around_a_building(
    sampler: PathSampler, bremen: City
) -> None:
    """A -> I passes the central block (building 0, at F and D) on either side.

    200 samples; the route right of the block (enclosing it) had a frequency of 0.34 in a
    2,000-sample run, so fewer than 20 or more than 180 of 200 (binomial mean 68, sd 6.7)
    would be a > 7 sd event.
    """
    block = bremen.buildings[0].representative_point()
    paths = sampler.sample_many("A", ["I"] * 200, None, 5)
    right_of_block = sum(encloses(p, block) for p in paths)
    assert 20 <= right_of_block <= 180, right_of_block


# -- n_steps ----------------------------------------------------------------------------------------
def test_n_steps_holds_at_the_goal_or_ends_short(sampler: PathSampler, bremen: City) -> None:
    full = sampler.sample("E", "F", rng=8)
    n = len(full)
    long = sampler.sample("E", "F", n_steps=n + 7, rng=8)
    assert long.shape == (n + 7, 2)
    np.testing.assert_array_equal(long[:n], full)
    np.testing.assert_array_equal(long[n:], np.repeat(bremen.landmark("F")[None, :], 7, axis=0))
    short = sampler.sample("E", "F", n_steps=n - 3, rng=8)
    np.testing.assert_array_equal(short, full[: n - 3])
    assert not np.array_equal(short[-1], bremen.landmark("F"))
    batch = sampler.sample_many(bremen.landmark("E"), ["F", "F"], 5, 8)
    assert batch.shape == (2, 5, 2) and batch.dtype == np.float64


def test_sample_is_the_first_row_of_sample_many(sampler: PathSampler) -> None:
    np.testing.assert_array_equal(
        sampler.sample("G", "B", 30, 21), sampler.sample_many("G", "B", 30, 21)[0]
    )


def test_batched_inputs_broadcast(sampler: PathSampler, bremen: City) -> None:
    goals = bremen.landmark_xy[1:4]
    out = sampler.sample_many(bremen.landmark("A"), goals, 12, 0)
    assert out.shape == (3, 12, 2)
    np.testing.assert_array_equal(out[:, 0], np.repeat(bremen.landmark("A")[None], 3, axis=0))
    listed = sampler.sample_many(["A", "A", "A"], ["B", "C", "D"], 12, 0)
    np.testing.assert_array_equal(out, listed)
    assert sampler.sample_many(np.zeros((0, 2)), np.zeros((0, 2)), 5, 0).shape == (0, 5, 2)
    with pytest.raises(ValueError, match="broadcast"):
        sampler.sample_many(bremen.landmark_xy[:2], goals, 12, 0)


# -- errors -----------------------------------------------------------------------------------------
def test_bad_endpoints_are_clear_errors(sampler: PathSampler, bremen: City) -> None:
    inside = np.asarray(bremen.buildings[3].representative_point().coords[0])
    with pytest.raises(ValueError, match=r"start\[0\].*inside a building"):
        sampler.sample(inside, "A", rng=0)
    with pytest.raises(ValueError, match=r"goal\[1\].*inside a building"):
        sampler.sample_many("A", [bremen.landmark("B"), inside], 5, 0)
    with pytest.raises(ValueError, match=r"goal\[0\].*outside the bounds"):
        sampler.sample("A", (1.5, 0.5), rng=0)
    with pytest.raises(ValueError, match="NaN"):
        sampler.sample((np.nan, 0.5), "A", rng=0)
    with pytest.raises(ValueError, match="shape"):
        sampler.sample([0.1, 0.2, 0.3], "A", rng=0)
    with pytest.raises(KeyError, match="unknown landmark"):
        sampler.sample("Z", "A", rng=0)
    with pytest.raises(ValueError, match="n_steps"):
        sampler.sample("A", "B", n_steps=0, rng=0)


def test_unreachable_goal_raises_planning_error(tmp_path: Path, backend: str) -> None:
    """The goal sits in the courtyard of a closed ring-shaped building."""
    outer = box(0.3, 0.3, 0.7, 0.7)
    hole = box(0.4, 0.4, 0.6, 0.6)
    features = [
        {
            "type": "Feature",
            "properties": {"kind": "building"},
            "geometry": {"type": "Polygon", "coordinates": [outer, hole[::-1]]},
        },
        {
            "type": "Feature",
            "properties": {"kind": "landmark", "name": "out"},
            "geometry": {"type": "Point", "coordinates": [0.1, 0.1]},
        },
        {
            "type": "Feature",
            "properties": {"kind": "landmark", "name": "court"},
            "geometry": {"type": "Point", "coordinates": [0.5, 0.5]},
        },
    ]
    path = tmp_path / "ring.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    city = load_city(path)
    sampler = PathSampler(city, RRTConfig(max_iterations=300), backend)  # type: ignore[arg-type]
    with pytest.raises(PlanningError, match=r"\(0\.1, 0\.1\).*\(0\.5, 0\.5\).*max_iterations=300"):
        sampler.sample("out", "court", rng=0)
    with pytest.raises(PlanningError, match="max_iterations=300"):
        sampler.sample_many(["court", "out"], ["court", "court"], 5, rng=0)
    with pytest.raises(PlanningError, match="max_iterations=300"):
        sampler.plan_raw("out", "court", rng=0)
    # inside the courtyard, paths work
    path_in = sampler.sample("court", (0.45, 0.55), rng=0)
    assert_walkable(city, interior(city), path_in, (0.5, 0.5), (0.45, 0.55))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"range": 0.0},
        {"range": float("nan")},
        {"goal_bias": 1.5},
        {"goal_tolerance": -0.1},
        {"max_iterations": 0},
        {"max_iterations": 10.5},
        {"speed": -1.0},
        {"speed": float("inf")},
        {"shortcut": "yes"},
        {"shortcut_range_ratio": 0.0},
        {"smooth_iterations": -1},
        {"smooth_fraction": 0.75},
    ],
)
def test_config_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="RRTConfig"):
        RRTConfig(**kwargs)


def test_config_defaults_are_the_papers() -> None:
    cfg = RRTConfig()
    assert (cfg.range, cfg.goal_bias, cfg.goal_tolerance) == (0.05, 0.25, 0.01)
    assert cfg.speed == 0.0583
    with pytest.raises(TypeError):
        PathSampler("bremen", config={"range": 0.05})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="backend"):
        PathSampler("bremen", backend="fast")  # type: ignore[arg-type]
    assert PathSampler("bremen").backend == "compiled"


# -- scripts ---------------------------------------------------------------------------------------
def test_rrt_paths_script_help_and_png(tmp_path: Path) -> None:
    res = run_script("rrt_paths.py", "--help", timeout=60)
    assert res.returncode == 0, res.stderr
    for opt in ("--start", "--goal", "-n", "--seed", "--out", "--city"):
        assert opt in res.stdout
    out = tmp_path / "fig.png"
    res = run_script("rrt_paths.py", "--start", "A", "--goal", "J", "-n", "5", "--out", out)
    assert res.returncode == 0, res.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_rrt_reports_its_fields(tmp_path: Path) -> None:
    """Structure only: the benchmark measures, a test never asserts on a timing."""
    out = tmp_path / "rrt.json"
    res = run_script(
        "bench_rrt.py", "--plans", "20", "--seed", "0", "--breakdown", "--out", out, timeout=600
    )
    assert res.returncode == 0, res.stderr
    result = json.loads(out.read_text())
    assert set(result["backends"]) == set(BACKENDS)
    for row in result["backends"].values():
        for key in ("plans_per_s", "median_ms", "p95_ms", "mean_ms", "batch_plans_per_s"):
            assert np.isfinite(row[key])
        assert row["plans"] == 20
    assert np.isfinite(result["compiled_over_ompl"])
    stages = result["stages"]
    for key in ("rrt_us", "simplify_us", "walk_us", "pipeline_us"):
        assert np.isfinite(stages[key]) and stages[key] > 0
    assert stages["rrt_motion_checks_per_plan"]["mean"] >= 1
    for length in ("length_0.05", "length_0.3"):
        shares = stages["grid_answers"][length]
        assert sum(shares.values()) == pytest.approx(1.0)
        assert all(0.0 <= v <= 1.0 for v in shares.values())
    # the grid answers a fair share of RRT-sized segments itself (Bremen is full of walls)
    assert stages["grid_answers"]["length_0.05"]["scanned"] < 0.5
    parts = result["breakdown"]
    # the replay runs the very same trees (bench_breakdown raises if its iterations diverge)
    assert parts["iterations_median"] >= 1 and parts["iterations_p95"] >= parts["iterations_median"]
    for key in ("replay_plans_per_s", "raw_rrt_exact_plans_per_s"):
        assert np.isfinite(parts[key])
    empty = parts["ompl_empty_map"]
    for key in ("cpp_only_us_per_iteration", "state_reads_us", "floor_plans_per_s"):
        assert np.isfinite(empty[key])


# -- the compiled RRT kernel itself (planners.paths.rrt_kernel.rrt_query) --------------------------
# An empty map: the only building (a City needs one) is a small box in the far corner, away
# from every query below.
CORNER_BOX = Polygon(box(0.97, 0.97, 0.99, 0.99))


@pytest.fixture(scope="module")
def open_city() -> City:
    return City(name="open", buildings=(CORNER_BOX,), landmarks={"a": (0.1, 0.1), "b": (0.9, 0.6)})


def rrt_kernel(city: City, start, goal, budget: int, step: float, bias: float, tol: float, seed):
    """One direct ``rrt_query`` on ``city`` from a fresh xoshiro stream ``(seed, 0)``."""
    state = np.empty(4, dtype=np.uint64)
    seed_stream(state, np.uint64(seed), 0)
    return rrt_query(
        float(start[0]), float(start[1]), float(goal[0]), float(goal[1]), budget,
        np.array(city.bounds, dtype=np.float64), RRTParams(step, bias, tol),
        city_arrays(city), state,
    )  # fmt: skip


def off_line(path: np.ndarray, a, b) -> np.ndarray:
    """Distance of each vertex of ``path`` from the line through ``a`` and ``b``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    u = (b - a) / np.hypot(*(b - a))
    rel = path - a
    return np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])


@pytest.mark.parametrize("seed", range(4))
def test_rrt_kernel_caps_every_extension_at_the_step(open_city: City, seed: int) -> None:
    """Rule (OMPL's RRT range): a new node is at most ``step`` from its parent; a sample
    farther away is cut to exactly ``step`` toward it.  On an (almost) empty map toward a far
    goal almost every sample is farther than ``step`` from the tree, so most edges of the path
    are exactly ``step`` long (to 1e-12 relative), none longer."""
    start, goal, step, tol = (0.05, 0.05), (0.95, 0.9), 0.05, 0.01
    path, it = rrt_kernel(open_city, start, goal, 100_000, step, 0.05, tol, seed)
    assert 0 < it < 100_000 and len(path) >= 2
    np.testing.assert_array_equal(path[0], start)
    assert math.dist(path[-1], goal) <= tol
    edges = np.hypot(*np.diff(path, axis=0).T)
    assert edges.max() <= step * (1 + 1e-12)
    assert np.mean(np.abs(edges - step) <= 1e-12 * step) >= 0.75


@pytest.mark.parametrize(
    ("goal", "tol"),
    [
        ((0.9, 0.6), 0.01),  # d = 0.9434: 19 iterations, the last one lands on the goal
        ((0.1 + 0.97 * 0.8, 0.1 + 0.97 * 0.6), 0.03),  # d = 0.97: 19, ends 0.02 short
    ],
)
def test_rrt_kernel_with_full_goal_bias_walks_the_straight_line(
    open_city: City, goal, tol: float
) -> None:
    """Rule: with probability ``goal_bias`` the RRT samples the goal itself.  With
    goal_bias = 1 on an empty map every sample is the goal and its nearest node is the last
    one added, so the tree is the straight segment to the goal in steps of exactly ``step``:
    iteration k leaves d - k * step to go (or reaches the goal once that is <= step), and it
    stops when within ``tol``; so after exactly k = ceil((d - tol) / step) iterations, at
    max(0, d - k * step) from the goal, with k + 1 vertices."""
    start, step = (0.1, 0.1), 0.05
    d = math.dist(start, goal)
    k = math.ceil((d - tol) / step)
    assert abs((d - tol) / step - round((d - tol) / step)) > 0.1  # k is not on a rounding edge
    path, it = rrt_kernel(open_city, start, goal, 1000, step, 1.0, tol, seed=0)
    assert it == k and len(path) == k + 1
    np.testing.assert_array_equal(path[0], start)
    assert off_line(path, start, goal).max() <= 1e-12
    edges = np.hypot(*np.diff(path, axis=0).T)
    np.testing.assert_allclose(edges[:-1], step, rtol=1e-12)
    assert math.dist(path[-1], goal) == pytest.approx(max(0.0, d - k * step), abs=1e-12)
    if d - k * step <= 0.0:
        assert tuple(path[-1]) == goal  # the last sample, the goal itself, was within step


def test_rrt_kernel_without_goal_bias_still_reaches_the_goal_but_not_straight(
    open_city: City,
) -> None:
    """With goal_bias = 0 the samples are uniform over the bounds only: the RRT still gets
    within ``tol`` of the goal, but not along the straight segment (vertices wander off it)
    and in more iterations than the straight walk's ceil((d - tol) / step)."""
    start, goal, step, tol = (0.1, 0.1), (0.9, 0.6), 0.05, 0.03
    k = math.ceil((math.dist(start, goal) - tol) / step)
    for seed in range(3):
        path, it = rrt_kernel(open_city, start, goal, 100_000, step, 0.0, tol, seed)
        assert len(path) >= 2 and math.dist(path[-1], goal) <= tol
        np.testing.assert_array_equal(path[0], start)
        assert np.hypot(*np.diff(path, axis=0).T).max() <= step * (1 + 1e-12)
        assert off_line(path, start, goal).max() > step
        assert it > k


# -- the nearest-node grid (planners.paths.rrt_kernel._grid_nearest) ----------------------------
def test_grid_nearest_node_is_the_scans_answer() -> None:
    """The grid's nearest node (rings of cells around the query) is the first minimum of a
    sequential pass, ties included: lattice points with many equal distances, queries inside
    and outside the nodes' cells, grids of 1 to 400 cells."""
    from planners.paths.rrt_kernel import _cell, _Grid, _grid_nearest

    rng = np.random.default_rng(7)
    # square grids, and oblong ones (wide and tall: a ring's rows and columns clip differently)
    for size, n, gw, gh in ((1.0, 40, 1, 1), (0.25, 90, 4, 4), (0.05, 300, 20, 20),
                            (0.1, 200, 10, 3), (0.1, 200, 2, 9)):  # fmt: skip
        side = max(1.0 / gw, 1.0 / gh)
        grid = _Grid(0.0, 0.0, side, gw, gh)
        pts = rng.integers(0, 21, size=(n, 2)).astype(np.float64) * 0.05
        head = np.full(gw * gh, -1, dtype=np.int64)
        nxt = np.empty(n, dtype=np.int64)
        for i in range(n):
            c = _cell(pts[i, 1], 0.0, side, gh) * gw + _cell(pts[i, 0], 0.0, side, gw)
            nxt[i], head[c] = head[c], i
        for rx, ry in rng.integers(0, 21, size=(60, 2)) * 0.05:
            d2 = (pts[:, 0] - rx) * (pts[:, 0] - rx) + (pts[:, 1] - ry) * (pts[:, 1] - ry)
            got = _grid_nearest(float(rx), float(ry), pts, head, nxt, grid)
            assert got == int(np.argmin(d2)), (size, n, rx, ry)


def test_vectorized_scan_is_the_sequential_first_minimum() -> None:
    """The small tree's three-pass scan (squared distances, their minimum read as int64, the
    smallest index holding it) gives the sequential pass's node: random nodes, lattice nodes
    with many equal distances, duplicates, zero distances, every tree size up to the grid's."""
    from planners.paths.rrt_kernel import _GRID_FROM, _scan_nearest

    rng = np.random.default_rng(11)
    scan = np.empty((3, _GRID_FROM))
    bits = scan[2].view(np.int64)
    for n in range(1, _GRID_FROM + 1):
        for kind in ("random", "lattice"):
            if kind == "random":
                pts = rng.random((n, 2))
            else:
                pts = rng.integers(0, 6, size=(n, 2)).astype(np.float64) * 0.125
            scan[0, :n], scan[1, :n] = pts[:, 0], pts[:, 1]
            queries = [tuple(pts[rng.integers(n)]), tuple(rng.integers(0, 6, 2) * 0.125)]
            queries.append((float(rng.random()), float(rng.random())))
            for rx, ry in queries:
                best, want = math.inf, 0
                for i in range(n):  # the sequential pass the scan replaces
                    dx, dy = pts[i, 0] - rx, pts[i, 1] - ry
                    if dx * dx + dy * dy < best:
                        best, want = dx * dx + dy * dy, i
                assert _scan_nearest(float(rx), float(ry), scan, bits, n) == want, (n, kind)


def test_a_skipped_bisection_could_not_have_ended_near_the_path() -> None:
    """The walk skips a bisection when ``_may_end_near_path`` says that no direction within one
    scan step of the free one gives a chord end within ``_NEAR_PATH * speed`` of the path
    window. Checked on random polylines, positions near them, windows and directions: wherever
    it says no, every direction of the step (both ends and points between) is farther; and it
    says no often enough for the check to mean something."""
    from planners.paths import walk
    from planners.paths.polyline import cumulative

    rng = np.random.default_rng(3)
    speed = 0.0583
    step = 2.0 * math.pi / walk._N_DIRECTIONS
    limit = walk._NEAR_PATH * speed
    skipped = 0
    for _ in range(400):
        pts = np.cumsum(rng.normal(0.0, 0.05, size=(rng.integers(2, 8), 2)), axis=0)
        cum = cumulative(pts)
        s0 = float(rng.uniform(0.0, cum[-1]))
        s1 = float(min(cum[-1], s0 + rng.uniform(0.0, 3.0 * speed)))
        for _ in range(20):
            x, y = pts[0] + rng.normal(0.0, 0.05, size=2)
            ang = float(rng.uniform(-math.pi, 3.0 * math.pi))
            if walk._may_end_near_path(float(x), float(y), ang, speed, pts, cum, s0, s1):
                continue
            skipped += 1
            for theta in ang + step * np.concatenate(([-1.0, 1.0], rng.uniform(-1, 1, 30))):
                px, py = x + speed * math.cos(theta), y + speed * math.sin(theta)
                _, dist = walk._nearest_in_window(pts, cum, s0, s1, px, py)
                assert dist > limit, (x, y, ang, theta)
    assert skipped > 1000


def test_nearest_in_window_passes_over_far_segments_with_the_same_answer() -> None:
    """The walk's nearest point of a path window skips the ``hypot`` of segments clearly
    farther than the best so far; its answers are those of the loop that takes every
    ``hypot``: random polylines and windows, points on and beside them, repeated vertices,
    and points equidistant from two segments (ties keep the first)."""
    import numba

    from planners.paths import walk
    from planners.paths.polyline import cumulative, locate

    @numba.njit(cache=False)
    def every_hypot(pts, cum, s0, s1, x, y):  # noqa: ANN001, ANN202 - the loop before the skip
        m = pts.shape[0]
        best, best_s = math.inf, s0
        for j in range(locate(cum, m, s0), locate(cum, m, s1) + 1):
            ax, ay = pts[j, 0], pts[j, 1]
            dx, dy = pts[j + 1, 0] - ax, pts[j + 1, 1] - ay
            seg = cum[j + 1] - cum[j]
            lo = max(s0 - cum[j], 0.0)
            hi = min(s1 - cum[j], seg)
            s = lo if seg * seg == 0.0 else ((x - ax) * dx + (y - ay) * dy) / seg
            s = min(max(s, lo), hi)
            f = s / seg if seg > 0.0 else 0.0
            d = math.hypot(ax + f * dx - x, ay + f * dy - y)
            if d < best:
                best, best_s = d, cum[j] + s
        return best_s, best

    rng = np.random.default_rng(8)
    cases = 0
    for trial in range(3000):
        k = int(rng.integers(2, 9))
        pts = np.cumsum(rng.normal(0.0, 0.05, size=(k, 2)), axis=0)
        if trial % 5 == 0:
            pts[rng.integers(1, k)] = pts[rng.integers(0, k)]  # a repeated vertex
        if trial % 7 == 0:  # a symmetric corner: points on its bisector tie
            pts = np.array([[-0.1, 0.1], [0.0, 0.0], [0.1, 0.1]])
        cum = cumulative(pts)
        s0 = float(rng.uniform(0.0, cum[-1]))
        s1 = float(min(cum[-1], s0 + rng.uniform(0.0, cum[-1])))
        for _ in range(6):
            if trial % 7 == 0:
                x, y = 0.0, float(rng.uniform(0.0, 0.2))
            else:
                x, y = pts[rng.integers(k)] + rng.normal(0.0, 0.03, size=2)
            got = walk._nearest_in_window(pts, cum, s0, s1, float(x), float(y))
            assert got == every_hypot(pts, cum, s0, s1, float(x), float(y)), (trial, x, y)
            cases += 1
    assert cases == 18000


def test_hard_starts_reach_the_escape_and_the_fallback_walk_unchanged() -> None:
    """Plans between free points within 0.01 of building edges (slots and corners): some plans
    are rejected as not walkable, the fallback walk along the path's vertices is reached, and
    the walks are those of the pipeline before ``_one_path`` had one call site of the inlined
    ``_walk_some_plan`` (the same digest)."""
    import hashlib

    from planners.paths import batch as kernels
    from pursuit_env.geometry import points_status

    s = PathSampler("bremen")
    bounds, ca = s._arrays
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = s.city.bounds
    edges = s.city.edges
    cand = []
    for _ in range(40000):
        if rng.random() < 0.85:
            e = edges[rng.integers(len(edges))]
            t = rng.random()
            px, py = e[0] + t * (e[2] - e[0]), e[1] + t * (e[3] - e[1])
            ang, r = rng.uniform(0, 2 * np.pi), rng.uniform(0, 0.01)
            px, py = px + r * np.cos(ang), py + r * np.sin(ang)
        else:
            px, py = rng.uniform(x0, x1), rng.uniform(y0, y1)
        cand.append((px, py))
    pts = np.array(cand)
    pts = pts[points_status(np.ascontiguousarray(pts), bounds, ca) == 0][:6000]
    a, b = np.ascontiguousarray(pts[:3000]), np.ascontiguousarray(pts[3000:])
    flat, offsets, rejected, irregular, failed = kernels.sample_batch(
        a, b, np.uint64(12345), s._params, s._iparams, bounds, ca
    )
    assert failed == -1
    assert (rejected, irregular) == (110, 2)
    assert hashlib.sha256(flat.tobytes()).hexdigest()[:16] == "3c5b879dc2a2a617"
    assert hashlib.sha256(offsets.tobytes()).hexdigest()[:16] == "77d36ce30965f133"
