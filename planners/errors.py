"""The planners' typed errors (modelled on :class:`pursuit_env.errors.PursuitEnvError`).

Every error the planners and experiments raise on bad input or misuse is a
:class:`PlannerError`; each also derives from the built-in exception a caller would expect
(``ValueError``, ``TypeError``, ``RuntimeError``, ``ImportError``), so ``except ValueError``
keeps working.  The scripts print these (and the env's errors) as one line ``error: ...``; any
other exception is a bug and keeps its traceback.  The ``check_*`` helpers are the one place
where the planners' configs validate their fields.
"""

from __future__ import annotations

__all__ = [
    "PlannerError",
    "AgentConfigError",
    "UnknownOptionError",
    "ObservationError",
    "EnvMismatchError",
    "ExperimentConfigError",
    "MissingExtraError",
    "check_int",
    "check_real",
    "check_choice",
    "check_bool",
]


class PlannerError(Exception):
    """Base class of every error the planner agents raise on bad input or misuse."""


class AgentConfigError(PlannerError, ValueError):
    """An invalid agent option value, role or level (see :class:`planners.agents.AgentConfig`),
    path sampler setting (:class:`planners.rrt.RRTConfig`) or path bank."""


class UnknownOptionError(AgentConfigError, TypeError):
    """An option name :func:`planners.make_agent` does not know (the message lists the known)."""


class ObservationError(PlannerError, ValueError):
    """An observation ``act`` cannot use: wrong shape, NaN/inf, the other role's, or out of
    step order (``reset`` not called, a step skipped)."""


class EnvMismatchError(PlannerError, ValueError):
    """The agent's horizon or speed disagrees with the env it plays in (build the agent with
    ``make_agent(..., env=env)`` to take both from the env)."""


class ExperimentConfigError(PlannerError, ValueError):
    """An experiment's argument that cannot run (a tournament's or benchmark's config value out
    of range, landmarks its protocol needs that the city lacks)."""


class MissingExtraError(PlannerError, ImportError):
    """An optional extra that a feature needs is not installed (the message names it)."""


def check_int(owner: str, name: str, value: object, low: int = 1) -> int:
    """``value`` as an ``int >= low``, else :class:`AgentConfigError` naming ``owner.name``."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < low:
        raise AgentConfigError(f"{owner}.{name} must be an int >= {low}, got {value!r}")
    return int(value)


def check_real(
    owner: str,
    name: str,
    value: object,
    *,
    low: float,
    high: float = float("inf"),
    low_open: bool = False,
    finite: bool = True,
) -> float:
    """``value`` as a ``float`` in ``[low, high]`` (``(low, high]`` when ``low_open``; ``+inf``
    allowed only when not ``finite``), else :class:`AgentConfigError` naming ``owner.name``."""
    import math
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise AgentConfigError(f"{owner}.{name} must be a real number, got {value!r}")
    v = float(value)
    ok = not math.isnan(v) and (v > low if low_open else v >= low) and v <= high
    if not ok or (finite and math.isinf(v)):
        lo = "(" if low_open else "["
        what = "finite and in" if finite else "in"
        raise AgentConfigError(f"{owner}.{name} must be {what} {lo}{low}, {high}], got {v!r}")
    return v


def check_choice(owner: str, name: str, value: object, choices: tuple[object, ...]) -> None:
    """Raise :class:`AgentConfigError` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise AgentConfigError(f"{owner}.{name} must be one of {choices}, got {value!r}")


def check_bool(owner: str, name: str, value: object) -> None:
    """Raise :class:`AgentConfigError` unless ``value`` is a bool."""
    if not isinstance(value, bool):
        raise AgentConfigError(f"{owner}.{name} must be a bool, got {value!r}")
