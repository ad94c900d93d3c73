"""The planner agent's options: the role and level names, the composed :class:`AgentConfig`
and the flat keyword options of :func:`planners.agents.make_agent` (:data:`AGENT_OPTIONS`),
mapped onto it by :func:`agent_config`.  Bad input raises the typed errors of
:mod:`planners.errors`."""

from __future__ import annotations

import dataclasses
import difflib
import os
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from planners.errors import (
    AgentConfigError,
    EnvMismatchError,
    UnknownOptionError,
    check_choice,
    check_int,
)
from planners.models import ModelConfig
from planners.rrt import RRTConfig
from pursuit_env.city import City
from pursuit_env.config import EnvConfig
from pursuit_env.errors import ConfigError

__all__ = [
    "AGENT_OPTIONS",
    "AgentConfig",
    "LEVEL_NAMES",
    "Role",
    "agent_config",
    "agent_options",
    "parse_level",
]

Role = Literal["chaser", "runner"]

LEVEL_NAMES: dict[str, dict[str, int]] = {
    "chaser": {"naive": 0, "smart": 1, "smartest": 2},
    "runner": {"naive": 0, "smarter": 1, "smartest": 2},
}


def parse_level(role: str, level: int | str) -> int:
    """A level as an int: ``0, 1, 2, ...`` or a name (``naive``, ``smart``, ``smartest``,
    ``smarter``)."""
    if role not in LEVEL_NAMES:
        raise AgentConfigError(f"role must be 'chaser' or 'runner', got {role!r}")
    if isinstance(level, (int, np.integer)) and not isinstance(level, bool):
        if level < 0:
            raise AgentConfigError(f"level must be >= 0, got {level}")
        return int(level)
    if isinstance(level, str):
        if level.isdigit():
            return int(level)
        try:
            return LEVEL_NAMES[role][level]
        except KeyError:
            raise AgentConfigError(
                f"unknown {role} level {level!r}; use an int >= 0 or one of "
                f"{', '.join(LEVEL_NAMES[role])}"
            ) from None
    raise AgentConfigError(
        f"level must be an int >= 0 or a name, got {type(level).__name__} {level!r}"
    )


_OWN = "AgentConfig"


@dataclass(frozen=True, eq=False)
class AgentConfig:
    """Options of a planner agent, composed of the configs of its parts.

    ``env`` is the game the agent plays (its horizon ``T = env.max_cycles`` and its speed
    ``env.speed`` come from there, never copied); ``model`` the nested models' parameters
    (:class:`~planners.models.ModelConfig`); ``rrt`` the path sampler's
    (:class:`~planners.rrt.RRTConfig`, ``None`` for its defaults; its ``speed`` is always
    replaced by the env's).  The remaining fields are the agent's own budget and behaviour;
    :data:`AGENT_OPTIONS` documents every option :func:`~planners.agents.make_agent` accepts.
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    rrt: RRTConfig | None = None
    rrt_backend: Literal["compiled", "ompl"] = "compiled"
    K: int = 128
    L: int = 16
    M: int = 1
    n_candidates: int = 64
    runner_start: str | None = None
    gaze: Literal["belief", "mean", "motion"] = "belief"
    replan_every: int | None = None
    workers: int = 1
    n_chunks: int = 8
    runner_path_bank: int | str | None = None
    bank_seed: int = 0
    robust_actions: bool = False

    def __post_init__(self) -> None:
        for name, kind in (("env", EnvConfig), ("model", ModelConfig)):
            if not isinstance(getattr(self, name), kind):
                raise AgentConfigError(
                    f"{_OWN}.{name} must be a {kind.__name__}, got {getattr(self, name)!r}"
                )
        if self.rrt is not None and not isinstance(self.rrt, RRTConfig):
            raise AgentConfigError(f"{_OWN}.rrt must be None or an RRTConfig, got {self.rrt!r}")
        for name in ("K", "L", "M", "n_candidates", "workers", "n_chunks"):
            check_int(_OWN, name, getattr(self, name))
        check_int(_OWN, "bank_seed", self.bank_seed, low=0)
        check_choice(_OWN, "gaze", self.gaze, ("belief", "mean", "motion"))
        check_choice(_OWN, "rrt_backend", self.rrt_backend, ("compiled", "ompl"))
        if self.replan_every is not None:
            check_int(_OWN, "replan_every", self.replan_every)
        if self.runner_start is not None and not isinstance(self.runner_start, str):
            raise AgentConfigError(
                f"{_OWN}.runner_start must be None or a landmark name, got {self.runner_start!r}"
            )
        if not isinstance(self.robust_actions, bool):
            raise AgentConfigError(
                f"{_OWN}.robust_actions must be a bool, got {self.robust_actions!r}"
            )
        bank = self.runner_path_bank
        if bank is not None and not isinstance(bank, str):
            check_int(_OWN, "runner_path_bank", bank)

    @property
    def max_cycles(self) -> int:
        """The horizon ``T``: the env's ``max_cycles``."""
        return self.env.max_cycles

    @property
    def speed(self) -> float:
        """The env's distance per step."""
        return self.env.speed

    def rrt_config(self) -> RRTConfig:
        """The path sampler's config, moving at the env's speed."""
        return dataclasses.replace(self.rrt or RRTConfig(), speed=self.env.speed)


