"""The batched step on persistent worker threads, handed its blocks by spinning:
:class:`StepWorkers`.

:func:`pursuit_env.threads.run_blocks` hands each block of worlds to a pool thread through
Python: the thread wakes, takes the GIL and calls the kernel, and the caller waits on a future,
two OS wake-ups per block and step (measured: results/README.md).  Here each of ``threads - 1``
workers instead stays inside one compiled call (:func:`serve_step`, GIL released) that spins
on its row of a control array:

* the caller copies the step's inputs into the workers' buffers, posts a new generation number
  to every worker's row, steps its own block (the first) and spins until every worker has
  marked the generation done;
* a worker sees the post, steps its block of the same buffers with
  :func:`~pursuit_env.step_kernels.step_batch` and marks it done.

Between steps a worker spins (calling ``sched_yield``, so a runnable thread on its core goes
first) for at most ``PURSUIT_SPIN_US`` microseconds (default :data:`DEFAULT_SPIN_US`), then
returns to Python and sleeps on a condition variable until the next post; ``0`` never spins.
Every world is stepped by the same kernel on the same rows as on one thread, so the results are
the same, bit for bit, for any number of threads.  The blocks are equal and contiguous, as
:meth:`StepWorkers.blocks` computes them.

The workers are made on first use, again in a forked child (threads do not survive a fork) and
again when numba's thread count changes; :meth:`StepWorkers.close`, or the object's garbage
collection, stops them.  Needs ``sched_yield`` (POSIX); elsewhere :func:`available` is False
and the env uses :func:`~pursuit_env.threads.run_blocks`.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import weakref
from typing import Any, NamedTuple

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from pursuit_env.city_arrays import CityArrays
from pursuit_env.errors import ConfigError
from pursuit_env.step_kernels import BatchState, StepParams, step_batch

__all__ = [
    "DEFAULT_SPIN_US",
    "SPIN_US_ENV",
    "StepInputs",
    "StepWorkers",
    "available",
    "serve_step",
    "spin_us",
]

SPIN_US_ENV = "PURSUIT_SPIN_US"
DEFAULT_SPIN_US = 500.0  # longer than the env's own Python between two steps
_POSTED, _DONE, _STOP = 0, 1, 2  # a worker's control row (8 int64: one cache line per worker)
_ROW = 8


class StepInputs(NamedTuple):
    """A step's inputs for all ``N`` worlds, the workers' buffers: ``mode`` (N,) int8, ``u``
    (N, 3), ``fixed`` (N, 3) int64 and ``act`` (N, 2, 3), as
    :func:`~pursuit_env.step_kernels.step_batch` takes them."""

    mode: np.ndarray
    u: np.ndarray
    fixed: np.ndarray
    act: np.ndarray


def available() -> bool:
    """Whether this platform has ``sched_yield`` for the workers' spin (POSIX)."""
    return sys.platform != "win32"


def spin_us() -> float:
    """The workers' spin between steps, in microseconds: ``PURSUIT_SPIN_US`` or
    :data:`DEFAULT_SPIN_US`.  Raises :class:`~pursuit_env.errors.ConfigError` for a value that
    is not a finite number >= 0."""
    raw = os.environ.get(SPIN_US_ENV)
    if raw is None:
        return DEFAULT_SPIN_US
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not (0.0 <= value < float("inf")):
        raise ConfigError(f"{SPIN_US_ENV} must be a finite number >= 0, got {raw!r}")
    return value


@intrinsic
def _yield_cpu(typingctx: Any) -> Any:
    """``sched_yield()``: an OS call, so also a point the compiler cannot move memory
    accesses across (the spins re-read the control rows)."""
    sig = types.void()

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(32), []), "sched_yield"
        )
        builder.call(fn, [])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, nogil=True)
def wait_for(ctl: np.ndarray, slot: int, value: int, spins: int) -> bool:
    """Spin until ``ctl[slot] >= value`` (True), at most ``spins`` yields (then False)."""
    for _ in range(spins):
        if ctl[slot] >= value:
            return True
        _yield_cpu()  # type: ignore[call-arg]
    return ctl[slot] >= value


@numba.njit(cache=True, nogil=True)
def serve_step(
    ctl: np.ndarray,
    inputs: StepInputs,
    s: BatchState,
    params: StepParams,
    ca: CityArrays,
    lo: int,
    hi: int,
    spins: int,
) -> int:
    """A worker's loop: for each generation posted to ``ctl[_POSTED]``, step rows ``lo:hi``
    of ``s`` from ``inputs`` (:func:`~pursuit_env.step_kernels.step_batch`) and write the
    generation to ``ctl[_DONE]``.  Returns the last generation done when nothing was posted
    for ``spins`` yields, or -1 when ``ctl[_STOP]`` is set."""
    rows = BatchState(
        s.pos[lo:hi], s.gaze[lo:hi], s.goal[lo:hi], s.goal_index[lo:hi], s.t[lo:hi],
        s.detected[lo:hi], s.at_goal[lo:hi], s.obs[lo:hi], s.rew[lo:hi], s.term[lo:hi],
        s.trunc[lo:hi], s.sees[lo:hi],
    )  # fmt: skip
    done = ctl[_DONE]
    while True:
        if not wait_for(ctl, _POSTED, done + 1, spins):
            return done
        if ctl[_STOP] != 0:
            return -1
        done = ctl[_POSTED]
        mode, u, fixed, act = inputs
        step_batch(mode[lo:hi], u[lo:hi], fixed[lo:hi], act[lo:hi], rows, params, ca)
        # the rows' stores come before the mark (an OS call: the compiler keeps that order)
        _yield_cpu()  # type: ignore[call-arg]
        ctl[_DONE] = done


