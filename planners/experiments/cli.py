"""What every script's ``main`` shares: one-line errors, ``--debug``, exit status 2.

A script builds its ``argparse`` parser, calls :func:`add_debug_flag` on it (which also makes
argparse's own errors one line), and ends with ``raise SystemExit(run_cli(main))``.  The project's own errors (a bad city, option, landmark or
argument, a planning failure, a locked output folder, a missing optional extra: every
:class:`~pursuit_env.errors.PursuitEnvError`, :class:`~planners.errors.PlannerError` and
:class:`ScriptError`) and ``OSError`` (a missing or unwritable file) are printed as one line
``error: ...`` on stderr with exit status 2, as argparse does for bad arguments; ``--debug``
shows the traceback instead.  Any other exception (a bare ``ValueError``, ``IndexError``, ...
from inside the library) is a bug: it keeps its traceback (exit status 1).  Ctrl-C exits with
status 130.

Agent flags.  :func:`add_agent_flags` adds the planner options of
:class:`~planners.experiments.options.PlannerOptions` (``-K``, ``-L``, ``--runner-candidates``,
``-M``, ``--inner-M``, ``--alpha``, ``--rrt-backend``) with its defaults, so that every script
has the same flags with the same defaults; :func:`planner_options` reads them back.

Checking values.  A script builds its config (or its options) from the parsed arguments
through :func:`checked`: the config's checks are the library's, and a bad value prints one
line ``error: <flag> must be ..., got <value>`` naming the flag (for an
:class:`~planners.experiments.options.OptionError`) and exits with status 2, as argparse does
for a malformed argument (``--debug``: the traceback).  :func:`config_from_args` does the same
inside ``main`` (a :class:`ScriptError`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn, TypeVar

from planners.errors import PlannerError
from planners.experiments.options import OptionError, PlannerOptions, check_count
from pursuit_env.errors import PursuitEnvError

__all__ = [
    "AGENT_FLAGS",
    "ScriptError",
    "EXPECTED_ERRORS",
    "add_agent_flags",
    "add_debug_flag",
    "add_deprecated_alias",
    "add_rrt_backend_flag",
    "check_counts",
    "checked",
    "config_from_args",
    "fail",
    "flag_of",
    "planner_options",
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
    """Add ``--debug`` (show the traceback of an error) to ``parser``, and make argparse's own
    errors (an unknown flag, a value of the wrong type, a missing argument) one line
    ``error: ...`` with exit status 2, like the project's, instead of a usage line and
    ``prog: error: ...`` (``--help`` still shows the usage)."""
    parser.add_argument("--debug", action="store_true", help="on an error, show the full traceback")

    def error(message: str) -> NoReturn:
        fail(parser, message)

    parser.error = error  # type: ignore[method-assign]
    return parser


AGENT_FLAGS: dict[str, tuple[str, str]] = {
    # PlannerOptions field: (flag, help); the defaults are the fields' defaults
    "K": ("-K", "chaser particles of a level >= 1 chaser"),
    "L": ("-L", "runner samples per chaser particle"),
    "runner_candidates": ("--runner-candidates", "paths a level >= 1 runner weighs when it plans"),
    "M": ("-M", "imagined chasers per candidate path of a level >= 1 runner"),
    "inner_M": (
        "--inner-M",
        "imagined chasers per runner sample inside a level >= 2 chaser's model",
    ),
    "alpha": ("--alpha", "utility scale alpha of every planner"),
    "rrt_backend": (
        "--rrt-backend",
        "RRT path sampler: the compiled kernel or OMPL's RRT (the reference)",
    ),
}
"""The flag and help of each :class:`~planners.experiments.options.PlannerOptions` field."""


def add_agent_flags(parser: Any, *names: str) -> Any:
    """Add the flags of the planner options ``names`` (fields of
    :class:`~planners.experiments.options.PlannerOptions`; all of them when none is given) to
    ``parser`` (or an argument group), with the dataclass's defaults."""
    from planners.rrt import BACKENDS

    defaults = PlannerOptions()
    for name in names or tuple(AGENT_FLAGS):
        flag, text = AGENT_FLAGS[name]
        default = getattr(defaults, name)
        kw: dict[str, Any] = {"dest": name, "default": default}
        if name == "rrt_backend":
            kw["choices"] = tuple(BACKENDS)
        else:
            kw["type"] = type(default)
        parser.add_argument(flag, help=f"{text} (default {default})", **kw)
    return parser