AGENT_OPTIONS: dict[str, tuple[str, str]] = {
    # option: (the config it lands in, meaning)
    "K": ("AgentConfig", "chaser particles (level >= 1); the paper's 128"),
    "L": ("AgentConfig", "runner samples per chaser particle; the paper's 16"),
    "M": (
        "AgentConfig",
        "imagined level-(k-1) chasers per candidate path of the acting level >= 1 runner "
        "(its risk estimate is their log-mean-exp); 1 = the paper's single imagined chaser",
    ),
    "n_candidates": ("AgentConfig", "paths a level >= 1 runner weighs per (re)plan (our choice)"),
    "runner_start": ("AgentConfig", "a known runner start landmark for the chaser's model"),
    "gaze": (
        "AgentConfig",
        "the acting chaser's gaze: 'belief' (max belief mass), 'mean' (weighted-mean direction) "
        "or 'motion'",
    ),
    "replan_every": (
        "AgentConfig",
        "level >= 1 runner: re-plan every N steps; None = plan once (the paper's code)",
    ),
    "workers": ("AgentConfig", "processes evaluating the chaser's particles (0 or -1: all CPUs)"),
    "n_chunks": ("AgentConfig", "fixed work split of the particles (determinism across workers)"),
    "runner_path_bank": (
        "AgentConfig",
        "opt-in: a bank of this many RRT paths per landmark pair, or an .npz file",
    ),
    "bank_seed": ("AgentConfig", "seed of a built path bank"),
    "robust_actions": (
        "AgentConfig",
        "pick float32 actions that the env carries out as planned where a planned move grazes "
        "a corner (planners.agent.moves); off by default",
    ),
    "alpha": ("ModelConfig", "utility scale in exp(+-alpha T_visible); not in the paper, 1"),
    "fov_deg": ("ModelConfig", "view cone inside the models, 45"),
    "view_range": ("ModelConfig", "view range inside the models (the paper's code: 0.4)"),
    "model_gaze": ("ModelConfig", "imagined chasers look at the 'target' (paper) or 'motion'"),
    "inner_L": ("ModelConfig", "runner samples per imagined chaser of level >= 1 (depth >= 3)"),
    "inner_M": (
        "ModelConfig",
        "imagined chasers per runner sample inside the chaser's model (depth >= 2); 1",
    ),
    "condition_undetected": ("ModelConfig", "zero weight for runners the past would have seen"),
    "distinct_runner_goal": ("ModelConfig", "runner goal drawn from the other landmarks"),
    "max_cycles": ("EnvConfig", "the horizon T (the env's max_cycles, 28)"),
    "speed": ("EnvConfig", "distance per step (the env's speed, config.DEFAULT_SPEED)"),
    "env": ("AgentConfig", "the env's config (EnvConfig) or an env: horizon, speed and city"),
    "model": ("AgentConfig", "a ModelConfig (flat model options override its fields)"),
    "rrt": ("AgentConfig", "an RRTConfig for the path sampler (its speed becomes the env's)"),
    "rrt_backend": (
        "AgentConfig",
        "the path sampler's RRT: 'compiled' (default) or 'ompl' (the reference backend)",
    ),
}
"""Every keyword option of :func:`~planners.agents.make_agent`: the config it lands in and its meaning."""

