"""What the env does: determinism over whole episodes, the movement rule (never inside or
through a building), the runner's goal, detection, truncation, the gaze rules, observations,
reset options, state, rendering and the scripts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers import run_script

from pursuit_env import GreedyAgent, Overlay, RandomAgent, draw_frame, geometry, pursuit_v0
from pursuit_env.config import AGENTS, CHASER, RUNNER, WALL_BACKOFF, EnvConfig
from pursuit_env.errors import StepOrderError
from pursuit_env.state import (
    OBS_DIM,
    OBS_GAZE_COS,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_T,
    ST_DETECTED,
    STATE_DIM,
    WorldState,
    action_space,
)
from pursuit_env.step import move_agents, observe


def act(vx=0.0, vy=0.0, gaze=0.0):
    return np.array([vx, vy, gaze], dtype=np.float32)


def still(env):
    return {a: act() for a in env.agents}


def assert_same(x, y):
    """Exact equality of nested step outputs (dicts of arrays / scalars / dicts)."""
    if isinstance(x, dict):
        assert x.keys() == y.keys()
        for k in x:
            assert_same(x[k], y[k])
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)
    else:
        assert type(x) is type(y) and x == y


# -- determinism -----------------------------------------------------------------------------
def play(env, seed, n_steps=40):
    """A whole episode (and the start of the next) with actions drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)]
    for _ in range(n_steps):
        if not env.agents:
            out.append(env.reset())  # unseeded: continues the seeded stream
        actions = {a: rng.uniform(-1, 1, 3) for a in env.agents}
        out.append(env.step(actions))
    return out


@pytest.mark.parametrize("kwargs", [{}, {"chaser_gaze": "oracle"}])
def test_same_seed_same_actions_same_whole_episodes(kwargs):
    env1, env2 = pursuit_v0.parallel_env(**kwargs), pursuit_v0.parallel_env(**kwargs)
    for seed in range(25):
        run1, run2 = play(env1, seed), play(env2, seed)
        assert len(run1) == len(run2)
        for step1, step2 in zip(run1, run2, strict=True):
            for part1, part2 in zip(step1, step2, strict=True):
                assert_same(part1, part2)
    # and the same env replays itself
    assert_same(play(env1, 3)[-1][0], play(env1, 3)[-1][0])


def test_world_state_cannot_be_changed_in_place():
    env = pursuit_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="read-only"):
        env.world.positions[0, 0] = 0.5
    env.step(still(env))
    with pytest.raises(ValueError, match="read-only"):
        env.world.gaze[0] = 1.0


def test_different_seeds_give_different_starts():
    env = pursuit_v0.parallel_env()
    starts = {tuple(env.reset(seed=s)[1][RUNNER]["position"]) for s in range(30)}
    assert len(starts) > 5


