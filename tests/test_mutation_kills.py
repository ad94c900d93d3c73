"""Tests written for mutants that survived the suite (``scripts/mutation_score.py``,
``results/mutation.json``): each pins a rule that no other test checked.  The mutant each
test kills is named in its docstring (see ``tests/mutation/mutants.py``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from pursuit_env import City, pursuit_v0
from pursuit_env import geometry as geo
from pursuit_env.config import CHASER, RUNNER, EnvConfig
from pursuit_env.state import WorldState
from pursuit_env.step import episode_done, move_agents

STILL = np.zeros(3, dtype=np.float32)


# -- the env's rules (pursuit_env/step_kernels.py, config.py, reset.py) ---------------------------
def test_detection_on_the_last_step_terminates_without_truncation(square_city: City) -> None:
    """Kills core-truncated-and-terminated.  Rule: terminated on detection, otherwise
    truncated at t == max_cycles, never both -- also when the detection is on the last step.
    W sees S at -45 degrees in the open (tests/test_env_behaviour.py); max_cycles = 1."""
    assert episode_done(EnvConfig(city=square_city, max_cycles=3), 3, True) == (True, False)
    assert episode_done(EnvConfig(city=square_city, max_cycles=3), 3, False) == (False, True)
    env = pursuit_v0.parallel_env(city=square_city, max_cycles=1)
    env.reset(seed=0, options={"chaser_start": "W", "runner_start": "S", "runner_goal": "E"})
    gaze = np.array([0.0, 0.0, -0.25], dtype=np.float32)
    _, rew, term, trunc, infos = env.step({CHASER: gaze, RUNNER: STILL})
    assert infos[CHASER]["step"] == 1 and infos[CHASER]["detected"] is True
    assert rew == {CHASER: 1.0, RUNNER: -1.0}
    assert term == {CHASER: True, RUNNER: True}
    assert trunc == {CHASER: False, RUNNER: False}


# (start x, speed) of a move east cut at the border x1 = 0.7 where ax + s * dx, with
# s = (x1 - ax) / dx, rounds to 0.7000000000000001: only the clip puts it on the border
CUT_MOVES = [(0.21, 0.55), (0.21, 0.66), (0.22, 0.74), (0.23, 0.58), (0.23, 0.7)]


@pytest.mark.parametrize(("ax", "speed"), CUT_MOVES)
def test_move_cut_at_a_border_other_than_one_ends_exactly_on_it(ax: float, speed: float) -> None:
    """Kills core-bounds-no-upper-clip.  Rule: a move is cut at the bounds, and the agent
    never leaves them, also where the cut point rounds past the border (bounds other than
    the unit square: here [0, 0.7]^2, as a city's bbox gives)."""
    x1 = 0.7
    assert ax + ((x1 - ax) / speed) * speed > x1  # the rounding the clip is there for
    city = City(
        name="small",
        buildings=(Polygon([(0.3, 0.4), (0.4, 0.4), (0.4, 0.5), (0.3, 0.5)]),),
        landmarks={"A": (0.1, 0.1), "B": (0.6, 0.6)},
        bounds=(0.0, 0.0, x1, x1),
    )
    cfg = EnvConfig(city=city, speed=speed)
    s = WorldState(
        np.array([[ax, 0.1], [0.1, 0.6]]), np.zeros(2), np.array([0.6, 0.6]), "B", 0, False, False
    )
    new = move_agents(cfg, s, np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    assert new[0, 0] == x1 and new[0, 1] == 0.1
    assert city.in_bounds(new).all()


# -- planners/inference.py -------------------------------------------------------------------
def test_stratified_resampling_draws_one_uniform_per_stratum() -> None:
    """Kills inf-stratified-one-uniform.  Weights (1/4, 1/2, 1/4), n = 2: the CDF steps at
    1/4 and 3/4 lie inside the strata [0, 1/2) and [1/2, 1).  Systematic resampling (one shared
    uniform) always copies the middle particle exactly once; stratified resampling (independent
    uniforms) copies it 0, 1 or 2 times (probabilities 1/4, 1/2, 1/4)."""
    from planners.inference import stratified_resample, systematic_resample

    log_w = np.log([0.25, 0.5, 0.25])
    strat = [
        int(np.sum(stratified_resample(log_w, 2, np.random.default_rng(s)) == 1))
        for s in range(400)
    ]
    syst = {
        int(np.sum(systematic_resample(log_w, 2, np.random.default_rng(s)) == 1))
        for s in range(400)
    }
    assert syst == {1}
    counts = np.bincount(strat, minlength=3)
    assert set(strat) == {0, 1, 2}
    np.testing.assert_allclose(counts / 400, [0.25, 0.5, 0.25], atol=0.08)


class _ZeroUniforms(np.random.Generator):
    """A Generator whose uniforms are all 0.0, a value ``Generator.random`` can return."""

    def random(self, size=None, dtype=np.float64, out=None):  # noqa: ANN001, ANN201
        return 0.0 if size is None else np.zeros(size)


@pytest.mark.parametrize("name", ["multinomial", "systematic", "stratified"])
def test_a_uniform_of_zero_never_picks_a_leading_zero_weight_particle(name: str) -> None:
    """Kills inf-cdf-side-left.  Rule: particles with zero weight are never chosen, also for
    the uniform 0.0 (in the support of ``rng.random()``), which lies on the flat CDF step of
    zero-weight particles at the front."""
    from planners.inference import RESAMPLERS

    log_w = np.array([-np.inf, -np.inf, 0.0, 0.0])
    idx = RESAMPLERS[name](log_w, 4, _ZeroUniforms(np.random.PCG64(0)))
    assert np.all(idx >= 2), idx


# -- pursuit_env/geometry.py -----------------------------------------------------------------
def test_target_at_exactly_the_view_range_is_visible(square_city: City) -> None:
    """Kills geo-range-strict.  Rule: visible when ``|q - p| <= view_range`` (the range's edge
    counts as inside).  Distances 0.5 and 0.25 whose squares are exact in float64 (0.25,
    0.0625), in the open below the building (the env's step calls the same kernel)."""
    p = np.array([0.25, 0.25])
    for q, r in (((0.75, 0.25), 0.5), ((0.25, 0.0), 0.25)):
        q = np.array(q)
        gaze = math.atan2(q[1] - p[1], q[0] - p[0])
        assert geo.visible(square_city, p, gaze, q, 45.0, r)
        assert not geo.visible(square_city, p, gaze, q, 45.0, math.nextafter(r, 0.0))


def test_ray_distances_agree_with_shapely_at_oblique_angles(two_city: City) -> None:
    """Kills geo-ray-sign.  The distance along a ray to the first building edge, against
    shapely, for rays at every angle (test_geometry's rays are axis-parallel, where the
    ray-edge cross term with the edge's x extent vanishes)."""
    rng = np.random.default_rng(0)
    origins = rng.uniform(0.0, 1.0, (400, 2))
    origins = origins[~two_city.in_building(origins)]
    toward = np.arctan2(0.5 - origins[:, 1], 0.5 - origins[:, 0])  # at the square, mostly
    angles = toward + rng.uniform(-0.6, 0.6, len(origins))
    walls = shapely.union_all(list(two_city.buildings)).boundary
    got = np.array(
        [
            geo.ray_distances(two_city, o, np.array([a]), 5.0)[0]
            for o, a in zip(origins, angles, strict=True)
        ]
    )
    want = []
    for o, a in zip(origins, angles, strict=True):
        hit = LineString([o, o + 5.0 * np.array([math.cos(a), math.sin(a)])]).intersection(walls)
        want.append(5.0 if hit.is_empty else shapely.Point(o).distance(hit))
    want = np.array(want)
    assert np.mean(want < 5.0) > 0.5  # most rays hit a wall, at all sorts of angles
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


# A building with a notch from below: the notch's ceiling (y = 0.5, x in [0.3, 0.5], with a
# collinear vertex at (0.4, 0.5)) and its walls x = 0.3 and x = 0.5 lie inside the building's
# bounding box, so segments along them reach the exact test (along the walls of the squares of
# test_geometry the bounding-box pre-filter answers first).  The ring is tried from each of its
# vertices: the segment test reads the edges in that order.
NOTCHED_RING = [
    (0.2, 0.2), (0.3, 0.2), (0.3, 0.5), (0.4, 0.5), (0.5, 0.5), (0.5, 0.2), (0.6, 0.2),
    (0.6, 0.7), (0.2, 0.7),
]  # fmt: skip
CORNERS = {"A": (0.1, 0.1), "B": (0.9, 0.9)}
ALONG_INNER_WALLS = [
    ((0.3, 0.5), (0.5, 0.5)),  # the whole ceiling, through its collinear vertex
    ((0.35, 0.5), (0.45, 0.5)),  # across the collinear vertex
    ((0.32, 0.5), (0.38, 0.5)),  # inside one edge: no vertex on the segment
    ((0.5, 0.25), (0.5, 0.45)),  # along the notch's right wall
    ((0.3, 0.25), (0.3, 0.45)),  # along its left wall
    ((0.5, 0.2), (0.5, 0.5)),  # the whole right wall, corner to corner
]


@pytest.mark.parametrize(("a", "b"), ALONG_INNER_WALLS)
def test_segments_along_walls_inside_the_bounding_box_are_free(a, b) -> None:
    """Kills geo-strict-inside-boundary and geo-midpoint-on-boundary.  Rule: running along a
    wall is not blocked, also where the ray-casting parity of the wall's points says 'inside'
    (walls with the building above them or to their right): the on-boundary rule decides."""
    inner = Polygon(NOTCHED_RING).buffer(-1e-9)
    for k in range(len(NOTCHED_RING)):
        ring = NOTCHED_RING[k:] + NOTCHED_RING[:k]
        city = City(name="notched", buildings=(Polygon(ring),), landmarks=dict(CORNERS))
        assert not geo.segments_blocked(city, np.array(a), np.array(b)), ring[0]
        assert not geo.segments_blocked(city, np.array(b), np.array(a)), ring[0]
        # and a hair off the wall it is blocked or not as shapely says
        for dx, dy in ((0.0, 1e-6), (1e-6, 0.0), (0.0, -1e-6), (-1e-6, 0.0)):
            a2, b2 = (a[0] + dx, a[1] + dy), (b[0] + dx, b[1] + dy)
            assert bool(geo.segments_blocked(city, np.array(a2), np.array(b2))) == LineString(
                [a2, b2]
            ).intersects(inner), (ring[0], dx, dy)


# -- planners/models.py ----------------------------------------------------------------------
class _Straight:
    """Straight lines at 0.1 per step (ignoring buildings), as tests/test_models.py's."""

    def sample_many(self, starts, goals, n_steps, rng):  # noqa: ANN001, ANN201
        starts = np.asarray(starts, dtype=np.float64)
        d = np.asarray(goals, dtype=np.float64) - starts
        dist = np.hypot(d[:, 0], d[:, 1])
        s = np.minimum(np.arange(n_steps)[None, :] * 0.1, dist[:, None])
        unit = np.divide(d, dist[:, None], out=np.zeros_like(d), where=dist[:, None] > 0)
        return starts[:, None, :] + s[..., None] * unit[:, None, :]


def test_chaser_counts_only_the_future_steps_it_sees_the_runner() -> None:
    """Kills mod-chaser-first-step.  Rule: a chaser plan at time t scores T_vis^C over the
    future steps t+1..T only.  The chaser stands still at SW; with a view range of 0.05 it
    sees a runner only at its own point.  A runner leaving SW (seen at step t = 0 only) scores
    0; a runner arriving at SW on the last step T (= 4) scores 1."""
    from planners.models import ModelConfig, PlanningModel, Situation

    city = City(
        name="block",
        buildings=(Polygon([(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)]),),
        landmarks={"SW": (0.1, 0.1), "SE": (0.9, 0.1), "NE": (0.9, 0.9), "NW": (0.1, 0.9)},
    )
    m = PlanningModel(city, _Straight(), ModelConfig(view_range=0.05), horizon=4)
    sw = np.array([0.1, 0.1])
    for start, goal, seen in (((0.1, 0.1), (0.9, 0.1), 0), ((0.5, 0.1), (0.1, 0.1), 1)):
        sit = Situation(
            0, sw[None], runner_start=np.array(start), runner_goal=np.array(goal), chaser_goal=sw
        )
        s = m.chaser(sit, level=1, n=3, L=2, rng=np.random.default_rng(0))
        assert s.visible_steps is not None
        np.testing.assert_array_equal(s.visible_steps, np.full((3, 2), seen))
        np.testing.assert_allclose(s.log_weights, np.full(3, float(seen)))


def test_motion_gaze_holds_a_heading_other_than_the_initial_one() -> None:
    """Kills mod-motion-gaze-no-hold.  Rule: standing still holds the last heading (test_models
    checks it for a heading of 0, the default initial gaze, where holding and resetting to
    ``initial`` agree): north, still, still, east."""
    from planners.models import motion_gaze

    p = np.array([(0.0, 0.0), (0.0, 1.0), (0.0, 1.0), (0.0, 1.0), (1.0, 1.0)])
    np.testing.assert_allclose(motion_gaze(p), [np.pi / 2] * 4 + [0.0])
    np.testing.assert_allclose(motion_gaze(p, initial=-1.0), [np.pi / 2] * 4 + [0.0])
    still = np.zeros((3, 2))
    np.testing.assert_allclose(motion_gaze(still, initial=-1.0), [-1.0] * 3)


# -- planners/paths/rng.py ------------------------------------------------------------------
_M64 = (1 << 64) - 1


def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (64 - k))) & _M64


