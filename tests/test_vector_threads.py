"""The batched env on several threads (``pursuit_env.threads.run_blocks``): the worlds' blocks
cover every world once, errors come back to the caller, and whole runs are the same, bit for
bit, for any number of threads."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest
from helpers import digests_per_thread_count

from pursuit_env import pursuit_v0
from pursuit_env import vector as vec
from pursuit_env.threads import run_blocks


def _record(n: int, block: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    seen = np.zeros(n, dtype=np.int64)
    calls: list[tuple[int, int]] = []
    lock = threading.Lock()

    def work(lo: int, hi: int) -> None:
        with lock:
            calls.append((lo, hi))
            seen[lo:hi] += 1

    run_blocks(work, n, block)
    return seen, calls


def test_run_blocks_covers_each_row_once_in_blocks() -> None:
    for n, block in [(1, 1), (10, 3), (64, 8), (65, 8), (7, 100)]:
        seen, calls = _record(n, block)
        assert (seen == 1).all(), (n, block)
        if numba.get_num_threads() == 1 or n <= block:
            assert calls == [(0, n)]  # one call in the caller's thread
        else:
            assert sorted(calls) == [(lo, min(lo + block, n)) for lo in range(0, n, block)]


def test_run_blocks_raises_a_blocks_error_after_the_others_finish() -> None:
    done: list[int] = []

    def work(lo: int, hi: int) -> None:
        if lo == 0:
            raise RuntimeError("block 0 failed")
        done.append(lo)

    with pytest.raises(RuntimeError, match="block 0 failed"):
        run_blocks(work, 40, 4)
    if numba.get_num_threads() > 1:
        assert len(done) >= 1  # the other threads went on taking blocks
    with pytest.raises(ValueError, match="block must be >= 1"):
        run_blocks(work, 4, 0)


def _raw_run(n: int, steps: int) -> list[np.ndarray]:
    venv = pursuit_v0.vector_env(n, max_cycles=12)  # short episodes: autoresets in the run
    out = list(venv.reset(seed=3)[0].values())
    rng = np.random.default_rng(4)
    for _ in range(steps):
        acts = {a: rng.uniform(-1, 1, (n, 3)) for a in venv.possible_agents}
        obs, rew, term, trunc, infos = venv.step(acts)
        out += list(obs.values()) + list(rew.values()) + list(term.values())
        out += list(trunc.values()) + [infos["runner_0"]["position"]]
    return out


def _role_run(n: int, steps: int) -> list[np.ndarray]:
    env = pursuit_v0.vector_env(n, role="chaser", opponent="scripted", max_cycles=12)
    out = [env.reset(seed=5)[0]]
    rng = np.random.default_rng(6)
    for _ in range(steps):
        obs, rew, term, trunc, infos = env.step(rng.uniform(-1, 1, (n, 3)))
        out += [obs, rew, term, trunc, infos["position"]]
    return out


def _assert_same(one: list[np.ndarray], other: list[np.ndarray]) -> None:
    assert len(one) == len(other)
    for x, y in zip(one, other, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("run", [_raw_run, _role_run])
def test_one_and_all_threads_give_the_same_runs(run: object) -> None:
    n = 2 * vec.MIN_WORLDS_PER_THREAD + 37  # two uneven blocks on two threads
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = run(n, 30)  # type: ignore[operator]
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        every = run(n, 30)  # type: ignore[operator]
    finally:
        numba.set_num_threads(before)
    _assert_same(one, every)


def test_blocks_of_few_worlds_give_the_same_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # with blocks of 8 worlds, a run of 61 worlds is split on every thread count above one
    reference = _raw_run(61, 20)
    monkeypatch.setattr(vec, "MIN_WORLDS_PER_THREAD", 8)
    _assert_same(reference, _raw_run(61, 20))


_CHILD = r"""
import hashlib, numba, numpy as np
from pursuit_env import pursuit_v0
n = 1100  # four blocks of 275 worlds on four threads
for th in range(1, numba.config.NUMBA_NUM_THREADS + 1):
    numba.set_num_threads(th)
    venv = pursuit_v0.vector_env(n, max_cycles=10)
    h = hashlib.sha256(venv.reset(seed=1)[0]["chaser_0"].tobytes())
    rng = np.random.default_rng(2)
    for _ in range(25):
        obs, rew, term, trunc, _ = venv.step(
            {a: rng.uniform(-1, 1, (n, 3)) for a in venv.possible_agents}
        )
        for x in (*obs.values(), *rew.values(), *term.values(), *trunc.values()):
            h.update(x.tobytes())
    print(th, h.hexdigest())
