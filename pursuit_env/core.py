"""The simulation core of the pursuit env: configuration, world state and the step, as plain
functions over small immutable values.  The PettingZoo class in :mod:`pursuit_env.pursuit_v0`
only translates dicts, spaces and rendering; a planner can use this module without the env.

One step (:func:`transition`) is the fixed template

    validate actions -> move agents -> gaze -> observe -> detect -> reward
    -> terminate/truncate  (-> infos, built by the adapter)

with one named function per stage.  Nothing here draws random numbers except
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

import numba
import numpy as np
from gymnasium import spaces

from pursuit_env.city import City, load_city
from pursuit_env.geometry import any_blocked, visible_kernel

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
    "StepOrderError",
    "Agent",
    "EnvConfig",
    "WorldState",
    "StepOutcome",
    "action_space",
    "observation_space",
    "state_space",
    "sample_initial_state",
    "initial_state",
    "validate_actions",
    "validate_action",
    "move_agents",
    "update_gaze",
    "observe",
    "detect",
    "compute_rewards",
    "episode_done",
    "transition",
    "transition_with_observations",
    "observations",
    "state_vector",
]

# -- names and constants ---------------------------------------------------------------------
CHASER = "chaser_0"
RUNNER = "runner_0"
AGENTS: tuple[str, str] = (CHASER, RUNNER)
ROLES: tuple[str, str] = ("chaser", "runner")  # row i of every per-agent array is AGENTS[i]

DEFAULT_SPEED = 0.0583  # distance per step, as in the paper's code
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

_CHASER_GAZE_MODES = ("action", "oracle")
_RENDER_MODES = (None, "rgb_array", "human")


# -- errors ----------------------------------------------------------------------------------
class PursuitEnvError(Exception):
    """Base class of every error the pursuit env raises on bad input or misuse."""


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

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.bounds_array.setflags(write=False)  # numpy does not pickle the flag (see City)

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
    """What :func:`transition` returns: the next state and everything the adapter reports."""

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
def _rand_landmark(u: float, n: int, exclude: int | None) -> int:
    """Map a uniform ``u`` in [0, 1) to a landmark index in ``range(n)`` other than
    ``exclude`` (uniformly)."""
    if exclude is None:
        return min(int(u * n), n - 1)
    k = min(int(u * (n - 1)), n - 2)
    return k + 1 if k >= exclude else k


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


def _heading(fx: float, fy: float, tx: float, ty: float) -> float:
    """Angle from (fx, fy) toward (tx, ty); 0 (+x) when the points coincide."""
    dx, dy = tx - fx, ty - fy
    return math.atan2(dy, dx) if (dx != 0.0 or dy != 0.0) else 0.0


def initial_state(
    config: EnvConfig, chaser_start: str, runner_start: str, runner_goal: str
) -> WorldState:
    """The state at ``t = 0`` for the given landmark names (no randomness).

    The chaser gazes toward the centre of the map's bounds, the runner faces its goal (0 when
    a point coincides with its target).  Unknown names raise :class:`InvalidOptionError`.
    """
    city = config.resolved_city
    opts = {"chaser_start": chaser_start, "runner_start": runner_start, "runner_goal": runner_goal}
    idx = {k: _landmark_option(city, opts, k) for k in opts}
    return _initial_state(config, idx["chaser_start"], idx["runner_start"], idx["runner_goal"])


def _initial_state(config: EnvConfig, ic: Any, ir: Any, ig: Any) -> WorldState:
    city = config.resolved_city
    xy = city.landmark_xy
    positions = np.array([xy[ic], xy[ir]], dtype=np.float64)
    goal = np.array(xy[ig], dtype=np.float64)
    cx, cy = config.centre
    gaze = np.array(
        [
            _heading(positions[0, 0], positions[0, 1], cx, cy),
            _heading(positions[1, 0], positions[1, 1], goal[0], goal[1]),
        ]
    )
    at_goal = math.hypot(positions[1, 0] - goal[0], positions[1, 1] - goal[1]) <= GOAL_RADIUS
    if at_goal:
        positions[1] = goal
    _freeze(positions, gaze, goal)
    return WorldState(positions, gaze, goal, city.landmark_names[ig], 0, False, at_goal)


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
    call draws exactly three uniforms from ``rng``, whatever is fixed.
    """
    city = config.resolved_city
    opts: Mapping[str, Any] = options if options is not None else {}
    if not isinstance(opts, Mapping):
        raise InvalidOptionError(f"reset options must be a dict or None, got {options!r}")
    ic = _landmark_option(city, opts, "chaser_start")
    ir = _landmark_option(city, opts, "runner_start")
    ig = _landmark_option(city, opts, "runner_goal")
    n = len(city.landmark_names)
    u = rng.random(3).tolist()  # always three draws, whatever is fixed
    if ic is None:
        ic = _rand_landmark(u[0], n, ir)
    if ir is None:
        ir = _rand_landmark(u[1], n, ic)
    if ig is None:
        ig = _rand_landmark(u[2], n, ir)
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


