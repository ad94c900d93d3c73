"""The batched env's step workers (``pursuit_env.step_workers``): the same runs as one thread
for any spin (none: every step wakes sleeping workers), spinning only after short pauses, workers that stop on close and are made again when numba's
thread count changes, a worker's error raised in the caller, and the spin's setting checked."""

from __future__ import annotations

import threading
import time

import numba
import numpy as np
import pytest

from pursuit_env import pursuit_v0
from pursuit_env import step_workers as sw
from pursuit_env import vector as vec
from pursuit_env.errors import ConfigError

pytestmark = pytest.mark.skipif(not sw.available(), reason="no sched_yield on this platform")
N = 3 * vec.MIN_WORLDS_PER_THREAD + 5  # blocks of unequal worlds on two or more threads
ALWAYS = "1e7"  # a spin of 10 s: every pause between two steps is shorter


def _run(venv: vec.PursuitVectorEnv, steps: int) -> list[np.ndarray]:
    out = list(venv.reset(seed=11)[0].values())
    rng = np.random.default_rng(12)
    for _ in range(steps):
        acts = {a: rng.uniform(-1, 1, (venv.num_envs, 3)) for a in venv.possible_agents}
        obs, rew, term, trunc, _ = venv.step(acts)
        out += [*obs.values(), *rew.values(), *term.values(), *trunc.values()]
    return out


def _threads_or_skip() -> int:
    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    if most < 2:
        pytest.skip("one numba thread on this machine")
    return most


def _one_thread_run(n: int, steps: int) -> list[np.ndarray]:
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        venv = pursuit_v0.vector_env(n, max_cycles=9)
        out = _run(venv, steps)
        assert venv._w.workers is None  # one thread: no workers
        return out
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize(("n", "spin"), [(N, "0"), (N, "50"), (N, "500"), (N, ALWAYS)])
def test_any_spin_gives_the_one_thread_run(
    n: int, spin: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    most = _threads_or_skip()
    reference = _one_thread_run(n, 25)
    monkeypatch.setenv(sw.SPIN_US_ENV, spin)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(most)
        venv = pursuit_v0.vector_env(n, max_cycles=9)
        got = _run(venv, 25)
        workers = venv._w.workers
        assert workers is not None and workers._shared is not None  # the workers stepped
        venv.close()
    finally:
        numba.set_num_threads(before)
    assert len(got) == len(reference)
    for x, y in zip(reference, got, strict=True):
        np.testing.assert_array_equal(x, y)


def test_workers_spin_only_after_short_pauses(monkeypatch: pytest.MonkeyPatch) -> None:
    _threads_or_skip()
    before = numba.get_num_threads()
    acts = {a: np.zeros((N, 3)) for a in pursuit_v0.vector_env(1).possible_agents}
    try:
        numba.set_num_threads(2)
        monkeypatch.setenv(sw.SPIN_US_ENV, ALWAYS)
        venv = pursuit_v0.vector_env(N)
        venv.reset(seed=0)
        venv.step(acts)
        ctl = venv._w.workers._shared.ctl
        assert ctl[0, 3] > 0  # _SPINS: the pause was shorter than 10 s
        venv.close()
        monkeypatch.setenv(sw.SPIN_US_ENV, "1000")
        venv = pursuit_v0.vector_env(N)
        venv.reset(seed=0)
        for _ in range(2):
            time.sleep(0.005)  # a pause of 5 ms, longer than the 1 ms spin
            venv.step(acts)
            assert venv._w.workers._shared.ctl[0, 3] == 0
        venv.close()
    finally:
        numba.set_num_threads(before)


def test_blocks_are_equal_and_at_least_the_smallest() -> None:
    venv = pursuit_v0.vector_env(N)
    arrays = (venv._w.state, venv._w.params, venv.config.arrays)
    half = -(-N // 2)
    assert sw.StepWorkers(*arrays, 2, 256).blocks() == [(0, half), (half, N)]
    assert sw.StepWorkers(*arrays, 8, 256).blocks() == [(0, 256), (256, 512), (512, 768), (768, N)]
    assert sw.StepWorkers(*arrays, 2, 1000).blocks() == [(0, N)]


def _worker_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("pursuit-step-")]


def test_close_stops_the_workers_and_a_new_thread_count_makes_new_ones() -> None:
    _threads_or_skip()
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        venv = pursuit_v0.vector_env(N)
        _run(venv, 2)
        first = venv._w.workers
        assert first is not None and first.threads == 2
        shared = first._shared
        assert shared is not None and all(t.is_alive() for t in shared.threads)
        if int(numba.config.NUMBA_NUM_THREADS) >= 3:  # type: ignore[attr-defined]
            numba.set_num_threads(3)
            _run(venv, 2)
            assert venv._w.workers is not first and venv._w.workers.threads == 3
            assert not any(t.is_alive() for t in shared.threads)  # the old ones stopped
            shared = venv._w.workers._shared
        venv.close()
        assert venv._w.workers is None
        assert not any(t.is_alive() for t in shared.threads)
    finally:
        numba.set_num_threads(before)


def test_dropping_the_env_stops_its_workers() -> None:
    _threads_or_skip()
    import gc

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        venv = pursuit_v0.vector_env(N)
        _run(venv, 1)
        shared = venv._w.workers._shared
        assert shared is not None
        del venv
        gc.collect()
        assert not any(t.is_alive() for t in shared.threads)
    finally:
        numba.set_num_threads(before)


def test_a_workers_error_is_raised_in_the_caller(monkeypatch: pytest.MonkeyPatch) -> None:
    _threads_or_skip()

    def broken(*args: object) -> int:
        raise RuntimeError("worker broke")

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        venv = pursuit_v0.vector_env(N)
        monkeypatch.setattr(sw, "serve_step", broken)
        with pytest.raises(RuntimeError, match="worker broke"):
            venv.reset(seed=0)
        assert venv._w.workers is None or venv._w.workers._shared is None
        monkeypatch.undo()
        _run(venv, 1)  # new workers step it
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize("bad", ["-1", "nan", "inf", "fast"])
def test_a_bad_spin_setting_is_refused(bad: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(sw.SPIN_US_ENV, bad)
    with pytest.raises(ConfigError, match="PURSUIT_SPIN_US must be a finite number >= 0"):
        sw.spin_us()
    monkeypatch.setenv(sw.SPIN_US_ENV, "250")
    assert sw.spin_us() == 250.0
    monkeypatch.delenv(sw.SPIN_US_ENV)
    assert sw.spin_us() == sw.DEFAULT_SPIN_US
