"""The compiled step: one numba kernel per rule, run for ``N`` worlds by :func:`step_batch`.

Each world's step is the fixed template

    move agents -> gaze -> observe -> detect -> reward -> terminate/truncate

with one compiled kernel per stage over one world (views of the batch arrays);
:func:`_step_world` runs them in that order, and :func:`step_batch` runs it (or the compiled
reset of :mod:`pursuit_env.reset`) for every world in one compiled call: the vector env's step,
and with ``N = 1`` (:func:`transition_kernel`) the single env's.  The kernels take bundles:
:class:`BatchState` (the state and step outputs of ``N`` worlds), :class:`StepParams` (the
config's options vector and the landmarks) and :class:`~pursuit_env.city_arrays.CityArrays`
(the city).  Nothing here draws random numbers; a reset takes its three uniforms as input.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pursuit_env.city_arrays import CityArrays, with_scratch
from pursuit_env.config import (
    GOAL_RADIUS,
    P_COS_HALF_FOV,
    P_DETECTION,
    P_GOAL_REWARD,
    P_MAX_CYCLES,
    P_ORACLE,
    P_ORACLE_RANGE,
    P_RANGE2,
    P_RUNNER_SEES,
    P_SPEED,
    P_X0,
    P_X1,
    P_Y0,
    P_Y1,
    WALL_BACKOFF,
    EnvConfig,
)
from pursuit_env.geometry import free_fraction_bisect, segment_blocked, sort_prefix, visible_pair
from pursuit_env.kernel_cache import LEAF
from pursuit_env.reset import initial_state_kernel, sample_landmarks
from pursuit_env.state import (
    ACT_DIM,
    OBS_DIM,
    OBS_GAZE_COS,
    OBS_GAZE_SIN,
    OBS_GOAL_X,
    OBS_GOAL_Y,
    OBS_HAS_GOAL,
    OBS_OTHER_GAZE_COS,
    OBS_OTHER_GAZE_SIN,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_ROLE,
    OBS_T,
    OBS_X,
    OBS_Y,
)

__all__ = [
    "BATCH_STEP",
    "BATCH_RESET",
    "BATCH_SKIP",
    "BatchState",
    "StepParams",
    "batch_state",
    "step_params",
    "step_batch",
    "transition_kernel",
    "move_kernel",
    "unobstructed_end",
    "oracle_gaze_step",
    "sees_kernel",
    "observe_kernel",
    "done_kernel",
]

BATCH_STEP, BATCH_RESET, BATCH_SKIP = 0, 1, 2  # per-world modes of step_batch
_BISECT_ITERS = 40  # bisection steps of a blocked move: 2**-40 of a step is far below backoff


# -- the bundles the kernels take ------------------------------------------------------------
class BatchState(NamedTuple):
    """The state of ``N`` worlds and the outputs of their last step (or reset), updated in
    place by :func:`step_batch` (a ``NamedTuple``: numba passes it as one value)."""

    pos: np.ndarray  # (N, 2, 2) float64, the agents' positions
    gaze: np.ndarray  # (N, 2) float64, chaser gaze and runner heading
    goal: np.ndarray  # (N, 2) float64, the runner's goal
    goal_index: np.ndarray  # (N,) int64, the goal's landmark index
    t: np.ndarray  # (N,) int64, steps taken
    detected: np.ndarray  # (N,) bool
    at_goal: np.ndarray  # (N,) bool
    obs: np.ndarray  # (N, 2, 14) float32, both observations (output)
    rew: np.ndarray  # (N, 2) float64, (chaser, runner) rewards (output)
    term: np.ndarray  # (N,) bool, terminated (output)
    trunc: np.ndarray  # (N,) bool, truncated (output)
    sees: np.ndarray  # (N,) bool, the chaser sees the runner (output)


class StepParams(NamedTuple):
    """What the compiled step reads of an :class:`~pursuit_env.config.EnvConfig`: its
    ``kernel_params`` (float64, the ``P_*`` layout) and the city's ``landmark_xy`` (L, 2)."""

    options: np.ndarray
    landmark_xy: np.ndarray


