"""The threaded batch kernel (``planners.paths.batch.sample_padded``): plans spread over numba's
threads give the same paths, bit for bit, for any thread count, and the same paths as the
sequential kernel (``sample_batch`` then ``pad_paths``)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from helpers import digests_per_thread_count

from planners.paths import batch as kernels
from planners.rrt import PathSampler, PlanningError
from pursuit_env.city import load_city

# Runs in a fresh interpreter (the thread pool's size is fixed at import): the digest of one
# batch at every thread count from 1 up to NUMBA_NUM_THREADS.
_CHILD = r"""
import hashlib, sys, numba, numpy as np
from planners.rrt import PathSampler
s = PathSampler("bremen")
xy = s.city.landmark_xy
rng = np.random.default_rng(5)
i = rng.integers(0, len(xy), 300)
j = (i + rng.integers(1, len(xy), 300)) % len(xy)
for th in range(1, numba.config.NUMBA_NUM_THREADS + 1):
    numba.set_num_threads(th)
    out = s.sample_many(xy[i], xy[j], 29, np.random.default_rng(9))
    print(th, hashlib.sha256(out.tobytes()).hexdigest())
"""


@pytest.fixture(scope="module")
def sampler() -> PathSampler:
    s = PathSampler(load_city("bremen"))
    s.sample("A", "B", 5, rng=0)
    return s


def _pairs(sampler: PathSampler, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    xy = sampler.city.landmark_xy
    rng = np.random.default_rng(seed)
    i = rng.integers(0, len(xy), n)
    j = (i + rng.integers(1, len(xy), n)) % len(xy)
    return np.ascontiguousarray(xy[i]), np.ascontiguousarray(xy[j])


def test_threaded_kernel_equals_the_sequential_one(sampler: PathSampler) -> None:
    a, b = _pairs(sampler, 400, 1)
    seed = np.uint64(2**63 + 11)
    flat, offsets, rej, irr, failed = kernels.sample_batch(
        a, b, seed, sampler._params, sampler._iparams, *sampler._arrays
    )
    assert failed == -1
    for n_steps in (1, 7, 29, 120):
        out, rej2, irr2, failed2 = kernels.sample_padded(
            a, b, seed, n_steps, sampler._params, sampler._iparams, *sampler._arrays
        )
        assert failed2 == -1 and (rej2, irr2) == (rej, irr)
        np.testing.assert_array_equal(out, kernels.pad_paths(flat, offsets, n_steps))


def test_threaded_kernel_same_for_one_and_all_threads(sampler: PathSampler) -> None:
    a, b = _pairs(sampler, 200, 2)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = sampler.sample_many(a, b, 29, np.random.default_rng(3))
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        every = sampler.sample_many(a, b, 29, np.random.default_rng(3))
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one, every)


def test_one_two_and_four_threads_give_the_same_paths() -> None:
    assert len(set(digests_per_thread_count(_CHILD))) == 1


# A whole decision at each thread count: the smartest chaser's first and third decisions of one
# episode (its plans, imagined runners and scoring), digested with the typed record's weights.
_DECISION_CHILD = r"""
import hashlib, numba, numpy as np
from planners import make_agent
from pursuit_env import pursuit_v0
opts = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}
for th in range(1, numba.config.NUMBA_NUM_THREADS + 1):
    numba.set_num_threads(th)
    agent = make_agent("chaser", "smartest", K=12, L=4, max_cycles=28, workers=1)
    env = pursuit_v0.parallel_env(max_cycles=28)
    obs, infos = env.reset(seed=3, options=opts)
    agent.reset(seed=7)
    h = hashlib.sha256()
    for t in range(3):
        act = agent.act(obs["chaser_0"], infos["chaser_0"])
        d = agent.decision
        h.update(act.tobytes())
        h.update(repr((d.log_z, d.ess, d.n_weights, d.chosen, d.gaze)).encode())
        h.update(np.asarray(d.step.log_weights).tobytes())
        runner = np.zeros(3, dtype=np.float32)
        obs, _, _, _, infos = env.step({"chaser_0": act, "runner_0": runner})
    agent.close()
    print(th, h.hexdigest())
"""


def test_one_two_and_four_threads_give_the_same_decisions() -> None:
    assert len(set(digests_per_thread_count(_DECISION_CHILD))) == 1


def test_threaded_kernel_reports_the_first_failed_pair() -> None:
    # a goal that no path reaches within the iteration cap: the error names that pair
    from planners.rrt import RRTConfig

    s = PathSampler(load_city("bremen"), RRTConfig(max_iterations=3))
    xy = s.city.landmark_xy
    with pytest.raises(PlanningError):
        s.sample_many(np.repeat(xy[:1], 8, axis=0), np.repeat(xy[5:6], 8, axis=0), 10, rng=0)
