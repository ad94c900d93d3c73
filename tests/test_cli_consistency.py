"""Consistency across the scripts and the experiments: the agent flags are the same in every
script, with the planner options' defaults (planners.experiments.options.PlannerOptions); one
parser of agent specs (AgentSpec.parse); the tournament's config and rows keep the format of
the results folders, so the same command resumes them; heatmaps.py's decision step is
--decision-step (``--t`` is a hidden, deprecated alias; ``-T`` stays the episode length); and a
budget-sweep trend whose slope and interval lie within floating-point noise of 0 is "flat",
not "rises"."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import ROOT, SCRIPTS

from planners.errors import AgentConfigError
from planners.experiments.cli import AGENT_FLAGS, planner_options
from planners.experiments.options import AgentSpec, OptionError, PlannerOptions, build_agent
from planners.experiments.stats import trend
from planners.experiments.storage import RunConfigError, check_run_config, jsonable


def _script(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(f"{name}_script", SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# -- the agent flags: the same in every script ---------------------------------------------------
ALL = tuple(AGENT_FLAGS)
SCRIPT_FLAGS: dict[str, tuple[list[str], tuple[str, ...]]] = {
    # script: (the least argv, the planner options it takes)
    "play": ([], ALL),
    "record_video": (["--out", "OUT/v.gif"], ALL),
    "tournament": (["--out", "OUT"], ALL),
    "train_ppo": (["--out", "OUT"], ALL),
    "record_dataset": (["--out", "OUT"], ALL),
    "bc_example": (["--out", "OUT"], ALL),
    "heatmaps": (["--out", "OUT"], ("K", "L", "inner_M", "alpha", "rrt_backend")),
    "budget_sweep": (["--out", "OUT"], ("inner_M", "alpha", "rrt_backend")),
}


@pytest.mark.parametrize("name", sorted(SCRIPT_FLAGS))
def test_every_script_has_the_agent_flags_with_the_same_defaults(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each script's agent flags are those of cli.add_agent_flags (same spelling, help and
    default: PlannerOptions'), and its config holds PlannerOptions() when none is given."""
    argv, flags = SCRIPT_FLAGS[name]
    script = _script(name)
    args = script.parse_args(argv)
    default = PlannerOptions()
    for field in ALL:
        assert hasattr(args, field) == (field in flags), (name, field)
        if field in flags:
            assert getattr(args, field) == getattr(default, field), (name, field)
    assert planner_options(args) == default
    config = getattr(args, "config", None)
    held = args.planner if config is None else config.planner
    assert held == default
    with pytest.raises(SystemExit):
        script.parse_args(["--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    for field in flags:
        flag, text = AGENT_FLAGS[field]
        assert f"{text} (default {getattr(default, field)})" in help_text, (name, flag)


def test_the_defaults_live_in_planner_options_and_agent_config() -> None:
    """PlannerOptions' defaults are the planner agents' own (AgentConfig, ModelConfig), and the
    README's table of the agent flags shows them."""
    from planners.agents import AgentConfig
    from planners.models import ModelConfig

    p, a, m = PlannerOptions(), AgentConfig(), ModelConfig()
    assert (p.K, p.L, p.runner_candidates, p.M) == (a.K, a.L, a.n_candidates, a.M)
    assert (p.inner_M, p.alpha, p.rrt_backend) == (m.inner_M, m.alpha, a.rrt_backend)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for field, (flag, _) in AGENT_FLAGS.items():
        value = getattr(p, field)
        shown = f"`{value}`" if isinstance(value, str) else str(value)
        assert f"| `{flag}` | {shown} |" in readme, flag


def test_planner_options_check_their_values_and_name_them() -> None:
    for kw, message in (
        ({"K": 0}, "K must be an integer >= 1, got 0"),
        ({"L": True}, "L must be an integer >= 1, got True"),
        ({"runner_candidates": 2.0}, "runner_candidates must be an integer >= 1, got 2.0"),
        ({"inner_M": -1}, "inner_M must be an integer >= 1, got -1"),
        ({"alpha": float("nan")}, "alpha must be a finite number >= 0, got nan"),
        ({"rrt_backend": "fast"}, "rrt_backend must be 'compiled' or 'ompl', got 'fast'"),
    ):
        with pytest.raises(OptionError) as info:
            PlannerOptions(**kw)
        assert str(info.value) == message
        assert info.value.option == next(iter(kw)) and info.value.value is next(iter(kw.values()))
    p = PlannerOptions(K=4, L=2, runner_candidates=3, M=2, inner_M=5, alpha=0.5)
    assert p.chaser_kwargs() == {
        "K": 4, "L": 2, "alpha": 0.5, "inner_M": 5, "rrt_backend": "compiled",
    }  # fmt: skip
    assert p.runner_kwargs() == {
        "n_candidates": 3, "M": 2, "alpha": 0.5, "inner_M": 5, "rrt_backend": "compiled",
    }  # fmt: skip
    import pickle

    err = pickle.loads(pickle.dumps(OptionError("K", "an integer >= 1", 0)))
    assert (err.option, err.value, str(err)) == ("K", 0, "K must be an integer >= 1, got 0")
    with pytest.raises(OptionError, match=r"M must be left at its default 1 \(the heat maps"):
        from planners.experiments.heatmaps import HeatmapConfig

        HeatmapConfig(out="x", planner=PlannerOptions(M=2))


# -- agent specs: one parser -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("role", "text", "kind", "level", "name"),
    [
        ("chaser", "0", "planner", 0, "naive"),
        ("chaser", "1", "planner", 1, "smart"),
        ("chaser", "2", "planner", 2, "smartest"),
        ("chaser", "3", "planner", 3, "level-3"),
        ("chaser", "naive", "planner", 0, "naive"),
        ("chaser", "smart", "planner", 1, "smart"),
        ("chaser", "smartest", "planner", 2, "smartest"),
        ("runner", "naive", "planner", 0, "naive"),
        ("runner", "smarter", "planner", 1, "smarter"),
        ("runner", "smartest", "planner", 2, "smartest"),
        ("runner", "2", "planner", 2, "smartest"),
        ("chaser", "random", "named", None, "random"),
        ("runner", "scripted", "named", None, "scripted"),
        ("chaser", "ppo:runs/a/model.zip", "ppo", None, "ppo(model)"),
        ("runner", "ppo-sample:m.zip", "ppo-sample", None, "ppo-sample(m)"),
        ("chaser", "bc:out/bc_policy.npz", "bc", None, "bc(bc_policy)"),
    ],
)
def test_agent_spec_parse(role: str, text: str, kind: str, level: int | None, name: str) -> None:
    spec = AgentSpec.parse(role, text)
    assert (spec.role, spec.spec, spec.kind, spec.level, spec.name) == (
        role,
        text,
        kind,
        level,
        name,
    )
    assert spec.plans == (kind == "planner")
    assert spec == AgentSpec(role, text)  # construction parses too
    learned = kind in ("ppo", "ppo-sample", "bc") or text == "scripted"
    assert spec.reacts == (role == "runner" and learned)
    if spec.path is not None:
        assert text.endswith(spec.path)


@pytest.mark.parametrize(
    ("role", "text", "kinds", "message"),
    [
        ("chaser", "clever", ("planner",), "unknown chaser level 'clever'; use an int >= 0 or one "
         "of naive, smart, smartest"),
        ("chaser", "smarter", ("planner",), "unknown chaser level 'smarter'"),
        ("runner", "smart", ("planner", "named"), "unknown runner level 'smart'; use an int >= 0, "
         "naive, smarter, smartest, random or scripted"),
        ("chaser", "-1", ("planner",), "unknown chaser level '-1'"),
        ("chaser", "ppo:", ("ppo",), "chaser 'ppo:' names no file after ppo:"),
        ("chaser", "smart", ("ppo", "ppo-sample"), "chaser 'smart' is not accepted here; use "
         "ppo:PATH.zip or ppo-sample:PATH.zip"),
        ("chaser", "random", ("planner",), "chaser 'random' is not accepted here"),
        ("judge", "naive", ("planner",), "role must be 'chaser' or 'runner'"),
    ],
)  # fmt: skip
def test_agent_spec_parse_refuses_with_what_is_accepted(
    role: str, text: str, kinds: tuple[str, ...], message: str
) -> None:
    with pytest.raises(AgentConfigError) as info:
        AgentSpec.parse(role, text, kinds)
    assert message in str(info.value)


def test_build_agent_builds_each_kind(tmp_path: Path) -> None:
    from planners.agents import PlannerAgent
    from pursuit_env.scripted import GreedyAgent, RandomAgent

    agent = build_agent(AgentSpec.parse("chaser", "smart"), "bremen", {"K": 3, "L": 2})
    assert isinstance(agent, PlannerAgent) and (agent.level, agent.config.K) == (1, 3)
    agent.close()
    assert isinstance(build_agent(AgentSpec.parse("chaser", "random"), "bremen"), RandomAgent)
    assert isinstance(build_agent(AgentSpec.parse("runner", "scripted"), "bremen"), GreedyAgent)


# -- the tournament's results folders: the same command resumes them ---------------------------
LEVELS_CORE = ROOT / "results" / "levels-core"


def _levels_core_command() -> list[str]:
    """The arguments of table 1's command in results/README.md (its ``--out`` left out)."""
    import shlex

    text = (ROOT / "results" / "README.md").read_text(encoding="utf-8")
    block = text[text.index("python scripts/tournament.py", text.index("Command of table 1")) :]
    block = block[: block.index("\n\n")].replace("\\\n", " ")
    words = shlex.split(block)[2:]  # after "python scripts/tournament.py"
    at = words.index("--out")
    assert words[at + 1] == "results/levels-core"
    return words[:at] + words[at + 2 :]


LEVELS_CORE_ARGV = _levels_core_command()


def test_the_levels_core_command_keeps_its_config_and_row_format() -> None:
    """The documented command gives the config.json that results/levels-core holds (same keys,
    order and values), and its episode rows have the stored rows' keys, order and values."""
    from planners.experiments.tournament import episode_row

    stored = json.loads((LEVELS_CORE / "config.json").read_text())
    args = _script("tournament").parse_args([*LEVELS_CORE_ARGV, "--out", "OUT"])
    config = jsonable(args.config.as_dict())
    assert list(config) == list(stored)
    assert {k: v for k, v in config.items() if k != "out"} == {
        k: v for k, v in stored.items() if k != "out"
    }
    first = json.loads((LEVELS_CORE / "episodes.jsonl").read_text().splitlines()[0])
    starts = {k: first[k] for k in ("chaser_start", "runner_start", "runner_goal")}
    row = episode_row(
        args.config,
        first["scenario"],
        AgentSpec.parse("chaser", first["chaser"]),
        AgentSpec.parse("runner", first["runner"]),
        first["restart"],
        first["runner_path"],
        first["gaze"],
        first["seed"],
        starts,
        first["detection_step"],
        first["runtime_s"],
        first["mode"],
    )
    assert list(row) == list(first)
    assert {k: v for k, v in row.items() if k != "commit"} == {
        k: v for k, v in first.items() if k != "commit"
    }


def test_the_same_command_resumes_a_results_folder_of_the_old_format(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A copy of results/levels-core (its config.json and the rows of its first two restarts)
    resumes under the documented command (fewer restarts: nothing is left to run): no
    refusal, no episode run again, the summary written from the old rows."""
    out = tmp_path / "levels-core"
    out.mkdir()
    shutil.copy(LEVELS_CORE / "config.json", out / "config.json")
    lines = (LEVELS_CORE / "episodes.jsonl").read_text().splitlines()
    kept = [ln for ln in lines if json.loads(ln)["restart"] < 2]
    assert len(kept) == 12  # 3 chasers x 2 runners x 2 restarts
    (out / "episodes.jsonl").write_text("\n".join(kept) + "\n")
    argv = [a if a != "300" else "2" for a in LEVELS_CORE_ARGV]
    assert _script("tournament").main([*argv, "--out", str(out)]) == 0
    assert (out / "episodes.jsonl").read_text().splitlines() == kept
    summary = json.loads((out / "summary.json").read_text())
    assert sum(r["n"] for t in summary["tables"] for r in t["rates"]) == 12
    capsys.readouterr()
    # another budget is refused, naming the option
    with pytest.raises(RunConfigError, match=r"K: 128 -> 64"):
        _script("tournament").main([*[a if a != "128" else "64" for a in argv], "--out", str(out)])


def test_options_added_since_an_old_run_resume_at_their_defaults(tmp_path: Path) -> None:
    """check_run_config(defaults=...): a key an old config.json lacks holds its default there
    (results/heatmaps and results/budget-sweep predate rrt_backend and inner_M)."""
    from planners.experiments.budget_sweep import SweepConfig

    old = json.loads((ROOT / "results" / "budget-sweep" / "config.json").read_text())
    assert "rrt_backend" not in old and "inner_M" not in old
    (tmp_path / "config.json").write_text(json.dumps(old))
    sweep = SweepConfig(out=tmp_path, seed=0, path_bank=512)
    defaults = PlannerOptions().as_dict()
    check_run_config(tmp_path, sweep.identity(), ignore=("argv",), defaults=defaults)
    with pytest.raises(
        RunConfigError, match=r"other arguments \(rrt_backend: 'compiled' -> 'ompl'\)"
    ):
        ompl = SweepConfig(out=tmp_path, path_bank=512, planner=PlannerOptions(rrt_backend="ompl"))
        check_run_config(tmp_path, ompl.identity(), ignore=("argv",), defaults=defaults)
    with pytest.raises(RunConfigError, match="rrt_backend"):  # without defaults: refused
        check_run_config(tmp_path, sweep.identity(), ignore=("argv",))


def test_an_old_heatmaps_folder_resumes_reusing_every_panel(tmp_path: Path) -> None:
    """A copy of results/heatmaps (config.json without inner_M and rrt_backend) resumes with
    the default arguments: every panel is re-used, none recomputed."""
    from planners.experiments.heatmaps import HeatmapConfig, run_heatmaps

    out = tmp_path / "heatmaps"
    shutil.copytree(ROOT / "results" / "heatmaps" / "panels", out / "panels")
    shutil.copy(ROOT / "results" / "heatmaps" / "config.json", out / "config.json")
    before = {f.name: f.read_bytes() for f in (out / "panels").glob("*.npz")}
    with pytest.raises(RunConfigError, match="inner_M: 1 -> 2"):
        run_heatmaps(HeatmapConfig(out=out, planner=PlannerOptions(inner_M=2)))
    run_heatmaps(HeatmapConfig(out=out, panels=("a",)))
    assert {f.name: f.read_bytes() for f in (out / "panels").glob("*.npz")} == before
    assert json.loads((out / "config.json").read_text())["rrt_backend"] == "compiled"


def test_a_deprecated_flag_name_still_works(capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("train_ppo", "record_video"):
        argv = [*SCRIPT_FLAGS[name][0], "--n-candidates", "7"]
        args = _script(name).parse_args(argv)
        assert args.runner_candidates == 7 and planner_options(args).runner_candidates == 7
        assert "--n-candidates is deprecated; use --runner-candidates" in capsys.readouterr().err


def test_a_config_holds_the_planner_options_not_copies_of_them() -> None:
    """No experiment config declares a planner option as a field of its own."""
    from planners.experiments.bc import BCExampleConfig
    from planners.experiments.budget_sweep import SweepConfig
    from planners.experiments.datasets import DatasetConfig
    from planners.experiments.heatmaps import HeatmapConfig
    from planners.experiments.tournament import CONFIG_KEYS, TournamentConfig
    from planners.experiments.training import TrainConfig

    own = set(PlannerOptions().as_dict())
    for cls in (TournamentConfig, SweepConfig, HeatmapConfig, DatasetConfig, BCExampleConfig,
                TrainConfig):  # fmt: skip
        names = {f.name for f in dataclasses.fields(cls)}
        assert "planner" in names and not names & own, cls.__name__
    tournament_fields = {f.name for f in dataclasses.fields(TournamentConfig)} - {"planner"}
    assert set(CONFIG_KEYS) == tournament_fields | own
    assert re.search(r"planner=PlannerOptions\(", (ROOT / "README.md").read_text())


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
