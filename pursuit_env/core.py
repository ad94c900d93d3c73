"""The simulation core of the pursuit env: configuration, world state and the step, as plain
functions over small immutable values.  The PettingZoo class in :mod:`pursuit_env.pursuit_v0`
only translates dicts, spaces and rendering; a planner can use this module without the env.

One step is :func:`validate_actions` followed by :func:`transition_with_observations` (what
the env's ``step`` calls), which runs the compiled batch step :func:`step_batch` for one world;
the vector env calls :func:`step_batch` for ``N`` worlds at once.  Each world's step is the
fixed template

    move agents -> gaze -> observe -> detect -> reward -> terminate/truncate
    (-> infos, built by the adapter)

with one compiled kernel per stage; :func:`move_agents`, :func:`observe` and
:func:`episode_done` call single stages on their own.  Nothing here draws random numbers except
:func:`sample_initial_state`, which takes a :class:`numpy.random.Generator`.

Layouts (index constants are exported so that nobody hard-codes a number):

* action ``[vx, vy, gaze]`` (:data:`ACT_VX`, :data:`ACT_VY`, :data:`ACT_GAZE`);
* observation, 14 floats (:data:`OBS_X` ... :data:`OBS_OTHER_GAZE_SIN`);
* state, 10 floats (:data:`ST_CHASER_X` ... :data:`ST_DETECTED`).

See :class:`pursuit_env.pursuit_v0.PursuitParallelEnv` for the full specification.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple, Protocol, runtime_checkable

import gymnasium
import numba
import numpy as np
from gymnasium import spaces

from pursuit_env.city import City, load_city
from pursuit_env.errors import PursuitEnvError
from pursuit_env.geometry import any_blocked, free_fraction_bisect, sort_prefix, visible_pair

__all__ = [
    "CHASER",
    "RUNNER",
    "AGENTS",
    "ROLES",
    "DEFAULT_SPEED",
    "DEFAULT_MAX_CYCLES",
    "DEFAULT_FOV_DEG",
    "DEFAULT_ORACLE_RANGE",
    "GOAL_RADIUS",
    "WALL_BACKOFF",
    "ACT_VX",
    "ACT_VY",
    "ACT_GAZE",
    "ACT_DIM",
    "OBS_X",
    "OBS_Y",
    "OBS_GAZE_COS",
    "OBS_GAZE_SIN",
    "OBS_T",
    "OBS_ROLE",
    "OBS_GOAL_X",
    "OBS_GOAL_Y",
    "OBS_HAS_GOAL",
    "OBS_OTHER_SEEN",
    "OBS_OTHER_X",
    "OBS_OTHER_Y",
    "OBS_OTHER_GAZE_COS",
    "OBS_OTHER_GAZE_SIN",
    "OBS_DIM",
    "ST_CHASER_X",
    "ST_CHASER_Y",
    "ST_CHASER_GAZE_COS",
    "ST_CHASER_GAZE_SIN",
    "ST_RUNNER_X",
    "ST_RUNNER_Y",
    "ST_GOAL_X",
    "ST_GOAL_Y",
    "ST_T",
    "ST_DETECTED",
    "STATE_DIM",
    "PursuitEnvError",
    "ConfigError",
    "InvalidActionError",
    "ActionTypeError",
    "InvalidOptionError",
    "InvalidSeedError",
    "SeedTypeError",
    "UnknownAgentError",
    "StepOrderError",
    "check_seed",
    "Agent",
    "EnvConfig",
    "WorldState",
    "StepOutcome",
    "action_space",
    "observation_space",
    "state_space",
    "sample_initial_state",
    "validate_actions",
    "validate_action",
    "move_agents",
    "observe",
    "episode_done",
    "transition_with_observations",
    "step_batch",
    "BATCH_STEP",
    "BATCH_RESET",
    "BATCH_SKIP",
    "validate_action_batch",
    "validate_actions_batch",
    "oracle_gaze_step",
    "landmark_options",
    "observations",
    "state_vector",
]

# -- names and constants ---------------------------------------------------------------------
CHASER = "chaser_0"
RUNNER = "runner_0"
AGENTS: tuple[str, str] = (CHASER, RUNNER)
ROLES: tuple[str, str] = ("chaser", "runner")  # row i of every per-agent array is AGENTS[i]

DEFAULT_SPEED = 0.0583  # distance per step, as in the paper's code
NO_GOAL = -1  # infos[agent]["goal_index"] of an agent without a goal (the chaser)
DEFAULT_MAX_CYCLES = 28  # episode length T, as in the paper
DEFAULT_FOV_DEG = 45.0  # full angle of the chaser's view cone, as in the paper
DEFAULT_ORACLE_RANGE = 0.4  # range of the oracle gaze rule, as in the paper's code
GOAL_RADIUS = 1e-6  # the runner counts as at its goal (and is snapped onto it) within this
WALL_BACKOFF = 1e-9  # a move blocked by a wall stops this far (in distance) short of it
_BISECT_ITERS = 40  # bisection steps of a blocked move: 2**-40 of a step is far below backoff

# action layout
ACT_VX, ACT_VY, ACT_GAZE = 0, 1, 2
ACT_DIM = 3
# observation layout
OBS_X, OBS_Y = 0, 1
OBS_GAZE_COS, OBS_GAZE_SIN = 2, 3
OBS_T = 4
OBS_ROLE = 5
OBS_GOAL_X, OBS_GOAL_Y = 6, 7
OBS_HAS_GOAL = 8
OBS_OTHER_SEEN = 9
OBS_OTHER_X, OBS_OTHER_Y = 10, 11
OBS_OTHER_GAZE_COS, OBS_OTHER_GAZE_SIN = 12, 13
OBS_DIM = 14
# state layout
ST_CHASER_X, ST_CHASER_Y = 0, 1
ST_CHASER_GAZE_COS, ST_CHASER_GAZE_SIN = 2, 3
ST_RUNNER_X, ST_RUNNER_Y = 4, 5
ST_GOAL_X, ST_GOAL_Y = 6, 7
ST_T = 8
ST_DETECTED = 9
STATE_DIM = 10

# layout of EnvConfig.kernel_params, the float64 options vector the compiled stages read
(
    _P_SPEED, _P_ORACLE, _P_ORACLE_RANGE, _P_COS_HALF_FOV, _P_RANGE2, _P_RUNNER_SEES,
    _P_DETECTION, _P_GOAL_REWARD, _P_MAX_CYCLES, _P_CX, _P_CY, _P_X0, _P_Y0, _P_X1, _P_Y1,
) = range(15)  # fmt: skip
_N_PARAMS = 15
BATCH_STEP, BATCH_RESET, BATCH_SKIP = 0, 1, 2  # per-world modes of step_batch

_CHASER_GAZE_MODES = ("action", "oracle")
_RENDER_MODES = (None, "rgb_array", "human")


# -- errors (the base, PursuitEnvError, lives in pursuit_env.errors) ---------------------------
class ConfigError(PursuitEnvError, ValueError):
    """An invalid constructor option (see :class:`EnvConfig`)."""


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


def check_seed(seed: Any, what: str = "seed") -> int | None:
    """``seed`` as a Python int (``None`` stays ``None``): a non-negative integer, numpy integers
    included; else :class:`InvalidSeedError` (negative) or :class:`SeedTypeError` (not an
    integer).  Bools are accepted as the ints they are (as Gymnasium's seeding does)."""
    if seed is None:
        return None
    if not isinstance(seed, (int, np.integer)):
        raise SeedTypeError(f"{what} must be None or an integer >= 0, got {seed!r}")
    if seed < 0:
        raise InvalidSeedError(f"{what} must be None or an integer >= 0, got {seed!r}")
    return int(seed)


# -- the agent interface ---------------------------------------------------------------------
@runtime_checkable
class Agent(Protocol):
    """The interface of every policy (scripted agents, planning agents, Gym-wrapper opponents).

    ``reset(seed)`` starts a new episode (all randomness of the agent must come from a
    Generator seeded by ``seed``); ``act(observation, info)`` gets the agent's own observation
    (``float32 (14,)``) and info dict and returns an action ``(3,)`` in ``[-1, 1]``.
    """

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray: ...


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
        kp = np.zeros(_N_PARAMS)
        kp[_P_SPEED] = speed
        kp[_P_ORACLE] = float(self.chaser_gaze == "oracle")
        kp[_P_ORACLE_RANGE] = orr
        kp[_P_COS_HALF_FOV] = self.cos_half_fov
        kp[_P_RANGE2] = self.view_range2
        kp[_P_RUNNER_SEES] = float(self.runner_observes_chaser)
        kp[_P_DETECTION] = float(self.detection)
        kp[_P_GOAL_REWARD] = gr
        kp[_P_MAX_CYCLES] = self.max_cycles
        kp[_P_CX], kp[_P_CY] = self.centre
        kp[_P_X0], kp[_P_Y0], kp[_P_X1], kp[_P_Y1] = b
        kp.setflags(write=False)
        set_(self, "kernel_params", kp)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.bounds_array.setflags(write=False)
        self.kernel_params.setflags(write=False)  # numpy does not pickle the flag (see City)

    @property
    def resolved_city(self) -> City:
        """The resolved :class:`City` (typed accessor for ``city``)."""
        assert isinstance(self.city, City)
        return self.city


# -- state -----------------------------------------------------------------------------------
class WorldState(NamedTuple):
    """The full, exact state of one episode (immutable: the env's states hold read-only
    arrays, and no function here modifies a state).

    Per-agent arrays have one row per agent in :data:`AGENTS` order (chaser, runner).
    """

    positions: np.ndarray  # (2, 2) float64
    gaze: np.ndarray  # (2,) float64 radians: chaser gaze, runner heading (0 = +x, CCW)
    goal: np.ndarray  # (2,) float64, the runner's goal position
    goal_name: str  # the runner's goal landmark
    t: int  # steps taken so far
    detected: bool  # did the chaser detect the runner in the last step (ends the episode)
    at_goal: bool  # is the runner at its goal


class StepOutcome(NamedTuple):
    """What :func:`transition_with_observations` returns (with the two observations): the next
    state and everything the adapter reports."""

    state: WorldState
    chaser_sees_runner: bool
    runner_sees_chaser: bool
    rewards: tuple[float, float]  # (chaser, runner)
    terminated: bool
    truncated: bool


# -- spaces ----------------------------------------------------------------------------------
def action_space() -> spaces.Box:
    """``Box(-1, 1, (3,), float32)``: ``[vx, vy, gaze]``."""
    return spaces.Box(-1.0, 1.0, shape=(ACT_DIM,), dtype=np.float32)


def observation_space(config: EnvConfig) -> spaces.Box:
    """The ``(14,)`` float32 observation box; position bounds come from the city bounds
    (widened to include 0 where an entry is zeroed when masked)."""
    x0, y0, x1, y1 = config.resolved_city.bounds
    low = np.zeros(OBS_DIM, dtype=np.float64)
    high = np.ones(OBS_DIM, dtype=np.float64)
    low[[OBS_X, OBS_Y]] = x0, y0
    high[[OBS_X, OBS_Y]] = x1, y1
    for ix, iy in ((OBS_GOAL_X, OBS_GOAL_Y), (OBS_OTHER_X, OBS_OTHER_Y)):
        low[[ix, iy]] = min(x0, 0.0), min(y0, 0.0)
        high[[ix, iy]] = max(x1, 0.0), max(y1, 0.0)
    for i in (OBS_GAZE_COS, OBS_GAZE_SIN, OBS_OTHER_GAZE_COS, OBS_OTHER_GAZE_SIN):
        low[i] = -1.0
    high[OBS_T] = config.max_cycles
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def state_space(config: EnvConfig) -> spaces.Box:
    """The ``(10,)`` float32 state box (see :func:`state_vector`)."""
    x0, y0, x1, y1 = config.resolved_city.bounds
    low = np.array([x0, y0, -1, -1, x0, y0, x0, y0, 0, 0], dtype=np.float64)
    high = np.array([x1, y1, 1, 1, x1, y1, x1, y1, config.max_cycles, 1], dtype=np.float64)
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


# -- reset -----------------------------------------------------------------------------------
def _landmark_option(city: City, options: Mapping[str, Any], key: str) -> int | None:
    if key not in options or options[key] is None:
        return None
    name = options[key]
    if not isinstance(name, str):
        raise InvalidOptionError(
            f"reset option {key!r} must be a landmark name (str), got {name!r}; "
            f"landmarks of {city.name!r}: {', '.join(city.landmark_names)}"
        )
    try:
        return city.landmark_names.index(name)
    except ValueError:
        raise InvalidOptionError(
            f"reset option {key}={name!r} is not a landmark of city {city.name!r}; "
            f"valid landmarks: {', '.join(city.landmark_names)}"
        ) from None


def landmark_options(city: City, options: Mapping[str, Any] | None) -> np.ndarray:
    """The reset ``options`` as an int64 ``(3,)`` array of landmark indices (chaser start,
    runner start, runner goal; -1 where not fixed), as the compiled reset takes them."""
    opts: Mapping[str, Any] = options if options is not None else {}
    if not isinstance(opts, Mapping):
        raise InvalidOptionError(f"reset options must be a dict or None, got {options!r}")
    idx = [_landmark_option(city, opts, k) for k in ("chaser_start", "runner_start", "runner_goal")]
    return np.array([-1 if i is None else i for i in idx], dtype=np.int64)


def _initial_state(config: EnvConfig, ic: int, ir: int, ig: int) -> WorldState:
    city = config.resolved_city
    positions = np.empty((2, 2))
    gaze = np.empty(2)
    goal = np.empty(2)
    at_goal = _initial_state_kernel(
        positions, gaze, goal, ic, ir, ig, city.landmark_xy, config.kernel_params
    )
    _freeze(positions, gaze, goal)
    return WorldState(positions, gaze, goal, city.landmark_names[ig], 0, False, bool(at_goal))


def _freeze(*arrays: np.ndarray) -> None:
    """Make the arrays of a WorldState read-only, so nobody can change a state in place."""
    for a in arrays:
        a.flags.writeable = False


def sample_initial_state(
    config: EnvConfig, rng: np.random.Generator, options: Mapping[str, Any] | None = None
) -> WorldState:
    """A random initial state; ``options`` may fix ``chaser_start``, ``runner_start`` and
    ``runner_goal`` by landmark name (other keys are ignored).

    Unfixed landmarks are drawn in this order: ``chaser_start`` uniformly (other than a fixed
    ``runner_start``), ``runner_start`` uniformly other than ``chaser_start``, ``runner_goal``
    uniformly other than ``runner_start``.  Explicitly fixed names are taken as given.  Every
    call draws exactly three uniforms from ``rng`` (``rng.random(3)``), whatever is fixed.
    """
    city = config.resolved_city
    fixed = landmark_options(city, options)
    u = rng.random(3)  # always three draws, whatever is fixed
    ic, ir, ig = _sample_landmarks(u, fixed, len(city.landmark_names))
    return _initial_state(config, ic, ir, ig)


# -- step: validate actions ------------------------------------------------------------------
def _as_numeric_array(agent: str, action: Any) -> np.ndarray:
    if isinstance(action, np.ndarray):
        arr = action
    else:
        try:
            arr = np.asarray(action)
        except (ValueError, TypeError) as exc:  # ragged nested sequences
            raise InvalidActionError(
                f"action of {agent!r} cannot be read as an array of shape (3,): {exc}"
            ) from None
    if arr.dtype.kind not in "iuf":
        raise ActionTypeError(
            f"action of {agent!r} must be real numbers, got dtype {arr.dtype} ({action!r})"
        )
    if arr.shape != (ACT_DIM,):
        raise InvalidActionError(
            f"action of {agent!r} must have shape ({ACT_DIM},) [vx, vy, gaze], got {arr.shape}"
        )
    return arr


def _check_values(agent: str, values: list[float], where: str = "") -> None:
    if all(-1.0 <= v <= 1.0 for v in values):  # False for NaN as well
        return
    if not all(math.isfinite(v) for v in values):
        raise InvalidActionError(f"action of {agent!r}{where} contains NaN or inf: {values}")
    raise InvalidActionError(
        f"action of {agent!r}{where} is outside the action space [-1, 1]^3: {values}"
    )


def validate_action(agent: str, action: Any) -> np.ndarray:
    """Convert one agent's action to a float64 ``(3,)`` array or raise a clear error.

    Any real numeric dtype (ints, float16/32/64) is accepted; strings, objects, bools and
    complex numbers raise :class:`ActionTypeError`; a wrong shape, NaN/inf or a value outside
    ``[-1, 1]`` raise :class:`InvalidActionError`.
    """
    a = _as_numeric_array(agent, action).astype(np.float64)
    _check_values(agent, a.tolist())
    return a


def validate_actions(actions: Any, agents: tuple[str, ...] | list[str] = AGENTS) -> np.ndarray:
    """Check an action dict holds exactly ``agents`` and return a ``(n, 3)`` float64 array
    (rows in ``agents`` order); raises like :func:`validate_action`, naming the agent."""
    if not isinstance(actions, (dict, Mapping)):
        raise InvalidActionError(
            f"actions must be a dict {{agent: action}}, got {type(actions).__name__}"
        )
    n = len(agents)
    out = np.empty((n, ACT_DIM), dtype=np.float64)
    if len(actions) != n:
        _raise_bad_keys(actions, agents)
    for i, agent in enumerate(agents):
        if agent not in actions:
            _raise_bad_keys(actions, agents)
        out[i] = _as_numeric_array(agent, actions[agent])
    values = out.ravel().tolist()
    if not all(-1.0 <= v <= 1.0 for v in values):  # False for NaN too
        for i, agent in enumerate(agents):
            _check_values(agent, values[ACT_DIM * i : ACT_DIM * (i + 1)])
    return out


def validate_action_batch(
    agent: str, actions: Any, num_envs: int, rows: np.ndarray | None = None
) -> np.ndarray:
    """The vectorised :func:`validate_action`: ``actions`` of one agent in ``num_envs`` worlds,
    shape ``(num_envs, 3)``, to a float64 array, or the same typed errors, naming the first bad
    world (``"action of 'chaser_0' in env 3 contains NaN or inf: ..."``).  Values are checked in
    the worlds where ``rows`` (bool ``(num_envs,)``) is True (all when None): the others do not
    step (a vector env's autoreset), so their actions are ignored."""
    if isinstance(actions, np.ndarray):
        arr = actions
    else:
        try:
            arr = np.asarray(actions)
        except (ValueError, TypeError) as exc:  # ragged nested sequences
            raise InvalidActionError(
                f"actions of {agent!r} cannot be read as an array of shape "
                f"({num_envs}, {ACT_DIM}): {exc}"
            ) from None
    if arr.dtype.kind not in "iuf":
        raise ActionTypeError(f"actions of {agent!r} must be real numbers, got dtype {arr.dtype}")
    if arr.shape != (num_envs, ACT_DIM):
        raise InvalidActionError(
            f"actions of {agent!r} must have shape ({num_envs}, {ACT_DIM}) (one [vx, vy, gaze] "
            f"per env), got {arr.shape}"
        )
    a = arr.astype(np.float64)
    ok = (a >= -1.0) & (a <= 1.0)  # False for NaN as well
    bad = ~ok.all(axis=1)
    if rows is not None:
        bad &= rows
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        _check_values(agent, a[k].tolist(), f" in env {k}")
    return a


def validate_actions_batch(
    actions: Any,
    num_envs: int,
    rows: np.ndarray | None = None,
    agents: tuple[str, ...] | list[str] = AGENTS,
) -> np.ndarray:
    """The vectorised :func:`validate_actions`: a dict ``{agent: (num_envs, 3) actions}`` with
    exactly ``agents`` to a float64 ``(num_envs, n_agents, 3)`` array, or the same typed
    errors (see :func:`validate_action_batch` for ``rows`` and the messages)."""
    if not isinstance(actions, (dict, Mapping)):
        raise InvalidActionError(
            f"actions must be a dict {{agent: (num_envs, 3) array}}, got {type(actions).__name__}"
        )
    if len(actions) != len(agents) or any(a not in actions for a in agents):
        _raise_bad_keys(actions, agents)
    out = np.empty((num_envs, len(agents), ACT_DIM))
    for i, agent in enumerate(agents):
        out[:, i] = validate_action_batch(agent, actions[agent], num_envs, rows)
    return out


def _raise_bad_keys(actions: Mapping[Any, Any], agents: tuple[str, ...] | list[str]) -> None:
    missing = [a for a in agents if a not in actions]
    unknown = [a for a in actions if a not in agents]
    parts = []
    if missing:
        parts.append(f"missing action for {', '.join(map(repr, missing))}")
    if unknown:
        parts.append(f"unknown agent {', '.join(map(repr, unknown))}")
    raise InvalidActionError(
        f"{'; '.join(parts)} (expected exactly the agents {', '.join(agents)})"
    )


# -- step: compiled stages -------------------------------------------------------------------
# Each rule is one compiled function over one world (views of the batch arrays).  The Python
# functions below (move_agents, observe, episode_done, observations) call single stages;
# _step_world runs them in the step template's order, and the batch kernel step_batch (the
# env's step with N = 1, and the vector env's step) runs _step_world for every world in one
# compiled call.
@numba.njit(cache=True)
def _entry_fraction(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
    cand: np.ndarray,
) -> float:
    """For a blocked segment a-b (``any_blocked`` true: the caller's precondition): the fraction
    where it first enters a building, or -1.0 if the candidates are inconsistent (the caller
    then bisects).

    The entry point lies on a building edge, so it is one of the segment's intersection
    parameters with the edges; between consecutive parameters the segment is entirely inside
    or outside, so the first piece that makes the segment blocked starts at the entry.
    """
    dx, dy = bx - ax, by - ay
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    n = 0
    for k in range(bboxes.shape[0]):
        if bboxes[k, 0] > hix or bboxes[k, 2] < lox or bboxes[k, 1] > hiy or bboxes[k, 3] < loy:
            continue
        for e in range(starts[k], starts[k + 1]):
            cx, cy = edges[e, 0], edges[e, 1]
            sx, sy = edges[e, 2] - cx, edges[e, 3] - cy
            den = dx * sy - dy * sx
            if den == 0.0:
                continue
            qx, qy = cx - ax, cy - ay
            t = (qx * sy - qy * sx) / den
            u = (qx * dy - qy * dx) / den
            if -1e-12 <= u <= 1.0 + 1e-12 and 0.0 <= t <= 1.0:
                cand[n] = t
                n += 1
    sort_prefix(cand, n)  # in place: no allocation in the hot loop
    prev = 0.0
    for i in range(n + 1):
        nxt = cand[i] if i < n else 1.0
        if nxt - prev <= 1e-12:
            continue
        cx, cy = ax + nxt * dx, ay + nxt * dy
        # the whole segment a-b is blocked (the caller's test): no need to test it again
        if (cx == bx and cy == by) or any_blocked(ax, ay, cx, cy, edges, starts, bboxes, touches):
            return prev
        prev = nxt
    return -1.0


@numba.njit(cache=True)
def _move_kernel(
    out: np.ndarray,
    pos: np.ndarray,
    act: np.ndarray,
    p: np.ndarray,
    goal: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
    cand: np.ndarray,
) -> None:
    """Write into ``out`` (2, 2) the positions after moving every row of ``pos`` by
    ``speed * act[:, :2]`` (norm clipped to 1), cut at the bounds and before the first
    building; the runner (row 1) stops on ``goal`` (see :func:`move_agents`)."""
    speed = p[_P_SPEED]
    x0, y0, x1, y1 = p[_P_X0], p[_P_Y0], p[_P_X1], p[_P_Y1]
    gx, gy = goal[0], goal[1]
    for i in range(2):
        ax, ay = pos[i, 0], pos[i, 1]
        out[i, 0] = ax
        out[i, 1] = ay
        has_goal = i == 1
        if has_goal and math.hypot(ax - gx, ay - gy) <= GOAL_RADIUS:
            continue  # stays at its goal
        vx, vy = act[i, 0], act[i, 1]
        norm = math.sqrt(vx * vx + vy * vy)
        if norm > 1.0:
            vx, vy = vx / norm, vy / norm
        dx, dy = speed * vx, speed * vy
        if dx == 0.0 and dy == 0.0:
            continue
        # largest fraction of the move inside the bounds
        s = 1.0
        if dx > 0.0:
            s = min(s, (x1 - ax) / dx)
        elif dx < 0.0:
            s = min(s, (x0 - ax) / dx)
        if dy > 0.0:
            s = min(s, (y1 - ay) / dy)
        elif dy < 0.0:
            s = min(s, (y0 - ay) / dy)
        s = max(s, 0.0)
        bx = min(max(ax + s * dx, x0), x1)
        by = min(max(ay + s * dy, y0), y1)
        ex, ey = bx, by
        if any_blocked(ax, ay, bx, by, edges, starts, bboxes, touches):
            # stop WALL_BACKOFF short of where the move first enters a building, so that no
            # tolerance of the exact test can leave the agent a hair inside it
            ddx, ddy = bx - ax, by - ay
            length = math.sqrt(ddx * ddx + ddy * ddy)
            ex, ey = ax, ay
            f = _entry_fraction(ax, ay, bx, by, edges, starts, bboxes, touches, cand)
            ok = False
            if f >= 0.0:
                f -= WALL_BACKOFF / length
                if f <= 0.0:
                    ok = True  # stuck at the wall
                else:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not any_blocked(ax, ay, cx, cy, edges, starts, bboxes, touches):
                        ex, ey = cx, cy
                        ok = True
            if not ok:  # degenerate geometry: bisection on the exact test
                lo = free_fraction_bisect(
                    ax, ay, ddx, ddy, edges, starts, bboxes, touches, _BISECT_ITERS
                )
                f = lo - WALL_BACKOFF / length
                if f > 0.0:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not any_blocked(ax, ay, cx, cy, edges, starts, bboxes, touches):
                        ex, ey = cx, cy
        if (
            has_goal
            and math.hypot(ex - gx, ey - gy) <= GOAL_RADIUS
            and not any_blocked(ex, ey, gx, gy, edges, starts, bboxes, touches)
        ):
            ex, ey = gx, gy  # land exactly on the goal
        out[i, 0] = ex
        out[i, 1] = ey


@numba.njit(cache=True)
def oracle_gaze_step(
    cx0: float,
    cy0: float,
    cx1: float,
    cy1: float,
    rx: float,
    ry: float,
    previous: float,
    oracle_range: float,
) -> float:
    """The paper's ground-truth gaze rule (``chaser_gaze="oracle"``) for one step: the chaser
    moved from (cx0, cy0) to (cx1, cy1), the runner is now at (rx, ry).  Toward the runner when
    it is within ``oracle_range`` and not at the chaser's point, else along the chaser's motion,
    else (it did not move) ``previous``.  Compiled; callable from Python and numba."""
    dx, dy = rx - cx1, ry - cy1
    dist = math.sqrt(dx * dx + dy * dy)
    if 0.0 < dist <= oracle_range:
        return math.atan2(dy, dx)
    if cx1 != cx0 or cy1 != cy0:
        return math.atan2(cy1 - cy0, cx1 - cx0)
    return previous


@numba.njit(cache=True)
def _gaze_kernel(
    out: np.ndarray,
    old_pos: np.ndarray,
    new_pos: np.ndarray,
    old_gaze: np.ndarray,
    act: np.ndarray,
    p: np.ndarray,
) -> None:
    """Write into ``out`` (2,) the new gaze angles: the chaser's gaze and the runner's heading.

    * chaser, ``chaser_gaze="action"``: ``pi * act[0, 2]``;
    * chaser, ``"oracle"`` (the paper's ground-truth rule, :func:`oracle_gaze_step`): toward
      the runner's true new position when it is within ``oracle_range`` (and not at the same
      point), else along the chaser's own motion this step, else (it did not move) the previous
      gaze;
    * runner: its heading, the direction of its motion this step, or the previous one if it did
      not move.  (The runner's gaze action entry is ignored.)
    """
    cx0, cy0, cx1, cy1 = old_pos[0, 0], old_pos[0, 1], new_pos[0, 0], new_pos[0, 1]
    if p[_P_ORACLE] == 0.0:
        out[0] = math.pi * act[0, 2]
    else:
        out[0] = oracle_gaze_step(
            cx0, cy0, cx1, cy1, new_pos[1, 0], new_pos[1, 1], old_gaze[0], p[_P_ORACLE_RANGE]
        )
    rx0, ry0, rx1, ry1 = old_pos[1, 0], old_pos[1, 1], new_pos[1, 0], new_pos[1, 1]
    if rx1 != rx0 or ry1 != ry0:
        out[1] = math.atan2(ry1 - ry0, rx1 - rx0)
    else:
        out[1] = old_gaze[1]


@numba.njit(cache=True)
def _sees_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    p: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> bool:
    """geometry.visible for the chaser (row 0) looking at the runner (row 1)."""
    return visible_pair(
        pos[0, 0], pos[0, 1], gaze[0], pos[1, 0], pos[1, 1], p[_P_COS_HALF_FOV], p[_P_RANGE2],
        edges, starts, bboxes, touches,
    )  # fmt: skip


@numba.njit(cache=True)
def _observe_kernel(
    out: np.ndarray,
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    t: int,
    chaser_sees: bool,
    runner_sees: bool,
) -> None:
    """Write both observations into the float32 rows of ``out`` (2, 14) (see
    :func:`observations`)."""
    out[:, :] = 0.0
    cc, sc = math.cos(gaze[0]), math.sin(gaze[0])
    cr, sr = math.cos(gaze[1]), math.sin(gaze[1])
    out[0, OBS_X], out[0, OBS_Y], out[0, OBS_GAZE_COS], out[0, OBS_GAZE_SIN] = (
        pos[0, 0],
        pos[0, 1],
        cc,
        sc,
    )
    out[1, OBS_X], out[1, OBS_Y], out[1, OBS_GAZE_COS], out[1, OBS_GAZE_SIN] = (
        pos[1, 0],
        pos[1, 1],
        cr,
        sr,
    )
    out[0, OBS_T] = t
    out[1, OBS_T] = t
    out[1, OBS_ROLE] = 1.0
    out[1, OBS_GOAL_X], out[1, OBS_GOAL_Y], out[1, OBS_HAS_GOAL] = goal[0], goal[1], 1.0
    if chaser_sees:
        out[0, OBS_OTHER_SEEN] = 1.0
        out[0, OBS_OTHER_X], out[0, OBS_OTHER_Y] = pos[1, 0], pos[1, 1]
        out[0, OBS_OTHER_GAZE_COS], out[0, OBS_OTHER_GAZE_SIN] = cr, sr
    if runner_sees:
        out[1, OBS_OTHER_SEEN] = 1.0
        out[1, OBS_OTHER_X], out[1, OBS_OTHER_Y] = pos[0, 0], pos[0, 1]
        out[1, OBS_OTHER_GAZE_COS], out[1, OBS_OTHER_GAZE_SIN] = cc, sc


@numba.njit(cache=True)
def _detect_kernel(chaser_sees: bool, detection: bool) -> bool:
    """Detection is the chaser seeing the runner at the end of a step (never, with
    ``detection=False``: then sightings neither end the episode nor reach the chaser's
    observation, for counterfactual rollouts that must run T steps)."""
    return chaser_sees and detection


@numba.njit(cache=True)
def _rewards_kernel(detected: bool, reached_goal: bool, goal_reward: float) -> tuple[float, float]:
    """``(chaser, runner)``: ``(+1, -1)`` on detection, else ``(0, 0)``; the runner gets
    ``goal_reward`` extra on the step it first reaches its goal."""
    rc, rr = (1.0, -1.0) if detected else (0.0, 0.0)
    if reached_goal:
        rr += goal_reward
    return rc, rr


@numba.njit(cache=True)
def _done_kernel(t: int, detected: bool, max_cycles: int) -> tuple[bool, bool]:
    return detected, (not detected) and t >= max_cycles


@numba.njit(cache=True)
def _heading(fx: float, fy: float, tx: float, ty: float) -> float:
    """Angle from (fx, fy) toward (tx, ty); 0 (+x) when the points coincide."""
    dx, dy = tx - fx, ty - fy
    return math.atan2(dy, dx) if (dx != 0.0 or dy != 0.0) else 0.0


@numba.njit(cache=True)
def _rand_landmark(u: float, n: int, exclude: int) -> int:
    """Map a uniform ``u`` in [0, 1) to a landmark index in ``range(n)`` other than
    ``exclude`` (uniformly; ``exclude = -1``: any)."""
    if exclude < 0:
        return min(int(u * n), n - 1)
    k = min(int(u * (n - 1)), n - 2)
    return k + 1 if k >= exclude else k


@numba.njit(cache=True)
def _sample_landmarks(u: np.ndarray, fixed: np.ndarray, n: int) -> tuple[int, int, int]:
    """(chaser start, runner start, runner goal) from three uniforms and the fixed indices
    (-1: draw); see :func:`sample_initial_state`."""
    ic, ir, ig = fixed[0], fixed[1], fixed[2]
    if ic < 0:
        ic = _rand_landmark(u[0], n, ir)
    if ir < 0:
        ir = _rand_landmark(u[1], n, ic)
    if ig < 0:
        ig = _rand_landmark(u[2], n, ir)
    return ic, ir, ig


@numba.njit(cache=True)
def _initial_state_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    ic: int,
    ir: int,
    ig: int,
    xy: np.ndarray,
    p: np.ndarray,
) -> bool:
    """Write the t = 0 positions, gaze and goal for landmarks (ic, ir, ig); returns at_goal.
    The chaser gazes toward the centre of the map's bounds, the runner faces its goal (0 when
    a point coincides with its target)."""
    pos[0, 0], pos[0, 1] = xy[ic, 0], xy[ic, 1]
    pos[1, 0], pos[1, 1] = xy[ir, 0], xy[ir, 1]
    goal[0], goal[1] = xy[ig, 0], xy[ig, 1]
    gaze[0] = _heading(pos[0, 0], pos[0, 1], p[_P_CX], p[_P_CY])
    gaze[1] = _heading(pos[1, 0], pos[1, 1], goal[0], goal[1])
    at_goal = math.hypot(pos[1, 0] - goal[0], pos[1, 1] - goal[1]) <= GOAL_RADIUS
    if at_goal:
        pos[1, 0], pos[1, 1] = goal[0], goal[1]
    return at_goal


