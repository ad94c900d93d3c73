"""What every script's ``main`` shares: one-line errors, ``--debug``, exit status 2.

A script builds its ``argparse`` parser, calls :func:`add_debug_flag` on it, and ends with
``raise SystemExit(run_cli(main))``.  The project's own errors (a bad city, option, landmark or
argument, a planning failure, a locked output folder, a missing optional extra: every
:class:`~pursuit_env.errors.PursuitEnvError`, :class:`~planners.errors.PlannerError` and
:class:`ScriptError`) and ``OSError`` (a missing or unwritable file) are printed as one line
``error: ...`` on stderr with exit status 2, as argparse does for bad arguments; ``--debug``
shows the traceback instead.  Any other exception (a bare ``ValueError``, ``IndexError``, ...
from inside the library) is a bug: it keeps its traceback (exit status 1).  Ctrl-C exits with
status 130.

A script that builds one of the experiments' config dataclasses from its arguments does so
through :func:`config_from_args`, whose ``ValueError`` is the user's (see there).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from planners.errors import PlannerError
from pursuit_env.errors import PursuitEnvError

__all__ = [
    "ScriptError",
    "EXPECTED_ERRORS",
    "add_debug_flag",
    "add_rrt_backend_flag",
    "config_from_args",
    "run_cli",
]

_C = TypeVar("_C")


class ScriptError(Exception):
    """A user-facing error of a script (bad combination of arguments, nothing to do, ...)."""


# the user's mistakes: every error class of the project derives from one of the first three
# (the env's: ConfigError, CityError, UnknownLandmarkError, UnknownOpponentError, RenderError,
# ...; the planners' and experiments': AgentConfigError, PlanningError, RunConfigError,
# VideoFormatError, ExperimentConfigError, MissingExtraError, ...), and OSError is a missing or
# unwritable file.  Nothing else is caught: a built-in error from the library is a bug.
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    ScriptError,
    PursuitEnvError,
    PlannerError,
    OSError,
)


def add_debug_flag(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``--debug`` (show the traceback of an error) to ``parser``."""
    parser.add_argument("--debug", action="store_true", help="on an error, show the full traceback")
    return parser


def add_rrt_backend_flag(parser: Any) -> Any:
    """Add ``--rrt-backend {compiled,ompl}`` (the path sampler's RRT) to ``parser`` (or a group)."""
    parser.add_argument(
        "--rrt-backend",
        choices=("compiled", "ompl"),
        default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )
    return parser


def config_from_args(cls: Callable[..., _C], **options: Any) -> _C:
    """``cls(**options)``: an experiment's config dataclass built from a script's arguments.

    The dataclass checks its fields with ``ValueError``; here those values are the user's
    arguments, so such an error is re-raised as :class:`ScriptError` (one line, exit status 2;
    ``--debug`` shows the original).  Only the construction is covered: a ``ValueError`` of
    the run itself is a bug and keeps its traceback.
    """
    try:
        return cls(**options)
    except (PursuitEnvError, PlannerError):
        raise
    except ValueError as exc:
        raise ScriptError(str(exc)) from exc


def _message(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, KeyError) and exc.args:  # KeyError's str() is the repr of its message
        text = str(exc.args[0])
    return " ".join(text.split())  # one line


def _say(text: str) -> None:
    """Print ``text`` on stderr on a line of its own, also while a progress bar is drawn."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the plot/dev extras
        print(text, file=sys.stderr)
        return
    tqdm.write(text, file=sys.stderr)


def run_cli(
    main: Callable[[list[str] | None], int | None], argv: Sequence[str] | None = None
) -> int:
    """Run ``main(argv)`` and turn the project's errors into one line and exit status 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    try:
        return int(main(args) or 0)
    except KeyboardInterrupt:
        if debug:
            raise
        _say("error: interrupted")
        return 130
    except SystemExit as exc:  # argparse (status 2) and explicit exits pass through
        if isinstance(exc.code, str):
            _say(f"error: {_message(exc)}")
            return 2
        return int(exc.code or 0)
    except EXPECTED_ERRORS as exc:
        if debug:
            raise
        _say(f"error: {_message(exc)}")
        return 2
