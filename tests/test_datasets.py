"""Planner episodes as Minari datasets (planners.experiments.datasets, scripts/record_dataset.py):
arrays as the Gym id gives them, bit-for-bit replay from the stored seed, resume, CLI errors.
Tiny budgets (K=4, L=2, T=6); skipped without the optional extra ``data``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import run_script

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")

from planners.experiments import datasets  # noqa: E402
from planners.experiments.datasets import (  # noqa: E402
    INFO_KEYS,
    DatasetConfig,
    episode_seeds,
    load_episode,
    record_dataset,
)
from planners.experiments.options import PlannerOptions  # noqa: E402
from planners.experiments.storage import RunConfigError  # noqa: E402

TINY_PLANNER = PlannerOptions(K=4, L=2, runner_candidates=4)
TINY: dict[str, Any] = {"planner": TINY_PLANNER, "T": 6, "seed": 0}
N_EPISODES = 3  # with seed 0 and T=6: one detection (terminated) and two truncations


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[DatasetConfig, dict[str, Any]]:
    args = DatasetConfig(out=tmp_path_factory.mktemp("ds") / "smart", episodes=N_EPISODES, **TINY)
    return args, record_dataset(args)


@pytest.fixture
def dataset(recorded: tuple[DatasetConfig, dict[str, Any]], monkeypatch: pytest.MonkeyPatch) -> Any:
    """The dataset loaded with Minari's own loader and the local path variable."""
    args, summary = recorded
    monkeypatch.setenv("MINARI_DATASETS_PATH", summary["datasets_path"])
    return minari.load_dataset(summary["dataset_id"])


def test_arrays_match_the_gym_spaces(recorded, dataset) -> None:
    args, summary = recorded
    assert summary["dataset_id"] == "pursuit/smart-chaser-v0" == dataset.spec.dataset_id
    assert dataset.total_episodes == N_EPISODES and summary["ran"] == N_EPISODES
    env = dataset.recover_environment()
    assert env.spec.id == "pursuit_env/Chaser-v0"
    assert env.spec.kwargs["opponent"] == "naive"
    assert dataset.observation_space == env.observation_space
    assert dataset.action_space == env.action_space
    metas = list(dataset.storage.get_episode_metadata(range(N_EPISODES)))
    ended = []
    for i, ep in enumerate(dataset.iterate_episodes()):
        n = len(ep.rewards)
        assert 1 <= n <= args.T
        assert ep.observations.shape == (n + 1, 14) and ep.observations.dtype == np.float32
        assert ep.actions.shape == (n, 3) and ep.actions.dtype == np.float32
        assert all(env.observation_space.contains(o) for o in ep.observations)
        assert all(env.action_space.contains(a) for a in ep.actions)
        assert ep.rewards.shape == (n,) and ep.rewards.dtype == np.float64
        for flags in (ep.terminations, ep.truncations):
            assert flags.shape == (n,) and flags.dtype == np.bool_
            assert not flags[:-1].any()
        assert ep.terminations[-1] or ep.truncations[-1]
        ended.append("terminated" if ep.terminations[-1] else "truncated")
        assert sorted(ep.infos) == sorted(INFO_KEYS)
        assert all(len(v) == n + 1 for v in ep.infos.values())
        assert ep.infos["position"].shape == (n + 1, 2)
        assert list(ep.infos["step"]) == list(range(n + 1))
        seed, agent_seed = episode_seeds(args.seed, i)
        assert metas[i]["seed"] == seed and int(metas[i]["agent_seed"]) == agent_seed
        assert int(metas[i]["unit"]) == i
    assert sorted(set(ended)) == ["terminated", "truncated"]  # both endings are covered
    assert summary["detected"] == ended.count("terminated")


def test_replaying_the_actions_with_the_seed_is_bit_for_bit(dataset) -> None:
    metas = list(dataset.storage.get_episode_metadata(range(N_EPISODES)))
    for ep, meta in zip(dataset.iterate_episodes(), metas, strict=True):
        env = dataset.recover_environment()
        obs, info = env.reset(seed=meta["seed"])
        assert obs.tobytes() == ep.observations[0].tobytes()
        assert info["position"].tobytes() == ep.infos["position"][0].tobytes()
        for t, action in enumerate(ep.actions):
            obs, reward, term, trunc, info = env.step(action)
            assert obs.tobytes() == ep.observations[t + 1].tobytes()
            assert reward == ep.rewards[t]
            assert term == ep.terminations[t] and trunc == ep.truncations[t]
            for k in INFO_KEYS:
                assert np.array_equal(info[k], ep.infos[k][t + 1]), k
        env.close()


def test_the_recorded_planner_replays_with_its_seed(recorded) -> None:
    """The episode is a function of its two seeds: the planner, rebuilt and reseeded, plays the
    stored actions again (also the first-step observation/info it was given)."""
    import gymnasium as gym

    args, _ = recorded
    stored = load_episode(args.out / "episodes" / "episode-00001.npz")
    env = gym.make(args.env_id, **args.env_kwargs())
    policy = datasets.build_policy(args.role, args.level, env, args.planner_options())
    again = datasets.play_episode(env, policy, int(stored["seed"]), int(stored["agent_seed"]))
    for k in ("observations", "actions", "rewards", "terminations", "truncations"):
        assert again[k].tobytes() == stored[k].tobytes(), k