"""


def test_one_to_four_threads_give_the_same_runs() -> None:
    assert len(set(digests_per_thread_count(_CHILD))) == 1


def _step_in_child(q: object) -> None:
    venv = pursuit_v0.vector_env(2 * vec.MIN_WORLDS_PER_THREAD)
    venv.reset(seed=1)
    for _ in range(3):
        venv.step({a: np.zeros((venv.num_envs, 3)) for a in venv.possible_agents})
    q.put(venv.num_envs)  # type: ignore[attr-defined]


def test_a_forked_child_steps_the_env_after_its_parent_did() -> None:
    """The reason for Python threads over numba's OpenMP prange: a child forked after the
    parent stepped the env (on its threads) can step one itself (Gymnasium's AsyncVectorEnv
    forks on Linux)."""
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():
        pytest.skip("no fork on this platform")
    venv = pursuit_v0.vector_env(2 * vec.MIN_WORLDS_PER_THREAD)
    venv.reset(seed=0)
    venv.step({a: np.zeros((venv.num_envs, 3)) for a in venv.possible_agents})
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    child = ctx.Process(target=_step_in_child, args=(q,))
    child.start()
    child.join(120)
    assert child.exitcode == 0
    assert q.get(timeout=5) == venv.num_envs


def test_no_threading_layer_steps_on_one_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where numba cannot load a threading layer (NUMBA_THREADING_LAYER naming one that is not
    installed), the env steps all its worlds in the caller's thread, the same run."""
    from pursuit_env import threads

    reference = _raw_run(2 * vec.MIN_WORLDS_PER_THREAD, 5)

    def no_layer() -> int:
        raise ValueError("No threading layer could be loaded.")

    monkeypatch.setattr(threads.numba, "get_num_threads", no_layer)
    assert threads.thread_count() == 1
    calls = []
    threads.run_blocks(lambda lo, hi: calls.append((lo, hi)), 100, 10)
    assert calls == [(0, 100)]
    _assert_same(reference, _raw_run(2 * vec.MIN_WORLDS_PER_THREAD, 5))


def test_the_pool_fallback_gives_the_same_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where the platform has no step workers (no ``sched_yield``), the blocks go to the
    threads' pool (``run_blocks``): the same runs as one thread."""
    n = 2 * vec.MIN_WORLDS_PER_THREAD + 37
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _raw_run(n, 20)
        monkeypatch.setattr(vec, "step_workers_available", lambda: False)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        venv = pursuit_v0.vector_env(n)
        venv.reset(seed=0)
        assert venv._w.workers is None  # stepped on the pool
        pool = _raw_run(n, 20)
    finally:
        numba.set_num_threads(before)
    _assert_same(one, pool)


# -- planner opponents of the role env, world by world on the threads ---------------------------
def _planner_run(n: int, steps: int) -> tuple[list[np.ndarray], int]:
    """A run of the runner against the smart opponent (a small budget, a wide cone so that
    detections end episodes at different steps), and how many steps began with an earlier
    world resetting while a later one acted (where a world's row and its rank differ)."""
    venv = pursuit_v0.vector_env(
        n,
        role="runner",
        opponent="smart",
        opponent_options={"K": 8, "L": 2},
        max_cycles=8,
        fov_deg=300.0,
    )
    out = list(venv.reset(seed=4))
    rng = np.random.default_rng(5)
    mixed = 0
    done = np.zeros(n, dtype=bool)
    for _ in range(steps):
        resetting = np.flatnonzero(done)
        acting = np.flatnonzero(~done)
        mixed += int(resetting.size > 0 and acting.size > 0 and acting.max() > resetting.min())
        obs, rew, term, trunc, _ = venv.step(rng.uniform(-1, 1, (n, 3)))
        out.extend((obs, rew, term, trunc))
        done = term | trunc
    venv.close()
    return [x for x in out if isinstance(x, np.ndarray)], mixed


def test_planner_opponents_act_in_parallel_with_the_same_runs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Planner opponents that share nothing (``parallel_safe``) act a world at a time on every
    thread, each on one numba thread: the run is the one of one thread, and of the agents acting
    one by one; the caller's numba thread count is left as it was."""
    from planners.agents import make_agent

    assert make_agent("chaser", "smart").parallel_safe
    assert not make_agent("chaser", "smart", rrt_backend="ompl").parallel_safe
    assert not make_agent("chaser", "smart", workers=2).parallel_safe
    before = numba.get_num_threads()
    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    try:
        numba.set_num_threads(1)
        one, mixed = _planner_run(4, 16)
        numba.set_num_threads(most)  # (more than NUMBA_NUM_THREADS would be refused)
        blocks: list[int] = []
        real = vec.run_blocks

        def counting(work, n, block):  # type: ignore[no-untyped-def]
            blocks.append(n)
            return real(work, n, block)

        monkeypatch.setattr(vec, "run_blocks", counting)
        every, _ = _planner_run(4, 16)
        assert numba.get_num_threads() == most
    finally:
        numba.set_num_threads(before)
    if most >= 2:
        assert blocks and max(blocks) == 4  # the four worlds' agents went to the threads
    assert mixed > 0  # a world acted after an earlier one that was resetting
    _assert_same(one, every)


class _Failing:
    """An agent that may act in parallel and fails in the worlds of ``bad``."""

    parallel_safe = True

    def __init__(self, i: int, bad: tuple[int, ...]) -> None:
        self.i, self.bad = i, bad

    def reset(self, seed: object = None) -> None:
        pass

    def act(self, obs: np.ndarray, info: object = None) -> np.ndarray:
        if self.i in self.bad:
            raise RuntimeError(f"world {self.i}")
        return np.zeros(3, dtype=np.float32)


def test_parallel_opponents_raise_the_first_world_s_error() -> None:
    venv = pursuit_v0.vector_env(4, role="chaser", opponent=lambda i: _Failing(i, (2, 1)))
    assert venv._opp.parallel
    shared = _Failing(0, ())
    assert not pursuit_v0.vector_env(2, role="chaser", opponent=lambda i: shared)._opp.parallel
    venv.reset(seed=0)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        with pytest.raises(RuntimeError, match="world 1"):
            venv.step(np.zeros((4, 3), dtype=np.float32))
    finally:
        numba.set_num_threads(before)