def batch_state(n: int) -> BatchState:
    """A zeroed :class:`BatchState` of ``n`` worlds."""
    return BatchState(
        pos=np.zeros((n, 2, 2)),
        gaze=np.zeros((n, 2)),
        goal=np.zeros((n, 2)),
        goal_index=np.zeros(n, dtype=np.int64),
        t=np.zeros(n, dtype=np.int64),
        detected=np.zeros(n, dtype=np.bool_),
        at_goal=np.zeros(n, dtype=np.bool_),
        obs=np.zeros((n, 2, OBS_DIM), dtype=np.float32),
        rew=np.zeros((n, 2)),
        term=np.zeros(n, dtype=np.bool_),
        trunc=np.zeros(n, dtype=np.bool_),
        sees=np.zeros(n, dtype=np.bool_),
    )


def step_params(config: EnvConfig) -> StepParams:
    """The :class:`StepParams` of ``config``."""
    return StepParams(config.kernel_params, config.resolved_city.landmark_xy)


# -- the stages ------------------------------------------------------------------------------
@numba.njit(**LEAF)
def _entry_fraction(
    ax: float, ay: float, bx: float, by: float, ca: CityArrays, cand: np.ndarray
) -> float:
    """For a blocked segment a-b (``segment_blocked`` true: the caller's precondition): the
    fraction where it first enters a building, or -1.0 if the candidates are inconsistent (the
    caller then bisects).

    The entry point lies on a building edge, so it is one of the segment's intersection
    parameters with the edges; between consecutive parameters the segment is entirely inside
    or outside, so the first piece that makes the segment blocked starts at the entry.
    """
    edges, starts, bboxes = ca.edges, ca.starts, ca.bboxes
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
        if (cx == bx and cy == by) or segment_blocked(ax, ay, cx, cy, ca):
            return prev
        prev = nxt
    return -1.0


@numba.njit(**LEAF)
def unobstructed_end(
    ax: float,
    ay: float,
    vx: float,
    vy: float,
    speed: float,
    x0: float,
    y0: float,
    x1: float,
    y1: float,
) -> tuple[float, float, bool]:
    """``(bx, by, moves)``: where a move from ``(ax, ay)`` by ``speed * (vx, vy)`` (the
    velocity's norm clipped to 1) ends before any building stops it, cut at the bounds
    ``(x0, y0, x1, y1)``; ``moves`` is False for a zero move, which ends at ``(ax, ay)``.  The
    one home of this arithmetic: :func:`move_kernel` and the agents' action checks share it."""
    norm = math.sqrt(vx * vx + vy * vy)
    if norm > 1.0:
        vx, vy = vx / norm, vy / norm
    dx, dy = speed * vx, speed * vy
    if dx == 0.0 and dy == 0.0:
        return ax, ay, False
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
    return min(max(ax + s * dx, x0), x1), min(max(ay + s * dy, y0), y1), True


