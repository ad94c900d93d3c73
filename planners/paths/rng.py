"""The path kernels' random numbers: xoshiro256** streams with explicit state (compiled).

The state is a ``uint64[4]`` array, seeded by SplitMix64 from a 64-bit seed and a stream number
(:func:`seed_stream`; plan k of a batch uses stream k); :func:`next_u64` advances it and
:func:`uniform01` maps an output to a double in [0, 1).  No global RNG, so the same seed gives
the same numbers in any process and on any thread.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = ["next_u64", "seed_stream", "uniform01"]


@numba.njit(cache=True, inline="always")
def _rotl(x: Any, k: int) -> Any:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@numba.njit(**LEAF)
def _splitmix64(x: Any) -> tuple[Any, Any]:
    x = x + np.uint64(0x9E3779B97F4A7C15)
    z = x
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x, z ^ (z >> np.uint64(31))


@numba.njit(**LEAF)
def seed_stream(state: np.ndarray, seed: Any, stream: Any) -> None:
    """Fill the xoshiro256** state ``uint64[4]`` from (seed, stream) with SplitMix64."""
    _, mixed = _splitmix64(np.uint64(stream))
    x = np.uint64(seed) ^ mixed
    for i in range(4):
        x, z = _splitmix64(x)
        state[i] = z


@numba.njit(**LEAF)
def next_u64(s: np.ndarray) -> Any:
    """Next output of xoshiro256** (Blackman & Vigna), advancing the state ``s`` in place."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@numba.njit(**LEAF)
def uniform01(s: np.ndarray) -> float:
    """A double uniform in [0, 1): the top 53 bits of :func:`next_u64`."""
    return float(next_u64(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
