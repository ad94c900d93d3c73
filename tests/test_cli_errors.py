"""What a script does with an error (planners.experiments.cli.run_cli): the project's own
errors (a user's mistake) are one line ``error: ...`` with exit status 2; anything else (a bug)
keeps its traceback."""

from __future__ import annotations

import importlib.util
from types import ModuleType

import pytest
from helpers import SCRIPTS

from planners.errors import (
    AgentConfigError,
    ExperimentConfigError,
    MissingExtraError,
    PlannerError,
)
from planners.experiments.cli import EXPECTED_ERRORS, ScriptError, run_cli
from planners.experiments.episodes import VideoFormatError
from planners.experiments.storage import RunConfigError
from planners.rrt import PlanningError, RRTConfig
from pursuit_env.city import CityError, UnknownLandmarkError
from pursuit_env.errors import ConfigError, PursuitEnvError
from pursuit_env.errors import PursuitEnvError as BaseFromErrors
from pursuit_env.opponents import UnknownOpponentError
from pursuit_env.render import RenderError


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_script_{name}", SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _raise(exc: BaseException):  # noqa: ANN202
    def main(argv: list[str] | None = None) -> int:
        raise exc

    return main


def test_the_caught_errors_are_the_projects_own_and_os_errors() -> None:
    assert set(EXPECTED_ERRORS) == {ScriptError, PursuitEnvError, PlannerError, OSError}
    assert BaseFromErrors is PursuitEnvError  # core re-exports the base of pursuit_env.errors
    for cls in (CityError, UnknownLandmarkError, UnknownOpponentError, RenderError, ConfigError):
        assert issubclass(cls, PursuitEnvError), cls
    for cls in (PlanningError, RunConfigError, VideoFormatError, ExperimentConfigError):
        assert issubclass(cls, PlannerError), cls
    # each keeps the built-in base callers catch
    assert issubclass(CityError, ValueError) and issubclass(UnknownLandmarkError, KeyError)
    assert issubclass(UnknownOpponentError, ValueError) and issubclass(RenderError, RuntimeError)
    assert issubclass(PlanningError, RuntimeError) and issubclass(MissingExtraError, ImportError)
    assert issubclass(RunConfigError, ValueError) and issubclass(VideoFormatError, ValueError)


