"""The agents of an experiment: which agent a spec names (:class:`AgentSpec`) and the planner
options every experiment shares (:class:`PlannerOptions`), each default and each check in one
place.

The experiments' configs (``TournamentConfig``, ``SweepConfig``, ``HeatmapConfig``,
``DatasetConfig``, ``TrainConfig``, ...) hold a :class:`PlannerOptions` instead of copies of its
fields, and the scripts add its flags with :func:`planners.experiments.cli.add_agent_flags`, so
every script has the same defaults and the same checks.  A bad value raises
:class:`OptionError`, which names the option and the value (``K must be an integer >= 1, got
0``); a script names its flag instead (``-K must be ...``).

Agent specs (:meth:`AgentSpec.parse`): a planner level (an int ``>= 0`` or a name: chaser
``naive``/``smart``/``smartest``, runner ``naive``/``smarter``/``smartest``), one of the env's
own opponents ``random`` and ``scripted``, a saved SB3 model ``ppo:PATH.zip`` (its mean action)
or ``ppo-sample:PATH.zip`` (actions sampled from the policy, seeded by ``reset``), or a
behaviour-cloned policy file ``bc:PATH`` (:mod:`planners.experiments.bc_policy`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from planners.errors import AgentConfigError, ExperimentConfigError

__all__ = [
    "AGENT_KINDS",
    "AgentSpec",
    "OptionError",
    "PlannerOptions",
    "build_agent",
    "check_count",
    "check_number",
    "check_one_of",
    "is_planner_level",
]


# -- checks ------------------------------------------------------------------------------------
class OptionError(ExperimentConfigError):
    """A bad value of one option: ``option`` (its name), ``requirement`` (what it must be) and
    ``value``; the message is ``"<option> must be <requirement>, got <value!r>"``."""

    def __init__(self, option: str, requirement: str, value: object) -> None:
        self.option = option
        self.requirement = requirement
        self.value = value
        super().__init__(self.text(option))

    def text(self, name: str) -> str:
        """The message with the option called ``name`` (a script's flag, say)."""
        return f"{name} must be {self.requirement}, got {self.value!r}"

    def __reduce__(self) -> tuple[Any, ...]:  # picklable with its three arguments
        return (type(self), (self.option, self.requirement, self.value))


def check_count(name: str, value: object, low: int = 1) -> int:
    """``value`` if it is an integer ``>= low`` (not a bool), else :class:`OptionError`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise OptionError(name, f"an integer >= {low}", value)
    return int(value)


def check_number(name: str, value: object, low: float = 0.0) -> float:
    """``value`` if it is a finite real number ``>= low`` (not a bool), else
    :class:`OptionError`."""
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or value < low
    ):
        raise OptionError(name, f"a finite number >= {low:g}", value)
    return float(value)


def check_one_of(name: str, value: object, choices: Iterable[object]) -> None:
    """Raise :class:`OptionError` unless ``value`` is one of ``choices``."""
    allowed = tuple(choices)
    if value not in allowed:
        shown = [repr(c) for c in allowed]
        text = " or ".join(shown) if len(shown) <= 2 else "one of " + ", ".join(shown)
        raise OptionError(name, text, value)


def _rrt_backends() -> tuple[str, ...]:
    from planners.rrt import BACKENDS

    return tuple(BACKENDS)


# -- planner options -----------------------------------------------------------------------------
@dataclass(frozen=True)
class PlannerOptions:
    """The planner options the experiments share; the defaults are the paper's budget (those of
    :class:`planners.agents.AgentConfig` and :class:`planners.models.ModelConfig`).

    ``K``, ``L``: a level >= 1 chaser's particles and runner samples per particle;
    ``runner_candidates``, ``M``: a level >= 1 runner's candidate paths and imagined chasers per
    candidate (:func:`planners.make_agent`'s ``n_candidates`` and ``M``); ``inner_M``: imagined
    chasers per runner sample inside a level >= 2 chaser's model; ``alpha``: every planner's
    utility scale; ``rrt_backend``: the path sampler (``"compiled"`` or ``"ompl"``).  An
    experiment whose agents cannot use a field refuses a value other than its default
    (:meth:`check_unused`).  Bad values raise :class:`OptionError` naming the field.
    """

    K: int = 128
    L: int = 16
    runner_candidates: int = 64
    M: int = 1
    inner_M: int = 1
    alpha: float = 1.0
    rrt_backend: str = "compiled"

    def __post_init__(self) -> None:
        for name in ("K", "L", "runner_candidates", "M", "inner_M"):
            check_count(name, getattr(self, name))
        check_number("alpha", self.alpha)
        check_one_of("rrt_backend", self.rrt_backend, _rrt_backends())

    def as_dict(self) -> dict[str, Any]:
        """The fields by name (the keys of the experiments' ``config.json``)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def chaser_kwargs(self) -> dict[str, Any]:
        """The keyword options of :func:`planners.make_agent` that a chaser uses."""
        return {
            "K": self.K,
            "L": self.L,
            "alpha": self.alpha,
            "inner_M": self.inner_M,
            "rrt_backend": self.rrt_backend,
        }

    def runner_kwargs(self) -> dict[str, Any]:
        """The keyword options of :func:`planners.make_agent` that a runner uses."""
        return {
            "n_candidates": self.runner_candidates,
            "M": self.M,
            "alpha": self.alpha,
            "inner_M": self.inner_M,
            "rrt_backend": self.rrt_backend,
        }

    def agent_kwargs(self) -> dict[str, Any]:
        """Every option as keywords of :func:`planners.make_agent` (for either role: each uses
        its own and keeps the others unused)."""
        return {**self.chaser_kwargs(), **self.runner_kwargs()}

    def check_unused(self, owner: str, names: Iterable[str], why: str) -> None:
        """Raise :class:`OptionError` if a field in ``names`` is not at its default: ``owner``'s
        agents do not use it (``why`` says so)."""
        default = PlannerOptions()
        for name in names:
            value = getattr(self, name)
            if value != getattr(default, name):
                raise OptionError(
                    name, f"left at its default {getattr(default, name)!r} ({owner}: {why})", value
                )


# -- agent specs ---------------------------------------------------------------------------------
AGENT_KINDS = ("planner", "named", "ppo", "ppo-sample", "bc")
"""The kinds of :class:`AgentSpec`: a planner level, one of the env's own opponents (``random``,
``scripted``), a saved SB3 model (``ppo:``, ``ppo-sample:``), a behaviour-cloned policy
(``bc:``)."""

NAMED_AGENTS = ("random", "scripted")
_PREFIXES = ("ppo", "ppo-sample", "bc")


def _level_names(role: str) -> dict[str, int]:
    from planners.agents import LEVEL_NAMES

    if role not in LEVEL_NAMES:
        raise AgentConfigError(f"role must be 'chaser' or 'runner', got {role!r}")
    return LEVEL_NAMES[role]


def is_planner_level(role: str, text: str) -> bool:
    """Whether ``text`` names a planner level of ``role`` (an int or a level name)."""
    return text.isdigit() or text in _level_names(role)


@dataclass(frozen=True)
class AgentSpec:
    """One agent of an experiment: ``role`` and the ``spec`` text as given (see the module
    docstring), parsed on construction into ``kind`` (one of :data:`AGENT_KINDS`), ``level``
    (a planner's) and ``path`` (a saved model's or policy file's)."""

    role: str
    spec: str
    kind: str = field(init=False, compare=False, repr=False)
    level: int | None = field(init=False, compare=False, repr=False)
    path: str | None = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        text = str(self.spec)
        set_(self, "spec", text)
        names = _level_names(self.role)
        kind, level, path = "planner", None, None
        prefix, sep, rest = text.partition(":")
        if sep and prefix in _PREFIXES:
            if not rest:
                raise AgentConfigError(f"{self.role} {text!r} names no file after {prefix}:")
            kind, path = prefix, rest
        elif text in NAMED_AGENTS:
            kind = "named"
        elif text.isdigit() or text in names:
            from planners.agents import parse_level

            level = parse_level(self.role, text)
        else:
            raise AgentConfigError(
                f"unknown {self.role} level {text!r}; use {_accepted(self.role, AGENT_KINDS)}"
            )
        set_(self, "kind", kind)
        set_(self, "level", level)
        set_(self, "path", path)

    @classmethod
    def parse(cls, role: str, text: str | int, kinds: Iterable[str] = AGENT_KINDS) -> AgentSpec:
        """The spec ``text`` of a ``role`` agent, refused unless its kind is among ``kinds``
        (:class:`~planners.errors.AgentConfigError` listing what is accepted)."""
        allowed = tuple(kinds)
        text = str(text)
        try:
            spec: AgentSpec | None = cls(role, text)
        except AgentConfigError as exc:
            if not str(exc).startswith(f"unknown {role} level"):
                raise
            spec = None
        if spec is not None and spec.kind in allowed:
            return spec
        head = (
            f"unknown {role} level {text!r}"
            if spec is None
            else f"{role} {text!r} is not accepted here"
        )
        raise AgentConfigError(f"{head}; use {_accepted(role, allowed)}") from None

    @property
    def name(self) -> str:
        """The agent's name in tables and file names: ``smart``, ``level-3``, ``random``,
        ``ppo(model)``, ``bc(policy)``."""
        if self.path is not None:
            return f"{self.kind}({Path(self.path).stem})"
        if self.kind == "named":
            return self.spec
        by_level = {v: k for k, v in _level_names(self.role).items()}
        return by_level.get(int(self.level or 0), f"level-{self.level}")

    @property
    def reacts(self) -> bool:
        """Does this agent react to the other agent's moves (then rollouts are not valid)?  A
        learned runner and the scripted (greedy) runner do; the chaser never observes the runner
        before a detection."""
        if self.role != "runner":
            return False
        return self.kind in ("ppo", "ppo-sample", "bc") or self.spec == "scripted"

    @property
    def plans(self) -> bool:
        """Is this a planner (built by :func:`planners.make_agent` with planner options)?"""
        return self.kind == "planner"


def _accepted(role: str, kinds: tuple[str, ...]) -> str:
    """What a spec of ``role`` may be, for the kinds ``kinds`` (an error message's tail)."""
    names = list(_level_names(role))
    if kinds == ("planner",):
        return f"an int >= 0 or one of {', '.join(names)}"
    forms = {
        "planner": ["an int >= 0", *names],
        "named": list(NAMED_AGENTS),
        "ppo": ["ppo:PATH.zip"],
        "ppo-sample": ["ppo-sample:PATH.zip"],
        "bc": ["bc:PATH"],
    }
    items = [x for k in AGENT_KINDS if k in kinds for x in forms[k]]
    return ", ".join(items[:-1]) + " or " + items[-1] if len(items) > 1 else items[0]


def build_agent(
    spec: AgentSpec,
    city: Any,
    options: dict[str, Any] | None = None,
    *,
    max_cycles: int | None = None,
    device: str = "cpu",
) -> Any:
    """The agent of ``spec`` playing on ``city`` (a name or a City): a planner
    (``make_agent(role, level, city=city, **options)``), the env's ``random``/``scripted``
    opponent (at ``max_cycles``), a saved SB3 model (``ppo:`` its mean action, ``ppo-sample:``
    sampled actions; on torch ``device``) or a BC policy file."""
    if spec.kind == "planner":
        from planners import make_agent

        return make_agent(spec.role, int(spec.level or 0), city=city, **(options or {}))  # type: ignore[arg-type]
    if spec.kind in ("ppo", "ppo-sample"):
        from planners.learned import SB3Policy  # optional extra "rl"

        assert spec.path is not None
        return SB3Policy(spec.path, deterministic=spec.kind == "ppo", device=device)
    if spec.kind == "bc":
        from planners.experiments.bc_policy import BCPolicy

        assert spec.path is not None
        return BCPolicy.load(spec.path)
    from pursuit_env import load_city
    from pursuit_env.config import DEFAULT_MAX_CYCLES
    from pursuit_env.opponents import resolve_opponent

    town = load_city(city) if isinstance(city, (str, Path)) else city
    horizon = DEFAULT_MAX_CYCLES if max_cycles is None else max_cycles
    return resolve_opponent(spec.spec, spec.role, town, max_cycles=horizon)
