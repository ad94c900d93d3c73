"""gymnasium.make_vec on the registered ids: the vector entry point (the batched role env) and
Gymnasium's sync / async vector envs over SingleAgentEnv give the same runs."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv

from pursuit_env import ConfigError, SingleAgentEnv
from pursuit_env.state import OBS_DIM
from pursuit_env.vector import PursuitRoleVectorEnv

IDS = {"chaser": "pursuit_env/Chaser-v0", "runner": "pursuit_env/Runner-v0"}
ENTRY = "vector_entry_point"


def _actions(space: gym.Space, seed: int, steps: int) -> list[np.ndarray]:
    space.seed(seed)
    return [space.sample() for _ in range(steps)]


def _run(envs: VectorEnv, seed: Any, actions: list[np.ndarray]) -> list[tuple]:
    out: list[tuple] = [envs.reset(seed=seed)[0]]
    for act in actions:
        obs, rew, term, trunc, _ = envs.step(act)
        out.append((obs, rew, term, trunc))
    return out


def _assert_same_runs(a: list[tuple], b: list[tuple]) -> None:
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:], strict=True):
        for u, v in zip(x, y, strict=True):
            np.testing.assert_array_equal(u, v)


def _check_vector_contract(envs: VectorEnv, n: int, env_id: str, **kwargs: Any) -> None:
    """What Gymnasium's vector API asks of a VectorEnv (gymnasium 1.x has no vector checker);
    ``kwargs``: the env's keywords."""
    single = gym.make(env_id, **kwargs)
    assert isinstance(envs, VectorEnv) and envs.unwrapped is envs
    assert envs.num_envs == n
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, n)
    assert envs.action_space == gym.vector.utils.batch_space(single.action_space, n)
    assert isinstance(envs.metadata["autoreset_mode"], AutoresetMode)
    assert envs.spec is not None and envs.spec.id == env_id
    obs, info = envs.reset(seed=0)
    assert obs.shape == (n, OBS_DIM) and obs.dtype == np.float32
    assert obs in envs.observation_space
    assert isinstance(info, dict)
    for k in [k for k in info if not k.startswith("_")]:
        assert len(info[k]) == n and info[f"_{k}"].dtype == np.bool_
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    assert rew.shape == term.shape == trunc.shape == (n,)
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    single.close()


@pytest.mark.parametrize("role", ["chaser", "runner"])
def test_vector_entry_point_is_the_batched_role_env(role: str) -> None:
    n = 3
    envs = gym.make_vec(
        IDS[role], num_envs=n, vectorization_mode=ENTRY, opponent="scripted", max_cycles=9
    )
    assert isinstance(envs, PursuitRoleVectorEnv)
    assert envs.role == role and envs.opponent_name == "scripted"
    assert envs.config.max_cycles == 9
    assert envs.spec.kwargs["vectorization_mode"] == ENTRY
    _check_vector_contract(envs, n, IDS[role], opponent="scripted", max_cycles=9)
    # the default mode, given a vector entry point, is the vector entry point
    default = gym.make_vec(IDS[role], num_envs=2, opponent="scripted")
    assert isinstance(default, PursuitRoleVectorEnv)
    # the spec remakes it
    again = gym.make_vec(envs.spec)
    assert isinstance(again, PursuitRoleVectorEnv) and again.num_envs == n
    assert again.config.max_cycles == 9
    envs.close()
    default.close()
    again.close()


@pytest.mark.parametrize("role", ["chaser", "runner"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_entry_point_equals_sync(role: str, mode: AutoresetMode) -> None:
    n, kw = 3, {"opponent": "random", "max_cycles": 8, "fov_deg": 300.0}
    batched = gym.make_vec(
        IDS[role], num_envs=n, vectorization_mode=ENTRY, autoreset_mode=mode, **kw
    )
    sync = gym.make_vec(
        IDS[role],
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kw,
    )
    assert isinstance(sync, SyncVectorEnv)
    assert batched.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == mode
    _check_vector_contract(sync, n, IDS[role], **kw)
    _check_vector_contract(batched, n, IDS[role], **kw)
    actions = _actions(batched.action_space, 1, 30)  # crosses episode ends (autoreset)
    _assert_same_runs(_run(batched, [4, 8, 15], actions), _run(sync, [4, 8, 15], actions))
    batched.close()
    sync.close()


def test_default_opponent_is_that_of_gym_make() -> None:
    pytest.importorskip("ompl")
    n, kw = 2, {"max_cycles": 5}
    batched = gym.make_vec(IDS["chaser"], num_envs=n, vectorization_mode=ENTRY, **kw)
    sync = gym.make_vec(IDS["chaser"], num_envs=n, vectorization_mode="sync", **kw)
    assert batched.opponent_name == "naive"
    assert type(sync.envs[0].unwrapped.opponent) is type(batched._opp.agents[0])
    actions = _actions(batched.action_space, 2, 7)
    _assert_same_runs(_run(batched, 1, actions), _run(sync, 1, actions))
    batched.close()
    sync.close()


def test_async_equals_sync() -> None:
    n, kw = 2, {"opponent": "scripted", "max_cycles": 6}
    asyn = gym.make_vec(IDS["runner"], num_envs=n, vectorization_mode="async", **kw)
    sync = gym.make_vec(IDS["runner"], num_envs=n, vectorization_mode="sync", **kw)
    try:
        assert isinstance(asyn, AsyncVectorEnv)
        _check_vector_contract(asyn, n, IDS["runner"], **kw)
        actions = _actions(sync.action_space, 3, 10)
        _assert_same_runs(_run(asyn, 7, actions), _run(sync, 7, actions))
        assert asyn.get_attr("role") == ("runner",) * n
    finally:
        asyn.close()
        sync.close()


def test_sync_passes_kwargs_to_every_env() -> None:
    envs = gym.make_vec(
        IDS["runner"], num_envs=2, vectorization_mode="sync", opponent="scripted", max_cycles=4
    )
    for e in envs.envs:
        assert isinstance(e.unwrapped, SingleAgentEnv) and e.unwrapped.role == "runner"
        assert e.unwrapped.parallel_env.max_cycles == 4
    envs.close()


def test_vector_entry_point_rejects_what_it_cannot_do() -> None:
    with pytest.raises(ConfigError, match="does not render"):
        gym.make_vec(IDS["chaser"], num_envs=2, render_mode="rgb_array", opponent="scripted")
    with pytest.raises(ConfigError, match="max_cycles"):
        gym.make_vec(IDS["chaser"], num_envs=2, max_episode_steps=5, opponent="scripted")
    with pytest.raises(gym.error.Error, match="wrappers"):
        gym.make_vec(
            IDS["chaser"],
            num_envs=2,
            vectorization_mode=ENTRY,
            wrappers=[gym.wrappers.TimeAwareObservation],
        )
    # sync renders
    envs = gym.make_vec(
        IDS["chaser"],
        num_envs=2,
        vectorization_mode="sync",
        render_mode="rgb_array",
        render_size=64,
        opponent="scripted",
    )
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].dtype == np.uint8
    envs.close()


def test_vector_wrappers_work_on_the_batched_env() -> None:
    envs = gym.make_vec(IDS["chaser"], num_envs=2, opponent="scripted", max_cycles=5)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    envs.reset(seed=0)
    seen = False
    for _ in range(12):
        *_, info = envs.step(envs.action_space.sample())
        seen = seen or "episode" in info
    assert seen
    envs.close()
