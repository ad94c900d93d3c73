"""Actions that the env carries out as planned: :func:`robust_velocity`.

An action is float32, so the env's move ``p + speed * v`` ends a few ulps away from the
planned position.  A planned move that grazes a building corner (the walk's chords often do:
they are refined until they touch the obstacle) can then cut the corner, and the env stops the
agent at the wall (:func:`pursuit_env.step.move_agents`).  The agent is off its plan, and a
level >= 1 runner re-plans from what it has seen of the chaser, which a rollout without the
chaser cannot reproduce.  :func:`robust_velocity` picks, among the float32 velocities within a
few ulps of the planned one, one whose move the env does not stop, as close to the plan as
possible; where the planned velocity's own move is free it is returned unchanged.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.city import City
from pursuit_env.geometry import segments_blocked
from pursuit_env.step_kernels import unobstructed_end

__all__ = ["env_move_end", "robust_velocity"]

_ULPS = 4  # float32 steps tried to either side, per component


def env_move_end(pos: np.ndarray, v: np.ndarray, speed: float, bounds: tuple) -> np.ndarray:
    """Where the env's move of an agent at ``pos`` with velocity ``v`` (float32 values, rows
    of ``(n, 2)``) ends before any building stops it, row by row: the env's own arithmetic,
    :func:`pursuit_env.step_kernels.unobstructed_end`."""
    x0, y0, x1, y1 = (float(b) for b in bounds)
    ax, ay, sp = float(pos[0]), float(pos[1]), float(speed)
    out = np.empty((len(v), 2))
    for k, (vx, vy) in enumerate(v):
        out[k, 0], out[k, 1], _ = unobstructed_end(ax, ay, float(vx), float(vy), sp, x0, y0, x1, y1)
    return out


def _nudged(v: np.ndarray, ulps: int) -> np.ndarray:
    """The float32 velocities within ``ulps`` float32 steps of ``v`` per component, nearest
    first (by the sum of the steps), ``v`` itself first."""
    steps = range(-ulps, ulps + 1)
    offsets = sorted(
        ((i, j) for i in steps for j in steps), key=lambda o: (abs(o[0]) + abs(o[1]), o)
    )
    out = np.empty((len(offsets), 2), dtype=np.float32)
    for k, (i, j) in enumerate(offsets):
        for c, n in ((0, i), (1, j)):
            x = v[c]
            toward = np.float32(np.inf if n > 0 else -np.inf)
            for _ in range(abs(n)):
                x = np.nextafter(x, toward, dtype=np.float32)
            out[k, c] = x
    return out


def robust_velocity(
    city: City, pos: np.ndarray, target: np.ndarray, v: np.ndarray, speed: float
) -> np.ndarray:
    """``v`` (float32 ``(2,)``, the velocity towards ``target``) if the env's move from ``pos``
    with it is free; else the float32 velocity within :data:`_ULPS` steps per component whose
    move is free and ends nearest ``target`` (the first such in the order of :func:`_nudged`);
    ``v`` when there is none (the plan's move is blocked by more than rounding)."""
    v = np.asarray(v, dtype=np.float32)
    pos = np.asarray(pos, dtype=np.float64)
    first = env_move_end(pos, v[None], speed, city.bounds)
    if not segments_blocked(city, pos, first[0]):
        return v
    cand = _nudged(v, _ULPS)
    ends = env_move_end(pos, cand, speed, city.bounds)
    free = ~np.asarray(segments_blocked(city, np.broadcast_to(pos, ends.shape), ends))
    if not free.any():
        return v
    miss = np.hypot(*(ends - np.asarray(target, dtype=np.float64)).T)
    miss[~free] = np.inf
    return cand[int(np.argmin(miss))]
