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
    from planners.experiments.tournament import TournamentConfig

    with pytest.raises(AgentConfigError, match=r"RRTConfig\.speed must be > 0"):
        RRTConfig(speed=-1.0)
    with pytest.raises(ExperimentConfigError, match="fov must be in"):
        TournamentConfig(out="x", fov=400.0)
    with pytest.raises(ExperimentConfigError, match="K must be an integer >= 1"):
        TournamentConfig(out="x", K=0)


def test_an_unknown_landmark_is_a_project_key_error() -> None:
    from pursuit_env import load_city

    with pytest.raises(UnknownLandmarkError, match="unknown landmark 'Q'") as info:
        load_city("bremen").landmark("Q")
    assert isinstance(info.value, KeyError)


def test_config_from_args_turns_a_config_check_into_the_users_error() -> None:
    from planners.experiments.cli import config_from_args
    from planners.experiments.heatmaps import HeatmapConfig

    with pytest.raises(ScriptError, match="smooth must be >= 0") as info:
        config_from_args(HeatmapConfig, out="x", smooth=-1.0)
    assert type(info.value.__cause__) is ValueError  # --debug shows the check that failed
    with pytest.raises(TypeError):  # a script passing a field the config lacks: a bug
        config_from_args(HeatmapConfig, out="x", no_such_field=1)
    assert config_from_args(HeatmapConfig, out="x").smooth == 1.0
