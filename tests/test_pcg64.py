"""The compiled PCG64 and SeedSequence (``pursuit_env.pcg64``) against numpy, bit for bit: the
states of seeded generators, their doubles, Lemire's bounded draws (rejections included) and
the role env's per-episode seeds."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

from pursuit_env import pcg64

EDGE_SEEDS = [0, 1, 2**31, 2**32 - 1, 2**32, 2**32 + 1, 2**40, 2**63 - 2, 2**63, 2**64 - 1]


def _seeds(n: int, seed: int) -> list[int]:
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 2**32, n // 2, dtype=np.uint64)
    large = rng.integers(0, 2**64 - 1, n // 2, dtype=np.uint64, endpoint=True)
    return EDGE_SEEDS + [int(s) for s in small] + [int(s) for s in large]


def test_seeded_states_and_doubles_are_numpys() -> None:
    g = np.empty(4, dtype=np.uint64)
    for s in _seeds(3000, 0):
        pcg64.seeded_state(np.uint64(s), g)
        ref = np.random.Generator(np.random.PCG64(s))
        assert (g == pcg64.state_of(ref)).all(), s
        draws = [pcg64.next_double(g) for _ in range(5)]
        assert draws == ref.random(5).tolist(), s
        assert (g == pcg64.state_of(ref)).all(), s  # the same state after the draws


@pytest.mark.parametrize(
    "rng",
    [
        2**32,  # the smallest range numpy draws with 64-bit Lemire
        2**63 - 2,  # the role env's seeds: integers(0, 2**63 - 1)
        3 * 2**62 - 1,  # a quarter of the draws rejected
        2**64 - 2,  # nearly all accepted, the largest range Lemire takes
        12345678901234567,
    ],
)
def test_bounded_draws_are_numpys(rng: int) -> None:
    for s in _seeds(40, 1):
        g = np.empty(4, dtype=np.uint64)
        pcg64.seeded_state(np.uint64(s), g)
        ref = np.random.Generator(np.random.PCG64(s))
        ours = [int(pcg64._bounded(g, np.uint64(rng))) for _ in range(200)]
        theirs = ref.integers(0, rng, size=200, dtype=np.uint64, endpoint=True)
        assert ours == [int(v) for v in theirs], (s, rng)
        assert (g == pcg64.state_of(ref)).all()


def test_begin_episodes_is_the_single_envs_seeding() -> None:
    # SingleAgentEnv.reset: two seeds from np_random, the world's uniforms from the first
    n = 300
    rng = np.random.default_rng(2)
    gens = [seeding.np_random(int(s))[0] for s in rng.integers(0, 2**63, n)]
    states = np.stack([pcg64.state_of(g) for g in gens])
    u = np.zeros((n, 3))
    opp = np.zeros(n, dtype=np.int64)
    for _ in range(6):
        rows = np.flatnonzero(rng.random(n) < 0.6)
        before = u.copy()
        pcg64.begin_episodes(rows, states, u, opp)
        for i in rows:
            env_seed, opp_seed = (int(v) for v in gens[i].integers(0, 2**63 - 1, size=2))
            assert opp[i] == opp_seed
            assert u[i].tolist() == seeding.np_random(env_seed)[0].random(3).tolist()
        others = np.setdiff1d(np.arange(n), rows)
        np.testing.assert_array_equal(u[others], before[others])  # untouched
        for i in range(n):
            assert (states[i] == pcg64.state_of(gens[i])).all()


def test_state_round_trip_and_rejected_generators() -> None:
    g = np.random.Generator(np.random.PCG64(7))
    g.random(3)
    h = pcg64.generator_of(pcg64.state_of(g))
    assert h.random(4).tolist() == g.random(4).tolist()
    with pytest.raises(ValueError, match="expected a PCG64 Generator, got 'MT19937'"):
        pcg64.state_of(np.random.Generator(np.random.MT19937(0)))
    buffered = np.random.Generator(np.random.PCG64(0))
    buffered.integers(0, 10, dtype=np.uint32)  # a 32-bit draw keeps the other half
    with pytest.raises(ValueError, match="buffered 32-bit draw"):
        pcg64.state_of(buffered)
