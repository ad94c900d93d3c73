"""numpy's ``PCG64`` and ``SeedSequence``, compiled: the role vector env's per-episode seeds.

A role env's world ``i`` begins each episode as :class:`~pursuit_env.wrappers.SingleAgentEnv`
does: two seeds ``g.integers(0, 2**63 - 1, size=2)`` from the world's Generator ``g``, then
the env's reset uniforms ``np.random.Generator(np.random.PCG64(env_seed)).random(3)``: in
Python, two Generator calls and a ``SeedSequence`` per world and episode.
:func:`begin_episodes` does the same arithmetic for every resetting world in one compiled call,
bit for bit (``tests/test_pcg64.py`` compares it with
numpy on many seeds and states):

* a Generator's state is the 128-bit LCG ``state`` and ``inc`` of its ``PCG64`` bit generator,
  four uint64 ``(state_hi, state_lo, inc_hi, inc_lo)`` (:func:`state_of`, :func:`generator_of`);
* ``next_uint64`` steps the LCG (multiplier ``0x2360ED051FC65DA44385DF649FCCF645``) and returns
  the XSL-RR output of the new state; ``random()`` is ``(next_uint64 >> 11) * 2**-53``;
* ``integers`` with a 64-bit range uses Lemire's multiply-and-reject (numpy's
  ``bounded_lemire_uint64``);
* ``PCG64(seed)`` hashes ``seed``'s 32-bit words into a pool of four
  (``SeedSequence.mix_entropy``), draws four uint64 from it (``generate_state``) and seeds the
  LCG with the first two as its state and the last two as its stream.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = ["begin_episodes", "generator_of", "next_double", "seeded_state", "state_of"]

_U = np.uint64
_M32 = _U(0xFFFFFFFF)
_M64 = (1 << 64) - 1
_MULT_HI = _U(0x2360ED051FC65DA4)
_MULT_LO = _U(0x4385DF649FCCF645)
# SeedSequence's hash constants (numpy/random/bit_generator.pyx)
_INIT_A = _U(0x43B0D7E5)
_MULT_A = _U(0x931E8875)
_INIT_B = _U(0x8B51F9DD)
_MULT_B = _U(0x58F38DED)
_MIX_MULT_L = _U(0xCA01F9DD)
_MIX_MULT_R = _U(0x4973F715)
_POOL = 4
_SEED_BOUND = _U(2**63 - 2)  # integers(0, 2**63 - 1): the inclusive range of the draws


@numba.njit(**LEAF)
def _mul_hi(a: np.uint64, b: np.uint64) -> Any:  # numba: uint64
    """The high 64 bits of the 128-bit product ``a * b``."""
    s32 = _U(32)
    a_lo, a_hi = a & _M32, a >> s32
    b_lo, b_hi = b & _M32, b >> s32
    p0, p1, p2, p3 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    mid = (p0 >> s32) + (p1 & _M32) + (p2 & _M32)
    return p3 + (p1 >> s32) + (p2 >> s32) + (mid >> s32)


@numba.njit(**LEAF)
def _step(g: np.ndarray) -> None:
    """``state = state * MULT + inc`` (mod 2**128) of ``g = (state_hi, state_lo, inc_hi,
    inc_lo)``, in place."""
    sh, sl = g[0], g[1]
    hi = _mul_hi(sl, _MULT_LO) + sl * _MULT_HI + sh * _MULT_LO
    lo = sl * _MULT_LO
    new_lo = lo + g[3]
    carry = _U(1) if new_lo < lo else _U(0)
    g[0] = hi + g[2] + carry
    g[1] = new_lo


@numba.njit(**LEAF)
def next_uint64(g: np.ndarray) -> Any:  # numba: uint64
    """``PCG64``'s next 64-bit output (the LCG stepped, then XSL-RR of the new state)."""
    _step(g)
    x = g[0] ^ g[1]
    rot = g[0] >> _U(58)
    return (x >> rot) | (x << ((_U(64) - rot) & _U(63)))


@numba.njit(**LEAF)
def next_double(g: np.ndarray) -> float:
    """``Generator.random()``: a double in [0, 1) from the next 64-bit output."""
    return float(next_uint64(g) >> _U(11)) * (1.0 / 9007199254740992.0)


@numba.njit(**LEAF)
def _bounded(g: np.ndarray, rng: np.uint64) -> Any:  # numba: uint64
    """``Generator.integers`` over ``[0, rng]`` for a 64-bit ``rng`` (not 2**64 - 1): Lemire's
    multiply-and-reject, as numpy's ``bounded_lemire_uint64``."""
    excl = rng + _U(1)
    r = next_uint64(g)
    leftover = r * excl
    if leftover < excl:
        threshold = (_U(0xFFFFFFFFFFFFFFFF) - rng) % excl
        while leftover < threshold:
            r = next_uint64(g)
            leftover = r * excl
    return _mul_hi(r, excl)


