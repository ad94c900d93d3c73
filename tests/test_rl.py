"""Smoke tests of the RL researcher's path: SB3 PPO (single agent and SuperSuit parameter
sharing), saved models in the tournament, videos, RLlib-style rendering, the mpe2 benchmark.

Tests that need Stable-Baselines3 / SuperSuit / torch (the ``rl`` extra) skip cleanly without
them; the video and render tests need only the ``plot`` extra.  One test is ``slow``: PPO
trained against the naive runner detects it more often than a random chaser.
"""

from __future__ import annotations

import json
import math
import pickle
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import run_script

# tiny PPO settings shared by the smoke tests: one update of 2 envs x 64 steps
TINY = "--n-steps 64 --batch-size 64 --n-epochs 1 --net-arch 16"


def cli(line: str) -> list[str]:
    """Command-line arguments from one line (shell quoting rules)."""
    return shlex.split(line)


def train_ppo(argv: list[str], timeout: float = 600) -> None:
    """``scripts/train_ppo.py`` as a subprocess; fails the test with its stderr."""
    res = run_script("train_ppo.py", *argv, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]


@pytest.fixture(scope="module")
def sb3() -> Any:
    sb3 = pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)  # tiny nets: more threads only contend (see train_ppo --help)
    return sb3


@pytest.fixture(scope="module")
def trained_chaser(sb3: Any, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A PPO chaser trained for 128 steps against the scripted runner (dummy vec env)."""

    out = tmp_path_factory.mktemp("ppo-chaser")
    argv = cli(
        "--role chaser --opponent scripted --timesteps 128 --n-envs 2 --vec dummy -T 8 "
        f"--eval-freq 0 --final-eval-episodes 2 --seed 3 --out {out} {TINY}"
    )
    train_ppo(argv)
    return out / "model.zip"


# -- SuperSuit parameter sharing ---------------------------------------------------------------
def _shared_vec(n_envs: int, seed: int) -> Any:
    import supersuit as ss

    from pursuit_env import pursuit_v0

    venv = ss.pettingzoo_env_to_vec_env_v1(pursuit_v0.parallel_env(max_cycles=8))
    venv = ss.concat_vec_envs_v1(venv, n_envs, num_cpus=0, base_class="stable_baselines3")
    venv.venv.reset(seed=seed)  # PPO(seed=...) / venv.reset(seed=...) call the missing .seed()
    return venv


@pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined")
def test_supersuit_parameter_sharing_ppo_learns(sb3: Any) -> None:
    from stable_baselines3.common.vec_env import VecMonitor

    venv = VecMonitor(_shared_vec(2, seed=0))
    assert venv.num_envs == 4  # 2 copies x 2 agents
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        n_steps=64,
        batch_size=64,
        n_epochs=1,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
    )
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    venv.close()


def test_supersuit_seeding_through_reset_is_reproducible(sb3: Any) -> None:
    runs = []
    for _ in range(2):
        venv = _shared_vec(2, seed=11)
        obs = [venv.reset()]  # PPO.learn's unseeded reset continues the seeded generators
        for i in range(12):  # crosses an episode end (T = 8): auto-reset inside SuperSuit
            o, _, _, _ = venv.step(np.full((4, 3), 0.1 * (i % 3), dtype=np.float32))
            obs.append(o)
        runs.append(np.array(obs))
        venv.close()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_train_ppo_parameter_sharing_script(sb3: Any, tmp_path: Path) -> None:

    argv = cli(
        "--parameter-sharing --opponent scripted --timesteps 256 --n-envs 1 --vec dummy -T 8 "
        f"--eval-freq 128 --eval-episodes 2 --final-eval-episodes 2 --out {tmp_path} {TINY}"
    )
    train_ppo(argv)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["parameter_sharing"] and summary["timesteps"] >= 256
    assert (tmp_path / "model.zip").exists() and (tmp_path / "evaluations.npz").exists()


# -- single-agent training against a planner in subprocesses -----------------------------------
def test_train_ppo_subprocess_planner_opponent_save_and_reload(sb3: Any, tmp_path: Path) -> None:

    from planners.learned import SB3Policy

    argv = cli(
        "--role chaser --opponent naive --timesteps 256 --n-envs 2 --vec subproc -T 8 --seed 1 "
        f"--eval-freq 128 --eval-episodes 2 --final-eval-episodes 2 --out {tmp_path} {TINY}"
    )
    train_ppo(argv)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["vec"] == "subproc" and summary["timesteps"] >= 256
    for name in ("model.zip", "best_model.zip", "progress.csv", "evaluations.npz", "config.json"):
        assert (tmp_path / name).exists(), name
    assert len(list((tmp_path / "monitor").glob("*.monitor.csv"))) == 2
    # reload: the policy acts like the model's own deterministic predict, inside the box
    model = sb3.PPO.load(tmp_path / "model.zip", device="cpu")
    policy = SB3Policy(tmp_path / "model.zip")
    policy.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs = rng.uniform(0, 1, size=14).astype(np.float32)
        a = policy.act(obs, {})
        assert a.dtype == np.float32 and a.shape == (3,)
        assert np.all(np.abs(a) <= 1.0)
        expected, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(a, np.clip(expected, -1, 1), rtol=0, atol=1e-6)


def test_planner_opponent_pickles_for_subprocess_envs() -> None:
    from planners import make_agent

    for role, level in (("runner", "naive"), ("chaser", "smart")):
        agent = make_agent(role, level, K=4, L=2, max_cycles=6)
        copy = pickle.loads(pickle.dumps(agent))
        assert copy.role == role and copy.level == agent.level


def test_sb3_policy_pickles_and_stochastic_mode_is_seeded(trained_chaser: Path) -> None:
    from planners.learned import SB3Policy

    obs = np.linspace(0, 1, 14, dtype=np.float32)
    det = SB3Policy(trained_chaser)
    clone = pickle.loads(pickle.dumps(det.load()))
    assert clone._model is None  # the network is not pickled; it is reloaded from the path
    np.testing.assert_array_equal(det.act(obs, {}), clone.act(obs, {}))
    sto = SB3Policy(trained_chaser, deterministic=False)
    draws = []
    for _ in range(2):
        sto.reset(seed=5)
        draws.append([sto.act(obs, {}) for _ in range(3)])
    np.testing.assert_array_equal(draws[0], draws[1])
    assert not np.array_equal(draws[0][0], draws[0][1])
    assert all(np.all(np.abs(a) <= 1.0) for a in draws[0])


def test_sb3_policy_errors(tmp_path: Path) -> None:
    from planners.learned import SB3Policy

    policy = SB3Policy(tmp_path / "missing.zip")  # lazy: constructing does not load
    with pytest.raises((FileNotFoundError, ImportError)):
        policy.act(np.zeros(14, dtype=np.float32), {})


def test_sb3_policy_without_stable_baselines3(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from planners.learned import SB3Policy

    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import raises ImportError
    with pytest.raises(ImportError, match=r'"rl" extra'):
        SB3Policy(tmp_path / "model.zip").load()


# -- the tournament ranks a saved model ---------------------------------------------------------
def test_tournament_accepts_a_saved_model(trained_chaser: Path, tmp_path: Path) -> None:
    from planners.experiments.options import PlannerOptions
    from planners.experiments.tournament import TournamentConfig, run_tournament

    chasers = ("smart", f"ppo:{trained_chaser}", f"ppo-sample:{trained_chaser}")
    cfg = TournamentConfig(
        out=tmp_path,
        chasers=chasers,
        runners=("naive",),
        restarts=2,
        planner=PlannerOptions(K=4, L=2),
        T=5,
    )
    run_tournament(cfg)
    summary = json.loads((tmp_path / "summary.json").read_text())
    rates = {r["scenario"]: r["n"] for t in summary["tables"] for r in t["rates"]}
    assert rates == {
        "smart chaser vs naive runner": 2,
        "ppo(model) chaser vs naive runner": 2,
        "ppo-sample(model) chaser vs naive runner": 2,
    }


# -- video ---------------------------------------------------------------------------------------
def _frames(path: Path) -> list[np.ndarray]:
    import imageio.v2 as imageio

    return [np.asarray(f) for f in imageio.mimread(path)]


def test_record_video_gif_with_planner_overlays(tmp_path: Path) -> None:
    pytest.importorskip("imageio")
    from planners import make_agent
    from planners.experiments.episodes import record_episode
    from pursuit_env import pursuit_v0

    out = tmp_path / "episode.gif"
    argv = cli(f"--chaser smart --runner naive -K 4 -L 2 -T 4 --seed 2 --size 128 --out {out}")
    res = run_script("record_video.py", *argv)
    assert res.returncode == 0, res.stderr
    frames = _frames(out)
    assert 2 <= len(frames) <= 5 and frames[0].shape[:2] == (128, 128)
    # the overlay is drawn: frames with and without the smart chaser's belief differ
    env = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=128, max_cycles=4)
    chaser = make_agent("chaser", "smart", K=4, L=2, max_cycles=4)
    runner = make_agent("runner", "naive", max_cycles=4)
    res_ov, with_ov = record_episode(env, chaser, runner, seed=2)
    res_bare, without = record_episode(env, chaser, runner, seed=2, overlays=False)
    assert res_ov.steps == res_bare.steps == len(frames) - 1
    assert not np.array_equal(with_ov.frames[1], without.frames[1])


def test_record_video_mp4_and_learned_agent(trained_chaser: Path, tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "learned.mp4"
    argv = cli(f"--chaser ppo:{trained_chaser} --runner naive -T 3 --size 96 --fps 2 --out {out}")
    res = run_script("record_video.py", *argv)
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 0
    assert len(_frames(out)) >= 2


def test_record_video_format_errors(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import importlib.util

    from planners.experiments.episodes import VideoFormatError, check_video_path

    with pytest.raises(VideoFormatError, match=r"\.gif or \.mp4"):
        check_video_path(tmp_path / "x.avi")
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "imageio_ffmpeg" else real(name, *a),
    )
    with pytest.raises(VideoFormatError, match=r"imageio-ffmpeg.*\.gif"):
        check_video_path(tmp_path / "x.mp4")


# -- RLlib-style rendering -----------------------------------------------------------------------
def test_render_accepts_rllib_style_argument() -> None:
    """RLlib's ``ParallelPettingZooEnv.render()`` calls ``self.par_env.render(self.render_mode)``
    (older releases: ``render(mode="human")``): the env's render must accept the argument."""
    pytest.importorskip("PIL")
    from pursuit_env import pursuit_v0

    env = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=64)
    env.reset(seed=0)
    frame = env.render(env.render_mode)
    assert isinstance(frame, np.ndarray) and frame.shape == (64, 64, 3)
    frame = env.render(*("rgb_array",))
    assert isinstance(frame, np.ndarray) and frame.shape == (64, 64, 3)