@numba.njit(cache=True)
def _step_world(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    act: np.ndarray,
    t: int,
    at_goal: bool,
    p: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    out_pos: np.ndarray,
    out_gaze: np.ndarray,
    out_obs: np.ndarray,
    touches: np.ndarray,
    cand: np.ndarray,
) -> tuple[bool, bool, float, float, bool, bool, bool]:
    """One step of one world: move -> gaze -> observe -> detect -> reward -> done.  Writes
    the new positions, gaze and observations; returns (chaser_sees, detected, chaser reward,
    runner reward, terminated, truncated, at_goal)."""
    _move_kernel(out_pos, pos, act, p, goal, edges, starts, bboxes, touches, cand)
    _gaze_kernel(out_gaze, pos, out_pos, gaze, act, p)
    sees = _sees_kernel(out_pos, out_gaze, p, edges, starts, bboxes, touches)
    detected = _detect_kernel(sees, p[_P_DETECTION] != 0.0)
    t_next = t + 1
    # with detection=False a sighting neither ends the episode nor reaches the chaser's
    # observation (counterfactual rollouts); infos still report it
    _observe_kernel(out_obs, out_pos, out_gaze, goal, t_next, detected, p[_P_RUNNER_SEES] != 0.0)
    now_at_goal = out_pos[1, 0] == goal[0] and out_pos[1, 1] == goal[1]
    rc, rr = _rewards_kernel(detected, now_at_goal and not at_goal, p[_P_GOAL_REWARD])
    term, trunc = _done_kernel(t_next, detected, int(p[_P_MAX_CYCLES]))
    return sees, detected, rc, rr, term, trunc, now_at_goal