_YIELD_US: list[float] = []  # one yield's cost, measured once per process


def _yield_cost_us() -> float:
    if not _YIELD_US:
        probe = np.zeros(_ROW, dtype=np.int64)
        wait_for(probe, 0, 1, 10)  # compile / load
        t0 = time.perf_counter()
        wait_for(probe, 0, 1, 2000)
        _YIELD_US.append(max(1e-3, (time.perf_counter() - t0) / 2000 * 1e6))
    return _YIELD_US[0]


class _Shared:
    """What the worker threads and the finalizer share (not the :class:`StepWorkers`, so that
    its garbage collection can stop them): the control rows, a condition variable, the
    sleeping flags and the first error."""

    def __init__(self, workers: int) -> None:
        self.ctl = np.zeros((workers, _ROW), dtype=np.int64)
        self.cv = threading.Condition()
        self.asleep = [False] * workers
        self.error: BaseException | None = None
        self.threads: list[threading.Thread] = []


def _worker(shared: _Shared, w: int, args: tuple[Any, ...], spins: int) -> None:
    ctl = shared.ctl[w]
    try:
        while True:
            if serve_step(ctl, *args, spins) < 0:  # type: ignore[call-arg]
                return
            with shared.cv:
                shared.asleep[w] = True
                while ctl[_POSTED] == ctl[_DONE] and ctl[_STOP] == 0:
                    shared.cv.wait()
                shared.asleep[w] = False
    except BaseException as exc:  # hand it to the caller, which is spinning on this row
        shared.error = exc
        ctl[_DONE] = ctl[_POSTED]


def _stop(shared: _Shared) -> None:
    with shared.cv:
        shared.ctl[:, _STOP] = 1
        shared.ctl[:, _POSTED] += 1
        shared.cv.notify_all()
    for t in shared.threads:
        if t is not threading.current_thread():
            t.join(timeout=5.0)


class StepWorkers:
    """``threads - 1`` worker threads stepping blocks of the worlds of ``state`` (this
    module's docstring); :meth:`run` is one step of all of them, the caller's thread taking
    the first block."""

    def __init__(
        self, state: BatchState, params: StepParams, ca: CityArrays, threads: int, min_block: int
    ) -> None:
        n = state.pos.shape[0]
        self.state, self.params, self.ca = state, params, ca
        self.n, self.threads = n, threads
        self.block = max(min_block, -(-n // threads))
        self.inputs = StepInputs(
            np.zeros(n, dtype=np.int8),
            np.zeros((n, 3)),
            np.full((n, 3), -1, dtype=np.int64),
            np.zeros((n, 2, 3)),
        )
        self._main_rows = BatchState(*(f[: self.block] for f in state))
        self._pid = -1
        self._generation = 0
        self._shared: _Shared | None = None
        self._finalizer: Any = None

    def blocks(self) -> list[tuple[int, int]]:
        """The rows ``(lo, hi)`` of each block: the caller's first, then one per worker."""
        return [(lo, min(lo + self.block, self.n)) for lo in range(0, self.n, self.block)]

    def _start(self) -> _Shared:
        blocks = self.blocks()[1:]
        shared = _Shared(len(blocks))
        spins = int(spin_us() / _yield_cost_us())
        for w, (lo, hi) in enumerate(blocks):
            args = (self.inputs, self.state, self.params, self.ca, lo, hi)
            t = threading.Thread(
                target=_worker, args=(shared, w, args, spins), daemon=True,
                name=f"pursuit-step-{w + 1}",
            )  # fmt: skip
            shared.threads.append(t)
        for t in shared.threads:
            t.start()
        if self._finalizer is not None:
            self._finalizer.detach()  # a parent's workers, not this process's
        self._shared, self._pid, self._generation = shared, os.getpid(), 0
        self._finalizer = weakref.finalize(self, _stop, shared)
        return shared

    def run(self, mode: np.ndarray, u: np.ndarray, fixed: np.ndarray, act: np.ndarray) -> None:
        """Step (or reset, by ``mode``) every world: the arguments of
        :func:`~pursuit_env.step_kernels.step_batch` for all ``N`` worlds."""
        shared = self._shared
        if shared is None or self._pid != os.getpid():
            shared = self._start()  # first use, or a forked child: its own threads
        for buf, given in zip(self.inputs, (mode, u, fixed, act), strict=True):
            np.copyto(buf, given)
        self._generation += 1
        g = self._generation
        with shared.cv:
            shared.ctl[:, _POSTED] = g
            if any(shared.asleep):
                shared.cv.notify_all()
        hi = self.block
        mode_, u_, fixed_, act_ = self.inputs
        step_batch(
            mode_[:hi], u_[:hi], fixed_[:hi], act_[:hi], self._main_rows, self.params, self.ca
        )
        ctl = shared.ctl
        stopped = None
        for w, t in enumerate(shared.threads):
            while not wait_for(ctl[w], _DONE, g, 100_000):
                if not t.is_alive():
                    stopped = RuntimeError(f"step worker {w + 1} stopped")
                    break
        error = shared.error or stopped
        if error is not None:
            self.close()
            raise error

    def close(self) -> None:
        """Stop the workers (the next :meth:`run` starts new ones)."""
        if self._finalizer is not None:
            self._finalizer()
        self._shared = None
