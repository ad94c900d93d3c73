"""Planner agents through the env API: every pairing runs, deterministically, at tiny budgets."""

from __future__ import annotations

import itertools
import pickle

import numpy as np
import pytest

from planners import make_agent
from planners.agents import parse_level
from pursuit_env import pursuit_v0
from pursuit_env.evaluation import first_detection, rollout, run_episode

T = 6
TINY = {"K": 4, "L": 2, "n_candidates": 4, "max_cycles": T, "n_chunks": 2}
OPTS = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}


def agent(role: str, level: int, **kw: object):  # noqa: ANN201
    opts = {k: v for k, v in TINY.items() if role == "chaser" or k not in ("K", "L")}
    opts.update(kw)
    return make_agent(role, level, **opts)


def play(chaser_level: int, runner_level: int, seed: int, **env_kw: object):  # noqa: ANN201
    env = pursuit_v0.parallel_env(max_cycles=T, **env_kw)
    return run_episode(
        env, agent("chaser", chaser_level), agent("runner", runner_level), seed, OPTS
    )


@pytest.mark.parametrize(("c", "r"), list(itertools.product([0, 1, 2], [0, 1])))
def test_every_pairing_runs_and_is_deterministic(c: int, r: int) -> None:
    a = play(c, r, seed=11)
    b = play(c, r, seed=11)
    assert 1 <= a.steps <= T
    np.testing.assert_array_equal(a.chaser.positions, b.chaser.positions)
    np.testing.assert_array_equal(a.runner.positions, b.runner.positions)
    np.testing.assert_array_equal(a.chaser.gazes, b.chaser.gazes)
    assert a.detection_step == b.detection_step


def test_different_seeds_give_different_chaser_moves() -> None:
    a = play(1, 0, seed=1)
    b = play(1, 0, seed=2)
    n = min(len(a.chaser.positions), len(b.chaser.positions))
    assert not np.array_equal(a.chaser.positions[:n], b.chaser.positions[:n])


def test_act_twice_on_same_observation_does_not_advance() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 2)
    ch.reset(seed=5)
    a1 = ch.act(obs["chaser_0"], infos["chaser_0"])
    d1 = ch.diagnostics
    a2 = ch.act(obs["chaser_0"], infos["chaser_0"])
    np.testing.assert_array_equal(a1, a2)
    assert ch.diagnostics is d1  # no new decision was made


def test_chaser_diagnostics() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 2, K=6, L=3)
    ch.reset(seed=0)
    ch.act(obs["chaser_0"], infos["chaser_0"])
    d = ch.diagnostics
    assert len(d["particles"]) == 6
    assert d["particles"].shape == (6, T + 1, 2)
    assert d["runner_samples"].shape == (6, 3, T + 1, 2)
    assert d["imagined_chasers"].shape == (6, 3, T + 1, 2)
    assert set(d["log_z"]) == {"chaser", "runner"}
    assert 1.0 <= d["ess"] <= 6.0
    assert 0 < d["fractional_ess"] <= 1
    assert np.isfinite(d["gaze"])
    overlays = ch.overlays()
    assert overlays  # something to draw


def test_action_in_space_and_moves_at_speed() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 1)
    ch.reset(seed=0)
    a = ch.act(obs["chaser_0"], infos["chaser_0"])
    assert env.action_space("chaser_0").contains(a)
    assert np.hypot(a[0], a[1]) == pytest.approx(1.0, abs=1e-6)


def test_workers_do_not_change_the_episode() -> None:
    """Particles evaluated in a 2-process pool give the same episode, bit for bit."""
    env_kw = {"max_cycles": T}
    res = []
    for w in (1, 2):
        ch = agent("chaser", 2, workers=w)
        env = pursuit_v0.parallel_env(**env_kw)
        res.append(run_episode(env, ch, agent("runner", 0), 3, OPTS))
        ch.close()
    np.testing.assert_array_equal(res[0].chaser.positions, res[1].chaser.positions)
    np.testing.assert_array_equal(res[0].chaser.gazes, res[1].chaser.gazes)