def _check_values(agent: str, values: list[float]) -> None:
    if all(-1.0 <= v <= 1.0 for v in values):  # False for NaN as well
        return
    if not all(math.isfinite(v) for v in values):
        raise InvalidActionError(f"action of {agent!r} contains NaN or inf: {values}")
    raise InvalidActionError(f"action of {agent!r} is outside the action space [-1, 1]^3: {values}")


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
# Each stage is one compiled function; the Python functions below (move_agents, update_gaze,
# observe, observations) call them one at a time, and _transition_kernel calls them in the
# step template's order in a single compiled call (one dispatch per step).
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
    """For a blocked segment a-b: the fraction where it first enters a building, or -1.0 if
    the candidates are inconsistent (the caller then bisects).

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
    ts = np.sort(cand[:n])
    prev = 0.0
    for i in range(n + 1):
        nxt = ts[i] if i < n else 1.0
        if nxt - prev <= 1e-12:
            continue
        if any_blocked(ax, ay, ax + nxt * dx, ay + nxt * dy, edges, starts, bboxes, touches):
            return prev
        prev = nxt
    return -1.0


@numba.njit(cache=True)
def _move(
    pos: np.ndarray,
    act: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    goal: np.ndarray,
    goal_row: int,
    goal_radius: float,
    backoff: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    iters: int,
) -> np.ndarray:
    """Move every row of ``pos`` by ``speed * act[:, :2]`` (norm clipped to 1), cut at the
    bounds and before the first building; row ``goal_row`` stops on ``goal`` (see
    :func:`move_agents`)."""
    n = pos.shape[0]
    out = pos.copy()
    touches = np.empty(edges.shape[0] + 2)
    cand = np.empty(edges.shape[0] + 2)
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    gx, gy = goal[0], goal[1]
    for i in range(n):
        ax, ay = pos[i, 0], pos[i, 1]
        has_goal = i == goal_row
        if has_goal and math.hypot(ax - gx, ay - gy) <= goal_radius:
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
                f -= backoff / length
                if f <= 0.0:
                    ok = True  # stuck at the wall
                else:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not any_blocked(ax, ay, cx, cy, edges, starts, bboxes, touches):
                        ex, ey = cx, cy
                        ok = True
            if not ok:  # degenerate geometry: bisection on the exact test
                lo, hi = 0.0, 1.0
                for _ in range(iters):
                    mid = 0.5 * (lo + hi)
                    if any_blocked(
                        ax, ay, ax + mid * ddx, ay + mid * ddy, edges, starts, bboxes, touches
                    ):
                        hi = mid
                    else:
                        lo = mid
                f = lo - backoff / length
                if f > 0.0:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not any_blocked(ax, ay, cx, cy, edges, starts, bboxes, touches):
                        ex, ey = cx, cy
        if (
            has_goal
            and math.hypot(ex - gx, ey - gy) <= goal_radius
            and not any_blocked(ex, ey, gx, gy, edges, starts, bboxes, touches)
        ):
            ex, ey = gx, gy  # land exactly on the goal
        out[i, 0] = ex
        out[i, 1] = ey
    return out


@numba.njit(cache=True)
def _gaze(
    old_pos: np.ndarray,
    new_pos: np.ndarray,
    old_gaze: np.ndarray,
    act: np.ndarray,
    oracle: bool,
    oracle_range: float,
) -> np.ndarray:
    """New gaze angles (chaser gaze, runner heading); see :func:`update_gaze`."""
    out = old_gaze.copy()
    cx0, cy0, cx1, cy1 = old_pos[0, 0], old_pos[0, 1], new_pos[0, 0], new_pos[0, 1]
    if not oracle:
        out[0] = math.pi * act[0, 2]
    else:
        dx, dy = new_pos[1, 0] - cx1, new_pos[1, 1] - cy1
        dist = math.sqrt(dx * dx + dy * dy)
        if 0.0 < dist <= oracle_range:
            out[0] = math.atan2(dy, dx)
        elif cx1 != cx0 or cy1 != cy0:
            out[0] = math.atan2(cy1 - cy0, cx1 - cx0)
    rx0, ry0, rx1, ry1 = old_pos[1, 0], old_pos[1, 1], new_pos[1, 0], new_pos[1, 1]
    if rx1 != rx0 or ry1 != ry0:
        out[1] = math.atan2(ry1 - ry0, rx1 - rx0)
    return out


@numba.njit(cache=True)
def _chaser_sees(
    pos: np.ndarray,
    gaze: np.ndarray,
    cos_half_fov: float,
    range2: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
) -> bool:
    """geometry.visible for the chaser (row 0) looking at the runner (row 1)."""
    return visible_kernel(
        pos[0:1], gaze[0:1], pos[1:2], cos_half_fov, range2, edges, starts, bboxes
    )[0]


@numba.njit(cache=True)
def _observations(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    t: int,
    chaser_sees: bool,
    runner_sees: bool,
) -> np.ndarray:
    """Both observations as rows of a float32 ``(2, 14)`` array (see :func:`observations`)."""
    out = np.zeros((2, OBS_DIM), dtype=np.float32)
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
    return out


@numba.njit(cache=True)
def _transition_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    act: np.ndarray,
    goal: np.ndarray,
    t_next: int,
    speed: float,
    bounds: np.ndarray,
    oracle: bool,
    oracle_range: float,
    cos_half_fov: float,
    range2: float,
    runner_sees: bool,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, bool, np.ndarray]:
    """move -> gaze -> observe in one compiled call: (positions, gaze, chaser_sees, obs)."""
    new_pos = _move(
        pos, act, speed, bounds, goal, 1, GOAL_RADIUS, WALL_BACKOFF, edges, starts, bboxes,
        _BISECT_ITERS,
    )  # fmt: skip
    new_gaze = _gaze(pos, new_pos, gaze, act, oracle, oracle_range)
    sees = _chaser_sees(new_pos, new_gaze, cos_half_fov, range2, edges, starts, bboxes)
    obs = _observations(new_pos, new_gaze, goal, t_next, sees, runner_sees)
    return new_pos, new_gaze, sees, obs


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
    return _move(
        state.positions,
        np.asarray(actions, dtype=np.float64),
        config.speed,
        config.bounds_array,
        state.goal,
        1,
        GOAL_RADIUS,
        WALL_BACKOFF,
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
        _BISECT_ITERS,
    )


def update_gaze(
    config: EnvConfig, state: WorldState, new_positions: np.ndarray, actions: np.ndarray
) -> np.ndarray:
    """New ``(2,)`` gaze angles: the chaser's gaze and the runner's heading.

    * chaser, ``chaser_gaze="action"``: ``pi * actions[0, 2]``;
    * chaser, ``"oracle"`` (the paper's ground-truth rule): toward the runner's true new
      position when it is within ``oracle_range`` (and not at the same point), else along the
      chaser's own motion this step, else (it did not move) the previous gaze;
    * runner: its heading, the direction of its motion this step, or the previous one if it did
      not move.  (The runner's gaze action entry is ignored.)
    """
    return _gaze(
        state.positions,
        np.asarray(new_positions, dtype=np.float64),
        state.gaze,
        np.asarray(actions, dtype=np.float64),
        config.chaser_gaze == "oracle",
        config.oracle_range,
    )


def observe(config: EnvConfig, positions: np.ndarray, gaze: np.ndarray) -> tuple[bool, bool]:
    """``(chaser_sees_runner, runner_sees_chaser)`` at the given positions and gazes.

    The chaser sees the runner exactly when :func:`pursuit_env.geometry.visible` says so (same
    compiled kernel, without the public function's broadcasting overhead); the runner sees the
    chaser iff ``runner_observes_chaser``.
    """
    city = config.resolved_city
    seen = _chaser_sees(
        np.asarray(positions, dtype=np.float64),
        np.asarray(gaze, dtype=np.float64),
        config.cos_half_fov,
        config.view_range2,
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
    )
    return bool(seen), config.runner_observes_chaser


def detect(config: EnvConfig, chaser_sees_runner: bool) -> bool:
    """Detection is the chaser seeing the runner at the end of a step (never, with
    ``detection=False``: then sightings neither end the episode nor reach the chaser's
    observation, for counterfactual rollouts that must run T steps)."""
    return chaser_sees_runner and config.detection


def compute_rewards(config: EnvConfig, detected: bool, reached_goal: bool) -> tuple[float, float]:
    """``(chaser, runner)``: ``(+1, -1)`` on detection, else ``(0, 0)``; the runner gets
    ``goal_reward`` extra on the step it first reaches its goal."""
    rc, rr = (1.0, -1.0) if detected else (0.0, 0.0)
    if reached_goal:
        rr += config.goal_reward
    return rc, rr


def episode_done(config: EnvConfig, t: int, detected: bool) -> tuple[bool, bool]:
    """``(terminated, truncated)``: terminated on detection; otherwise truncated at
    ``t == max_cycles`` (never both)."""
    return detected, (not detected) and t >= config.max_cycles


def transition(config: EnvConfig, state: WorldState, actions: np.ndarray) -> StepOutcome:
    """One step of the world from validated ``(2, 3)`` float64 actions (see
    :func:`validate_actions`): move -> gaze -> observe (one compiled call running the same
    compiled stages as :func:`move_agents`, :func:`update_gaze`, :func:`observe`) -> detect ->
    reward -> terminate/truncate.  Pure: ``state`` is not modified.
    """
    return transition_with_observations(config, state, actions)[0]


def transition_with_observations(
    config: EnvConfig, state: WorldState, actions: np.ndarray
) -> tuple[StepOutcome, np.ndarray, np.ndarray]:
    """:func:`transition` plus the two new observations (chaser, runner), computed in the
    same compiled call (this is what the env's step uses)."""
    city = config.resolved_city
    t = state.t + 1
    positions, gaze, sees, obs = _transition_kernel(
        state.positions,
        state.gaze,
        np.ascontiguousarray(actions, dtype=np.float64),
        state.goal,
        t,
        config.speed,
        config.bounds_array,
        config.chaser_gaze == "oracle",
        config.oracle_range,
        config.cos_half_fov,
        config.view_range2,
        config.runner_observes_chaser,
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
    )
    _freeze(positions, gaze)
    if sees and not config.detection:
        # counterfactual rollouts: the episode goes on as if the runner had not been seen, so
        # the chaser must not observe it either (infos still report the sighting)
        obs[0, OBS_OTHER_SEEN:] = 0.0
    detected = detect(config, bool(sees))
    goal = state.goal
    at_goal = bool(positions[1, 0] == goal[0] and positions[1, 1] == goal[1])
    rewards = compute_rewards(config, detected, at_goal and not state.at_goal)
    terminated, truncated = episode_done(config, t, detected)
    new = WorldState(positions, gaze, goal, state.goal_name, t, detected, at_goal)
    outcome = StepOutcome(
        new, bool(sees), config.runner_observes_chaser, rewards, terminated, truncated
    )
    return outcome, obs[0], obs[1]


# -- observations and state vector -----------------------------------------------------------
def observations(
    state: WorldState, chaser_sees_runner: bool, runner_sees_chaser: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The two float32 ``(14,)`` observations ``(chaser, runner)`` of ``state``.

    The other agent's entries (10-13) are zeros unless it is observed (entry 9 = 1).
    """
    obs = _observations(
        state.positions, state.gaze, state.goal, state.t, chaser_sees_runner, runner_sees_chaser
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