def _xoshiro_reference(s: list[int], n: int) -> list[int]:
    """xoshiro256** (Blackman & Vigna, xoshiro256starstar.c) in plain Python integers."""
    out = []
    for _ in range(n):
        out.append((_rotl((s[1] * 5) & _M64, 7) * 9) & _M64)
        t = (s[1] << 17) & _M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
    return out


def test_xoshiro256starstar_known_answers() -> None:
    """Kills pk-xoshiro-rotation and pk-xoshiro-scrambler.  The compiled generator is
    xoshiro256**: from the state (1, 2, 3, 4) its first outputs are the reference
    implementation's (11520, 0, 1509978240, 1215971899390074240, ...), and it agrees with a
    plain-Python transcription from random states; uniform01 is its top 53 bits / 2^53."""
    from planners.paths.rng import next_u64, uniform01

    state = np.array([1, 2, 3, 4], dtype=np.uint64)
    got = [int(next_u64(state)) for _ in range(4)]
    assert got == [11520, 0, 1509978240, 1215971899390074240]
    rng = np.random.default_rng(0)
    for _ in range(5):
        s = [
            int(v)
            for v in rng.integers(0, 1 << 63, 4, dtype=np.uint64) * np.uint64(2) + np.uint64(1)
        ]
        state = np.array(s, dtype=np.uint64)
        got = [int(next_u64(state)) for _ in range(64)]
        assert got == _xoshiro_reference(list(s), 64)
    state = np.array([1, 2, 3, 4], dtype=np.uint64)
    ref = _xoshiro_reference([1, 2, 3, 4], 1000)
    u = [uniform01(state) for _ in range(1000)]
    assert u == [(r >> 11) / 2.0**53 for r in ref]
    assert min(u) >= 0.0 and max(u) < 1.0