@numba.njit(cache=True)
def step_batch(
    mode: np.ndarray,
    u: np.ndarray,
    fixed: np.ndarray,
    act: np.ndarray,
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    goal_index: np.ndarray,
    t: np.ndarray,
    detected: np.ndarray,
    at_goal: np.ndarray,
    p: np.ndarray,
    xy: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    out_obs: np.ndarray,
    out_rew: np.ndarray,
    out_term: np.ndarray,
    out_trunc: np.ndarray,
    out_sees: np.ndarray,
) -> None:
    """Step (or reset) ``N`` worlds in one compiled call, updating the state arrays in place.

    State: ``pos (N, 2, 2)``, ``gaze (N, 2)``, ``goal (N, 2)``, ``goal_index (N,)``, ``t (N,)``,
    ``detected (N,)``, ``at_goal (N,)``.  ``mode[k]`` (int8) says what world ``k`` does:
    :data:`BATCH_STEP` takes one step (the template of the module docstring) with the
    validated float64 actions ``act[k] (2, 3)``; :data:`BATCH_RESET` resets it from the three
    uniforms ``u[k]`` and the fixed landmark indices ``fixed[k]`` (-1: drawn; see
    :func:`sample_initial_state`); any other value leaves it and its outputs untouched.
    Outputs: observations ``(N, 2, 14)`` float32, rewards ``(N, 2)``, terminated, truncated and
    chaser-sees-runner ``(N,)`` (zero for a reset world).  The single env's step is this kernel
    with ``N = 1``.
    """
    n = pos.shape[0]
    m = edges.shape[0] + 2
    touches = np.empty(m)
    cand = np.empty(m)
    new_pos = np.empty((2, 2))
    new_gaze = np.empty(2)
    n_landmarks = xy.shape[0]
    runner_sees = p[_P_RUNNER_SEES] != 0.0
    for k in range(n):
        if mode[k] == BATCH_RESET:
            ic, ir, ig = _sample_landmarks(u[k], fixed[k], n_landmarks)
            at_goal[k] = _initial_state_kernel(pos[k], gaze[k], goal[k], ic, ir, ig, xy, p)
            goal_index[k] = ig
            t[k] = 0
            detected[k] = False
            # t[k] / detected[k] (0 / False), not literals: one compiled specialization
            _observe_kernel(out_obs[k], pos[k], gaze[k], goal[k], t[k], detected[k], runner_sees)
            out_rew[k, 0] = 0.0
            out_rew[k, 1] = 0.0
            out_term[k] = False
            out_trunc[k] = False
            out_sees[k] = False
            continue
        if mode[k] != BATCH_STEP:
            continue
        sees, det, rc, rr, term, trunc, ag = _step_world(
            pos[k], gaze[k], goal[k], act[k], t[k], at_goal[k], p, edges, starts, bboxes,
            new_pos, new_gaze, out_obs[k], touches, cand,
        )  # fmt: skip
        pos[k, :, :] = new_pos
        gaze[k, :] = new_gaze
        t[k] += 1
        detected[k] = det
        at_goal[k] = ag
        out_rew[k, 0] = rc
        out_rew[k, 1] = rr
        out_term[k] = term
        out_trunc[k] = trunc
        out_sees[k] = sees