@numba.njit(**LEAF)
def move_kernel(
    out: np.ndarray,
    pos: np.ndarray,
    act: np.ndarray,
    p: np.ndarray,
    goal: np.ndarray,
    ca: CityArrays,
    cand: np.ndarray,
) -> None:
    """Write into ``out`` (2, 2) the positions after moving every row of ``pos`` by
    ``speed * act[:, :2]`` (norm clipped to 1), cut at the bounds and before the first
    building; the runner (row 1) stops on ``goal`` (see :func:`pursuit_env.step.move_agents`).
    ``cand``: scratch of ``len(ca.edges) + 2`` floats."""
    speed = p[P_SPEED]
    x0, y0, x1, y1 = p[P_X0], p[P_Y0], p[P_X1], p[P_Y1]
    gx, gy = goal[0], goal[1]
    for i in range(2):
        ax, ay = pos[i, 0], pos[i, 1]
        out[i, 0] = ax
        out[i, 1] = ay
        has_goal = i == 1
        if has_goal and math.hypot(ax - gx, ay - gy) <= GOAL_RADIUS:
            continue  # stays at its goal
        bx, by, moves = unobstructed_end(ax, ay, act[i, 0], act[i, 1], speed, x0, y0, x1, y1)
        if not moves:
            continue
        ex, ey = bx, by
        if segment_blocked(ax, ay, bx, by, ca):
            # stop WALL_BACKOFF short of where the move first enters a building, so that no
            # tolerance of the exact test can leave the agent a hair inside it
            ddx, ddy = bx - ax, by - ay
            length = math.sqrt(ddx * ddx + ddy * ddy)
            ex, ey = ax, ay
            f = _entry_fraction(ax, ay, bx, by, ca, cand)
            ok = False
            if f >= 0.0:
                f -= WALL_BACKOFF / length
                if f <= 0.0:
                    ok = True  # stuck at the wall
                else:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not segment_blocked(ax, ay, cx, cy, ca):
                        ex, ey = cx, cy
                        ok = True
            if not ok:  # degenerate geometry: bisection on the exact test
                lo = free_fraction_bisect(
                    ax, ay, ddx, ddy, ca.edges, ca.starts, ca.bboxes, ca.touches, _BISECT_ITERS
                )
                f = lo - WALL_BACKOFF / length
                if f > 0.0:
                    cx = min(max(ax + f * ddx, x0), x1)
                    cy = min(max(ay + f * ddy, y0), y1)
                    if not segment_blocked(ax, ay, cx, cy, ca):
                        ex, ey = cx, cy
        if (
            has_goal
            and math.hypot(ex - gx, ey - gy) <= GOAL_RADIUS
            and not segment_blocked(ex, ey, gx, gy, ca)
        ):
            ex, ey = gx, gy  # land exactly on the goal
        out[i, 0] = ex
        out[i, 1] = ey


@numba.njit(**LEAF)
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


@numba.njit(**LEAF)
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
    if p[P_ORACLE] == 0.0:
        out[0] = math.pi * act[0, 2]
    else:
        out[0] = oracle_gaze_step(
            cx0, cy0, cx1, cy1, new_pos[1, 0], new_pos[1, 1], old_gaze[0], p[P_ORACLE_RANGE]
        )
    rx0, ry0, rx1, ry1 = old_pos[1, 0], old_pos[1, 1], new_pos[1, 0], new_pos[1, 1]
    if rx1 != rx0 or ry1 != ry0:
        out[1] = math.atan2(ry1 - ry0, rx1 - rx0)
    else:
        out[1] = old_gaze[1]


@numba.njit(**LEAF)
def sees_kernel(pos: np.ndarray, gaze: np.ndarray, p: np.ndarray, ca: CityArrays) -> bool:
    """geometry.visible for the chaser (row 0) looking at the runner (row 1)."""
    return visible_pair(
        pos[0, 0], pos[0, 1], gaze[0], pos[1, 0], pos[1, 1], p[P_COS_HALF_FOV], p[P_RANGE2], ca
    )


@numba.njit(**LEAF)
def observe_kernel(
    out: np.ndarray,
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    t: int,
    chaser_sees: bool,
    runner_sees: bool,
) -> None:
    """Write both observations into the float32 rows of ``out`` (2, 14) (see
    :func:`pursuit_env.step.observations`)."""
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


@numba.njit(**LEAF)
def _detect_kernel(chaser_sees: bool, detection: bool) -> bool:
    """Detection is the chaser seeing the runner at the end of a step (never, with
    ``detection=False``: then sightings neither end the episode nor reach the chaser's
    observation, for counterfactual rollouts that must run T steps)."""
    return chaser_sees and detection