# -- mpe2 benchmark -------------------------------------------------------------------------------
def test_bench_mpe_skips_without_mpe2(monkeypatch: pytest.MonkeyPatch) -> None:
    from planners.experiments import benchmarks

    monkeypatch.setitem(sys.modules, "mpe2", None)
    assert set(benchmarks.bench_mpe(0.1, 0)) == {"skipped"}


def test_bench_mpe_action_pool_covers_box_and_discrete() -> None:
    from gymnasium import spaces

    from planners.experiments import benchmarks

    class Env:
        def action_space(self, agent: str) -> Any:
            return spaces.Discrete(5) if agent == "d" else spaces.Box(-1, 1, (3,), np.float32)

    pool = benchmarks._action_pool(Env(), ["d", "b"], np.random.default_rng(0), 50)
    assert len(pool) == 50
    assert all(0 <= p["d"] < 5 and p["b"].shape == (3,) for p in pool)


# -- slow: does PPO learn anything? --------------------------------------------------------------
def _wilson(x: int, n: int, z: float = 1.96) -> tuple[float, float]:
    p = x / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def _detections(chaser: Any, seeds: range) -> int:
    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import run_episode

    env = pursuit_v0.parallel_env()
    runner = make_agent("runner", "naive")
    return sum(run_episode(env, chaser, runner, s).detected for s in seeds)


