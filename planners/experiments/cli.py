"""What every script's ``main`` shares: one-line errors, ``--debug``, exit status 2.

A script builds its ``argparse`` parser, calls :func:`add_debug_flag` on it, and ends with
``raise SystemExit(run_cli(main))``.  The project's own errors (a bad city, option, landmark or
argument, a planning failure, a locked output folder, a missing optional extra) are printed as
one line ``error: ...`` on stderr with exit status 2, as argparse does for bad arguments;
``--debug`` shows the traceback instead.  Ctrl-C exits with status 130.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["ScriptError", "EXPECTED_ERRORS", "add_debug_flag", "add_rrt_backend_flag", "run_cli"]


class ScriptError(Exception):
    """A user-facing error of a script (bad combination of arguments, nothing to do, ...)."""


# every error class of the project derives from one of these (PursuitEnvError and its
# subclasses, CityError, UnknownOpponentError, PlanningError, RunConfigError, RenderError)
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    ScriptError,
    ValueError,
    TypeError,
    RuntimeError,
    OSError,
    ImportError,
    KeyError,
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


def _message(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, KeyError) and exc.args:
        text = f"{type(exc).__name__}: {exc.args[0]}"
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