@numba.njit(**LEAF)
def _rewards_kernel(detected: bool, reached_goal: bool, goal_reward: float) -> tuple[float, float]:
    """``(chaser, runner)``: ``(+1, -1)`` on detection, else ``(0, 0)``; the runner gets
    ``goal_reward`` extra on the step it first reaches its goal."""
    rc, rr = (1.0, -1.0) if detected else (0.0, 0.0)
    if reached_goal:
        rr += goal_reward
    return rc, rr


@numba.njit(**LEAF)
def done_kernel(t: int, detected: bool, max_cycles: int) -> tuple[bool, bool]:
    """``(terminated, truncated)`` after step ``t``: terminated on detection, else truncated
    at ``t >= max_cycles`` (never both)."""
    return detected, (not detected) and t >= max_cycles


# -- one world, N worlds ---------------------------------------------------------------------
@numba.njit(**LEAF)
def _step_world(
    s: BatchState,
    k: int,
    acts: np.ndarray,
    p: np.ndarray,
    ca: CityArrays,
    out_pos: np.ndarray,
    out_gaze: np.ndarray,
    cand: np.ndarray,
) -> tuple[bool, bool, float, float, bool, bool, bool]:
    """One step of world ``k`` of ``s`` with its actions ``acts[k]`` (2, 3): move -> gaze ->
    observe -> detect -> reward -> done.  Writes the new positions and gaze into ``out_pos``
    and ``out_gaze`` and the observations into ``s.obs[k]``; returns (chaser_sees, detected,
    chaser reward, runner reward, terminated, truncated, at_goal).  The rows of world ``k`` are
    taken here, in a leaf: a view made by the caller would count a reference per world."""
    pos, gaze, goal, act = s.pos[k], s.gaze[k], s.goal[k], acts[k]
    move_kernel(out_pos, pos, act, p, goal, ca, cand)
    _gaze_kernel(out_gaze, pos, out_pos, gaze, act, p)
    sees = sees_kernel(out_pos, out_gaze, p, ca)
    detected = _detect_kernel(sees, p[P_DETECTION] != 0.0)
    t_next = s.t[k] + 1
    # with detection=False a sighting neither ends the episode nor reaches the chaser's
    # observation (counterfactual rollouts); infos still report it
    observe_kernel(s.obs[k], out_pos, out_gaze, goal, t_next, detected, p[P_RUNNER_SEES] != 0.0)
    now_at_goal = out_pos[1, 0] == goal[0] and out_pos[1, 1] == goal[1]
    rc, rr = _rewards_kernel(detected, now_at_goal and not s.at_goal[k], p[P_GOAL_REWARD])
    term, trunc = done_kernel(t_next, detected, int(p[P_MAX_CYCLES]))
    return sees, detected, rc, rr, term, trunc, now_at_goal