@numba.njit(cache=True)
def _transition_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    act: np.ndarray,
    t: int,
    at_goal: bool,
    p: np.ndarray,
    xy: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, bool, float, float, bool, bool, bool]:
    """:func:`step_batch` with ``N = 1`` for one immutable state: copies the state into batch
    arrays, steps, returns (positions, gaze, observations, chaser_sees, detected, rewards,
    terminated, truncated, at_goal)."""
    bpos = pos.copy().reshape(1, 2, 2)
    bgaze = gaze.copy().reshape(1, 2)
    bgoal = goal.copy().reshape(1, 2)
    bgi = np.zeros(1, dtype=np.int64)
    bt = np.full(1, t, dtype=np.int64)
    bdet = np.zeros(1, dtype=np.bool_)
    bag = np.full(1, at_goal, dtype=np.bool_)
    obs = np.empty((1, 2, OBS_DIM), dtype=np.float32)
    rew = np.empty((1, 2))
    term = np.empty(1, dtype=np.bool_)
    trunc = np.empty(1, dtype=np.bool_)
    sees = np.empty(1, dtype=np.bool_)
    step_batch(
        np.zeros(1, dtype=np.int8), np.zeros((1, 3)), np.full((1, 3), -1, dtype=np.int64),
        act.reshape(1, 2, ACT_DIM), bpos, bgaze, bgoal, bgi, bt, bdet, bag, p, xy, edges,
        starts, bboxes, obs, rew, term, trunc, sees,
    )  # fmt: skip
    return (
        bpos[0],
        bgaze[0],
        obs[0],
        sees[0],
        bdet[0],
        rew[0, 0],
        rew[0, 1],
        term[0],
        trunc[0],
        bag[0],
    )