def test_agent_pickles_and_continues_identically() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 1)
    ch.reset(seed=4)
    ch.act(obs["chaser_0"], infos["chaser_0"])
    clone = pickle.loads(pickle.dumps(ch))
    obs, _, _, _, infos = env.step(
        {
            "chaser_0": ch.act(obs["chaser_0"], infos["chaser_0"]),
            "runner_0": np.zeros(3, np.float32),
        }
    )
    np.testing.assert_array_equal(
        ch.act(obs["chaser_0"], infos["chaser_0"]), clone.act(obs["chaser_0"], infos["chaser_0"])
    )


@pytest.mark.parametrize("gaze", ["action", "oracle"])
@pytest.mark.parametrize("runner_level", [0, 1])
def test_scored_rollouts_match_direct_episodes(gaze: str, runner_level: int) -> None:
    """The tournament's shortcut: one chaser rollout and one runner rollout, scored with the
    env's detection rule, give the direct episode's detection step.

    Exact only while the runner follows its plan: a planned move that grazes a building corner
    can be stopped at the corner by the env (the action is float32), and the runner then
    replans with what it saw of the chaser, which a rollout without the chaser cannot
    reproduce.  The compiled backend's paths hit that case in these seeds (seed 0: stopped at
    a corner of a building at step 7), the OMPL backend's do not; this test pins the shortcut
    itself, so it runs with the OMPL backend."""
    env_kw = {"max_cycles": 12, "chaser_gaze": gaze}
    city = pursuit_v0.parallel_env(**env_kw).unwrapped.city
    opts = {"max_cycles": 12, "rrt_backend": "ompl"}
    for seed in range(4):
        direct = run_episode(
            pursuit_v0.parallel_env(**env_kw),
            make_agent("chaser", 1, K=4, L=2, **opts),
            make_agent("runner", runner_level, n_candidates=4, **opts),
            seed,
            OPTS,
        )
        factory = lambda **kw: pursuit_v0.parallel_env(**{**env_kw, "chaser_gaze": "action"}, **kw)  # noqa: E731
        c = rollout(factory, make_agent("chaser", 1, K=4, L=2, **opts), "chaser", seed, OPTS)
        r = rollout(
            factory,
            make_agent("runner", runner_level, n_candidates=4, **opts),
            "runner",
            seed,
            OPTS,
        )
        n = direct.steps + 1
        np.testing.assert_array_equal(c.positions[:n], direct.chaser.positions)
        np.testing.assert_array_equal(r.positions[:n], direct.runner.positions)
        step = first_detection(city, c, r.positions, gaze_rule=gaze)
        assert step == direct.detection_step


def test_parse_level_and_option_errors() -> None:
    assert parse_level("chaser", "smartest") == 2
    assert parse_level("runner", "smarter") == 1
    assert parse_level("chaser", 3) == 3
    with pytest.raises(ValueError, match="unknown chaser level"):
        parse_level("chaser", "genius")
    with pytest.raises(ValueError, match="role"):
        parse_level("referee", 0)
    with pytest.raises(TypeError, match="unknown agent option"):
        make_agent("chaser", 1, k=3)
    with pytest.raises(ValueError, match="K must be"):
        make_agent("chaser", 1, K=0)
    with pytest.raises(KeyError, match="unknown landmark"):
        make_agent("chaser", 1, runner_start="Z")


def test_runner_path_bank_option() -> None:
    a = play_with_bank = agent("chaser", 1, runner_path_bank=2)
    assert a.model.bank is not None and a.model.bank.paths.shape[2] == 2
    env = pursuit_v0.parallel_env(max_cycles=T)
    res = run_episode(env, play_with_bank, agent("runner", 0), 0, OPTS)
    assert res.steps >= 1
    with pytest.raises(ValueError, match="runner_path_bank"):
        make_agent("chaser", 1, runner_path_bank=0)