@numba.njit(cache=True, nogil=True)
def step_batch(
    mode: np.ndarray,
    u: np.ndarray,
    fixed: np.ndarray,
    act: np.ndarray,
    s: BatchState,
    params: StepParams,
    ca: CityArrays,
) -> None:
    """Step (or reset) the ``N`` worlds of ``s`` in one compiled call, updating it in place.

    ``mode[k]`` (int8) says what world ``k`` does: :data:`BATCH_STEP` takes one step (the
    template of the module docstring) with the validated float64 actions ``act[k] (2, 3)``;
    :data:`BATCH_RESET` resets it from the three uniforms ``u[k]`` and the fixed landmark
    indices ``fixed[k]`` (-1: drawn; see :func:`pursuit_env.reset.sample_initial_state`); any
    other value leaves it and its outputs untouched.  Outputs (in ``s``): observations, rewards,
    terminated, truncated and chaser-sees-runner (zero for a reset world).  The segment tests
    use scratch of their own (``ca.touches`` is not written).  The single env's step is this
    kernel with ``N = 1`` (:func:`transition_kernel`).  It releases the GIL: threads may step
    disjoint row blocks of one state at once (:func:`pursuit_env.threads.run_blocks`).
    """
    n = s.pos.shape[0]
    own = with_scratch(ca)
    cand = np.empty(ca.edges.shape[0] + 2)
    new_pos = np.empty((2, 2))
    new_gaze = np.empty(2)
    p = params.options
    xy = params.landmark_xy
    n_landmarks = xy.shape[0]
    runner_sees = p[P_RUNNER_SEES] != 0.0
    # the fields bound once: a field read from ``s`` inside the loop counts a reference to
    # its array on every pass (an atomic increment and decrement per world)
    pos, gaze, goal, goal_index, t, detected, at_goal, obs, rew, term, trunc, sees_ = s
    for k in range(n):
        if mode[k] == BATCH_RESET:
            ic, ir, ig = sample_landmarks(u[k], fixed[k], n_landmarks)
            at_goal[k] = initial_state_kernel(pos[k], gaze[k], goal[k], ic, ir, ig, xy, p)
            goal_index[k] = ig
            t[k] = 0
            detected[k] = False
            # t[k] / detected[k] (0 / False), not literals: one compiled specialization
            observe_kernel(obs[k], pos[k], gaze[k], goal[k], t[k], detected[k], runner_sees)
            rew[k, 0] = 0.0
            rew[k, 1] = 0.0
            term[k] = False
            trunc[k] = False
            sees_[k] = False
            continue
        if mode[k] != BATCH_STEP:
            continue
        sees, det, rc, rr, tm, tr, ag = _step_world(s, k, act, p, own, new_pos, new_gaze, cand)
        for i in range(2):  # element by element: an array assignment costs seconds to compile
            pos[k, i, 0], pos[k, i, 1] = new_pos[i, 0], new_pos[i, 1]
            gaze[k, i] = new_gaze[i]
        t[k] += 1
        detected[k] = det
        at_goal[k] = ag
        rew[k, 0] = rc
        rew[k, 1] = rr
        term[k] = tm
        trunc[k] = tr
        sees_[k] = sees


@numba.njit(cache=True)
def transition_kernel(
    pos: np.ndarray,
    gaze: np.ndarray,
    goal: np.ndarray,
    act: np.ndarray,
    t: int,
    at_goal: bool,
    p: np.ndarray,
    xy: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, bool, float, float, bool, bool, bool]:
    """:func:`step_batch` with ``N = 1`` for one immutable state: copies the state into a
    :class:`BatchState`, steps, returns (positions, gaze, observations, chaser_sees, detected,
    rewards, terminated, truncated, at_goal).  ``p`` and ``xy`` are the
    :class:`StepParams` fields, taken loose (each bundle a Python caller passes costs numba's
    dispatcher a pass over its fields)."""
    s = BatchState(
        pos.copy().reshape(1, 2, 2),
        gaze.copy().reshape(1, 2),
        goal.copy().reshape(1, 2),
        np.zeros(1, dtype=np.int64),
        np.full(1, t, dtype=np.int64),
        np.zeros(1, dtype=np.bool_),
        np.full(1, at_goal, dtype=np.bool_),
        np.empty((1, 2, OBS_DIM), dtype=np.float32),
        np.empty((1, 2)),
        np.empty(1, dtype=np.bool_),
        np.empty(1, dtype=np.bool_),
        np.empty(1, dtype=np.bool_),
    )
    step_batch(
        np.zeros(1, dtype=np.int8), np.zeros((1, 3)), np.full((1, 3), -1, dtype=np.int64),
        act.reshape(1, 2, ACT_DIM), s, StepParams(p, xy), ca,
    )  # fmt: skip
    return (
        s.pos[0],
        s.gaze[0],
        s.obs[0],
        s.sees[0],
        s.detected[0],
        s.rew[0, 0],
        s.rew[0, 1],
        s.term[0],
        s.trunc[0],
        s.at_goal[0],
    )