def _scratch(config: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    m = config.resolved_city.edges.shape[0] + 2
    return np.empty(m), np.empty(m)


# -- step: Python stage functions ------------------------------------------------------------
def move_agents(config: EnvConfig, state: WorldState, actions: np.ndarray) -> np.ndarray:
    """New ``(2, 2)`` positions after the moves ``actions[:, :2]`` (both agents, one kernel).

    Rule: an agent at ``p`` with velocity ``v`` (rescaled to norm 1 when longer) moves to
    ``p + speed * v``; if that straight segment leaves the bounds it is cut at the border; if it
    passes strictly inside a building, the agent moves the largest free fraction of it, less
    :data:`WALL_BACKOFF`.  No sliding along walls.  The runner does not move once within
    :data:`GOAL_RADIUS` of its goal, and a move ending within it lands exactly on the goal.
    """
    city = config.resolved_city
    out = np.empty((2, 2))
    _move_kernel(
        out,
        np.asarray(state.positions, dtype=np.float64),
        np.ascontiguousarray(actions, dtype=np.float64),
        config.kernel_params,
        np.asarray(state.goal, dtype=np.float64),
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
        *_scratch(config),
    )
    return out


def observe(config: EnvConfig, positions: np.ndarray, gaze: np.ndarray) -> tuple[bool, bool]:
    """``(chaser_sees_runner, runner_sees_chaser)`` at the given positions and gazes.

    The chaser sees the runner exactly when :func:`pursuit_env.geometry.visible` says so (the
    same compiled rule, :func:`pursuit_env.geometry.visible_pair`); the runner sees the
    chaser iff ``runner_observes_chaser``.
    """
    city = config.resolved_city
    seen = _sees_kernel(
        np.asarray(positions, dtype=np.float64),
        np.asarray(gaze, dtype=np.float64),
        config.kernel_params,
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
        _scratch(config)[0],
    )
    return bool(seen), config.runner_observes_chaser


def episode_done(config: EnvConfig, t: int, detected: bool) -> tuple[bool, bool]:
    """``(terminated, truncated)``: terminated on detection; otherwise truncated at
    ``t == max_cycles`` (never both)."""
    term, trunc = _done_kernel(int(t), bool(detected), config.max_cycles)
    return bool(term), bool(trunc)


def transition_with_observations(
    config: EnvConfig, state: WorldState, actions: np.ndarray
) -> tuple[StepOutcome, np.ndarray, np.ndarray]:
    """One step of the world from validated ``(2, 3)`` float64 actions (see
    :func:`validate_actions`): move -> gaze -> observe -> detect -> reward -> terminate/truncate,
    and the two new observations (chaser, runner), in one compiled call (the batch kernel
    :func:`step_batch` with one world, which the vector env runs with N).  This is the env's
    step.  Pure: ``state`` is not modified."""
    city = config.resolved_city
    positions, gaze, obs, sees, detected, rc, rr, term, trunc, at_goal = _transition_kernel(
        state.positions,
        state.gaze,
        state.goal,
        np.ascontiguousarray(actions, dtype=np.float64),
        state.t,
        state.at_goal,
        config.kernel_params,
        city.landmark_xy,
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
    )
    _freeze(positions, gaze)
    new = WorldState(
        positions, gaze, state.goal, state.goal_name, state.t + 1, bool(detected), bool(at_goal)
    )
    outcome = StepOutcome(
        new,
        bool(sees),
        config.runner_observes_chaser,
        (float(rc), float(rr)),
        bool(term),
        bool(trunc),
    )
    return outcome, obs[0], obs[1]


# -- observations and state vector -----------------------------------------------------------
def observations(
    state: WorldState, chaser_sees_runner: bool, runner_sees_chaser: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The two float32 ``(14,)`` observations ``(chaser, runner)`` of ``state``.

    The other agent's entries (10-13) are zeros unless it is observed (entry 9 = 1).
    """
    obs = np.empty((2, OBS_DIM), dtype=np.float32)
    # writable copies of the (read-only) state arrays: the kernel's one specialization, the
    # one step_batch uses (numba compiles read-only arrays separately)
    _observe_kernel(
        obs,
        np.array(state.positions, dtype=np.float64),
        np.array(state.gaze, dtype=np.float64),
        np.array(state.goal, dtype=np.float64),
        state.t,
        bool(chaser_sees_runner),
        bool(runner_sees_chaser),
    )
    return obs[0], obs[1]


def state_vector(state: WorldState) -> np.ndarray:
    """The float32 ``(10,)`` state: chaser x, y, gaze cos, sin; runner x, y; runner goal x, y;
    t; detected flag."""
    (cx, cy), (rx, ry) = state.positions.tolist()
    gc = float(state.gaze[0])
    gx, gy = state.goal.tolist()
    return np.array(
        [cx, cy, math.cos(gc), math.sin(gc), rx, ry, gx, gy, float(state.t), float(state.detected)],
        dtype=np.float32,
    )
