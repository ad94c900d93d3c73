"""Small consistency fixes: heatmaps.py's decision step is --decision-step (``--t`` is a hidden,
deprecated alias; ``-T`` stays the episode length), and a budget-sweep trend whose slope and
interval lie within floating-point noise of 0 is "flat", not "rises"."""

from __future__ import annotations

import importlib.util
from typing import Any

import numpy as np
import pytest
from helpers import SCRIPTS

from planners.experiments.stats import trend


def _script(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(f"{name}_script", SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_heatmaps_decision_step_option(capsys: pytest.CaptureFixture[str]) -> None:
    heatmaps = _script("heatmaps")
    with pytest.raises(SystemExit):
        heatmaps.parse_args(["--help"])
    help_text = capsys.readouterr().out
    assert "--decision-step" in help_text and "-T T" in help_text
    assert "--t " not in help_text and "--t T" not in help_text  # the old name is hidden
    args = heatmaps.parse_args(["--out", "OUT", "--decision-step", "5"])
    assert args.t == 5 and args.T == 28  # HeatmapConfig.t: the field keeps its name
    assert heatmaps.parse_args(["--out", "OUT"]).t == 3
    # the old spelling still works and says it is deprecated
    assert heatmaps.parse_args(["--out", "OUT", "--t", "4"]).t == 4
    assert "--t is deprecated; use --decision-step" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        heatmaps.parse_args(["--out", "OUT", "--decision-step", "28"])
    assert "--decision-step must be in [0, T) = [0, 28), got 28" in capsys.readouterr().err
    for argv, message in ((["-K", "0"], "-K must be"), (["--grid", "-2"], "--grid must be")):
        with pytest.raises(SystemExit):
            heatmaps.parse_args(["--out", "OUT", *argv])
        assert f"{message} an integer >= 1, got {argv[1]}" in capsys.readouterr().err


def test_trend_within_floating_point_noise_is_flat() -> None:
    t = np.arange(28, dtype=np.float64)
    # a quantity constant up to rounding (an ESS of 16): the same tiny slope in every restart
    per = np.full((4, 28), 16.0) + 1e-15 * (t / 27.0)
    tr = trend(t, per)
    assert tr["verdict"] == "flat (within floating-point noise of 0)", tr
    assert tr["noise_slope"] == pytest.approx(1e-9 * np.abs(per).max() / 27, rel=1e-6)
    # the numbers: slope +7.95e-18 with a zero-width interval
    base = 0.5 + np.zeros((3, 28))
    base[:, 1:] += np.cumsum(np.full(27, 7.95e-18))
    assert trend(t, base)["verdict"].startswith("flat")
    # real trends are still called: rises, falls, and a CI holding 0
    rng = np.random.default_rng(0)
    rising = 0.01 * t + rng.normal(0, 1e-3, (5, 28))
    assert trend(t, rising)["verdict"] == "rises"
    assert trend(t, -rising)["verdict"] == "falls"
    noisy = rng.normal(0, 1.0, (5, 28))
    assert trend(t, noisy)["verdict"] == "flat (95% CI holds 0)"
    # small data with a real slope is not noise: the threshold scales with the data
    tiny = 1e-12 * (1 + 0.01 * t) + np.zeros((3, 1))
    tiny = tiny + rng.normal(0, 1e-17, (3, 28))
    assert trend(t, tiny)["verdict"] == "rises"
    # one restart: no interval, but an exactly constant series is flat
    assert trend(t, np.full((1, 28), 3.0))["verdict"].startswith("flat")
    assert trend(t, rising[:1])["verdict"].startswith("undecided")
