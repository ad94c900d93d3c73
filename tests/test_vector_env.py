"""The batched env (``pursuit_v0.vector_env``): bit-identical to independent single envs over
whole runs (several episodes per world, autoresets included), Gymnasium's vector-env contract
(spaces, dtypes, autoreset modes, seeding), bad-action validation and the SB3 adapter."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

try:
    from gymnasium.vector import AutoresetMode
except ImportError:  # gymnasium 1.0: the vector env needs the autoreset modes of 1.1+
    pytest.skip("the vector env needs gymnasium >= 1.1", allow_module_level=True)

from pursuit_env import (
    CHASER,
    RUNNER,
    ActionTypeError,
    GreedyAgent,
    InvalidActionError,
    SingleAgentEnv,
    StepOrderError,
    pursuit_v0,
)
from pursuit_env.vector import PursuitRoleVectorEnv, PursuitVectorEnv

AGENTS = (CHASER, RUNNER)
ENV_OPTIONS = [
    {"max_cycles": 12, "fov_deg": 160.0},
    {"max_cycles": 9, "chaser_gaze": "oracle"},
    {"max_cycles": 10, "detection": False, "goal_reward": 1.0, "view_range": 0.5},
]
INFO_KEYS = ("position", "gaze", "step", "detected", "observed_other", "goal_index", "at_goal")


def _single_info_numbers(info: dict[str, Any], names: list[str]) -> dict[str, Any]:
    return {k: info[k] for k in INFO_KEYS}


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random actions, some of them on the box's edges and corners."""
    a = rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32)
    a[rng.random(n) < 0.2] = np.float32(1.0)
    return a


# -- multi-agent form vs independent parallel envs --------------------------------------------
@pytest.mark.parametrize("kwargs", ENV_OPTIONS)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_multi_agent_form_equals_independent_parallel_envs(kwargs: dict, mode: Any) -> None:
    n, steps, seed = 4, 70, 100
    venv = pursuit_v0.vector_env(n, autoreset_mode=mode, **kwargs)
    assert isinstance(venv, PursuitVectorEnv)
    refs = [pursuit_v0.parallel_env(**kwargs) for _ in range(n)]
    names = list(refs[0].city.landmark_names)
    obs, infos = venv.reset(seed=seed)
    ref_done = [False] * n
    for i, env in enumerate(refs):
        o, inf = env.reset(seed=seed + i)
        for a in AGENTS:
            np.testing.assert_array_equal(obs[a][i], o[a])
            for k, v in _single_info_numbers(inf[a], names).items():
                np.testing.assert_array_equal(infos[a][k][i], v)
    rng = np.random.default_rng(7)
    ends = {"terminated": 0, "truncated": 0}
    for _ in range(steps):
        acts = {a: _actions(rng, n) for a in AGENTS}
        obs, rew, term, trunc, infos = venv.step(acts)
        for i, env in enumerate(refs):
            if ref_done[i] and mode == AutoresetMode.NEXT_STEP:
                o, inf = env.reset()
                r = {a: 0.0 for a in AGENTS}
                te = tr = {a: False for a in AGENTS}
                ref_done[i] = False
            else:
                o, r, te, tr, inf = env.step({a: acts[a][i] for a in AGENTS})
                ref_done[i] = te[CHASER] or tr[CHASER]
                if ref_done[i] and mode == AutoresetMode.SAME_STEP:
                    for a in AGENTS:
                        assert infos[a]["_final_obs"][i]
                        np.testing.assert_array_equal(infos[a]["final_obs"][i], o[a])
                        for k, v in _single_info_numbers(inf[a], names).items():
                            np.testing.assert_array_equal(infos[a]["final_info"][k][i], v)
                    o, inf = env.reset()
                    ref_done[i] = False
            for a in AGENTS:
                np.testing.assert_array_equal(obs[a][i], o[a])
                assert rew[a][i] == r[a] and term[a][i] == te[a] and trunc[a][i] == tr[a]
                for k, v in _single_info_numbers(inf[a], names).items():
                    np.testing.assert_array_equal(infos[a][k][i], v)
            ends["terminated"] += bool(te[CHASER])
            ends["truncated"] += bool(tr[CHASER])
    assert ends["truncated"] > 0  # several episodes per world
    if kwargs.get("detection", True):
        assert ends["terminated"] > 0, "no detection: the run does not cover terminations"
    for a in AGENTS:
        assert obs[a].dtype == np.float32 and rew[a].dtype == np.float64
        assert term[a].dtype == np.bool_ and trunc[a].dtype == np.bool_


