"""scripts/train_ppo.py shows progress while it trains (a bar of the timesteps and a line per
evaluation on stderr), and a run shorter than --eval-freq still writes best_model.zip and
evaluations.npz (one evaluation at its end).  Tiny in-process runs (the rl extra)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import SCRIPTS

TINY = ["--n-steps", "64", "--batch-size", "64", "--n-epochs", "1", "--net-arch", "16"]
BASE = ["--role", "chaser", "--opponent", "scripted", "--timesteps", "128", "--n-envs", "2"]
BASE += ["--vec", "dummy", "-T", "8", "--eval-episodes", "2", "--final-eval-episodes", "2"]
BASE += ["--no-tensorboard", *TINY]


@pytest.fixture(scope="module")
def train_ppo() -> Any:
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    pytest.importorskip("torch")
    spec = importlib.util.spec_from_file_location("train_ppo_script", SCRIPTS / "train_ppo.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_short_run_shows_progress_and_writes_best_model_and_evaluations(
    train_ppo: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 128 timesteps, --eval-freq at its default 10000: no evaluation was due during training
    assert train_ppo.main([*BASE, "--out", str(tmp_path)]) == 0
    cap = capsys.readouterr()
    assert "training" in cap.err and "128/128" in cap.err  # the bar, to its end
    assert "evaluation 1 at 128 timesteps: mean reward" in cap.err
    assert "best so far: best_model.zip" in cap.err
    assert "final evaluation: 2 held-out episodes" in cap.err
    assert (tmp_path / "best_model.zip").exists()
    ev = np.load(tmp_path / "evaluations.npz")
    assert ev["timesteps"].tolist() == [128] and ev["results"].shape == (1, 2)
    assert json.loads(cap.out)["timesteps"] == 128


def test_every_evaluation_prints_a_line_and_no_extra_one_at_the_end(
    train_ppo: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [*BASE, "--eval-freq", "64", "--no-progress", "--out", str(tmp_path)]
    assert train_ppo.main(argv) == 0
    err = capsys.readouterr().err
    assert "evaluation 1 at 64 timesteps" in err and "evaluation 2 at 128 timesteps" in err
    assert "evaluation 3" not in err and "128/128" not in err  # no bar
    assert np.load(tmp_path / "evaluations.npz")["timesteps"].tolist() == [64, 128]


def test_no_evaluations_no_evaluation_files(
    train_ppo: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [*BASE, "--eval-freq", "0", "--final-eval-episodes", "0", "--out", str(tmp_path)]
    assert train_ppo.main(argv) == 0
    assert "evaluation" not in capsys.readouterr().err
    assert (tmp_path / "model.zip").exists()
    assert not (tmp_path / "best_model.zip").exists()
    assert not (tmp_path / "evaluations.npz").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["-K", "0"], "-K must be an integer >= 1, got 0"),
        (["--n-envs", "0"], "--n-envs must be an integer >= 1, got 0"),
        (["--eval-freq", "-1"], "--eval-freq must be an integer >= 0, got -1"),
    ],
)
def test_bad_numbers_name_the_option_and_the_value(
    train_ppo: Any, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        train_ppo.parse_args([*argv, "--out", "OUT"])
    assert message in capsys.readouterr().err
