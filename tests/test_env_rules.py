"""Exact rules of the env that a small change to the library would otherwise alter silently.

Each test pins one rule with expectations derived by hand from the geometry of the square city
(the unit square with one building [0.4, 0.6]^2, see ``helpers.SQUARE``), through the compiled
kernel (:func:`pursuit_env.step.move_agents`) and through the public env's ``step``:

* a blocked move stops :data:`~pursuit_env.config.WALL_BACKOFF` *in distance* short of the wall;
* a runner move ending within :data:`~pursuit_env.config.GOAL_RADIUS` of its goal lands on it,
  one ending a few radii short does not;
* the chaser's view cone is ``fov_deg / 2`` either side of the gaze, edge included, for the
  env's default (45 degrees) and the paper protocol's cone (40 degrees);
* a move is its velocity with the norm clipped to 1, times the speed, cut at the bounds;
* a detection pays the chaser +1 and the runner -1 in every form of the env (parallel, AEC,
  the Gym ids, the vector envs).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from helpers import SQUARE, TINY_LANDMARKS

from pursuit_env import City, pursuit_v0
from pursuit_env.config import CHASER, DEFAULT_FOV_DEG, GOAL_RADIUS, RUNNER, WALL_BACKOFF, EnvConfig
from pursuit_env.state import WorldState
from pursuit_env.step import move_agents

# The square city plus four landmarks for these set-ups: P and Q face the building's left and
# right walls (x = 0.4 and x = 0.6) from 0.2 away; SW and SE are joined by the free line
# y = 0.1, below the building.
LANDMARKS = {**TINY_LANDMARKS, "P": (0.2, 0.5), "Q": (0.8, 0.5), "SW": (0.1, 0.1), "SE": (0.9, 0.1)}
STILL = np.zeros(3, dtype=np.float32)


@pytest.fixture(scope="module")
def city() -> City:
    return City(name="rules", buildings=(SQUARE,), landmarks=dict(LANDMARKS))


def state_at(chaser, runner, goal) -> WorldState:
    return WorldState(
        np.array([chaser, runner], dtype=np.float64),
        np.zeros(2),
        np.array(goal, dtype=np.float64),
        "goal",
        0,
        False,
        False,
    )


def reset(env, chaser: str, runner: str, goal: str):
    opts = {"chaser_start": chaser, "runner_start": runner, "runner_goal": goal}
    return env.reset(seed=0, options=opts)


# -- 1. wall backoff -------------------------------------------------------------------------
SPEEDS = (0.25, 0.5, 0.9)
ANGLES_DEG = (0.0, 15.0, -25.0)


def backoff_along_move(start, direction, wall_x: float, stop) -> tuple[float, float]:
    """(distance along the move from ``stop`` to where the ray ``start + s * direction``
    crosses ``x = wall_x``, distance of ``stop`` off the ray)."""
    start, stop = np.asarray(start, dtype=np.float64), np.asarray(stop, dtype=np.float64)
    u = np.asarray(direction, dtype=np.float64)
    u = u / math.hypot(*u)
    entry = start + (wall_x - start[0]) / u[0] * u
    gap = entry - stop
    return float(gap @ u), float(abs(gap[0] * u[1] - gap[1] * u[0]))


@pytest.mark.parametrize("speed", SPEEDS)
def test_blocked_move_stops_wall_backoff_short_in_distance_kernel(city, speed) -> None:
    """Rule: a move that would enter a building stops WALL_BACKOFF short of the entry point,
    measured in distance along the move (not as a fraction of the move), whatever the length
    of the move (speed; at 0.9 the move is also cut at the bounds first) and its angle to the
    wall.  The chaser at P heads for the left wall x = 0.4, the runner at Q mirrored for the
    right wall x = 0.6 (its goal is far away)."""
    cfg = EnvConfig(city=city, speed=speed)
    for deg in ANGLES_DEG:
        th = math.radians(deg)
        vc = (math.cos(th), math.sin(th))
        vr = (-math.cos(th), math.sin(th))
        s = state_at(LANDMARKS["P"], LANDMARKS["Q"], LANDMARKS["N"])
        new = move_agents(cfg, s, np.array([[*vc, 0.0], [*vr, 0.0]]))
        for row, start, v, wall in ((0, "P", vc, 0.4), (1, "Q", vr, 0.6)):
            along, off = backoff_along_move(LANDMARKS[start], v, wall, new[row])
            assert along == pytest.approx(WALL_BACKOFF, rel=1e-3), (speed, deg, row)
            assert off < 1e-15
            assert not city.in_building(new[row])


@pytest.mark.parametrize("speed", SPEEDS)
def test_blocked_move_stops_wall_backoff_short_in_distance_env(city, speed) -> None:
    """The same rule through ``parallel_env(...).step`` with the float32 action the env gets:
    the expected entry point is that of the ray along the float32 velocity."""
    for deg in ANGLES_DEG:
        env = pursuit_v0.parallel_env(city=city, speed=speed, view_range=1e-6)
        reset(env, "P", "N", "S")
        th = math.radians(deg)
        a = np.array([math.cos(th), math.sin(th), 0.0], dtype=np.float32)
        *_, infos = env.step({CHASER: a, RUNNER: STILL})
        stop = infos[CHASER]["position"]
        along, off = backoff_along_move(LANDMARKS["P"], a[:2], 0.4, stop)
        assert along == pytest.approx(WALL_BACKOFF, rel=1e-3), (speed, deg)
        assert off < 1e-15
        np.testing.assert_array_equal(env.world.positions[0], stop)


# -- 2. landing on the goal ------------------------------------------------------------------
# (distance short of the goal where the move ends, lands?): 5e-6 and 0.5e-6
SHORTS = ((5 * GOAL_RADIUS, False), (0.5 * GOAL_RADIUS, True))
SHORT_IDS = ("5e-6-short-stays", "0.5e-6-short-lands")


@pytest.mark.parametrize(("short", "lands"), SHORTS, ids=SHORT_IDS)
def test_runner_lands_on_its_goal_only_within_goal_radius_kernel(city, short, lands) -> None:
    """Rule: a runner move ending within GOAL_RADIUS (1e-6) of its goal is snapped exactly
    onto the goal; one ending 5 radii short stays where it ended.  The runner at (0.8, 0.5)
    moves toward E = (0.9, 0.5) by speed * vx = 0.1 - short (float64 actions: exact)."""
    cfg = EnvConfig(city=city, speed=0.1)
    goal = LANDMARKS["E"]
    s = state_at(LANDMARKS["SW"], (0.8, 0.5), goal)
    vx = (0.1 - short) / 0.1
    new = move_agents(cfg, s, np.array([[0.0, 0.0, 0.0], [vx, 0.0, 0.0]]))
    np.testing.assert_array_equal(new[0], LANDMARKS["SW"])
    if lands:
        assert tuple(new[1]) == goal
    else:
        assert tuple(new[1]) != goal
        assert new[1][1] == 0.5
        assert math.dist(new[1], goal) == pytest.approx(short, rel=1e-6)


@pytest.mark.parametrize(("short", "lands"), SHORTS, ids=SHORT_IDS)
def test_runner_lands_on_its_goal_only_within_goal_radius_env(city, short, lands) -> None:
    """The same rule through ``env.step``: the runner at SW = (0.1, 0.1) walks east with the
    float32 action [1, 0] (exact in float32, so no rounding of the velocity) toward its goal
    SE = (0.9, 0.1) at speed 0.8 - short; the move ends ``short`` before SE.  Landing is
    ``at_goal`` and pays ``goal_reward`` on that step; not landing pays nothing."""
    env = pursuit_v0.parallel_env(city=city, speed=0.8 - short, view_range=1e-6, goal_reward=0.5)
    reset(env, "N", "SW", "SE")
    east = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    _, rew, term, _, infos = env.step({CHASER: STILL, RUNNER: east})
    pos, goal = infos[RUNNER]["position"], LANDMARKS["SE"]
    assert not term[RUNNER]
    if lands:
        assert tuple(pos) == goal
        assert infos[RUNNER]["at_goal"] is True and rew[RUNNER] == 0.5
    else:
        assert tuple(pos) != goal
        assert math.dist(pos, goal) == pytest.approx(short, rel=1e-6)
        assert infos[RUNNER]["at_goal"] is False and rew[RUNNER] == 0.0


# -- 3. the edge of the view cone ------------------------------------------------------------
def cone_defaults() -> list[tuple[str, float | None, float]]:
    """(name, fov_deg to pass (None: the env's default), full cone angle in degrees)."""
    from planners.experiments.tournament import PAPER

    return [("general", None, 45.0), ("paper", PAPER["fov_deg"], 40.0)]


EPS = 1e-4  # radians; float32 rounding of gaze / pi moves the gaze by < 1e-7 rad


@pytest.mark.parametrize(("name", "fov_arg", "fov_deg"), cone_defaults())
def test_view_cone_edge_through_step(city, name, fov_arg, fov_deg) -> None:
    """Rule: the chaser detects the runner when the angle between its gaze and the runner is
    at most fov_deg / 2.  The chaser stands at S = (0.5, 0.1), the runner at E = (0.9, 0.5),
    at exactly 45 degrees, with a free line of sight (y = x - 0.4 passes below the building);
    both stand still.  A gaze (fov/2 - EPS) to either side detects (+1 / -1, terminated),
    (fov/2 + EPS) does not.  Checked for the env's default cone (45 degrees) and the paper
    protocol's (40 degrees, passed as ``fov_deg``)."""
    if fov_arg is None:
        assert fov_deg == DEFAULT_FOV_DEG
    else:
        assert fov_arg == fov_deg
    kwargs = {} if fov_arg is None else {"fov_deg": fov_arg}
    target = math.atan2(0.4, 0.4)
    half = math.radians(fov_deg) / 2.0
    for side in (1.0, -1.0):
        for offset, seen in ((half - EPS, True), (half + EPS, False)):
            env = pursuit_v0.parallel_env(city=city, **kwargs)
            assert env.config.fov_deg == fov_deg
            reset(env, "S", "E", "N")
            gaze = np.float32((target + side * offset) / math.pi)
            # the margin survives float32: the gaze actually sent is within 1e-6 of the aim
            assert abs(abs(float(gaze) * math.pi - target) - offset) < 1e-6
            a = np.array([0.0, 0.0, gaze], dtype=np.float32)
            _, rew, term, _, infos = env.step({CHASER: a, RUNNER: STILL})
            np.testing.assert_array_equal(infos[CHASER]["position"], LANDMARKS["S"])
            np.testing.assert_array_equal(infos[RUNNER]["position"], LANDMARKS["E"])
            where = (name, side, offset)
            if seen:
                assert rew == {CHASER: 1.0, RUNNER: -1.0}, where
                assert term == {CHASER: True, RUNNER: True}, where
                assert infos[CHASER]["detected"] is True, where
            else:
                assert rew == {CHASER: 0.0, RUNNER: 0.0}, where
                assert term == {CHASER: False, RUNNER: False}, where
                assert infos[CHASER]["detected"] is False, where


# -- 4. reward signs in every form of the env ------------------------------------------------
# W = (0.1, 0.5) sees S = (0.5, 0.1) along x + y = 0.6, 0.14 clear of the building's corner
# (0.4, 0.4): with a full-circle cone and speed 0.01, the chaser detects the runner on the
# first step whatever either agent does in that step.
DETECT_KW = {"fov_deg": 360.0, "speed": 0.01}
DETECT_OPTS = {"chaser_start": "W", "runner_start": "S", "runner_goal": "E"}


def test_detection_rewards_parallel_env(city) -> None:
    """Rule: detection pays the chaser +1 and the runner -1 and terminates (parallel env)."""
    env = pursuit_v0.parallel_env(city=city, **DETECT_KW)
    env.reset(seed=0, options=DETECT_OPTS)
    _, rew, term, trunc, _ = env.step({CHASER: STILL, RUNNER: STILL})
    assert rew == {CHASER: 1.0, RUNNER: -1.0}
    assert term == {CHASER: True, RUNNER: True} and not any(trunc.values())


def test_detection_rewards_aec_env(city) -> None:
    """The same through the AEC env: after the runner (who acts second) has acted, ``last()``
    gives each agent its reward, +1 for the chaser and -1 for the runner, terminated."""
    env = pursuit_v0.env(city=city, **DETECT_KW)
    env.reset(seed=0, options=DETECT_OPTS)
    got = {}
    for agent in env.agent_iter(max_iter=10):
        _, rew, term, trunc, _ = env.last()
        if term or trunc:
            got[agent] = (rew, term)
            env.step(None)
        else:
            env.step(STILL)
    assert got == {CHASER: (1.0, True), RUNNER: (-1.0, True)}


@pytest.mark.parametrize(("env_id", "expected"), [("Chaser-v0", 1.0), ("Runner-v0", -1.0)])
def test_detection_rewards_gym_ids(city, env_id, expected) -> None:
    """The same through the Gym ids against the scripted opponent: Chaser-v0 gets +1,
    Runner-v0 -1, terminated, on the first step."""
    env = gymnasium.make(f"pursuit_env/{env_id}", opponent="scripted", city=city, **DETECT_KW)
    env.reset(seed=0, options=DETECT_OPTS)
    _, rew, term, trunc, info = env.step(STILL)
    assert rew == expected and term is True and trunc is False
    assert info["detected"] is True
    env.close()


def test_detection_rewards_vector_envs(city) -> None:
    """The same through ``pursuit_v0.vector_env``: both agents (``role=None``), and each role
    against the scripted opponent, in every world."""
    n = 3
    venv = pursuit_v0.vector_env(n, city=city, **DETECT_KW)
    venv.reset(seed=0, options=DETECT_OPTS)
    still = np.zeros((n, 3), dtype=np.float32)
    _, rew, term, trunc, _ = venv.step({CHASER: still, RUNNER: still})
    np.testing.assert_array_equal(rew[CHASER], np.ones(n))
    np.testing.assert_array_equal(rew[RUNNER], -np.ones(n))
    assert term[CHASER].all() and term[RUNNER].all() and not trunc[CHASER].any()
    for role, expected in (("chaser", 1.0), ("runner", -1.0)):
        renv = pursuit_v0.vector_env(n, role=role, opponent="scripted", city=city, **DETECT_KW)
        renv.reset(seed=0, options=DETECT_OPTS)
        _, r, t, tr, _ = renv.step(still)
        np.testing.assert_array_equal(r, np.full(n, expected))
        assert t.all() and not tr.any()
        renv.close()


@pytest.mark.parametrize(
    ("start", "v", "speed", "end", "moves"),
    [
        ((0.5, 0.1), (3.0, 4.0), 0.1, (0.56, 0.18), True),  # norm 5 clipped to 1: 0.1 * (0.6, 0.8)
        ((0.5, 0.1), (0.3, 0.4), 0.1, (0.53, 0.14), True),  # norm 0.5 kept
        ((0.95, 0.5), (1.0, 0.0), 0.1, (1.0, 0.5), True),  # cut at the right border x = 1
        ((0.5, 0.02), (-0.6, -0.8), 0.1, (0.485, 0.0), True),  # cut at y = 0 at a quarter
        ((0.3, 0.3), (0.0, 0.0), 0.1, (0.3, 0.3), False),  # no move
    ],
)
def test_unobstructed_end_clips_the_norm_and_cuts_at_the_bounds(start, v, speed, end, moves):
    """The move's arithmetic that the env and the agents' action checks share, by hand on the
    unit square's bounds."""
    from pursuit_env.step_kernels import unobstructed_end

    bx, by, m = unobstructed_end(*start, *v, speed, 0.0, 0.0, 1.0, 1.0)
    assert m is moves
    assert (bx, by) == pytest.approx(end, abs=1e-12)
