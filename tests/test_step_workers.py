"""The batched env's step workers (``pursuit_env.step_workers``): the same runs as one thread
for any spin (none: every step wakes sleeping workers), spinning only after short pauses,
workers that stop on close and are made again when numba's thread count changes, a worker's
error raised in the caller, and the spin's setting checked."""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator

import numba
import numpy as np
import pytest

from pursuit_env import pursuit_v0
from pursuit_env import step_workers as sw
from pursuit_env import vector as vec
from pursuit_env.errors import ConfigError
from pursuit_env.threads import numba_threads

pytestmark = pytest.mark.skipif(not sw.available(), reason="no sched_yield on this platform")
N = 3 * vec.MIN_WORLDS_PER_THREAD + 5  # blocks of unequal worlds on two or more threads
ALWAYS = "1e7"  # a spin of 10 s: every pause between two steps is shorter
_SPINS = 3  # the control row's slot of the yields a worker spins after its block


def _run(venv: vec.PursuitVectorEnv, steps: int) -> list[np.ndarray]:
    out = list(venv.reset(seed=11)[0].values())
    rng = np.random.default_rng(12)
    for _ in range(steps):
        acts = {a: rng.uniform(-1, 1, (venv.num_envs, 3)) for a in venv.possible_agents}
        obs, rew, term, trunc, _ = venv.step(acts)
        out += [*obs.values(), *rew.values(), *term.values(), *trunc.values()]
    return out


@pytest.fixture
def two_threads() -> Iterator[int]:
    if int(numba.config.NUMBA_NUM_THREADS) < 2:  # type: ignore[attr-defined]
        pytest.skip("one numba thread on this machine")
    with numba_threads(2) as used:
        yield used


@pytest.mark.parametrize("spin", ["0", "50", "500", ALWAYS])
def test_any_spin_gives_the_one_thread_run(spin: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with numba_threads(1):
        one = pursuit_v0.vector_env(N, max_cycles=9)
        reference = _run(one, 25)
        assert one._w.workers is None  # one thread: no workers
    monkeypatch.setenv(sw.SPIN_US_ENV, spin)
    with numba_threads(None) as used:
        if used < 2:
            pytest.skip("one numba thread on this machine")
        venv = pursuit_v0.vector_env(N, max_cycles=9)
        got = _run(venv, 25)
        workers = venv._w.workers
        assert workers is not None and workers._shared is not None  # the workers stepped
        venv.close()
    assert len(got) == len(reference)
    for x, y in zip(reference, got, strict=True):
        np.testing.assert_array_equal(x, y)


def test_workers_spin_only_after_short_pauses(
    two_threads: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    acts = {a: np.zeros((N, 3)) for a in pursuit_v0.vector_env(1).possible_agents}
    monkeypatch.setenv(sw.SPIN_US_ENV, ALWAYS)
    venv = pursuit_v0.vector_env(N)
    venv.reset(seed=0)
    venv.step(acts)
    assert venv._w.workers._shared.ctl[0, _SPINS] > 0  # the pause was shorter than 10 s
    venv.close()
    monkeypatch.setenv(sw.SPIN_US_ENV, "1000")
    venv = pursuit_v0.vector_env(N)
    venv.reset(seed=0)
    for _ in range(2):
        time.sleep(0.005)  # a pause of 5 ms, longer than the 1 ms spin
        venv.step(acts)
        assert venv._w.workers._shared.ctl[0, _SPINS] == 0
    venv.close()


def test_chunks_cut_a_step_into_about_eight_per_thread() -> None:
    venv = pursuit_v0.vector_env(N)
    arrays = (venv._w.state, venv._w.params, venv.config.arrays)
    assert sw.StepWorkers(*arrays, 2).chunk == -(-N // 16)
    assert sw.StepWorkers(*arrays, 64).chunk == 16  # at least 16 worlds


def test_threads_sharing_a_counter_step_every_world_once() -> None:
    """Four threads take chunks of a step from one counter: each world is stepped exactly
    once (its step counter is 1), whichever thread took it."""
    import threading

    n = 1000
    venv = pursuit_v0.vector_env(n)
    venv.reset(seed=0)
    w = sw.StepWorkers(venv._w.state, venv._w.params, venv.config.arrays, 1)
    job = w.job._replace(chunk=7)  # inputs of zeros: every world steps with zero actions
    taken: list[int] = []
    threads = [threading.Thread(target=lambda: taken.append(sw.step_chunks(job))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sum(taken) == n
    assert (venv._w.t == 1).all()


def test_close_stops_the_workers_and_a_new_thread_count_makes_new_ones(two_threads: int) -> None:
    venv = pursuit_v0.vector_env(N)
    _run(venv, 2)
    first = venv._w.workers
    assert first is not None and first.threads == 2
    shared = first._shared
    assert shared is not None and all(t.is_alive() for t in shared.threads)
    if int(numba.config.NUMBA_NUM_THREADS) >= 3:  # type: ignore[attr-defined]
        with numba_threads(3):
            _run(venv, 2)
            assert venv._w.workers is not first and venv._w.workers.threads == 3
        assert not any(t.is_alive() for t in shared.threads)  # the old ones stopped
        shared = venv._w.workers._shared
    venv.close()
    assert venv._w.workers is None
    assert not any(t.is_alive() for t in shared.threads)


def test_dropping_the_env_stops_its_workers(two_threads: int) -> None:
    venv = pursuit_v0.vector_env(N)
    _run(venv, 1)
    shared = venv._w.workers._shared
    assert shared is not None
    del venv
    gc.collect()
    assert not any(t.is_alive() for t in shared.threads)


def test_a_workers_error_is_raised_in_the_caller(
    two_threads: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*args: object) -> int:
        raise RuntimeError("worker broke")

    venv = pursuit_v0.vector_env(N)
    monkeypatch.setattr(sw, "serve_step", broken)
    with pytest.raises(RuntimeError, match="worker broke"):
        venv.reset(seed=0)
    assert venv._w.workers is None or venv._w.workers._shared is None
    monkeypatch.undo()
    _run(venv, 1)  # new workers step it


@pytest.mark.parametrize("bad", ["-1", "nan", "inf", "fast"])
def test_a_bad_spin_setting_is_refused(bad: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(sw.SPIN_US_ENV, bad)
    with pytest.raises(ConfigError, match="PURSUIT_SPIN_US must be a finite number >= 0"):
        sw.spin_us()
    monkeypatch.setenv(sw.SPIN_US_ENV, "250")
    assert sw.spin_us() == 250.0
    monkeypatch.delenv(sw.SPIN_US_ENV)
    assert sw.spin_us() == sw.DEFAULT_SPIN_US


_FORK_CHILD = r"""
import os, sys
import numpy as np
from pursuit_env import pursuit_v0
venv = pursuit_v0.vector_env(800)
venv.reset(seed=0)
venv.step({a: np.zeros((800, 3)) for a in venv.possible_agents})  # the workers are made
pid = os.fork()
if pid == 0:
    sys.exit(0)  # a normal exit: the finalizers run in the child, on the parent's copies
_, status = os.waitpid(pid, 0)
venv.step({a: np.zeros((800, 3)) for a in venv.possible_agents})
print("child", os.waitstatus_to_exitcode(status))
"""


def test_a_forked_child_exits_normally_and_the_parent_steps_on() -> None:
    import os
    import subprocess
    import sys

    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    done = subprocess.run(
        [sys.executable, "-c", _FORK_CHILD], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("child 0")