# -- never inside or through a building ------------------------------------------------------
def cut_at_unit_square(p, d):
    """p + s d with the largest s <= 1 that stays in [0, 1]^2 (the env's bounds rule)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        to_border = np.where(d > 0, (1 - p) / d, np.where(d < 0, -p / d, np.inf))
    s = np.minimum(1.0, to_border.min(axis=1))
    return np.clip(p + s[:, None] * d, 0.0, 1.0)


def test_no_agent_ever_inside_or_through_a_building():
    env = pursuit_v0.parallel_env(view_range=1e-6)  # no detection: long walks along walls
    city, speed = env.city, env.config.speed
    rng = np.random.default_rng(0)
    starts, ends, requested, at_goal = [], [], [], []
    n_steps = episodes = 0
    while n_steps < 6000:
        env.reset(seed=int(rng.integers(1 << 30)))
        heading = rng.uniform(-1, 1, size=(2, 3))  # half the episodes push one way into walls
        persistent = episodes % 2 == 0
        episodes += 1
        while env.agents:
            prev = env.world.positions.copy()
            a = (
                heading + 0.2 * rng.normal(size=(2, 3))
                if persistent
                else rng.uniform(-1, 1, (2, 3))
            )
            a = np.clip(a, -1, 1)
            env.step({CHASER: a[0], RUNNER: a[1]})
            v = a[:, :2] / np.maximum(1.0, np.hypot(a[:, 0], a[:, 1]))[:, None]
            starts.append(prev)
            ends.append(env.world.positions.copy())
            requested.append(cut_at_unit_square(prev, speed * v))
            at_goal.append([False, env.world.at_goal and bool((prev[1] == env.world.goal).all())])
            n_steps += 1
    p0, p1, req = np.concatenate(starts), np.concatenate(ends), np.concatenate(requested)
    waiting = np.concatenate(at_goal)  # the runner waiting at its goal does not move
    moved = np.hypot(*(p1 - p0).T)
    assert (moved <= speed * (1 + 1e-12)).all()
    assert city.in_bounds(p1).all()
    pts = shapely.points(p1)
    segs = shapely.linestrings(np.stack([p0, p1], axis=1))
    still_ = moved == 0
    for poly in city.buildings:  # independent check with shapely (GEOS)
        assert not shapely.contains_properly(poly, pts).any()
        assert not shapely.relate_pattern(segs[~still_], poly, "T********").any()
    # the walls were actually hit: many requested moves were blocked and cut short
    hit = geometry.segments_blocked(city, p0, req) & ~waiting
    assert hit.mean() > 0.1
    assert (moved[hit] < np.hypot(*(req - p0)[hit].T)).all()
    # and those that were not blocked (after the bounds cut) were made in full
    free = ~hit & ~waiting
    np.testing.assert_allclose(p1[free], req[free], atol=1e-12)
    assert (p1[waiting] == p0[waiting]).all()


# -- the movement rule on the tiny city ------------------------------------------------------
def square_config(square_city, **kw):
    return EnvConfig(city=square_city, **kw)


def state_at(chaser, runner, goal=(0.9, 0.5), gaze=(0.0, 0.0)):
    return WorldState(
        np.array([chaser, runner], dtype=np.float64),
        np.array(gaze, dtype=np.float64),
        np.array(goal, dtype=np.float64),
        "E",
        0,
        False,
        False,
    )


def move(cfg, chaser, runner, a_chaser, a_runner, goal=(0.9, 0.5)):
    s = state_at(chaser, runner, goal)
    return move_agents(cfg, s, np.array([a_chaser, a_runner], dtype=np.float64))


def test_free_move_and_speed(square_city):
    cfg = square_config(square_city, speed=0.1)
    new = move(cfg, (0.1, 0.2), (0.7, 0.2), (1, 0, 0), (0, -0.5, 0))
    np.testing.assert_allclose(new, [[0.2, 0.2], [0.7, 0.15]], atol=1e-15)


def test_velocity_longer_than_one_is_rescaled(square_city):
    cfg = square_config(square_city, speed=0.1)
    new = move(cfg, (0.1, 0.1), (0.7, 0.2), (1, 1, 0), (1, 0.5, 0))
    np.testing.assert_allclose(new[0], [0.1 + 0.1 / math.sqrt(2)] * 2, atol=1e-15)
    step = new[1] - [0.7, 0.2]
    assert np.hypot(*step) == pytest.approx(0.1)


def test_move_into_a_building_stops_just_short_of_it(square_city):
    cfg = square_config(square_city, speed=0.5)
    new = move(cfg, (0.1, 0.5), (0.7, 0.1), (1, 0, 0), (0, 0, 0))
    assert 0.4 - 2 * WALL_BACKOFF <= new[0, 0] < 0.4
    assert new[0, 1] == 0.5
    # diagonal into the corner region
    new = move(cfg, (0.2, 0.2), (0.7, 0.1), (1, 1, 0), (0, 0, 0))
    assert new[0, 0] == pytest.approx(0.4, abs=1e-8) and new[0, 0] < 0.4
    assert not square_city.in_building(new).any()


def test_agent_at_the_wall_pushing_in_does_not_move(square_city):
    cfg = square_config(square_city, speed=0.1)
    new = move(cfg, (0.4, 0.5), (0.7, 0.1), (1, 0, 0), (0, 0, 0))
    np.testing.assert_array_equal(new[0], [0.4, 0.5])
    new = move(cfg, (0.4, 0.5), (0.7, 0.1), (-1, 0, 0), (0, 0, 0))  # but can leave
    np.testing.assert_allclose(new[0], [0.3, 0.5])


def test_move_along_a_wall_and_past_a_corner_is_free(square_city):
    cfg = square_config(square_city, speed=0.4)
    new = move(cfg, (0.3, 0.4), (0.7, 0.1), (1, 0, 0), (0, 0, 0))
    np.testing.assert_allclose(new[0], [0.7, 0.4])
    # grazing the corner (0.4, 0.4) along x + y = 0.8
    new = move(cfg, (0.3, 0.5), (0.7, 0.1), (1 / math.sqrt(2), -1 / math.sqrt(2), 0), (0, 0, 0))
    np.testing.assert_allclose(new[0], [0.3 + 0.4 / math.sqrt(2), 0.5 - 0.4 / math.sqrt(2)])


def test_move_is_cut_at_the_bounds(square_city):
    cfg = square_config(square_city, speed=0.3)
    new = move(cfg, (0.9, 0.5), (0.05, 0.95), (1, 0, 0), (-1, 1, 0))
    assert new[0, 0] == 1.0 and new[0, 1] == 0.5
    assert new[1, 0] == 0.0 and new[1, 1] == pytest.approx(0.95 + 0.05)  # first wall: x = 0


def test_runner_move_ending_near_its_goal_lands_on_it(square_city):
    cfg = square_config(square_city, speed=0.1)
    goal = (0.9, 0.5)
    start = np.array([0.83, 0.47])
    v = (np.array(goal) - start) / 0.1 * (1 + 3e-9)  # overshoots by ~2e-10
    new = move(cfg, (0.1, 0.1), start, (0, 0, 0), (v[0], v[1], 0), goal)
    assert tuple(new[1]) == goal
    # and it does not move away once there
    new2 = move(cfg, (0.1, 0.1), goal, (0, 0, 0), (-1, 0, 0), goal)
    assert tuple(new2[1]) == goal


def test_runner_stays_at_goal_in_an_episode(square_city):
    env = pursuit_v0.parallel_env(city=square_city, view_range=1e-6, goal_reward=0.5)
    obs, infos = env.reset(
        seed=0, options={"runner_start": "W", "runner_goal": "S", "chaser_start": "N"}
    )
    runner = GreedyAgent("runner", speed=env.config.speed)
    rng = np.random.default_rng(0)
    total, arrived_at = 0.0, None
    while env.agents:
        a_r = (
            runner.act(obs[RUNNER], infos[RUNNER]) if arrived_at is None else rng.uniform(-1, 1, 3)
        )
        obs, rew, term, trunc, infos = env.step({CHASER: act(), RUNNER: a_r})
        total += rew[RUNNER]
        if infos[RUNNER]["at_goal"] and arrived_at is None:
            arrived_at = infos[RUNNER]["step"]
        if arrived_at is not None:
            assert tuple(infos[RUNNER]["position"]) == square_city.landmarks["S"]
            assert infos[RUNNER]["at_goal"] is True
    # W -> S is a free straight line of length 0.566: 10 steps of 0.0583
    assert arrived_at == math.ceil(math.hypot(0.4, 0.4) / env.config.speed)
    assert total == 0.5  # goal_reward once, no detection
    assert trunc[RUNNER] and not term[RUNNER]


# -- detection, rewards, termination ---------------------------------------------------------
def test_detection_terminates_with_plus_minus_one(square_city):
    env = pursuit_v0.parallel_env(city=square_city)
    env.reset(seed=0, options={"chaser_start": "W", "runner_start": "S", "runner_goal": "E"})
    # S is at -45 degrees from W, in the open (x + y = 0.6 passes below the square)
    obs, rew, term, trunc, infos = env.step({CHASER: act(gaze=-0.25), RUNNER: act()})
    assert rew == {CHASER: 1.0, RUNNER: -1.0}
    assert term == {CHASER: True, RUNNER: True}
    assert trunc == {CHASER: False, RUNNER: False}
    assert env.agents == []
    assert infos[CHASER]["detected"] and infos[RUNNER]["detected"]
    o = obs[CHASER]
    assert o[OBS_OTHER_SEEN] == 1
    np.testing.assert_allclose(o[[OBS_OTHER_X, OBS_OTHER_Y]], [0.5, 0.1], rtol=1e-6)
    assert env.state()[ST_DETECTED] == 1


def test_detection_switched_off_hides_the_sighting(square_city):
    """Counterfactual rollouts: the runner is in view, but the episode goes on as if it were
    not (no end, no reward, nothing in the chaser's observation); infos report the sighting."""
    env = pursuit_v0.parallel_env(city=square_city, detection=False, max_cycles=3)
    env.reset(seed=0, options={"chaser_start": "W", "runner_start": "S", "runner_goal": "E"})
    for t in range(1, 4):
        obs, rew, term, trunc, infos = env.step({CHASER: act(gaze=-0.25), RUNNER: act()})
        assert rew == {CHASER: 0.0, RUNNER: 0.0} and not term[CHASER]
        assert infos[CHASER]["observed_other"]
        assert not obs[CHASER][OBS_OTHER_SEEN:].any()
        assert infos[CHASER]["detected"] is False
        assert trunc[CHASER] is (t == 3)


def test_occluded_runner_is_not_detected(square_city):
    env = pursuit_v0.parallel_env(city=square_city)
    env.reset(seed=0, options={"chaser_start": "W", "runner_start": "E", "runner_goal": "S"})
    obs, rew, term, trunc, infos = env.step({CHASER: act(gaze=0.0), RUNNER: act()})
    assert rew == {CHASER: 0.0, RUNNER: 0.0} and not term[CHASER]
    assert obs[CHASER][OBS_OTHER_SEEN] == 0
    assert (obs[CHASER][OBS_OTHER_X:] == 0).all()
    assert infos[CHASER]["detected"] is False


def test_truncation_at_max_cycles():
    env = pursuit_v0.parallel_env(max_cycles=7, view_range=1e-6)
    env.reset(seed=4)
    for t in range(1, 8):
        obs, rew, term, trunc, infos = env.step(still(env))
        assert infos[CHASER]["step"] == t
        assert obs[CHASER][OBS_T] == t
        assert trunc[CHASER] is (t == 7) and trunc[RUNNER] is (t == 7)
        assert not term[CHASER]
    assert env.agents == []


def test_env_detection_agrees_with_geometry_visible():
    cfg = EnvConfig()
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 1, size=(3000, 2, 2))
    gaze = rng.uniform(-math.pi, math.pi, size=(3000, 2))
    ours = [observe(cfg, p, g)[0] for p, g in zip(pos, gaze, strict=True)]
    theirs = geometry.visible(cfg.resolved_city, pos[:, 0], gaze[:, 0], pos[:, 1], 45.0)
    np.testing.assert_array_equal(ours, theirs)
    assert 0 < np.sum(ours) < len(ours)