def test_resume_runs_only_missing_episodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    original = datasets.episode_unit

    def counting(*unit: Any) -> Any:
        calls.append(unit[5])  # the episode index
        return original(*unit)

    monkeypatch.setattr(datasets, "episode_unit", counting)
    out = tmp_path / "run"
    kw = dict(TINY, T=3, role="runner", level="naive", opponent="random")
    first = record_dataset(DatasetConfig(out=out, episodes=2, **kw))
    assert calls == [0, 1] and first["ran"] == 2 and first["skipped"] == 0
    f0 = out / "episodes" / "episode-00000.npz"
    before = f0.read_bytes()
    more = record_dataset(DatasetConfig(out=out, episodes=3, **kw))  # one more episode
    assert calls == [0, 1, 2] and more["ran"] == 1 and more["skipped"] == 2
    assert f0.read_bytes() == before
    again = record_dataset(DatasetConfig(out=out, episodes=3, **kw))  # nothing to do
    assert calls == [0, 1, 2] and again["ran"] == 0
    (out / "episodes" / "episode-00001.npz").write_bytes(b"torn")  # a damaged file is redone
    record_dataset(DatasetConfig(out=out, episodes=3, **kw))
    assert calls == [0, 1, 2, 1]
    ds = datasets.load_dataset(out, "pursuit/naive-runner-v0")
    assert ds.total_episodes == 3  # rebuilt from every finished episode
    with pytest.raises(RunConfigError, match="K"):
        five = dataclasses.replace(TINY_PLANNER, K=5)
        record_dataset(DatasetConfig(out=out, episodes=3, **{**kw, "planner": five}))


def test_cli_records_and_reports_bad_options_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    base = ["-K", "2", "-L", "2", "-T", "2", "--out", out]
    ok = run_script(
        "record_dataset.py", *base, "--level", "random", "--episodes", "1", "--dataset-id",
        "pursuit/random-chaser-v1",
    )  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert "pursuit/random-chaser-v1" in ok.stdout
    assert datasets.load_dataset(out, "pursuit/random-chaser-v1").total_episodes == 1
    bad = tmp_path / "bad"
    for extra, needle in (
        (["--level", "smarter"], "unknown chaser level 'smarter'"),
        (["--opponent", "nobody"], "unknown opponent 'nobody'"),
        (["--dataset-id", "no id!"], "Malformed dataset ID"),
        (["--episodes", "0"], "episodes must be an integer >= 1"),
    ):
        res = run_script("record_dataset.py", *base[:-1], bad, *extra)
        assert res.returncode == 2, (extra, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], lines
    assert not bad.exists()  # nothing written before the arguments check out


def test_behaviour_cloning_fits_and_plays_through_the_gym_id(recorded, dataset, tmp_path) -> None:
    """planners.experiments.bc on the tiny dataset: same seed -> same weights, the saved file
    acts like the trained policy, and the clone is recorded like any agent (``bc:PATH``)."""
    pytest.importorskip("torch")
    from planners.experiments.bc import BCPolicy, BCTrainConfig, dataset_arrays, train_bc

    args, _ = recorded
    obs, act = dataset_arrays(dataset)
    assert [len(o) for o in obs] == [len(a) for a in act] == [len(ep.rewards) for ep in dataset]
    space = dataset.observation_space
    cfg = BCTrainConfig(hidden=(8,), epochs=5, holdout=0.34, seed=3)
    import torch

    threads = torch.get_num_threads()
    policy, report = train_bc(obs, act, space.low, space.high, cfg)
    assert torch.get_num_threads() == threads  # restored after training on one thread
    again, _ = train_bc(obs, act, space.low, space.high, cfg)
    assert all(np.array_equal(a, b) for a, b in zip(policy.weights, again.weights, strict=True))
    assert report["holdout_episodes"] == 1 and report["train_episodes"] == 2
    assert report["holdout_loss"] is not None and np.isfinite(report["train_loss"])
    f = tmp_path / "bc.npz"
    policy.save(f)
    loaded = BCPolicy.load(f)
    assert loaded.digest() == policy.digest() == again.digest()
    a = loaded.act(obs[0][0], None)
    assert a.dtype == np.float32 and a.shape == (3,) and np.array_equal(a, policy.act(obs[0][0]))
    summary = record_dataset(
        DatasetConfig(out=tmp_path / "bc-run", level=f"bc:{f}", episodes=1, dataset=False, **TINY)
    )
    played = load_episode(tmp_path / "bc-run" / "episodes" / "episode-00000.npz")
    assert summary["ran"] == 1 and "dataset_id" not in summary
    expected = np.stack([policy.act(o) for o in played["observations"][:-1]])
    assert played["actions"].tobytes() == expected.tobytes()
    # the same seeds as the smart chaser's episode 0: the same start observation (paired)
    assert played["observations"][0].tobytes() == dataset[0].observations[0].tobytes()


def test_bc_example_reports_a_bad_option_in_one_line(tmp_path: Path) -> None:
    res = run_script("bc_example.py", "--seed", "3", "--eval-seed", "3", "--out", tmp_path / "x")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: eval_seed must differ"), lines
    assert not (tmp_path / "x").exists()


def test_bc_example_end_to_end(tmp_path: Path) -> None:
    """The whole example at a toy size: record, train, evaluate three policies on paired seeds."""
    pytest.importorskip("torch")
    import json

    out = tmp_path / "bc"
    res = run_script(
        "bc_example.py", "--episodes", "2", "--eval-episodes", "2", "-K", "2", "-L", "2",
        "-T", "3", "--epochs", "2", "--out", out,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    result = json.loads((out / "result.json").read_text())
    rates = result["evaluation"]["rates"]
    assert list(rates) == ["bc", "random", "smart"] and all(r["n"] == 2 for r in rates.values())
    assert {(t["a"], t["b"]) for t in result["evaluation"]["mcnemar"]} == {
        ("bc", "random"), ("bc", "smart"), ("random", "smart"),
    }  # fmt: skip
    assert result["dataset"]["episodes"] == 2 and (out / "bc_policy.npz").exists()
    assert "| smart |" in (out / "result.md").read_text()
