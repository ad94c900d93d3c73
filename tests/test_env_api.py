"""The PettingZoo contract (pettingzoo.test) plus the checks those tests leave out:
observations in their space and float32, plain-bool done flags, fresh info dicts, spaces
identity, pickling."""

from __future__ import annotations

import functools
import pickle
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

with warnings.catch_warnings():  # pettingzoo.test imports a deprecated classic env
    warnings.simplefilter("ignore", DeprecationWarning)
    from pettingzoo.test import (
        api_test,
        max_cycles_test,
        parallel_api_test,
        parallel_seed_test,
        render_test,
        seed_test,
        state_test,
    )

from pursuit_env import pursuit_v0
from pursuit_env.config import AGENTS, CHASER, RUNNER
from pursuit_env.state import OBS_DIM, OBS_T, OBS_X, ST_T, STATE_DIM


def test_parallel_api():
    parallel_api_test(pursuit_v0.parallel_env(), num_cycles=200)


def test_parallel_api_oracle_gaze_and_blind_runner():
    env = pursuit_v0.parallel_env(chaser_gaze="oracle", runner_observes_chaser=False)
    parallel_api_test(env, num_cycles=100)


def test_parallel_seed():
    parallel_seed_test(pursuit_v0.parallel_env, num_cycles=100)


def test_aec_api():
    api_test(pursuit_v0.env(), num_cycles=100)


def test_aec_seed():
    seed_test(pursuit_v0.env, num_cycles=100)


def test_state():
    state_test(pursuit_v0.env(), pursuit_v0.parallel_env())


def test_max_cycles():
    # max_cycles_test counts steps with random actions and an unseeded reset: a random
    # detection would end an episode early, so the chaser is given a view range (1e-6) it
    # cannot meet from distinct start landmarks within 4 steps; everything else is the module.
    module = types.SimpleNamespace(
        parallel_env=functools.partial(pursuit_v0.parallel_env, view_range=1e-6),
        env=functools.partial(pursuit_v0.env, view_range=1e-6),
    )
    max_cycles_test(module)


def test_render(fake_display):
    # no display in CI: the "human" window is replaced by a recorder of its frames
    render_test(pursuit_v0.env)
    assert fake_display, "human mode showed no frames"
    f = fake_display[-1]
    assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3


def test_module_convention():
    assert pursuit_v0.raw_env is pursuit_v0.PursuitParallelEnv
    assert isinstance(pursuit_v0.parallel_env(), pursuit_v0.raw_env)
    aec = pursuit_v0.env()
    assert isinstance(aec.unwrapped, pursuit_v0.raw_env)
    assert pursuit_v0.parallel_env().metadata["name"] == "pursuit_v0"


def test_env_modules_export_only_what_is_used() -> None:
    """The stage wrappers nothing called are gone (the step is transition_with_observations,
    the batch kernel step_batch with one world); every name of each module's __all__ exists,
    and no module docstring presents an unused ``transition`` as the step.  The former
    ``pursuit_env.core`` is split into these modules, one concern each."""
    from pursuit_env import agent, config, errors, reset, state, step, step_kernels, validation

    assert not (Path(config.__file__).parent / "core.py").exists()
    for module in (agent, config, errors, reset, state, step, step_kernels, validation):
        for name in ("initial_state", "update_gaze", "detect", "compute_rewards", "transition"):
            assert not hasattr(module, name), (module.__name__, name)
        assert all(hasattr(module, name) for name in module.__all__), module.__name__
        assert ":func:`transition`" not in (module.__doc__ or ""), module.__name__
    assert ":func:`transition_with_observations`" in (step.__doc__ or "")


def test_agents_and_spaces():
    env = pursuit_v0.parallel_env()
    assert env.possible_agents == ["chaser_0", "runner_0"]
    assert env.agents == []
    env.reset(seed=0)
    assert env.agents == ["chaser_0", "runner_0"]
    for a in AGENTS:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
        assert env.observation_space(a).shape == (OBS_DIM,)
        assert env.observation_space(a).dtype == np.float32
        assert env.action_space(a).shape == (3,)
        assert env.action_space(a).dtype == np.float32
        assert (env.action_space(a).low == -1).all() and (env.action_space(a).high == 1).all()
    assert env.observation_space(CHASER) == env.observation_space(RUNNER)
    assert env.state_space.shape == (STATE_DIM,)
    with pytest.raises(ValueError, match="unknown agent 'nobody'"):
        env.observation_space("nobody")