# -- gaze ------------------------------------------------------------------------------------
def test_initial_gaze_faces_the_map_centre(square_city):
    env = pursuit_v0.parallel_env(city=square_city)
    obs, infos = env.reset(options={"chaser_start": "S", "runner_start": "W", "runner_goal": "N"})
    assert infos[CHASER]["gaze"] == pytest.approx(math.pi / 2)  # S (0.5, 0.1) -> centre above
    assert infos[RUNNER]["gaze"] == pytest.approx(math.atan2(0.4, 0.4))  # W faces its goal N


def test_action_gaze_is_pi_times_the_action(square_city):
    env = pursuit_v0.parallel_env(city=square_city, view_range=1e-6)
    env.reset(seed=0)
    for g in (-1.0, -0.5, 0.0, 0.3, 1.0):
        obs, *_, infos = env.step({CHASER: act(gaze=g), RUNNER: act(gaze=0.9)})
        assert infos[CHASER]["gaze"] == pytest.approx(math.pi * g)
        assert obs[CHASER][OBS_GAZE_COS] == pytest.approx(math.cos(math.pi * g), abs=1e-6)


def test_oracle_gaze_looks_at_the_runner_within_range(square_city):
    env = pursuit_v0.parallel_env(city=square_city, chaser_gaze="oracle", oracle_range=1.0)
    env.reset(options={"chaser_start": "W", "runner_start": "S", "runner_goal": "E"})
    *_, infos = env.step({CHASER: act(gaze=0.7), RUNNER: act()})  # gaze action ignored
    assert infos[CHASER]["gaze"] == pytest.approx(-math.pi / 4)
    assert infos[CHASER]["detected"]


