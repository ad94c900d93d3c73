"""Named opponents for the Gym ids: a registry that other packages fill.

The env ships two opponents of its own, ``"scripted"`` (:class:`~pursuit_env.scripted.GreedyAgent`)
and ``"random"`` (:class:`~pursuit_env.scripted.RandomAgent`).  Other packages add theirs through
the entry-point group ``pursuit_env.opponents``: each entry point names a callable
``register(registry)`` that calls ``registry.register(name, factory)``.  A factory is called as
``factory(role, city=City, speed=float, max_cycles=int, **options)`` and returns an agent
(``reset(seed)``, ``act(observation, info)``).  The entry points are loaded once, on the first
lookup of a name that is not registered yet, so importing the env loads no other package.

    from pursuit_env import opponents
    opponents.register_opponent("mine", lambda role, **kw: MyAgent(role))
    opponents.available_opponents()        # ('random', 'scripted', 'mine', ...)
    opponents.make_opponent("mine", "runner", city=city, speed=speed, max_cycles=T)
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from pursuit_env.city import City
from pursuit_env.config import DEFAULT_MAX_CYCLES, DEFAULT_SPEED
from pursuit_env.errors import PursuitEnvError
from pursuit_env.scripted import normalize_role
from pursuit_env.state import action_space

__all__ = [
    "ENTRY_POINT_GROUP",
    "OpponentFactory",
    "OpponentRegistry",
    "UnknownOpponentError",
    "REGISTRY",
    "register_opponent",
    "make_opponent",
    "available_opponents",
    "DEFAULT_OPPONENT",
    "resolve_opponent",
]

ENTRY_POINT_GROUP = "pursuit_env.opponents"

OpponentFactory = Callable[..., Any]


class UnknownOpponentError(PursuitEnvError, ValueError):
    """No opponent of that name is registered (the message lists the registered names)."""


class OpponentRegistry:
    """Opponent names -> factories, with entry points of ``group`` loaded on demand."""

    def __init__(self, group: str = ENTRY_POINT_GROUP) -> None:
        self.group = group
        self._factories: dict[str, OpponentFactory] = {}
        self._loaded = False
        self.load_errors: dict[str, str] = {}

    def register(self, name: str, factory: OpponentFactory, *, replace: bool = False) -> None:
        """Register ``factory`` under ``name``; a second registration of a name is an error
        unless ``replace``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"an opponent name must be a non-empty string, got {name!r}")
        if not callable(factory):
            raise TypeError(f"the factory of opponent {name!r} must be callable, got {factory!r}")
        if name in self._factories and not replace and self._factories[name] is not factory:
            raise ValueError(f"opponent {name!r} is already registered")
        self._factories[name] = factory

    def load_entry_points(self, entry_points: Iterable[Any] | None = None) -> None:
        """Call every entry point of the group (or the given ones) with this registry.

        An entry point that fails to load is skipped and its error kept in
        :attr:`load_errors` (reported when a name cannot be resolved), so one broken plugin
        does not break the env.
        """
        self._loaded = True
        eps = (
            importlib.metadata.entry_points(group=self.group)
            if entry_points is None
            else entry_points
        )
        for ep in eps:
            try:
                ep.load()(self)
            except Exception as exc:  # a broken plugin must not break the env
                self.load_errors[ep.name] = f"{type(exc).__name__}: {exc}"

    def _ensure_loaded(self) -> None:
        if not self._loaded:
            self.load_entry_points()

    def names(self) -> tuple[str, ...]:
        """The registered names (entry points loaded)."""
        self._ensure_loaded()
        return tuple(self._factories)

    def factory(self, name: str) -> OpponentFactory:
        """The factory registered under ``name``."""
        if name not in self._factories:
            self._ensure_loaded()
        try:
            return self._factories[name]
        except KeyError:
            hint = ""
            if self.load_errors:
                hint = "; entry points that failed to load: " + ", ".join(
                    f"{k} ({v})" for k, v in self.load_errors.items()
                )
            raise UnknownOpponentError(
                f"unknown opponent {name!r}; registered: {', '.join(self._factories)} "
                f"(packages add opponents through the entry-point group {self.group!r}){hint}"
            ) from None

    def make(self, name: str, role: str, **kwargs: Any) -> Any:
        """``factory(role, **kwargs)`` of the opponent ``name``."""
        return self.factory(name)(role, **kwargs)


REGISTRY = OpponentRegistry()


def register_opponent(name: str, factory: OpponentFactory, *, replace: bool = False) -> None:
    """Register an opponent in the env's registry (see the module docstring)."""
    REGISTRY.register(name, factory, replace=replace)


def make_opponent(name: str, role: str, **kwargs: Any) -> Any:
    """Build the registered opponent ``name`` playing ``role``."""
    return REGISTRY.make(name, role, **kwargs)


def available_opponents() -> tuple[str, ...]:
    """Every registered opponent name (the env's own and those of installed packages)."""
    return REGISTRY.names()


DEFAULT_OPPONENT = "naive"


def resolve_opponent(
    opponent: Any,
    role: str,
    city: City,
    speed: float = DEFAULT_SPEED,
    max_cycles: int = DEFAULT_MAX_CYCLES,
    options: Mapping[str, Any] | None = None,
) -> Any:
    """Turn ``opponent`` into an agent object playing ``role``.

    A string is a name of this module's registry (:func:`available_opponents`), built as
    ``make_opponent(name, role, city=city, speed=speed, max_cycles=max_cycles, **options)``;
    ``None`` means :data:`DEFAULT_OPPONENT` (``"naive"``, the level-0 planning agent, present
    when a package registers it); any other object must have callable ``reset`` and ``act``
    and is used as is.  An unknown name raises :class:`UnknownOpponentError` listing the
    registered ones.  (Also importable from :mod:`pursuit_env.wrappers`, its former home.)
    """
    role = normalize_role(role)
    if opponent is None:
        opponent = DEFAULT_OPPONENT
    if isinstance(opponent, str):
        return make_opponent(
            opponent, role, city=city, speed=speed, max_cycles=max_cycles, **dict(options or {})
        )
    if not (
        callable(getattr(opponent, "reset", None)) and callable(getattr(opponent, "act", None))
    ):
        raise TypeError(
            "opponent must be None, a registered opponent name or an "
            f"object with reset(seed) and act(observation, info); got {opponent!r}"
        )
    return opponent


def _scripted(role: str, *, city: City, speed: float, max_cycles: int) -> Any:
    from pursuit_env.scripted import GreedyAgent

    x0, y0, x1, y1 = city.bounds
    return GreedyAgent(role, speed=speed, centre=(0.5 * (x0 + x1), 0.5 * (y0 + y1)))


def _random(role: str, *, city: City, speed: float, max_cycles: int) -> Any:
    from pursuit_env.scripted import RandomAgent

    return RandomAgent(action_space())


register_opponent("scripted", _scripted)
register_opponent("random", _random)