def test_observation_space_bounds_follow_city_and_max_cycles():
    env = pursuit_v0.parallel_env(max_cycles=50)
    space = env.observation_space(CHASER)
    assert space.high[OBS_T] == 50
    assert space.low[OBS_X] == 0 and space.high[OBS_X] == 1
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    env.max_cycles = 10
    assert env.observation_space(CHASER).high[OBS_T] == 10
    assert env.state_space.high[ST_T] == 10


def run_random_episodes(env, n_episodes, seed):
    """Yield every (obs, rewards, terms, truncs, infos) of random-action episodes."""
    rng = np.random.default_rng(seed)
    for ep in range(n_episodes):
        obs, infos = env.reset(seed=seed + ep)
        yield obs, None, None, None, infos
        while env.agents:
            actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
            yield env.step(actions)


def test_observations_in_space_float32_and_flags_bool():
    env = pursuit_v0.parallel_env()
    n_steps = 0
    for obs, rew, term, trunc, infos in run_random_episodes(env, 30, seed=1):
        for a in AGENTS:
            o = obs[a]
            assert o.dtype == np.float32 and o.shape == (OBS_DIM,)
            assert env.observation_space(a).contains(o), (a, o)
            assert set(infos[a]) >= {"position", "detected", "step", "gaze"}
            if rew is not None:
                n_steps += 1
                assert type(term[a]) is bool and type(trunc[a]) is bool
                assert type(rew[a]) is float
        assert set(infos[RUNNER]) >= {"goal_index", "at_goal"}
        assert env.state_space.contains(env.state())
    assert n_steps > 300


def test_info_dicts_and_observations_are_fresh_each_step():
    env = pursuit_v0.parallel_env()
    seen: list = []
    for obs, _, _, _, infos in run_random_episodes(env, 2, seed=2):
        for a in AGENTS:
            for old_obs, old_infos in seen:
                assert not np.shares_memory(old_obs[a], obs[a])
                assert old_infos[a] is not infos[a]
                assert not np.shares_memory(old_infos[a]["position"], infos[a]["position"])
        seen.append((obs, infos))
    # mutating what the env returned does not change the env
    obs, infos = env.reset(seed=5)
    before = env.state().copy()
    obs[CHASER][:] = 0
    infos[CHASER]["position"][:] = 99
    np.testing.assert_array_equal(env.state(), before)


def test_info_contents_match_state():
    env = pursuit_v0.parallel_env()
    obs, infos = env.reset(seed=3, options={"runner_goal": "J"})
    w = env.world
    assert type(infos[RUNNER]["goal_index"]) is int
    assert env.landmark_names[infos[RUNNER]["goal_index"]] == "J" == w.goal_name
    assert infos[RUNNER]["at_goal"] is False
    assert infos[CHASER]["step"] == 0 and infos[CHASER]["detected"] is False
    np.testing.assert_array_equal(infos[CHASER]["position"], w.positions[0])
    assert infos[CHASER]["position"].dtype == np.float64
    assert infos[CHASER]["gaze"] == w.gaze[0]


def test_env_pickles_round_trip_then_steps_identically():
    env = pursuit_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step({a: rng.uniform(-1, 1, 3) for a in env.agents})
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    actions = [{a: rng.uniform(-1, 1, 3) for a in AGENTS} for _ in range(30)]
    for act in actions:
        if not env.agents:
            assert not clone.agents
            break
        r1, r2 = env.step(act), clone.step(act)
        for d1, d2 in zip(r1, r2, strict=True):
            assert d1.keys() == d2.keys()
            for k in d1:
                if isinstance(d1[k], dict):
                    assert d1[k].keys() == d2[k].keys()
                    for kk in d1[k]:
                        np.testing.assert_array_equal(d1[k][kk], d2[k][kk])
                else:
                    np.testing.assert_array_equal(d1[k], d2[k])
    # the RNG travels too: the next unseeded reset agrees
    o1, _ = env.reset()
    o2, _ = clone.reset()
    np.testing.assert_array_equal(o1[RUNNER], o2[RUNNER])
    np.testing.assert_array_equal(env.render(), clone.render())


def test_unpickled_city_keeps_read_only_arrays():
    # numpy drops the flag in pickles; a writable copy would make numba recompile every kernel
    env = pickle.loads(pickle.dumps(pursuit_v0.parallel_env()))
    assert not env.city.edges.flags.writeable
    assert not env.config.bounds_array.flags.writeable


def test_fresh_env_pickles_before_reset():
    clone = pickle.loads(pickle.dumps(pursuit_v0.parallel_env()))
    clone.reset(seed=0)
    assert clone.agents == list(AGENTS)
