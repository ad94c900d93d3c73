"""Reset: the initial state of an episode, drawn from three uniforms.

:func:`sample_initial_state` is the single env's reset (it takes a
:class:`numpy.random.Generator`, the only source of randomness of the env); the compiled batch
step resets worlds with the same kernels, :func:`sample_landmarks` and
:func:`initial_state_kernel`, from uniforms drawn the same way.  :func:`landmark_options`
reads the landmark names a ``reset(options=...)`` may fix.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np

from pursuit_env.city import City
from pursuit_env.config import GOAL_RADIUS, P_CX, P_CY, EnvConfig
from pursuit_env.errors import InvalidOptionError
from pursuit_env.kernel_cache import LEAF
from pursuit_env.state import WorldState, freeze

__all__ = ["landmark_options", "sample_initial_state", "sample_landmarks", "initial_state_kernel"]


# -- reset options ---------------------------------------------------------------------------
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


# -- the compiled reset ----------------------------------------------------------------------
@numba.njit(**LEAF)
def _heading(fx: float, fy: float, tx: float, ty: float) -> float:
    """Angle from (fx, fy) toward (tx, ty); 0 (+x) when the points coincide."""
    dx, dy = tx - fx, ty - fy
    return math.atan2(dy, dx) if (dx != 0.0 or dy != 0.0) else 0.0


@numba.njit(**LEAF)
def _rand_landmark(u: float, n: int, exclude: int) -> int:
    """Map a uniform ``u`` in [0, 1) to a landmark index in ``range(n)`` other than
    ``exclude`` (uniformly; ``exclude = -1``: any)."""
    if exclude < 0:
        return min(int(u * n), n - 1)
    k = min(int(u * (n - 1)), n - 2)
    return k + 1 if k >= exclude else k


@numba.njit(**LEAF)
def sample_landmarks(u: np.ndarray, fixed: np.ndarray, n: int) -> tuple[int, int, int]:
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


@numba.njit(**LEAF)
def initial_state_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    ic: int,
    ir: int,
    ig: int,
    xy: np.ndarray,
    p: np.ndarray,
) -> bool:
    """Write the t = 0 positions, gaze and goal for landmarks (ic, ir, ig) of ``xy``; returns
    at_goal.  The chaser gazes toward the centre of the map's bounds (from ``p``, the
    :attr:`~pursuit_env.config.EnvConfig.kernel_params`), the runner faces its goal (0 when a
    point coincides with its target)."""
    pos[0, 0], pos[0, 1] = xy[ic, 0], xy[ic, 1]
    pos[1, 0], pos[1, 1] = xy[ir, 0], xy[ir, 1]
    goal[0], goal[1] = xy[ig, 0], xy[ig, 1]
    gaze[0] = _heading(pos[0, 0], pos[0, 1], p[P_CX], p[P_CY])
    gaze[1] = _heading(pos[1, 0], pos[1, 1], goal[0], goal[1])
    at_goal = math.hypot(pos[1, 0] - goal[0], pos[1, 1] - goal[1]) <= GOAL_RADIUS
    if at_goal:
        pos[1, 0], pos[1, 1] = goal[0], goal[1]
    return at_goal


# -- the single env's reset ------------------------------------------------------------------
def _initial_state(config: EnvConfig, ic: int, ir: int, ig: int) -> WorldState:
    city = config.resolved_city
    positions = np.empty((2, 2))
    gaze = np.empty(2)
    goal = np.empty(2)
    at_goal = initial_state_kernel(
        positions, gaze, goal, ic, ir, ig, city.landmark_xy, config.kernel_params
    )
    freeze(positions, gaze, goal)
    return WorldState(positions, gaze, goal, city.landmark_names[ig], 0, False, bool(at_goal))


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
    ic, ir, ig = sample_landmarks(u, fixed, len(city.landmark_names))
    return _initial_state(config, ic, ir, ig)
