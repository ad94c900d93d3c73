"""The pursuit env's options and constants: the agents' names, the paper's defaults, the
rules' tolerances, and :class:`EnvConfig` (the validated constructor options, with the
options vector the compiled stages read, laid out by the ``P_*`` indices).

Every constant of the env's rules is defined here once; the other modules import it.
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import CityArrays, city_arrays
from pursuit_env.errors import ConfigError

__all__ = [
    "CHASER",
    "RUNNER",
    "AGENTS",
    "ROLES",
    "DEFAULT_SPEED",
    "NO_GOAL",
    "DEFAULT_MAX_CYCLES",
    "DEFAULT_FOV_DEG",
    "DEFAULT_ORACLE_RANGE",
    "GOAL_RADIUS",
    "WALL_BACKOFF",
    "P_SPEED",
    "P_ORACLE",
    "P_ORACLE_RANGE",
    "P_COS_HALF_FOV",
    "P_RANGE2",
    "P_RUNNER_SEES",
    "P_DETECTION",
    "P_GOAL_REWARD",
    "P_MAX_CYCLES",
    "P_CX",
    "P_CY",
    "P_X0",
    "P_Y0",
    "P_X1",
    "P_Y1",
    "N_PARAMS",
    "EnvConfig",
]

# -- names and constants ---------------------------------------------------------------------
CHASER = "chaser_0"
RUNNER = "runner_0"
AGENTS: tuple[str, str] = (CHASER, RUNNER)
ROLES: tuple[str, str] = ("chaser", "runner")  # row i of every per-agent array is AGENTS[i]

DEFAULT_SPEED = 0.0583  # distance per step, as in the paper's code
NO_GOAL = -1  # infos[agent]["goal_index"] of an agent without a goal (the chaser)
DEFAULT_MAX_CYCLES = 28  # episode length T, as in the paper
DEFAULT_FOV_DEG = 45.0  # full angle of the view cone: the paper's text (its code's scenario: 40)
DEFAULT_ORACLE_RANGE = 0.4  # range of the oracle gaze rule, as in the paper's code
GOAL_RADIUS = 1e-6  # the runner counts as at its goal (and is snapped onto it) within this
WALL_BACKOFF = 1e-9  # a move blocked by a wall stops this far (in distance) short of it

# layout of EnvConfig.kernel_params, the float64 options vector the compiled stages read
(
    P_SPEED, P_ORACLE, P_ORACLE_RANGE, P_COS_HALF_FOV, P_RANGE2, P_RUNNER_SEES,
    P_DETECTION, P_GOAL_REWARD, P_MAX_CYCLES, P_CX, P_CY, P_X0, P_Y0, P_X1, P_Y1,
) = range(15)  # fmt: skip
N_PARAMS = 15

_CHASER_GAZE_MODES = ("action", "oracle")
_RENDER_MODES = (None, "rgb_array", "human")


# -- configuration ---------------------------------------------------------------------------
def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if math.isnan(v):
        raise ConfigError(f"{name} must not be NaN")
    return v


@dataclass(frozen=True, eq=False)
class EnvConfig:
    """Validated options of the pursuit env (all defaults are the paper's).

    The fields are the env's constructor options; their table (defaults and meaning) is the
    env's specification, :class:`pursuit_env.pursuit_v0.PursuitParallelEnv`'s docstring
    (``help(pursuit_v0.raw_env)``), and the README.

    ``city`` is resolved with :func:`pursuit_env.load_city` (a :class:`City` after
    construction).  Every invalid value raises :class:`ConfigError` (a ``ValueError``).
    Derived: ``kernel_params`` (the options vector of the compiled stages, ``P_*`` layout)
    and ``arrays`` (the city's :class:`~pursuit_env.city_arrays.CityArrays`; a kernel that
    writes the scratch gets its own copy, see :func:`~pursuit_env.city_arrays.with_scratch`).
    """

    city: City | str | os.PathLike[str] = "bremen"
    max_cycles: int = DEFAULT_MAX_CYCLES
    speed: float = DEFAULT_SPEED
    fov_deg: float = DEFAULT_FOV_DEG
    view_range: float = math.inf
    runner_observes_chaser: bool = True
    chaser_gaze: Literal["action", "oracle"] = "action"
    oracle_range: float = DEFAULT_ORACLE_RANGE
    goal_reward: float = 0.0
    detection: bool = True
    render_mode: str | None = None
    # derived
    cos_half_fov: float = field(init=False, repr=False)
    view_range2: float = field(init=False, repr=False)
    bounds_array: np.ndarray = field(init=False, repr=False)
    centre: tuple[float, float] = field(init=False, repr=False)
    kernel_params: np.ndarray = field(init=False, repr=False)
    arrays: CityArrays = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "city", load_city(self.city))
        mc = self.max_cycles
        if isinstance(mc, bool) or not isinstance(mc, numbers.Integral) or int(mc) < 1:
            raise ConfigError(f"max_cycles must be an integer >= 1, got {mc!r}")
        set_(self, "max_cycles", int(mc))
        speed = _real("speed", self.speed)
        if not (0.0 < speed < math.inf):
            raise ConfigError(f"speed must be finite and > 0, got {speed}")
        set_(self, "speed", speed)
        fov = _real("fov_deg", self.fov_deg)
        if not (0.0 < fov <= 360.0):
            raise ConfigError(f"fov_deg must be in (0, 360], got {fov}")
        set_(self, "fov_deg", fov)
        vr = _real("view_range", self.view_range)
        if not vr > 0.0:
            raise ConfigError(f"view_range must be > 0 (math.inf for unlimited), got {vr}")
        set_(self, "view_range", vr)
        roc = self.runner_observes_chaser
        if not isinstance(roc, (bool, np.bool_)):
            raise ConfigError(f"runner_observes_chaser must be a bool, got {roc!r}")
        set_(self, "runner_observes_chaser", bool(roc))
        det = self.detection
        if not isinstance(det, (bool, np.bool_)):
            raise ConfigError(f"detection must be a bool, got {det!r}")
        set_(self, "detection", bool(det))
        if self.chaser_gaze not in _CHASER_GAZE_MODES:
            raise ConfigError(
                f"chaser_gaze must be one of {_CHASER_GAZE_MODES}, got {self.chaser_gaze!r}"
            )
        orr = _real("oracle_range", self.oracle_range)
        if not orr > 0.0:
            raise ConfigError(f"oracle_range must be > 0, got {orr}")
        set_(self, "oracle_range", orr)
        gr = _real("goal_reward", self.goal_reward)
        if not math.isfinite(gr):
            raise ConfigError(f"goal_reward must be finite, got {gr}")
        set_(self, "goal_reward", gr)
        if self.render_mode not in _RENDER_MODES:
            raise ConfigError(
                f"render_mode must be one of {_RENDER_MODES}, got {self.render_mode!r}"
            )
        set_(self, "cos_half_fov", -1.0 if fov >= 360.0 else math.cos(math.radians(fov) / 2.0))
        set_(self, "view_range2", math.inf if math.isinf(vr) else vr * vr)
        b = np.array(self.resolved_city.bounds, dtype=np.float64)
        b.setflags(write=False)
        set_(self, "bounds_array", b)
        set_(self, "centre", (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])))
        kp = np.zeros(N_PARAMS)
        kp[P_SPEED] = speed
        kp[P_ORACLE] = float(self.chaser_gaze == "oracle")
        kp[P_ORACLE_RANGE] = orr
        kp[P_COS_HALF_FOV] = self.cos_half_fov
        kp[P_RANGE2] = self.view_range2
        kp[P_RUNNER_SEES] = float(self.runner_observes_chaser)
        kp[P_DETECTION] = float(self.detection)
        kp[P_GOAL_REWARD] = gr
        kp[P_MAX_CYCLES] = self.max_cycles
        kp[P_CX], kp[P_CY] = self.centre
        kp[P_X0], kp[P_Y0], kp[P_X1], kp[P_Y1] = b
        kp.setflags(write=False)
        set_(self, "kernel_params", kp)
        set_(self, "arrays", city_arrays(self.resolved_city))

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.bounds_array.setflags(write=False)
        self.kernel_params.setflags(write=False)  # numpy does not pickle the flag (see City)

    @property
    def resolved_city(self) -> City:
        """The resolved :class:`City` (typed accessor for ``city``)."""
        assert isinstance(self.city, City)
        return self.city
