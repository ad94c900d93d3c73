"""The pursuit env's errors, in a module that imports nothing of the project, so that every
module of :mod:`pursuit_env` (the city loader, the config, the validation, the renderer, the
opponent registry) can raise them without an import cycle.

Every error the env raises on bad input or misuse is a :class:`PursuitEnvError`; each also
derives from the built-in exception a caller would expect (``ValueError``, ``TypeError``,
``KeyError``, ``RuntimeError``).  A command-line front end may print these as one line (they
are the user's mistakes) and let any other exception show its traceback (a bug).
"""

from __future__ import annotations

import gymnasium

__all__ = [
    "PursuitEnvError",
    "ConfigError",
    "InvalidActionError",
    "ActionTypeError",
    "InvalidOptionError",
    "InvalidSeedError",
    "SeedTypeError",
    "UnknownAgentError",
    "StepOrderError",
]


class PursuitEnvError(Exception):
    """Base class of every error the pursuit env raises on bad input or misuse."""


class ConfigError(PursuitEnvError, ValueError):
    """An invalid constructor option (see :class:`pursuit_env.config.EnvConfig`)."""


class InvalidActionError(PursuitEnvError, ValueError):
    """An action with a bad shape or value, or an action dict with missing/unknown agents."""


class ActionTypeError(PursuitEnvError, TypeError):
    """An action that is not a real-valued numeric array (strings, objects, bools, complex)."""


class InvalidOptionError(PursuitEnvError, ValueError):
    """A bad ``reset`` option, e.g. an unknown landmark name."""


class StepOrderError(PursuitEnvError, RuntimeError):
    """``step`` before ``reset`` or after the episode ended (and similar call-order misuse)."""


class InvalidSeedError(InvalidOptionError, gymnasium.error.Error):
    """A bad ``reset(seed=...)``: a negative integer, or (vector envs) a seed list of the wrong
    length.  Also a ``gymnasium.error.Error``, what Gymnasium's seeding raised before."""


class SeedTypeError(InvalidSeedError, TypeError):
    """A ``reset`` seed of the wrong type (a float, a string, ...; a bool in a vector env)."""


class UnknownAgentError(PursuitEnvError, KeyError, ValueError):
    """An agent name that is not one of the env's agents (``observation_space("x")``)."""

    def __str__(self) -> str:  # the message, not KeyError's repr of it
        return str(self.args[0]) if self.args else ""
