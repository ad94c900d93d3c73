"""The single-agent Gymnasium views: registered ids, check_env, vector envs, opponents,
seeding and pickling."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pursuit_env
from pursuit_env import GreedyAgent, RandomAgent, SingleAgentEnv, StepOrderError
from pursuit_env.errors import InvalidActionError
from pursuit_env.state import OBS_DIM

IDS = ["pursuit_env/Chaser-v0", "pursuit_env/Runner-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id, fake_display):
    # the render check makes one env per render mode, "human" included (headless here)
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()
    assert fake_display


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_rendering(env_id):
    env = gym.make(env_id, render_mode="rgb_array", render_size=128)
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (128, 128, 3) and frame.dtype == np.uint8


def test_registered_ids_and_roles():
    assert set(IDS) <= set(gym.registry)
    assert gym.make(IDS[0]).unwrapped.agent == "chaser_0"
    assert gym.make(IDS[1]).unwrapped.agent == "runner_0"
    pursuit_env.register_envs()  # idempotent


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_without_arguments(env_id):
    # what SB3's make_vec_env(env_id) does: gym.make(env_id) per copy, no arguments
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(3)])
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, OBS_DIM) and obs.dtype == np.float32
    for _ in range(40):  # crosses episode ends (autoreset)
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert obs.shape == (3, OBS_DIM)
    envs.close()


def test_episode_runs_with_gym_make_kwargs():
    env = gym.make("pursuit_env/Runner-v0", max_cycles=5, opponent="random")
    obs, info = env.reset(seed=1)
    names = env.unwrapped.parallel_env.landmark_names
    assert names[info["goal_index"]] == env.unwrapped.parallel_env.world.goal_name
    n = 0
    done = False
    while not done:
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        n += 1
        done = term or trunc
        assert type(term) is bool and type(trunc) is bool and isinstance(rew, float)
    assert n <= 5


def test_seeded_resets_are_reproducible_opponent_included():
    def run(env, seed):
        env.action_space.seed(seed)
        out = [env.reset(seed=seed)[0]]
        for _ in range(60):
            obs, rew, term, trunc, info = env.step(env.action_space.sample())
            out.append(obs)
            if term or trunc:
                out.append(env.reset()[0])  # unseeded: continues the seeded stream
        return np.array(out)

    a = SingleAgentEnv("chaser", opponent="random")
    b = SingleAgentEnv("chaser", opponent="random")
    np.testing.assert_array_equal(run(a, 7), run(b, 7))
    assert not np.array_equal(run(a, 7), run(a, 8))


def test_opponent_seed_is_derived_from_the_reset_seed():
    class Recorder:
        def __init__(self):
            self.seeds = []

        def reset(self, seed=None):
            self.seeds.append(seed)

        def act(self, observation, info):
            return np.zeros(3, dtype=np.float32)

    r1, r2 = Recorder(), Recorder()
    SingleAgentEnv("runner", opponent=r1).reset(seed=5)
    SingleAgentEnv("runner", opponent=r2).reset(seed=5)
    assert r1.seeds == r2.seeds and isinstance(r1.seeds[0], int)


def test_opponent_gets_its_own_observation_and_info():
    class Spy:
        def reset(self, seed=None):
            self.obs = []

        def act(self, observation, info):
            self.obs.append((observation.copy(), dict(info)))
            return np.zeros(3, dtype=np.float32)

    spy = Spy()
    env = SingleAgentEnv("chaser", opponent=spy)
    env.reset(seed=0)
    env.step(np.zeros(3, dtype=np.float32))
    obs, info = spy.obs[0]
    assert obs[5] == 1.0 and "goal_index" in info  # the runner's view


def test_opponent_resolution():
    from planners.agents import PlannerAgent

    env = SingleAgentEnv("chaser", max_cycles=9)
    # the default opponent is the naive planner, built for the env's episode length and speed
    assert isinstance(env.opponent, PlannerAgent) and env.opponent.role == "runner"
    assert env.opponent.level == 0 and env.opponent.config.max_cycles == 9
    smart = SingleAgentEnv("runner", opponent="smart", opponent_options={"K": 3, "L": 2})
    assert smart.opponent.level == 1 and (smart.opponent.config.K, smart.opponent.config.L) == (
        3,
        2,
    )
    assert isinstance(SingleAgentEnv("runner", opponent="scripted").opponent, GreedyAgent)
    assert isinstance(SingleAgentEnv("runner", opponent="random").opponent, RandomAgent)
    with pytest.raises(TypeError, match="reset"):
        SingleAgentEnv("runner", opponent=42)
    with pytest.raises(ValueError, match="role"):
        SingleAgentEnv("referee")


def test_named_opponents_go_through_the_registry(monkeypatch):
    from pursuit_env import opponents

    calls = []

    def factory(role, *, city, speed, max_cycles, **options):
        calls.append((role, city.name, speed, max_cycles, options))
        return GreedyAgent(role)

    registry = opponents.OpponentRegistry(group="pursuit_env.no-such-group")
    registry.register("mine", factory)
    monkeypatch.setattr(opponents, "REGISTRY", registry)
    env = SingleAgentEnv("chaser", opponent="mine", opponent_options={"x": 1}, max_cycles=9)
    assert calls == [("runner", "bremen", pytest.approx(0.0583), 9, {"x": 1})]
    env.reset(seed=0)
    env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(opponents.UnknownOpponentError, match="registered: mine"):
        SingleAgentEnv("chaser", opponent="naive")


def test_bad_action_is_rejected_before_the_opponent_moves():
    env = SingleAgentEnv("chaser", opponent="scripted")
    env.reset(seed=0)
    state = env.parallel_env.state().copy()
    opponent_memory = env.opponent._last
    with pytest.raises(InvalidActionError, match="chaser_0"):
        env.step(np.array([np.nan, 0, 0]))
    np.testing.assert_array_equal(env.parallel_env.state(), state)
    assert env.opponent._last == opponent_memory
    env.step(np.zeros(3))


def test_step_order_errors():
    env = SingleAgentEnv("runner", max_cycles=2)
    with pytest.raises(StepOrderError, match="before reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    env.step(np.zeros(3))
    *_, trunc, _ = env.step(np.zeros(3))
    assert trunc
    with pytest.raises(StepOrderError, match="episode ended"):
        env.step(np.zeros(3))


@pytest.mark.parametrize("env_id", IDS)
def test_wrapper_pickles_and_steps_identically(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    env.step(np.full(3, 0.3, dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(10):
        a = np.array([0.5, -0.4, 0.2], dtype=np.float32)
        r1, r2 = env.step(a), clone.step(a)
        np.testing.assert_array_equal(r1[0], r2[0])
        assert r1[1:4] == r2[1:4]
        if r1[2] or r1[3]:
            break