def test_oracle_gaze_follows_motion_out_of_range_and_keeps_it_when_still(square_city):
    env = pursuit_v0.parallel_env(city=square_city, chaser_gaze="oracle", oracle_range=0.4)
    env.reset(options={"chaser_start": "W", "runner_start": "E", "runner_goal": "S"})
    *_, infos = env.step({CHASER: act(0.0, 1.0, gaze=-0.9), RUNNER: act()})
    assert infos[CHASER]["gaze"] == pytest.approx(math.pi / 2)  # moved north
    *_, infos = env.step({CHASER: act(-1.0, -1.0), RUNNER: act()})
    assert infos[CHASER]["gaze"] == pytest.approx(-3 * math.pi / 4)
    *_, infos = env.step({CHASER: act(), RUNNER: act()})  # no move: keep the gaze
    assert infos[CHASER]["gaze"] == pytest.approx(-3 * math.pi / 4)


def test_oracle_gaze_uses_the_true_position_even_behind_walls(square_city):
    # E is 0.8 from W, behind the square: within oracle_range the oracle still "knows" it
    env = pursuit_v0.parallel_env(city=square_city, chaser_gaze="oracle", oracle_range=0.85)
    env.reset(options={"chaser_start": "W", "runner_start": "E", "runner_goal": "S"})
    *_, infos = env.step(still(env))
    assert infos[CHASER]["gaze"] == pytest.approx(0.0)
    assert not infos[CHASER]["detected"]


