"""The base of the pursuit env's errors, in a module that imports nothing of the project, so
that every module of :mod:`pursuit_env` (the city loader, the core, the renderer, the opponent
registry) can derive its errors from it without an import cycle.

Every error the env raises on bad input or misuse is a :class:`PursuitEnvError`; each also
derives from the built-in exception a caller would expect (``ValueError``, ``TypeError``,
``KeyError``, ``RuntimeError``).  A command-line front end may print these as one line (they
are the user's mistakes) and let any other exception show its traceback (a bug).
"""

from __future__ import annotations

__all__ = ["PursuitEnvError"]


class PursuitEnvError(Exception):
    """Base class of every error the pursuit env raises on bad input or misuse."""