# -- role envs vs Gymnasium's SyncVectorEnv over SingleAgentEnv --------------------------------
def _compare_infos(got: dict, exp: dict, names: list[str], keys: tuple[str, ...]) -> None:
    for k in keys:
        np.testing.assert_array_equal(got[k], exp[k], err_msg=k)
        np.testing.assert_array_equal(got[f"_{k}"], exp[f"_{k}"], err_msg=k)


@pytest.mark.parametrize("role", ["chaser", "runner"])
@pytest.mark.parametrize("opponent", ["scripted", "random"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_role_env_equals_sync_vector_env_of_single_agent_envs(
    role: str, opponent: str, mode: Any
) -> None:
    n, steps = 4, 60
    kwargs = {"max_cycles": 11, "fov_deg": 300.0}
    venv = pursuit_v0.vector_env(n, role=role, opponent=opponent, autoreset_mode=mode, **kwargs)
    ref = gym.vector.SyncVectorEnv(
        [lambda: SingleAgentEnv(role, opponent=opponent, **kwargs) for _ in range(n)],
        autoreset_mode=mode,
    )
    assert venv.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"] == mode
    names = list(venv.city.landmark_names)
    obs, infos = venv.reset(seed=[5, 17, 2, 40])
    o, inf = ref.reset(seed=[5, 17, 2, 40])
    np.testing.assert_array_equal(obs, o)
    _compare_infos(infos, inf, names, INFO_KEYS)
    rng = np.random.default_rng(3)
    n_done = n_term = 0
    for _ in range(steps):
        act = _actions(rng, n)
        obs, rew, term, trunc, infos = venv.step(act)
        o, r, te, tr, inf = ref.step(act)
        np.testing.assert_array_equal(obs, o)
        np.testing.assert_array_equal(rew, r)
        np.testing.assert_array_equal(term, te)
        np.testing.assert_array_equal(trunc, tr)
        assert rew.dtype == r.dtype and term.dtype == te.dtype
        _compare_infos(infos, inf, names, INFO_KEYS)
        if mode == AutoresetMode.SAME_STEP and "final_obs" in inf:
            np.testing.assert_array_equal(infos["_final_obs"], inf["_final_obs"])
            for k in np.flatnonzero(inf["_final_obs"]):
                np.testing.assert_array_equal(infos["final_obs"][k], inf["final_obs"][k])
            _compare_infos(infos["final_info"], inf["final_info"], names, INFO_KEYS)
        else:
            assert "final_obs" not in infos
        n_done += int((te | tr).sum())
        n_term += int(te.sum())
    assert n_done >= n and n_term > 0  # several episodes per world, detections among them
    # unseeded resets continue every world's generator, as SyncVectorEnv does
    np.testing.assert_array_equal(venv.reset()[0], ref.reset()[0])


def test_agent_factory_fallback_equals_batched_scripted_opponent() -> None:
    """Opponent objects act in Python, one per world: GreedyAgents played that way give the
    same run as the batched scripted opponent (both call the same compiled rule)."""
    n = 3
    kw = {"max_cycles": 10}
    batched = pursuit_v0.vector_env(n, role="chaser", opponent="scripted", **kw)
    centre = tuple(0.5 * (np.array(batched.city.bounds[:2]) + batched.city.bounds[2:]))
    fallback = pursuit_v0.vector_env(
        n, role="chaser", opponent=lambda i: GreedyAgent("runner", centre=centre), **kw
    )
    np.testing.assert_array_equal(batched.reset(seed=9)[0], fallback.reset(seed=9)[0])
    rng = np.random.default_rng(0)
    for _ in range(25):
        act = _actions(rng, n)
        a, b = batched.step(act), fallback.step(act)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)


def test_planner_opponent_falls_back_to_per_world_agents() -> None:
    pytest.importorskip("ompl")
    n, kw = 2, {"max_cycles": 5}
    venv = pursuit_v0.vector_env(n, role="chaser", opponent="naive", **kw)
    ref = gym.vector.SyncVectorEnv(
        [lambda: SingleAgentEnv("chaser", opponent="naive", **kw) for _ in range(n)]
    )
    np.testing.assert_array_equal(venv.reset(seed=1)[0], ref.reset(seed=1)[0])
    rng = np.random.default_rng(1)
    for _ in range(7):
        act = _actions(rng, n)
        for x, y in zip(venv.step(act)[:4], ref.step(act)[:4], strict=True):
            np.testing.assert_array_equal(x, y)


# -- Gymnasium's vector-env contract -----------------------------------------------------------
def test_role_env_spaces_dtypes_and_seeding() -> None:
    n = 5
    venv = pursuit_v0.vector_env(n, role="runner", opponent="scripted")
    assert isinstance(venv, gym.vector.VectorEnv) and isinstance(venv, PursuitRoleVectorEnv)
    single = SingleAgentEnv("runner", opponent="scripted")
    assert venv.num_envs == n
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == gym.vector.utils.batch_space(single.observation_space, n)
    assert venv.action_space == gym.vector.utils.batch_space(single.action_space, n)
    obs, _ = venv.reset(seed=3)
    assert obs.dtype == np.float32 and venv.observation_space.contains(obs)
    venv.action_space.seed(0)
    for _ in range(40):
        obs, rew, term, trunc, _ = venv.step(venv.action_space.sample())
        assert venv.observation_space.contains(obs)
        assert rew.shape == term.shape == trunc.shape == (n,)
        assert rew.dtype == np.float64 and term.dtype == trunc.dtype == np.bool_
        assert not (term & trunc).any()
    again = pursuit_v0.vector_env(n, role="runner", opponent="scripted")
    np.testing.assert_array_equal(again.reset(seed=3)[0], venv.reset(seed=3)[0])
    assert not np.array_equal(again.reset(seed=4)[0], venv.reset(seed=3)[0])
    # seed=s is [s, s+1, ...]; a list seeds world by world
    np.testing.assert_array_equal(again.reset(seed=list(range(3, 3 + n)))[0], venv.reset(seed=3)[0])
    with pytest.raises(ValueError, match="one seed per env"):
        venv.reset(seed=[1, 2])


def test_next_step_autoreset_ignores_the_action_of_a_finished_world() -> None:
    venv = pursuit_v0.vector_env(2, role="chaser", opponent="scripted", max_cycles=3)
    first, _ = venv.reset(seed=0)
    for _ in range(3):
        _, _, _, trunc, _ = venv.step(np.zeros((2, 3), dtype=np.float32))
    assert trunc.all()
    bad = np.full((2, 3), np.nan, dtype=np.float32)  # ignored: every world is being reset
    obs, rew, term, trunc, infos = venv.step(bad)
    assert not rew.any() and not term.any() and not trunc.any()
    assert (infos["step"] == 0).all() and (obs[:, 4] == 0).all()


def test_vector_env_rejects_bad_options() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        pursuit_v0.vector_env(0)
    with pytest.raises(ValueError, match="render"):
        pursuit_v0.vector_env(2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="autoreset_mode"):
        pursuit_v0.vector_env(2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="landmark"):
        pursuit_v0.vector_env(2).reset(options={"chaser_start": "nowhere"})


def test_reset_options_fix_landmarks_in_every_world() -> None:
    venv = pursuit_v0.vector_env(3)
    opts = {"chaser_start": "A", "runner_start": "E", "runner_goal": "I"}
    obs, infos = venv.reset(seed=0, options=opts)
    ref = pursuit_v0.parallel_env()
    o, _ = ref.reset(seed=0, options=opts)
    for a in AGENTS:
        assert (obs[a] == o[a]).all()
    assert (infos[RUNNER]["goal_index"] == venv.city.landmark_names.index("I")).all()


# -- bad actions -------------------------------------------------------------------------------
def test_bad_actions_raise_the_single_envs_errors_naming_the_world() -> None:
    n = 4
    venv = pursuit_v0.vector_env(n)
    with pytest.raises(StepOrderError):
        venv.step({a: np.zeros((n, 3)) for a in AGENTS})
    venv.reset(seed=0)
    ok = np.zeros((n, 3), dtype=np.float32)
    nan = ok.copy()
    nan[2, 1] = np.nan
    with pytest.raises(InvalidActionError, match=r"'runner_0' in env 2 contains NaN"):
        venv.step({CHASER: ok, RUNNER: nan})
    big = ok.copy()
    big[3, 0] = 1.5
    with pytest.raises(InvalidActionError, match=r"'chaser_0' in env 3 is outside"):
        venv.step({CHASER: big, RUNNER: ok})
    with pytest.raises(InvalidActionError, match="shape"):
        venv.step({CHASER: ok[:2], RUNNER: ok})
    with pytest.raises(ActionTypeError):
        venv.step({CHASER: ok.astype(str), RUNNER: ok})
    with pytest.raises(InvalidActionError, match="missing action"):
        venv.step({CHASER: ok})
    with pytest.raises(InvalidActionError, match="unknown agent"):
        venv.step({CHASER: ok, RUNNER: ok, "referee": ok})
    # agent by agent, in the agents' order: the chaser's bad value before the runner's bad
    # shape or bad value, the runner's bad shape before nothing
    with pytest.raises(InvalidActionError, match=r"'chaser_0' in env 3 is outside"):
        venv.step({CHASER: big, RUNNER: ok[:2]})
    with pytest.raises(InvalidActionError, match=r"'chaser_0' in env 3 is outside"):
        venv.step({CHASER: big, RUNNER: nan})
    with pytest.raises(ActionTypeError):
        venv.step({CHASER: ok, RUNNER: ok.astype(str)})
    # nothing changed: the next good step is the first step of every world
    _, _, _, _, infos = venv.step({CHASER: ok, RUNNER: ok})
    assert (infos[CHASER]["step"] == 1).all()
    role = pursuit_v0.vector_env(n, role="chaser", opponent="random")
    with pytest.raises(StepOrderError):
        role.step(ok)
    role.reset(seed=0)
    with pytest.raises(InvalidActionError, match=r"'chaser_0' in env 2 contains NaN"):
        role.step(nan)
    with pytest.raises(ActionTypeError):
        role.step(np.array([["a", "b", "c"]] * n))


# -- Stable-Baselines3 ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sb3() -> Any:
    sb3 = pytest.importorskip("stable_baselines3")
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    return sb3


def test_sb3_adapter_equals_dummy_vec_env(sb3: Any) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from pursuit_env.vector import make_sb3_vec_env

    n, kw = 3, {"max_cycles": 7}
    ours = make_sb3_vec_env(n, "chaser", opponent="scripted", **kw)
    ref = DummyVecEnv([lambda: SingleAgentEnv("chaser", opponent="scripted", **kw)] * n)
    ours.seed(21)
    ref.seed(21)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(20):
        act = _actions(rng, n)
        o, r, d, infos = ours.step(act)
        o2, r2, d2, infos2 = ref.step(act)
        np.testing.assert_array_equal(o, o2)
        np.testing.assert_array_equal(r, r2)
        np.testing.assert_array_equal(d, d2)
        for k in np.flatnonzero(d):
            ends += 1
            np.testing.assert_array_equal(
                infos[k]["terminal_observation"], infos2[k]["terminal_observation"]
            )
            assert infos[k]["TimeLimit.truncated"] == infos2[k]["TimeLimit.truncated"]
    assert ends >= n
    assert ours.get_attr("render_mode") == [None] * n
    assert ours.env_is_wrapped(gym.Wrapper) == [False] * n


def test_sb3_ppo_trains_on_the_batched_env(sb3: Any) -> None:
    from stable_baselines3.common.vec_env import VecMonitor

    from pursuit_env.vector import make_sb3_vec_env

    venv = VecMonitor(make_sb3_vec_env(8, "chaser", opponent="random", max_cycles=8))
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        n_steps=32,
        batch_size=64,
        n_epochs=1,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
        seed=0,
    )
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    assert len(model.ep_info_buffer) > 0  # episodes ended and were logged through VecMonitor