def add_rrt_backend_flag(parser: Any) -> Any:
    """Add ``--rrt-backend {compiled,ompl}`` (the path sampler's RRT) to ``parser`` (or a group)."""
    return add_agent_flags(parser, "rrt_backend")


def planner_options(args: argparse.Namespace) -> PlannerOptions:
    """The :class:`~planners.experiments.options.PlannerOptions` of the parsed flags (a field
    whose flag the script lacks keeps its default); raises its ``OptionError``."""
    return PlannerOptions(**{n: getattr(args, n) for n in AGENT_FLAGS if hasattr(args, n)})


class _DeprecatedAlias(argparse.Action):
    """An old flag name: stores like the new one and says on stderr that it is deprecated."""

    def __init__(self, *a: Any, new: str, convert: Callable[[str], Any], **kw: Any) -> None:
        self.new, self.convert = new, convert
        super().__init__(*a, **kw)

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None) -> None:
        print(f"{parser.prog}: {option_string} is deprecated; use {self.new}", file=sys.stderr)
        try:
            value = self.convert(values)
        except ValueError:
            raise argparse.ArgumentError(self, f"invalid value: {values!r}") from None
        setattr(namespace, self.dest, value)


def add_deprecated_alias(
    parser: Any, old: str, new: str, dest: str, convert: Callable[[str], Any] = str
) -> None:
    """Keep the old flag ``old`` working as ``new`` (same ``dest``): hidden from ``--help``,
    it says on stderr that it is deprecated."""
    parser.add_argument(
        old,
        dest=dest,
        default=argparse.SUPPRESS,
        action=_DeprecatedAlias,
        new=new,
        convert=convert,
        help=argparse.SUPPRESS,
    )


def flag_of(parser: argparse.ArgumentParser, dest: str) -> str:
    """The flag that sets ``dest`` in ``parser`` (its first spelling), else ``dest`` itself."""
    for action in parser._actions:
        if action.dest == dest and action.option_strings and action.help != argparse.SUPPRESS:
            return str(action.option_strings[0])
    return dest


def fail(parser: argparse.ArgumentParser, message: str) -> NoReturn:
    """Print ``error: <message>`` (one line) on stderr and exit with status 2."""
    parser.exit(2, f"error: {_message(Exception(message))}\n")


def checked(
    parser: argparse.ArgumentParser, args: argparse.Namespace, build: Callable[[], _C]
) -> _C:
    """``build()``: a config or options built from ``args``, the parsed arguments of
    ``parser``.  A bad value (a ``ValueError`` of the config's checks, the project's typed
    errors included) is the user's: one line ``error: ...`` and exit status 2, an
    :class:`~planners.experiments.options.OptionError` naming the flag (``-K must be an integer
    >= 1, got -3``); with ``--debug`` it is raised (the traceback).  Any other exception is a
    bug and propagates."""
    try:
        return build()
    except ValueError as exc:
        if getattr(args, "debug", False):
            raise
        if isinstance(exc, OptionError):
            fail(parser, exc.text(flag_of(parser, exc.option)))
        fail(parser, _message(exc))


def check_counts(
    parser: argparse.ArgumentParser, args: argparse.Namespace, *dests: str, low: int = 1
) -> None:
    """Check that each of ``dests`` in ``args`` is an integer ``>= low``
    (:func:`~planners.experiments.options.check_count`), as :func:`checked` does."""
    checked(parser, args, lambda: [check_count(d, getattr(args, d), low) for d in dests])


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