_MODEL_FIELDS = frozenset(f.name for f in fields(ModelConfig))
_ENV_FIELDS = frozenset({"max_cycles", "speed"})
_AGENT_FIELDS = frozenset(f.name for f in fields(AgentConfig))


def _env_config_of(env: Any) -> EnvConfig:
    """An :class:`EnvConfig` from a config or from an env (PettingZoo or Gym, wrapped or not)."""
    if isinstance(env, EnvConfig):
        return env
    for obj in (env, getattr(env, "unwrapped", None), getattr(env, "env", None)):
        cfg = getattr(obj, "config", None)
        if isinstance(cfg, EnvConfig):
            return cfg
    raise AgentConfigError(
        f"env must be a pursuit_env.EnvConfig or a pursuit env, got {type(env).__name__}"
    )


def agent_config(city: str | City | None = None, **options: Any) -> AgentConfig:
    """Map :func:`~planners.agents.make_agent`'s flat keyword options onto the composed :class:`AgentConfig`.

    ``max_cycles``/``speed`` go to the env's config (or must agree with ``env`` when it is
    given), the :class:`ModelConfig` fields to ``model`` (overriding its fields), the rest to
    the agent's own fields.

    Raises
    ------
    UnknownOptionError
        For an option name that is not in :data:`AGENT_OPTIONS` (the message lists them).
    AgentConfigError, EnvMismatchError
        For a bad value, or a ``max_cycles``/``speed`` that contradicts the given env.
    """
    unknown = sorted(set(options) - set(AGENT_OPTIONS) - _AGENT_FIELDS)
    if unknown:
        hints = []
        for u in unknown:
            close = [o for o in AGENT_OPTIONS if o.lower() == u.lower()]
            close = close or difflib.get_close_matches(u, list(AGENT_OPTIONS), n=1, cutoff=0.6)
            if close:
                hints.append(f"{u!r}: did you mean {close[0]!r}?")
        hint = f" ({'; '.join(hints)})" if hints else ""
        raise UnknownOptionError(
            f"unknown agent option(s) {unknown}{hint}; "
            f"known options: {', '.join(sorted(AGENT_OPTIONS | dict.fromkeys(_AGENT_FIELDS)))}"
        )
    opts = dict(options)
    env_given = opts.pop("env", None)
    env_opts = {k: opts.pop(k) for k in sorted(_ENV_FIELDS & set(opts))}
    env: EnvConfig
    if env_given is not None:
        env = _env_config_of(env_given)
        for k, v in env_opts.items():
            if v != getattr(env, k):
                raise EnvMismatchError(
                    f"{k}={v!r} contradicts the env's {k}={getattr(env, k)!r}; the agent takes "
                    f"its {k} from the env (leave the option out)"
                )
    else:
        try:
            env = EnvConfig(city=city if city is not None else "bremen", **env_opts)
        except ConfigError as exc:
            raise AgentConfigError(f"bad env option: {exc}") from exc
    model = opts.pop("model", None)
    if model is None:
        model = ModelConfig()
    elif not isinstance(model, ModelConfig):
        raise AgentConfigError(f"model must be a ModelConfig, got {model!r}")
    model_opts = {k: opts.pop(k) for k in _MODEL_FIELDS & set(opts)}
    if model_opts:
        model = dataclasses.replace(model, **model_opts)
    if opts.get("workers") in (0, -1):
        opts["workers"] = os.cpu_count() or 1
    return AgentConfig(env=env, model=model, **opts)


def agent_options(config: AgentConfig) -> dict[str, Any]:
    """The config as flat keyword options of :func:`~planners.agents.make_agent` (for logs), the inverse of
    :func:`agent_config` up to the env's fields other than ``max_cycles`` and ``speed``."""
    out: dict[str, Any] = {
        f.name: getattr(config, f.name)
        for f in fields(AgentConfig)
        if f.name not in ("env", "model")
    }
    out.update(dataclasses.asdict(config.model))
    out["max_cycles"], out["speed"] = config.max_cycles, config.speed
    return out