@numba.njit(**LEAF)
def _hashmix(value: np.uint64, h: np.uint64, mult: np.uint64) -> tuple[Any, Any]:  # uint64s
    """SeedSequence's 32-bit hash of ``value`` with the running constant ``h``, which it
    multiplies by ``mult`` first: (hashed value, next constant).  ``mult`` is ``MULT_A`` when
    mixing the entropy into the pool and ``MULT_B`` when drawing words from it."""
    value = (value ^ h) & _M32
    h = (h * mult) & _M32
    value = (value * h) & _M32
    return value ^ (value >> _U(16)), h


@numba.njit(**LEAF)
def _mix(x: np.uint64, y: np.uint64) -> Any:  # numba: uint64
    r = (_MIX_MULT_L * x - _MIX_MULT_R * y) & _M32
    return r ^ (r >> _U(16))


@numba.njit(cache=True)
def seeded_state(seed: np.uint64, g: np.ndarray) -> None:
    """Write into ``g`` the state of ``np.random.PCG64(seed)`` for a seed below 2**64
    (``SeedSequence(seed)``: its 32-bit words hashed into a pool of four, four uint64 drawn from
    the pool, the LCG seeded with them)."""
    # the seed's 32-bit words, low first (one word below 2**32: the missing one hashes as 0)
    lo, hi = seed & _M32, seed >> _U(32)
    h = _INIT_A
    pool = np.empty(_POOL, dtype=np.uint64)
    for i in range(_POOL):
        pool[i], h = _hashmix(lo if i == 0 else (hi if i == 1 else _U(0)), h, _MULT_A)
    for i_src in range(_POOL):
        for i_dst in range(_POOL):
            if i_src != i_dst:
                v, h = _hashmix(pool[i_src], h, _MULT_A)
                pool[i_dst] = _mix(pool[i_dst], v)
    # generate_state(4, uint64): eight 32-bit words, little-endian pairs
    out = np.zeros(4, dtype=np.uint64)
    h = _INIT_B
    for k in range(8):
        v, h = _hashmix(pool[k % _POOL], h, _MULT_B)
        out[k // 2] |= v << _U(32 * (k % 2))
    # pcg64_set_seed: state 0, inc = (stream << 1) | 1, step, state += seed, step
    g[0], g[1] = _U(0), _U(0)
    g[2] = (out[2] << _U(1)) | (out[3] >> _U(63))
    g[3] = (out[3] << _U(1)) | _U(1)
    _step(g)
    lo = g[1] + out[1]
    g[0] = g[0] + out[0] + (_U(1) if lo < g[1] else _U(0))
    g[1] = lo
    _step(g)


@numba.njit(cache=True)
def begin_episodes(
    rows: np.ndarray, gens: np.ndarray, u: np.ndarray, opp_seeds: np.ndarray
) -> None:
    """For every world ``i`` in ``rows`` (int64 indices): two seeds from its Generator
    ``gens[i]`` (advanced in place) as ``integers(0, 2**63 - 1, size=2)``, the second into
    ``opp_seeds[i]``, and ``u[i] = Generator(PCG64(first)).random(3)``."""
    env = np.empty(4, dtype=np.uint64)
    for k in range(rows.shape[0]):
        i = rows[k]
        g = gens[i]
        env_seed = _bounded(g, _SEED_BOUND)
        opp_seeds[i] = np.int64(_bounded(g, _SEED_BOUND))
        seeded_state(env_seed, env)
        for j in range(3):
            u[i, j] = next_double(env)


def state_of(g: np.random.Generator) -> np.ndarray:
    """The four uint64 ``(state_hi, state_lo, inc_hi, inc_lo)`` of a ``PCG64`` Generator.

    Raises ValueError for another bit generator, or one holding a buffered 32-bit draw (which
    the compiled draws would skip)."""
    st = g.bit_generator.state
    if st.get("bit_generator") != "PCG64":
        raise ValueError(f"expected a PCG64 Generator, got {st.get('bit_generator')!r}")
    if st.get("has_uint32"):
        raise ValueError("the Generator holds a buffered 32-bit draw")
    s, inc = int(st["state"]["state"]), int(st["state"]["inc"])
    return np.array([s >> 64, s & _M64, inc >> 64, inc & _M64], dtype=np.uint64)


def generator_of(state: np.ndarray) -> np.random.Generator:
    """A ``PCG64`` Generator in the state ``(state_hi, state_lo, inc_hi, inc_lo)``."""
    bg = np.random.PCG64()
    hi, lo, ihi, ilo = (int(v) for v in state)
    bg.state = {
        "bit_generator": "PCG64",
        "state": {"state": (hi << 64) | lo, "inc": (ihi << 64) | ilo},
        "has_uint32": 0,
        "uinteger": 0,
    }
    return np.random.Generator(bg)