def test_runner_heading_follows_its_motion(square_city):
    env = pursuit_v0.parallel_env(city=square_city, view_range=1e-6)
    env.reset(options={"chaser_start": "W", "runner_start": "E", "runner_goal": "S"})
    *_, infos = env.step({CHASER: act(), RUNNER: act(0.0, 1.0)})
    assert infos[RUNNER]["gaze"] == pytest.approx(math.pi / 2)
    *_, infos = env.step(still(env))
    assert infos[RUNNER]["gaze"] == pytest.approx(math.pi / 2)


# -- observations ----------------------------------------------------------------------------
def test_observation_layout(square_city):
    env = pursuit_v0.parallel_env(city=square_city)
    obs, _ = env.reset(options={"chaser_start": "W", "runner_start": "E", "runner_goal": "N"})
    c, r = obs[CHASER], obs[RUNNER]
    np.testing.assert_allclose(c[:6], [0.1, 0.5, 1.0, 0.0, 0.0, 0.0], atol=1e-7)
    assert (c[6:] == 0).all()  # no goal, runner not observed at reset
    np.testing.assert_allclose(r[[0, 1, 4, 5]], [0.9, 0.5, 0.0, 1.0])
    np.testing.assert_allclose(r[6:10], [0.5, 0.9, 1.0, 1.0])
    np.testing.assert_allclose(r[10:], [0.1, 0.5, 1.0, 0.0], atol=1e-7)