@pytest.mark.slow
def test_ppo_chaser_beats_random_chaser_against_naive_runner(sb3: Any, tmp_path: Path) -> None:
    """PPO trained for 100k steps against the naive runner vs a uniformly random chaser, on the
    same 2,400 held-out episodes; one-sided two-proportion z-test at the 1% level.

    2,400 episodes per arm give 80% power at the 1% level for an improvement of 0.04 over the
    random chaser's ~0.21 (600 had that power only for ~0.08; the gain PPO reaches in 100k steps
    varies with the training seed and the runner's random paths, 0.03-0.08 seen).

    The trained policy is played as trained: stochastic (seeded per episode).  Its mean action
    alone (``deterministic=True``) is reported too but not tested: a fixed gaze per position
    and time sees less than the sampled one at this budget.
    """
    import time

    from planners.learned import SB3Policy
    from pursuit_env.scripted import RandomAgent

    timesteps = 100_000
    t0 = time.perf_counter()
    argv = cli(
        f"--role chaser --opponent naive --timesteps {timesteps} --n-envs 8 --vec dummy "
        f"--eval-freq 0 --final-eval-episodes 0 --seed 0 --out {tmp_path}"
    )
    train_ppo(argv)
    train_s = time.perf_counter() - t0
    seeds = range(1_000_000, 1_002_400)  # held out: episode seeds the training never used
    n = len(seeds)
    t1 = time.perf_counter()
    x_ppo = _detections(SB3Policy(tmp_path / "model.zip", deterministic=False), seeds)
    x_mean = _detections(SB3Policy(tmp_path / "model.zip", deterministic=True), seeds)
    x_rnd = _detections(RandomAgent(), seeds)
    eval_s = time.perf_counter() - t1
    p_ppo, p_rnd = x_ppo / n, x_rnd / n
    pooled = (x_ppo + x_rnd) / (2 * n)
    z = (p_ppo - p_rnd) / math.sqrt(2 * pooled * (1 - pooled) / n)
    p_value = 0.5 * math.erfc(z / math.sqrt(2))
    report = {
        "timesteps": timesteps,
        "train_s": round(train_s, 1),
        "eval_s": round(eval_s, 1),
        "episodes": n,
        "ppo_stochastic": [x_ppo, p_ppo, _wilson(x_ppo, n)],
        "ppo_mean_action": [x_mean, x_mean / n, _wilson(x_mean, n)],
        "random": [x_rnd, p_rnd, _wilson(x_rnd, n)],
        "z": z,
        "p_value": p_value,
    }
    print(json.dumps(report))
    assert p_value < 0.01, report


def test_env_under_rllib_parallel_pettingzoo_env() -> None:
    """The real RLlib wrapper (skipped unless ``ray[rllib]`` is installed; checked by hand with
    ray 2.61 + gymnasium 1.2.2): a whole episode, then ``render()``, which passes a mode."""
    pytest.importorskip("PIL")
    wrappers = pytest.importorskip("ray.rllib.env.wrappers.pettingzoo_env")
    from pursuit_env import pursuit_v0

    env = wrappers.ParallelPettingZooEnv(
        pursuit_v0.parallel_env(render_mode="rgb_array", render_size=64)
    )
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"chaser_0", "runner_0"}
    steps = 0
    while True:
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        steps += 1
        if term["__all__"] or trunc["__all__"]:
            break
    assert 1 <= steps <= 28
    assert env.render().shape == (64, 64, 3)
