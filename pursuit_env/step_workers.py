"""The batched step on persistent worker threads, handed each step in compiled code:
:class:`StepWorkers`.

:func:`pursuit_env.threads.run_blocks` hands each block of worlds to a pool thread through
Python: the thread wakes, takes the GIL and calls the kernel, and the caller waits on a future,
two OS wake-ups per block and step (measured: results/README.md).  Here each of up to
``threads - 1`` workers instead runs inside one compiled call (:func:`serve_step`, GIL
released) that watches its row of a control array:

* the caller copies the step's inputs into the workers' buffers, sets the shared chunk counter
  to 0 and posts a new generation number to every worker's control row;
* then the caller and the workers take chunks of worlds, each the next ``chunk`` rows that an
  atomic add on the counter hands out (:func:`step_chunks`), and step them with
  :func:`~pursuit_env.step_kernels.step_batch` until none is left; a worker then marks the
  generation done, and the caller spins until every worker has.

Taken as they free up, the chunks balance the threads (the worlds' costs differ: an agent
against a wall costs more), and a worker that wakes late takes fewer of them instead of
delaying the step.

**Spinning or sleeping.**  After a step a worker either spins for the next post (calling
``sched_yield``, so that a runnable thread on its core goes first) or returns to Python and
sleeps on a condition variable until one (an OS wake-up).  It spins, for at most
``PURSUIT_SPIN_US`` microseconds (default :data:`DEFAULT_SPIN_US`; ``0``: never), when the
caller's last pause between two steps was shorter than that and the process's other threads
(neither the caller's nor the workers') used less than :data:`_OTHERS_SHARE` of a core in it:
a loop that steps back to back keeps its workers awake; one that spends longer between steps,
or runs threads of its own between them (a policy's forward pass on several threads), does not
have its cores taken by spinning workers.  (Other processes' use of the cores is not seen.)

Every world is stepped by the same kernel on the same rows as on one thread, so the results are
the same, bit for bit, for any number of threads and any spin.  The workers are made on
first use and again in a forked child (threads do not survive a fork); :meth:`StepWorkers.close`,
or the object's garbage collection, stops them.  Needs ``sched_yield`` (POSIX); elsewhere
:func:`available` is False and the env uses :func:`~pursuit_env.threads.run_blocks`.
"""

from __future__ import annotations

import contextlib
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
    "StepJob",
    "StepWorkers",
    "available",
    "serve_step",
    "spin_us",
    "step_chunks",
]

SPIN_US_ENV = "PURSUIT_SPIN_US"
DEFAULT_SPIN_US = 500.0  # longer than the env's own Python between two steps
_OTHERS_SHARE = 0.25  # of a core: other threads busier than this in a pause stop the spin
# a worker's control row, 8 int64 (one cache line per worker): the generation posted and done,
# stop, the yields to spin after the step
_POSTED, _DONE, _STOP, _SPINS = 0, 1, 2, 3
_ROW = 8
_CHUNKS_PER_THREAD = 8  # chunks a step is cut into, per thread (fewer: blocks that balance worse)
_MIN_CHUNK = 16  # fewer worlds than this per chunk cost more in taking it than they balance


class StepInputs(NamedTuple):
    """A step's inputs for all ``N`` worlds, the workers' buffers: ``mode`` (N,) int8, ``u``
    (N, 3), ``fixed`` (N, 3) int64 and ``act`` (N, 2, 3), as
    :func:`~pursuit_env.step_kernels.step_batch` takes them."""

    mode: np.ndarray
    u: np.ndarray
    fixed: np.ndarray
    act: np.ndarray


class StepJob(NamedTuple):
    """What the threads of one env's step share: the chunk ``counter`` (int64, its first entry
    the next chunk's first world), the ``chunk`` size, the step's ``inputs``, the worlds'
    ``state``, and the step's ``params`` and city arrays ``ca``."""

    counter: np.ndarray
    chunk: int
    inputs: StepInputs
    state: BatchState
    params: StepParams
    ca: CityArrays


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