def test_blind_runner_does_not_observe_the_chaser(square_city):
    env = pursuit_v0.parallel_env(city=square_city, runner_observes_chaser=False)
    obs, infos = env.reset(seed=0)
    assert obs[RUNNER][OBS_OTHER_SEEN] == 0 and (obs[RUNNER][10:] == 0).all()
    assert infos[RUNNER]["observed_other"] is False


# -- reset options and state -----------------------------------------------------------------
def test_reset_options_fix_landmarks():
    env = pursuit_v0.parallel_env()
    city = env.city
    env.reset(seed=0, options={"chaser_start": "A", "runner_start": "B", "runner_goal": "C"})
    w = env.world
    np.testing.assert_array_equal(w.positions, [city.landmarks["A"], city.landmarks["B"]])
    assert w.goal_name == "C"
    env.reset(seed=0, options={"runner_goal": "C", "something_else": 1})  # unknown key ignored
    assert env.world.goal_name == "C"


def test_random_landmarks_are_distinct_and_cover_the_map():
    env = pursuit_v0.parallel_env()
    names = env.city.landmark_names
    seen = set()
    for s in range(200):
        env.reset(seed=s)
        w = env.world
        lm = {tuple(np.round(xy, 9)): n for n, xy in zip(names, env.city.landmark_xy, strict=True)}
        c, r = lm[tuple(np.round(w.positions[0], 9))], lm[tuple(np.round(w.positions[1], 9))]
        assert c != r and w.goal_name != r
        seen |= {c, r, w.goal_name}
    assert seen == set(names)


def test_state_layout():
    env = pursuit_v0.parallel_env()
    env.reset(seed=2)
    env.step({a: act(0.3, -0.2, 0.4) for a in AGENTS})
    w, s = env.world, env.state()
    assert s.dtype == np.float32 and s.shape == (STATE_DIM,)
    expected = [
        *w.positions[0],
        math.cos(w.gaze[0]),
        math.sin(w.gaze[0]),
        *w.positions[1],
        *w.goal,
        1,
        0,
    ]
    np.testing.assert_allclose(s, expected, rtol=1e-6)
    assert env.state_space.contains(s)


# -- rendering -------------------------------------------------------------------------------
def test_rgb_frame_and_overlays():
    env = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=256)
    env.reset(seed=0)
    env.step(still(env))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (256, 256, 3)
    path = np.array([[0.1, 0.1], [0.5, 0.5], [0.9, 0.2]])
    env.unwrapped.set_overlay(
        "plan", Overlay(paths=(path,), color=(255, 0, 255), label="plan", alpha=1.0)
    )
    env.set_overlay(
        "particles", Overlay(points=np.array([[0.3, 0.7], [0.6, 0.8]]), color=(0, 200, 0))
    )
    with_overlays = env.render()
    assert (with_overlays != frame).any()
    assert set(env.overlays) == {"plan", "particles"}
    env.set_overlay("plan", None)
    env.set_overlay("particles", None)
    np.testing.assert_array_equal(env.render(), frame)
    env.set_overlay("x", Overlay(paths=(path,)))
    env.reset(seed=0)
    assert env.overlays == {}  # reset clears overlays
    with pytest.raises(TypeError, match="Overlay"):
        env.set_overlay("bad", "not an overlay")  # type: ignore[arg-type]