@pytest.mark.parametrize(
    "exc",
    [
        ScriptError("nothing to do"),
        CityError("city file not found: x.geojson"),
        UnknownLandmarkError("unknown landmark 'Q'"),
        UnknownOpponentError("unknown opponent 'x'"),
        RenderError("no display"),
        ConfigError("max_cycles must be an integer >= 1"),
        AgentConfigError("K must be\n an int"),
        ExperimentConfigError("fov must be in (0, 360]"),
        PlanningError("no path"),
        RunConfigError("other arguments"),
        VideoFormatError("must end in .gif or .mp4"),
        MissingExtraError("needs stable-baselines3"),
        FileNotFoundError("no SB3 model at 'm.zip'"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_a_project_error_is_one_line_and_status_2(
    exc: BaseException, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_cli(_raise(exc), []) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    text = exc.args[0].split()[0]
    assert text in lines[0] and "Traceback" not in lines[0]
    with pytest.raises(type(exc)):  # --debug: the traceback
        run_cli(_raise(exc), ["--debug"])


@pytest.mark.parametrize(
    "exc",
    [
        ValueError("a bug"),
        TypeError("a bug"),
        KeyError("a bug"),
        IndexError("a bug"),
        RuntimeError("a bug"),
        ImportError("a bug"),
        AssertionError("a bug"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_a_builtin_error_keeps_its_traceback(exc: BaseException) -> None:
    with pytest.raises(type(exc), match="a bug"):
        run_cli(_raise(exc), [])


def test_a_script_shows_a_bug_but_one_line_for_a_user_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """rrt_paths.py in-process: its city loader raising a bare ValueError (a bug deep in the
    library) propagates out of run_cli (a traceback, exit status 1); a CityError is one line."""
    rrt_paths = _script("rrt_paths")

    def buggy(name: object) -> None:
        raise ValueError("an internal invariant broke")

    monkeypatch.setattr(rrt_paths, "load_city", buggy)
    with pytest.raises(ValueError, match="internal invariant"):
        run_cli(rrt_paths.main, ["--city", "bremen"])

    def missing(name: object) -> None:
        raise CityError(f"city file not found: {name}")

    monkeypatch.setattr(rrt_paths, "load_city", missing)
    assert run_cli(rrt_paths.main, ["--city", "nowhere.geojson"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: city file not found: nowhere.geojson"]


def test_config_validation_errors_are_the_projects() -> None:
    """User-facing config checks raise project errors (ValueError subclasses as before)."""
    from planners.experiments.options import PlannerOptions
    from planners.experiments.tournament import TournamentConfig

    with pytest.raises(AgentConfigError, match=r"RRTConfig\.speed must be > 0"):
        RRTConfig(speed=-1.0)
    with pytest.raises(ExperimentConfigError, match="fov must be in"):
        TournamentConfig(out="x", fov=400.0)
    with pytest.raises(ExperimentConfigError, match="K must be an integer >= 1"):
        TournamentConfig(out="x", planner=PlannerOptions(K=0))


def test_an_unknown_landmark_is_a_project_key_error() -> None:
    from pursuit_env import load_city

    with pytest.raises(UnknownLandmarkError, match="unknown landmark 'Q'") as info:
        load_city("bremen").landmark("Q")
    assert isinstance(info.value, KeyError)


def test_config_from_args_turns_a_config_check_into_the_users_error() -> None:
    from planners.experiments.cli import config_from_args
    from planners.experiments.heatmaps import HeatmapConfig
    from planners.experiments.options import OptionError

    with pytest.raises(ScriptError, match="start and goal must differ") as info:
        config_from_args(HeatmapConfig, out="x", goal="J")
    assert type(info.value.__cause__) is ValueError  # --debug shows the check that failed
    with pytest.raises(OptionError, match="smooth must be >= 0"):  # a project error: as is
        config_from_args(HeatmapConfig, out="x", smooth=-1.0)
    with pytest.raises(TypeError):  # a script passing a field the config lacks: a bug
        config_from_args(HeatmapConfig, out="x", no_such_field=1)
    assert config_from_args(HeatmapConfig, out="x").smooth == 1.0


# -- a bad value of a script's option: one line naming the flag and the value, exit status 2 ---
@pytest.mark.parametrize(
    ("name", "argv", "line"),
    [
        ("play", ["-K", "-3"], "error: -K must be an integer >= 1, got -3"),
        ("play", ["--runner-candidates", "0"], "error: --runner-candidates must be an integer >= 1, got 0"),
        ("play", ["-T", "0"], "error: -T must be an integer >= 1, got 0"),
        ("record_video", ["--alpha", "-1", "--out", "v.gif"], "error: --alpha must be a finite number >= 0, got -1.0"),
        ("record_video", ["-L", "0", "--out", "v.gif"], "error: -L must be an integer >= 1, got 0"),
        ("tournament", ["-M", "0", "--out", "OUT"], "error: -M must be an integer >= 1, got 0"),
        ("tournament", ["-K", "-3", "--out", "OUT"], "error: -K must be an integer >= 1, got -3"),
        ("tournament", ["--restarts", "0", "--out", "OUT"], "error: --restarts must be an integer >= 1, got 0"),
        ("tournament", ["--fov", "400", "--out", "OUT"], "error: --fov must be in (0, 360] degrees, got 400.0"),
        ("budget_sweep", ["--inner-M", "0", "--out", "OUT"], "error: --inner-M must be an integer >= 1, got 0"),
        ("budget_sweep", ["--alpha", "inf", "--out", "OUT"], "error: --alpha must be a finite number >= 0, got inf"),
        ("budget_sweep", ["--workers", "0", "--out", "OUT"], "error: --workers must be an integer >= 1, got 0"),
        ("heatmaps", ["-L", "0", "--out", "OUT"], "error: -L must be an integer >= 1, got 0"),
        ("heatmaps", ["--samples", "0", "--out", "OUT"], "error: --samples must be an integer >= 1, got 0"),
        ("train_ppo", ["--runner-candidates", "0", "--out", "OUT"], "error: --runner-candidates must be an integer >= 1, got 0"),
        ("train_ppo", ["--n-steps", "0", "--out", "OUT"], "error: --n-steps must be an integer >= 1, got 0"),
        ("train_ppo", ["--final-eval-episodes", "-1", "--out", "OUT"], "error: --final-eval-episodes must be an integer >= 0, got -1"),
        ("record_dataset", ["-K", "0", "--out", "OUT"], "error: -K must be an integer >= 1, got 0"),
        ("record_dataset", ["--episodes", "0", "--out", "OUT"], "error: --episodes must be an integer >= 1, got 0"),
        ("bc_example", ["-L", "-1", "--out", "OUT"], "error: -L must be an integer >= 1, got -1"),
    ],
)  # fmt: skip
def test_a_bad_value_is_one_line_naming_the_flag_and_the_value(
    name: str, argv: list[str], line: str, capsys: pytest.CaptureFixture[str]
) -> None:
    script = _script(name)
    with pytest.raises(SystemExit) as info:
        script.parse_args(argv)
    assert info.value.code == 2
    assert capsys.readouterr().err.splitlines() == [line]
    with pytest.raises(ValueError):  # --debug: the library's error itself (its traceback)
        script.parse_args([*argv, "--debug"])


def test_a_bad_value_through_run_cli_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    """In the whole script path (run_cli), in process and as a subprocess."""
    from helpers import run_script

    tournament = _script("tournament")
    assert run_cli(tournament.main, ["-K", "-3", "--out", "OUT"]) == 2
    assert capsys.readouterr().err.splitlines() == ["error: -K must be an integer >= 1, got -3"]
    res = run_script("play.py", "-K", "-3", timeout=120)
    assert res.returncode == 2
    assert res.stderr.splitlines() == ["error: -K must be an integer >= 1, got -3"]


def test_checked_names_the_flag_of_an_option_error() -> None:
    import argparse

    from planners.experiments.cli import checked, flag_of
    from planners.experiments.options import OptionError

    p = argparse.ArgumentParser()
    p.add_argument("--n-envs", type=int, dest="n_envs")
    p.add_argument("-T", type=int)
    assert (flag_of(p, "n_envs"), flag_of(p, "T"), flag_of(p, "nothing")) == (
        "--n-envs",
        "-T",
        "nothing",
    )
    args = p.parse_args([])

    def bad() -> None:
        raise OptionError("n_envs", "an integer >= 1", 0)

    with pytest.raises(SystemExit):
        checked(p, args, bad)
    with pytest.raises(TypeError):  # anything but a ValueError is a bug: it propagates
        checked(p, args, lambda: int(None))  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(p.stem for p in SCRIPTS.glob("*.py")))
def test_argparse_s_own_errors_are_one_line_in_every_script(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """An unknown flag (or a missing required one, which argparse reports first): one line
    ``error: ...`` and exit status 2, not a usage line and ``prog: error: ...``."""
    script = _script(name)
    assert run_cli(script.main, ["--no-such-flag"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert "--no-such-flag" in err[0] or "required" in err[0], err
