"""The env under the PettingZoo wrappers of multi-agent RL libraries (TorchRL, BenchMARL,
Tianshou, skrl, AgileRL): a rollout through each wrapper and a few hundred training steps
with one of its algorithms.  Each library test skips cleanly when the library is not
installed (extra ``marl``; AgileRL needs a venv of its own, see the README).

The first tests need none of the libraries: they check what those wrappers rely on — every
public attribute of PettingZoo's ``ParallelEnv``/``AECEnv`` (the ``observation_spaces`` and
``action_spaces`` dicts beside the methods included), and infos whose values all convert to
tensors (numbers, bools and numeric arrays; the same keys, dtypes and shapes for both agents
at every step, since wrappers build their specs from the first reset).
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pettingzoo import AECEnv, ParallelEnv

from pursuit_env import pursuit_v0
from pursuit_env.config import AGENTS, CHASER, RUNNER

# -- what every wrapper relies on (no library needed) ---------------------------------------


def _public_annotations(cls: type) -> list[str]:
    names: list[str] = []
    for klass in reversed(cls.__mro__):
        names += [n for n in getattr(klass, "__annotations__", {}) if not n.startswith("_")]
    return sorted(set(names))


def test_parallel_env_has_every_public_parallel_env_attribute() -> None:
    env = pursuit_v0.parallel_env(max_cycles=9)
    attrs = _public_annotations(ParallelEnv)
    assert {"observation_spaces", "action_spaces", "possible_agents", "metadata"} <= set(attrs)
    env.reset(seed=0)
    for name in [*attrs, "num_agents", "max_num_agents", "render_mode", "state_space"]:
        assert hasattr(env, name), name
    assert env.metadata["name"] == "pursuit_v0" and env.render_mode is None
    assert env.possible_agents == list(AGENTS) and env.agents == list(AGENTS)
    assert env.num_agents == env.max_num_agents == 2
    assert env.agent_name_mapping == {CHASER: 0, RUNNER: 1}
    assert env.max_cycles == 9
    for a in AGENTS:  # the dicts hold the very objects the methods return
        assert env.observation_spaces[a] is env.observation_space(a)
        assert env.action_spaces[a] is env.action_space(a)
    assert env.landmark_names == env.city.landmark_names


def test_spaces_dicts_follow_max_cycles_assignment() -> None:
    env = pursuit_v0.parallel_env()
    env.max_cycles = 5
    for a in AGENTS:
        assert env.observation_spaces[a] is env.observation_space(a)
        assert env.observation_spaces[a].high[4] == 5  # OBS_T's bound is max_cycles


def test_aec_env_has_every_public_aec_env_attribute_without_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # parallel_to_aec's dicts warn "deprecated"; ours do not
        aec = pursuit_v0.env(render_mode="rgb_array")
        assert aec.metadata["name"] == "pursuit_v0" and aec.render_mode == "rgb_array"
        assert aec.possible_agents == list(AGENTS) and aec.max_num_agents == 2
        assert aec.max_cycles == 28 and aec.agent_name_mapping == {CHASER: 0, RUNNER: 1}
        assert aec.state_space is aec.unwrapped.state_space
        for a in AGENTS:
            assert aec.observation_spaces[a] is aec.observation_space(a)
            assert aec.action_spaces[a] is aec.action_space(a)
        aec.reset(seed=0)
        for name in _public_annotations(AECEnv):
            assert hasattr(aec, name), name
        assert aec.num_agents == 2 and aec.agent_selection == CHASER
    assert isinstance(aec.unwrapped, pursuit_v0.PursuitParallelEnv)
    assert str(aec) == "pursuit_v0"


def _episodes(env: pursuit_v0.PursuitParallelEnv, n: int, seed: int) -> Any:
    rng = np.random.default_rng(seed)
    for i in range(n):
        obs, infos = env.reset(seed=seed + i)
        yield infos
        while env.agents:
            acts = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
            *_, infos = env.step(acts)
            yield infos


def _signature(value: Any) -> tuple[str, tuple[int, ...]]:
    arr = np.asarray(value)
    return arr.dtype.kind, arr.shape


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"chaser_gaze": "oracle", "runner_observes_chaser": False}, {"detection": False}],
)
def test_every_info_value_is_numeric_with_a_fixed_signature(kwargs: dict[str, Any]) -> None:
    env = pursuit_v0.parallel_env(**kwargs)
    first: dict[str, tuple[str, tuple[int, ...]]] | None = None
    n = 0
    for infos in _episodes(env, 6, seed=3):
        assert set(infos) == set(AGENTS)
        for a in AGENTS:
            info = infos[a]
            for key, value in info.items():
                assert isinstance(value, (bool, int, float, np.ndarray)), (a, key, value)
                kind, _ = _signature(value)
                assert kind in "biuf", (a, key, value)  # bool, int, uint or float: no strings
            sig = {k: _signature(v) for k, v in info.items()}
            first = sig if first is None else first
            assert sig == first, (a, sig, first)  # same keys, dtypes and shapes everywhere
            n += 1
    assert n > 2 * 6 * 2


def test_goal_index_names_the_goal_through_landmark_names() -> None:
    env = pursuit_v0.parallel_env()
    for name in env.landmark_names:
        start = "A" if name != "A" else "B"
        _, infos = env.reset(seed=1, options={"runner_goal": name, "runner_start": start})
        assert type(infos[RUNNER]["goal_index"]) is int
        assert env.landmark_names[infos[RUNNER]["goal_index"]] == name == env.world.goal_name
        assert infos[CHASER]["goal_index"] == pursuit_v0.NO_GOAL
        assert infos[CHASER]["at_goal"] is False
        *_, infos = env.step({a: np.zeros(3, np.float32) for a in AGENTS})
        assert env.landmark_names[infos[RUNNER]["goal_index"]] == name


# -- TorchRL ----------------------------------------------------------------------------------


@pytest.fixture
def torch() -> Any:
    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    return torch


def _params(module: Any) -> list[Any]:
    return [p.detach().clone() for p in module.parameters()]


def _changed(before: list[Any], module: Any, torch: Any) -> bool:
    return any(not torch.equal(b, p) for b, p in zip(before, module.parameters(), strict=True))


def test_torchrl_wrappers_rollout_and_mappo_loss_steps(torch: Any) -> None:
    pz = pytest.importorskip("torchrl.envs.libs.pettingzoo")
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer, SamplerWithoutReplacement
    from torchrl.envs.utils import MarlGroupMapType, check_env_specs
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    # one group per role (the default), the AEC form, and both agents in one group
    per_role = pz.PettingZooWrapper(
        pursuit_v0.parallel_env(), return_state=True, use_mask=False, seed=0
    )
    assert per_role.group_map == {"chaser": [CHASER], "runner": [RUNNER]}
    check_env_specs(per_role)
    td = per_role.rollout(60, break_when_any_done=False)  # random actions: episodes may end early
    assert td.batch_size == (60,) and bool(td["next", "done"].any())  # > max_cycles: crosses an end
    aec = pz.PettingZooWrapper(pursuit_v0.env(), return_state=True, use_mask=True, seed=0)
    check_env_specs(aec)
    assert aec.rollout(40, break_when_any_done=False).batch_size == (40,)

    env = pz.PettingZooWrapper(
        pursuit_v0.parallel_env(),
        group_map=MarlGroupMapType.ALL_IN_ONE_GROUP,
        use_mask=False,
        return_state=True,
        seed=0,
    )
    check_env_specs(env)
    info = env.rollout(5)["agents", "info"]
    assert info["goal_index"][0, 0] == pursuit_v0.NO_GOAL and info["goal_index"][0, 1] >= 0

    # MAPPO: shared-parameter actor, centralised critic, clipped PPO loss
    obs_dim = env.observation_spec["agents", "observation"].shape[-1]
    act_spec = env.full_action_spec["agents", "action"]

    def mlp(n_out: int, centralised: bool) -> Any:
        return MultiAgentMLP(
            n_agent_inputs=obs_dim,
            n_agent_outputs=n_out,
            n_agents=2,
            centralised=centralised,
            share_params=True,
            depth=2,
            num_cells=32,
            activation_class=torch.nn.Tanh,
        )

    net = torch.nn.Sequential(mlp(2 * act_spec.shape[-1], False), NormalParamExtractor())
    policy = ProbabilisticActor(
        module=TensorDictModule(
            net,
            in_keys=[("agents", "observation")],
            out_keys=[("agents", "loc"), ("agents", "scale")],
        ),
        spec=act_spec,
        in_keys=[("agents", "loc"), ("agents", "scale")],
        out_keys=[("agents", "action")],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": act_spec.space.low, "high": act_spec.space.high},
        return_log_prob=True,
    )
    critic = TensorDictModule(
        mlp(1, True), in_keys=[("agents", "observation")], out_keys=[("agents", "state_value")]
    )
    loss = ClipPPOLoss(actor_network=policy, critic_network=critic, normalize_advantage=False)
    loss.set_keys(
        reward=env.reward_key,
        action=env.action_key,
        value=("agents", "state_value"),
        done=("agents", "done"),
        terminated=("agents", "terminated"),
        sample_log_prob=("agents", "action_log_prob"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), 3e-4)
    frames = 64
    collector = Collector(env, policy, frames_per_batch=frames, total_frames=5 * frames)
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(), batch_size=32
    )
    before = _params(policy)
    n_steps = n_frames = 0
    for batch in collector:
        n_frames += batch.numel()
        with torch.no_grad():
            loss.value_estimator(
                batch,
                params=loss.critic_network_params,
                target_params=loss.target_critic_network_params,
            )
        buffer.extend(batch.reshape(-1))
        for _ in range(frames // 32):
            out = loss(buffer.sample())
            total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
            assert math.isfinite(total.item())
            total.backward()
            optim.step()
            optim.zero_grad()
            n_steps += 1
    collector.shutdown()
    assert n_frames == 5 * frames and n_steps == 10
    assert _changed(before, policy, torch)


# -- BenchMARL (on TorchRL) -------------------------------------------------------------------


def test_benchmarl_mappo_experiment(torch: Any, tmp_path: Path) -> None:
    pytest.importorskip("benchmarl")
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from benchmarl_task import PursuitTask

    cfg = ExperimentConfig.get_from_yaml()
    cfg.loggers, cfg.create_json, cfg.render, cfg.evaluation = [], False, False, False
    cfg.checkpoint_at_end, cfg.save_folder = False, str(tmp_path)
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"
    cfg.on_policy_collected_frames_per_batch, cfg.on_policy_n_envs_per_worker = 100, 1
    cfg.on_policy_n_minibatch_iters, cfg.on_policy_minibatch_size = 2, 50
    cfg.max_n_frames = 300
    experiment = Experiment(
        task=PursuitTask(name="PURSUIT", config={"max_cycles": 28}),
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=cfg,
    )
    assert experiment.group_map == {"chaser": [CHASER], "runner": [RUNNER]}
    before = _params(experiment.policy)
    experiment.run()
    assert experiment.total_frames == 300 and experiment.n_iters_performed == 3
    assert _changed(before, experiment.policy, torch)


# -- Tianshou ---------------------------------------------------------------------------------


def test_tianshou_pettingzoo_env_and_multi_agent_ppo(torch: Any) -> None:
    pytest.importorskip("tianshou")
    from pettingzoo.utils.env_logger import EnvLogger
    from pettingzoo.utils.wrappers import ClipOutOfBoundsWrapper
    from tianshou.algorithm import PPO
    from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy
    from tianshou.algorithm.multiagent.marl import MultiAgentOnPolicyAlgorithm
    from tianshou.algorithm.optim import AdamOptimizerFactory
    from tianshou.data import Collector, CollectStats, ReplayBuffer
    from tianshou.env import DummyVectorEnv
    from tianshou.env.pettingzoo_env import PettingZooEnv
    from tianshou.trainer import OnPolicyTrainerParams
    from tianshou.utils.net.common import Net
    from tianshou.utils.net.continuous import ContinuousActorProbabilistic, ContinuousCritic

    # rollout through the wrapper (AEC: one agent acts per step)
    env = PettingZooEnv(pursuit_v0.env())
    obs, info = env.reset(seed=0)
    assert obs["agent_id"] == CHASER and obs["obs"].shape == (14,)
    n, done = 0, False
    while not done:
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        n, done = n + 1, term or trunc
    assert 2 <= n <= 2 * 28 and len(rew) == 2

    # Tianshou's MultiAgentPolicy maps actions with its own settings (no scaling, no bounding),
    # not its sub-policies', so Gaussian samples reach the env as drawn; the env rejects
    # actions outside its box, so PettingZoo's ClipOutOfBoundsWrapper clips them first.
    def make() -> Any:
        return PettingZooEnv(ClipOutOfBoundsWrapper(pursuit_v0.env()))

    def dist(loc_scale: Any) -> Any:
        loc, scale = loc_scale
        return torch.distributions.Independent(torch.distributions.Normal(loc, scale), 1)

    shape = env.observation_space.shape
    algorithms = []
    for _ in env.agents:
        actor = ContinuousActorProbabilistic(
            preprocess_net=Net(state_shape=shape, hidden_sizes=[32, 32]),
            action_shape=env.action_space.shape,
        )
        critic = ContinuousCritic(preprocess_net=Net(state_shape=shape, hidden_sizes=[32, 32]))
        policy = ProbabilisticActorPolicy(
            actor=actor,
            dist_fn=dist,
            action_space=env.action_space,
            action_scaling=False,  # MultiAgentPolicy would not apply it (see above)
            action_bound_method=None,
        )
        algorithms.append(PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4)))
    marl = MultiAgentOnPolicyAlgorithm(algorithms=algorithms, env=env)
    envs = DummyVectorEnv([make])  # one env and a plain buffer: fewer numba compilations
    envs.seed(0)
    collector = Collector[CollectStats](marl, envs, ReplayBuffer(2000))
    before = _params(marl)
    EnvLogger.suppress_output()  # the clipping warning, once per clipped action
    try:
        result = marl.run_training(
            OnPolicyTrainerParams(
                training_collector=collector,
                max_epochs=1,
                epoch_num_steps=400,
                collection_step_num_env_steps=200,
                batch_size=64,
                update_step_num_repetitions=2,
                verbose=False,
                show_progress=False,
            )
        )
    finally:
        EnvLogger.unsuppress_output()
    assert result.train_step == 400 and result.update_step == 2 and result.train_episode > 0
    assert _changed(before, marl, torch)


# -- skrl -------------------------------------------------------------------------------------


def test_skrl_pettingzoo_wrapper_and_mappo(torch: Any, tmp_path: Path) -> None:
    pytest.importorskip("skrl")
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.memories.torch import RandomMemory
    from skrl.multi_agents.torch.mappo import MAPPO
    from skrl.trainers.torch import SequentialTrainer
    from skrl.utils.model_instantiators.torch import deterministic_model, gaussian_model

    env = wrap_env(pursuit_v0.parallel_env(), wrapper="pettingzoo")
    assert env.possible_agents == list(AGENTS) and env.num_envs == 1
    obs, infos = env.reset()
    assert obs[CHASER].shape == (1, 14)
    actions = {a: torch.as_tensor(env.action_space(a).sample()).view(1, -1) for a in AGENTS}
    obs, rew, term, trunc, infos = env.step(actions)
    assert rew[RUNNER].shape == (1, 1) and infos[RUNNER]["step"] == 1

    def net(inputs: str) -> list[dict[str, Any]]:
        return [{"name": "net", "input": inputs, "layers": [32, 32], "activations": "tanh"}]

    models = {}
    for uid in AGENTS:
        spaces = {
            "observation_space": env.observation_space(uid),
            "state_space": env.state_space(uid),
            "action_space": env.action_space(uid),
            "device": env.device,
        }
        models[uid] = {
            "policy": gaussian_model(
                **spaces, network=net("OBSERVATIONS"), output="ACTIONS", clip_actions=True
            ),
            "value": deterministic_model(**spaces, network=net("STATES"), output="ONE"),
        }
        for role, model in models[uid].items():
            model.init_state_dict(role=role)
    memories = {uid: RandomMemory(memory_size=64, num_envs=env.num_envs) for uid in AGENTS}
    # skrl 2.1.1: the {} defaults of these per-agent fields fail MAPPO_CFG.expand, so give
    # them per agent
    per_agent = {uid: {} for uid in AGENTS}
    cfg = {
        "learning_rate_scheduler_kwargs": per_agent,
        "observation_preprocessor_kwargs": per_agent,
        "state_preprocessor_kwargs": per_agent,
        "value_preprocessor_kwargs": per_agent,
        "rollouts": 64,
        "learning_epochs": 2,
        "mini_batches": 2,
        "experiment": {"write_interval": 0, "checkpoint_interval": 0, "directory": str(tmp_path)},
    }
    agent = MAPPO(
        possible_agents=env.possible_agents,
        models=models,
        memories=memories,
        cfg=cfg,
        observation_spaces=env.observation_spaces,
        state_spaces=env.state_spaces,
        action_spaces=env.action_spaces,
        device=env.device,
    )
    before = {uid: _params(models[uid]["policy"]) for uid in AGENTS}
    trainer_cfg = {
        "timesteps": 320,
        "headless": True,
        "disable_progressbar": True,
        "close_environment_at_exit": False,
    }
    trainer = SequentialTrainer(cfg=trainer_cfg, env=env, agents=agent)
    trainer.train()  # 320 env steps: five MAPPO updates of 2 epochs x 2 mini-batches
    for uid in AGENTS:
        assert _changed(before[uid], models[uid]["policy"], torch), uid


# -- AgileRL ----------------------------------------------------------------------------------
AGILERL_SKIP_REASON = (
    "AgileRL is not installed; CI does not run this test: .ci/run installs the extras dev, ray, "
    "rl, marl and data, and AgileRL is in none of them, since agilerl 2.58 pins tensordict==0.13.0 "
    "(the marl extra's TorchRL 0.11 needs tensordict 0.11) and pettingzoo<1.27, and imports "
    "peft without declaring it; run it in a venv of its own (see the README)"
)


def test_agilerl_is_in_no_extra_that_ci_installs() -> None:
    """What the skip reason says is true: no optional extra names AgileRL, and .ci/run installs
    extras only (so CI never has it)."""
    import re

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    root = Path(__file__).resolve().parents[1]
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert not [r for reqs in extras.values() for r in reqs if "agilerl" in r.lower()]
    ci = (root / ".ci" / "run").read_text()
    assert "agilerl" not in ci.lower()
    installed = re.findall(r'-e "\.\[([a-z,]+)\]"', ci)
    assert installed == ["dev,ray,rl,marl,data"]
    assert "CI does not run this test" in AGILERL_SKIP_REASON
    assert all(f" {x}" in AGILERL_SKIP_REASON for x in installed[0].split(","))


@pytest.mark.skipif(importlib.util.find_spec("agilerl") is None, reason=AGILERL_SKIP_REASON)
def test_agilerl_vector_env_rollout_and_ippo_training(torch: Any) -> None:
    from agilerl.algorithms import IPPO
    from agilerl.training.train_multi_agent_on_policy import train_multi_agent_on_policy
    from agilerl.vector.pz_async_vec_env import AsyncPettingZooVecEnv

    # AgileRL's PettingZoo vector env (subprocesses) batches observations and infos into arrays
    envs = AsyncPettingZooVecEnv([pursuit_v0.parallel_env for _ in range(2)])
    try:
        obs, info = envs.reset(seed=0)
        assert obs[CHASER].shape == (2, 14)
        for _ in range(40):  # crosses episode ends (autoreset)
            actions = {a: np.stack([envs.single_action_space(a).sample()] * 2) for a in AGENTS}
            obs, rew, term, trunc, info = envs.step(actions)
        assert rew[RUNNER].shape == (2,)
        assert info[RUNNER]["goal_index"].dtype.kind == "i"
        assert (info[CHASER]["goal_index"] == pursuit_v0.NO_GOAL).all()

        env = pursuit_v0.parallel_env()
        agent = IPPO(
            observation_spaces=[env.observation_space(a) for a in env.possible_agents],
            action_spaces=[env.action_space(a) for a in env.possible_agents],
            agent_ids=env.possible_agents,
            learn_step=64,
            batch_size=32,
            update_epochs=2,
            device="cpu",
        )
        before = _params(agent.actors)
        pop, _ = train_multi_agent_on_policy(
            envs, "pursuit_v0", "IPPO", pop=[agent], max_steps=320, evo_steps=320, verbose=False
        )
    finally:
        envs.close()
    assert pop[0].steps >= 320
    assert _changed(before, pop[0].actors, torch)