@intrinsic
def _fetch_add(typingctx: Any, arr: Any, idx: Any, val: Any) -> Any:
    """``arr[idx] += val`` as one atomic operation (sequentially consistent) on an int64 array;
    the value before the add."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64 and arr.ndim == 1):
        return None
    sig = types.int64(arr, types.intp, types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")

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
def step_chunks(job: StepJob) -> int:
    """Step chunks of the worlds of ``job.state`` from ``job.inputs``
    (:func:`~pursuit_env.step_kernels.step_batch`), each the ``job.chunk`` rows from the value
    that an atomic add of ``chunk`` to ``job.counter[0]`` returns, until it is past the last
    world; the worlds stepped.  Threads that share the counter step every world once between
    them."""
    counter, chunk, inputs, s, params, ca = job
    n = s.pos.shape[0]
    mode, u, fixed, act = inputs
    done = 0
    while True:
        lo: int = _fetch_add(counter, 0, chunk)  # type: ignore[call-arg]
        if lo >= n:
            return done
        hi = min(lo + chunk, n)
        rows = BatchState(
            s.pos[lo:hi], s.gaze[lo:hi], s.goal[lo:hi], s.goal_index[lo:hi], s.t[lo:hi],
            s.detected[lo:hi], s.at_goal[lo:hi], s.obs[lo:hi], s.rew[lo:hi], s.term[lo:hi],
            s.trunc[lo:hi], s.sees[lo:hi],
        )  # fmt: skip
        step_batch(mode[lo:hi], u[lo:hi], fixed[lo:hi], act[lo:hi], rows, params, ca)
        done += hi - lo


@numba.njit(cache=True, nogil=True)
def serve_step(ctl: np.ndarray, job: StepJob) -> int:
    """A worker's loop: for each generation posted to ``ctl[_POSTED]``, take and step chunks
    of ``job`` (:func:`step_chunks`), write the generation to ``ctl[_DONE]`` and wait for the
    next post for at most ``ctl[_SPINS]`` yields.  Returns the last generation done when
    nothing was posted in that time, or -1 when ``ctl[_STOP]`` is set."""
    done = ctl[_DONE]
    while True:
        if not wait_for(ctl, _POSTED, done + 1, ctl[_SPINS]):
            return done
        _yield_cpu()  # type: ignore[call-arg]  # the buffers are read after the post is seen
        if ctl[_STOP] != 0:
            return -1
        done = ctl[_POSTED]
        step_chunks(job)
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
        self.pid = os.getpid()  # a forked child has none of these threads
        self.ctl = np.zeros((workers, _ROW), dtype=np.int64)
        self.cv = threading.Condition()
        self.asleep = [False] * workers
        self.error: BaseException | None = None
        self.threads: list[threading.Thread] = []


def _worker(shared: _Shared, w: int, job: StepJob) -> None:
    ctl = shared.ctl[w]
    try:
        while True:
            if serve_step(ctl, job) < 0:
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
    if shared.pid != os.getpid():
        return  # a forked child's copy: no threads, and the lock may have been held at the fork
    with shared.cv:
        shared.ctl[:, _STOP] = 1
        shared.ctl[:, _POSTED] += 1
        shared.cv.notify_all()
    for t in shared.threads:
        if t is not threading.current_thread():
            t.join(timeout=5.0)


class StepWorkers:
    """``threads - 1`` worker threads stepping the worlds of ``state`` with the caller's
    thread, in chunks of :attr:`chunk` worlds (this module's docstring); :meth:`run` is one
    step of all of them."""

    def __init__(self, state: BatchState, params: StepParams, ca: CityArrays, threads: int) -> None:
        n = state.pos.shape[0]
        self.threads = threads
        self.chunk = max(_MIN_CHUNK, -(-n // (threads * _CHUNKS_PER_THREAD)))
        self.inputs = StepInputs(
            np.zeros(n, dtype=np.int8),
            np.zeros((n, 3)),
            np.full((n, 3), -1, dtype=np.int64),
            np.zeros((n, 2, 3)),
        )
        counter = np.zeros(_ROW, dtype=np.int64)  # one cache line
        self.job = StepJob(counter, self.chunk, self.inputs, state, params, ca)
        self._spin_us = spin_us()
        self._pid = -1
        self._generation = 0
        self._last_end = -float("inf")
        self._others_cpu = 0.0
        self._clocks: list[int] = []
        self._shared: _Shared | None = None
        self._finalizer: Any = None

    def _start(self) -> _Shared:
        shared = _Shared(self.threads - 1)
        for w in range(self.threads - 1):
            t = threading.Thread(
                target=_worker,
                args=(shared, w, self.job),
                daemon=True,
                name=f"pursuit-step-{w + 1}",
            )
            shared.threads.append(t)
        for t in shared.threads:
            t.start()
        self._clocks = []
        for t in shared.threads:
            with contextlib.suppress(OSError):  # a thread that has already ended
                self._clocks.append(time.pthread_getcpuclockid(t.ident or 0))
        if self._finalizer is not None:
            self._finalizer.detach()  # a parent's workers, not this process's
        self._shared, self._pid, self._generation = shared, os.getpid(), 0
        self._finalizer = weakref.finalize(self, _stop, shared)
        return shared

    def _others(self) -> float:
        """CPU seconds the process has used so far outside the calling thread and the
        workers."""
        cpu = time.process_time() - time.thread_time()
        for clock in self._clocks:
            # a thread that ended (in a forked child, the parent's) has no clock
            with contextlib.suppress(OSError):
                cpu -= time.clock_gettime(clock)
        return cpu

    def _pause_ended(self) -> bool:
        """Whether the workers spin after this step: the pause since the last step was
        shorter than the spin and the other threads were nearly idle in it."""
        pause = time.perf_counter() - self._last_end
        if not pause * 1e6 < self._spin_us:
            return False
        return self._others() - self._others_cpu < _OTHERS_SHARE * pause

    def _mark_end(self) -> None:
        self._others_cpu = self._others() if self._spin_us > 0 else 0.0
        self._last_end = time.perf_counter()

    def _wait(self, shared: _Shared, w: int, g: int) -> None:
        """Spin until worker ``w`` has done generation ``g``; raise its error (or that it
        stopped) after stopping the workers."""
        while not wait_for(shared.ctl[w], _DONE, g, 100_000):
            if not shared.threads[w].is_alive():
                break
        if shared.error is not None or shared.ctl[w, _DONE] < g:
            error = shared.error or RuntimeError(f"step worker {w + 1} stopped")
            self.close()
            raise error

    def run(self, mode: np.ndarray, u: np.ndarray, fixed: np.ndarray, act: np.ndarray) -> None:
        """Step (or reset, by ``mode``) every world: the arguments of
        :func:`~pursuit_env.step_kernels.step_batch` for all ``N`` worlds."""
        spins = int(self._spin_us / _yield_cost_us()) if self._pause_ended() else 0
        shared = self._shared if self._pid == os.getpid() else None
        shared = shared or self._start()  # first use, or a forked child: its own threads
        ctl = shared.ctl
        workers = range(self.threads - 1)
        for w in workers:  # done with the buffers and the counter (also after an interrupt)
            self._wait(shared, w, int(ctl[w, _POSTED]))
        for buf, given in zip(self.inputs, (mode, u, fixed, act), strict=True):
            np.copyto(buf, given)
        self.job.counter[0] = 0
        self._generation += 1
        g = self._generation
        with shared.cv:
            for w in workers:
                ctl[w, _SPINS] = spins
                ctl[w, _POSTED] = g
            if any(shared.asleep):
                shared.cv.notify_all()
        step_chunks(self.job)
        for w in workers:
            self._wait(shared, w, g)
        self._mark_end()

    def close(self) -> None:
        """Stop the workers (the next :meth:`run` starts new ones)."""
        if self._finalizer is not None:
            self._finalizer()
        self._shared = None