def test_overlay_validation():
    with pytest.raises(ValueError, match="shape"):
        Overlay(paths=(np.zeros((3, 3)),))
    with pytest.raises(TypeError, match="sequence"):
        Overlay(paths=np.zeros((3, 2)))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="color"):
        Overlay(color=(300, 0, 0))
    with pytest.raises(ValueError, match="alpha"):
        Overlay(alpha=2.0)
    with pytest.raises(ValueError, match="NaN"):
        Overlay(points=np.array([[np.nan, 0.0]]))


def test_draw_frame_without_an_env(square_city):
    empty = draw_frame(square_city, size=128)
    assert empty.shape == (128, 128, 3)
    s = state_at((0.1, 0.5), (0.9, 0.5))
    frame = draw_frame(square_city, s, size=128, overlays=[Overlay(points=np.array([[0.2, 0.2]]))])
    assert (frame != empty).any()


def test_render_needs_a_mode_and_a_reset():
    env = pursuit_v0.parallel_env(render_mode="rgb_array")
    with pytest.raises(StepOrderError, match="reset"):
        env.render()
    env = pursuit_v0.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_human_mode_without_a_display_draws_offscreen(monkeypatch):
    # require_display is still a clear error; the env falls back to off-screen drawing
    # (more in tests/test_headless.py)
    import matplotlib

    from pursuit_env import render
    from pursuit_env.render import HeadlessRenderWarning, RenderError

    monkeypatch.setattr(matplotlib, "get_backend", lambda: "agg")
    monkeypatch.setattr(render, "_headless_warned", False)
    with pytest.raises(RenderError, match="display"):
        render.require_display()
    with pytest.warns(HeadlessRenderWarning, match="without a display"):
        env = pursuit_v0.parallel_env(render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    assert isinstance(env._screen.window, render.OffscreenWindow)


# -- scripted agents and scripts -------------------------------------------------------------
def test_greedy_runner_walks_straight_to_its_goal(square_city):
    env = pursuit_v0.parallel_env(city=square_city, view_range=1e-6)
    obs, infos = env.reset(options={"chaser_start": "N", "runner_start": "W", "runner_goal": "S"})
    agents = {CHASER: GreedyAgent("chaser", centre=(0.5, 0.5)), RUNNER: GreedyAgent("runner")}
    while env.agents:
        obs, *_, infos = env.step({a: agents[a].act(obs[a], infos[a]) for a in env.agents})
    assert infos[RUNNER]["at_goal"]


def test_greedy_chaser_sweeps_when_stuck(square_city):
    agent = GreedyAgent("chaser_0", centre=(0.5, 0.5))  # agent names are accepted too
    obs = np.zeros(OBS_DIM, dtype=np.float32)
    obs[[0, 1]] = 0.5, 0.3
    a1 = agent.act(obs, {})
    a2 = agent.act(obs, {})  # did not move: sweeps by the field of view
    assert a1[2] == pytest.approx(0.5)
    assert a2[2] == pytest.approx(0.75)
    with pytest.raises(ValueError, match="role"):
        GreedyAgent("referee")


def test_random_agent_is_seeded_and_in_space():
    agent = RandomAgent()
    agent.reset(5)
    a = [agent.act(np.zeros(14), {}) for _ in range(20)]
    agent.reset(5)
    b = [agent.act(np.zeros(14), {}) for _ in range(20)]
    np.testing.assert_array_equal(a, b)
    space = action_space()
    assert all(space.contains(x) for x in a)


def test_demo_script_runs_and_writes_a_gif(tmp_path):
    gif = tmp_path / "demo.gif"
    res = run_script("demo_scripted.py", "--seed", "1", "--gif", gif, "--max-cycles", "6")
    assert res.returncode == 0, res.stderr
    assert gif.stat().st_size > 1000
    assert "seed 1 on bremen" in res.stdout


def test_bench_env_reports_steps_per_second():
    from planners.experiments.benchmarks import bench_env

    out = bench_env(0.2, seed=0)
    assert out["steps_per_s"] > 0 and out["steps"] >= 2000 and out["seed"] == 0
