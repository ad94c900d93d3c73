"""Stateful fuzzing of every env form with Hypothesis (``RuleBasedStateMachine``).

One machine drives, interleaved, the parallel env, the AEC env, the batched vector env (raw
multi-agent form) and its role form (a Gymnasium ``VectorEnv``) through random sequences of
construction, ``reset`` (with and without seed and options), ``step``, ``render``
(``render_mode="rgb_array"``; human mode is not fuzzed), ``close`` and a few attribute calls,
with valid and invalid input: NaN, +-inf, huge values, wrong shapes, wrong dtypes (ints, bools,
objects, strings, complex, datetimes, None), missing and unknown agents, non-dict actions,
steps before reset and after the episode ended, bad reset options.  Properties:

* only the project's typed errors escape (:data:`TYPED`; anything else fails the test);
* every input the docstrings call valid is accepted and every one they call invalid is
  rejected (with the documented error class);
* a rejected call changes nothing: ``state()`` (vector envs: their state arrays, last
  observations, autoreset flags and random streams), the agent list, trails; and a *twin* env
  that receives only the accepted calls returns exactly what the fuzzed env returns (so no
  hidden state, such as a random stream, was touched either);
* after every accepted call: no agent inside a building or outside the bounds, the step
  counter ``t`` is 0 after a reset and grows by exactly one per step of its world, never past
  ``max_cycles``, truncation comes exactly at ``t == max_cycles`` (never with termination), and
  every observation (and ``state()``) is inside its space.

Inputs whose handling is a known bug are listed in :data:`KNOWN_BUGS`: the machine does not
generate them, and each has a minimal ``xfail(strict=True)`` test at the end of this file.
When a bug is fixed its test XPASSes, which fails the suite: then delete the entry, and the
machine fuzzes that input too.

``test_fuzz_short`` (default suite) is derandomized; ``test_fuzz_long`` (``-m slow``) runs
random machines until the fuzzed envs have taken >= 100,000 calls and prints the counts.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import math
import time
import types
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils import seeding as gym_seeding
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    rule,
    run_state_machine_as_test,
)
from pettingzoo.utils.env_logger import EnvLogger

from pursuit_env import (
    ActionTypeError,
    CityError,
    ConfigError,
    InvalidActionError,
    InvalidOptionError,
    PursuitEnvError,
    RenderError,
    StepOrderError,
    load_city,
    pursuit_v0,
)
from pursuit_env.config import AGENTS, CHASER, DEFAULT_SPEED, RUNNER
from pursuit_env.opponents import UnknownOpponentError
from pursuit_env.state import OBS_T, ST_T

# the project's own error types: the only exceptions any env call may raise
TYPED = (PursuitEnvError, RenderError, CityError, UnknownOpponentError)

KNOWN_BUGS: frozenset[str] = frozenset(
    # each entry: a comment saying which inputs it excludes, and a `known` xfail test below;
    # none at present
)

CALLS: collections.Counter[tuple[str, str, str]] = collections.Counter()
EVENTS: collections.Counter[str] = collections.Counter()  # situations reached (for the report)
NAMES = tuple("ABCDEFGHIJ")  # the Bremen landmarks
ERR_VALUE, ERR_TYPE, ERR_ORDER = InvalidActionError, ActionTypeError, StepOrderError


def fuzzed_calls() -> int:
    """Calls taken by the fuzzed envs (not their twins)."""
    return sum(n for (form, _, _), n in CALLS.items() if form != "twin")


def call(form: str, method: str, fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """One env call: ``(result, None)`` or ``(None, typed_error)``; any other exception
    propagates (a failure)."""
    try:
        out = fn(*args, **kwargs)
    except TYPED as exc:
        CALLS[form, method, type(exc).__name__] += 1
        return None, exc
    CALLS[form, method, "ok"] += 1
    return out, None


def twin(method: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
    """A call to a twin env, which only ever gets calls the fuzzed env accepted."""
    CALLS["twin", method, "ok"] += 1
    return fn(*args, **kwargs)


def assert_rejected(err: Any, expected: set[type]) -> None:
    assert err is not None, f"accepted, expected one of {sorted(c.__name__ for c in expected)}"
    assert isinstance(err, tuple(expected)), f"{err!r}, expected one of {expected}"


def assert_accepted(err: Any) -> None:
    assert err is None, f"a valid call was rejected: {err!r}"


def assert_same(a: Any, b: Any, path: str = "") -> None:
    """Exact equality of nested results (dicts, sequences, arrays, scalars; NaN == NaN)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), f"{path}: keys {list(a)} != {list(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), f"{path}: {a!r} != {b!r}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{path}: {type(b)}"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{path}: {a.dtype}{a.shape} vs {b}"
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a.ravel(), b.ravel(), strict=True)):
                assert_same(x, y, f"{path}[{i}]")
        else:
            assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), f"{path}: {a} != {b}"
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), path
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"


def check_positions(city: Any, pos: np.ndarray) -> None:
    """No agent inside a building or outside the bounds (``pos (..., 2)``)."""
    pos = np.asarray(pos)
    inside = city.in_building(pos)
    assert not inside.any(), f"agent inside a building: {pos[inside]}"
    assert city.in_bounds(pos).all(), f"agent out of bounds: {pos}"


def rng_state(g: Any) -> Any:
    return None if g is None else g.bit_generator.state


# -- inputs ----------------------------------------------------------------------------------
# Every input is built from one Hypothesis draw, a seed, by a numpy Generator (the failing
# example still prints the input itself): a handful of draws per call keeps the long run's
# 100,000 calls affordable.  Numbers in the box are uniform, a quarter of them edge values
# (+-1: velocities of norm up to sqrt 2, which are rescaled; -0.0; subnormals).
seeds = st.integers(0, 2**32 - 1)
SPECIAL_UNIT = np.array(
    [-1.0, -0.0, 0.0, 1.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1 - 2**-53, -1 + 2**-53]
)
with np.errstate(over="ignore"):
    F16_OVERFLOW = np.array([7e4, 0.0, 0.0]).astype(np.float16)  # [inf, 0, 0]
BAD_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.0000001, -1.5, 7.0, 2.0**63]
OK_FLOAT_DTYPES = [np.float64, np.float32, np.float16, np.longdouble]
OK_INT_DTYPES = [np.int8, np.int16, np.int32, np.int64]
OK_UINT_DTYPES = [np.uint8, np.uint16, np.uint64]
CONTAINERS = ["array", "array", "array", "list", "tuple", "strided", "readonly"]


def pick(rng: np.random.Generator, options: Any) -> Any:
    return options[int(rng.integers(len(options)))]


def unit_values(rng: np.random.Generator, size: int) -> np.ndarray:
    values = rng.uniform(-1.0, 1.0, size)
    special = rng.random(size) < 0.25
    values[special] = rng.choice(SPECIAL_UNIT, int(special.sum()))
    return values


def ok_values(rng: np.random.Generator, shape: tuple[int, ...]) -> Any:
    """Values in the box, as one of the accepted real numeric containers of ``shape``."""
    size = int(np.prod(shape))
    ints = rng.random() < 0.3
    values = rng.integers(-1, 2, size) if ints else unit_values(rng, size)
    how = pick(rng, CONTAINERS)
    if how in ("list", "tuple"):
        out = values.reshape(shape).tolist()
        return tuple(out) if how == "tuple" and len(shape) == 1 else out
    if ints:
        nonneg = bool((values >= 0).all())
        dtype = pick(rng, OK_INT_DTYPES + (OK_UINT_DTYPES if nonneg else []))
    else:
        dtype = pick(rng, OK_FLOAT_DTYPES)
    arr = values.astype(dtype).reshape(shape)
    if how == "strided":  # a non-contiguous view
        wide = np.zeros((*shape[:-1], 2 * shape[-1]), dtype=dtype)
        wide[..., ::2] = arr
        return wide[..., ::2]
    if how == "readonly":
        arr.setflags(write=False)
    return arr


def _bad_dtype_values(shape: tuple[int, ...]) -> list[Any]:
    n = int(np.prod(shape))
    half = np.full(shape, 0.5)
    return [
        np.full(shape, "a"),
        np.full(shape, "0.5").tolist(),
        half.astype(object),
        np.ones(shape, dtype=bool),
        half.astype(complex),
        np.ones(shape, dtype="datetime64[s]"),
        np.ones(shape, dtype="timedelta64[s]"),
        np.full(shape, b"x"),
        None,
        "up",
        b"abc",
        {"vx": 0.0},
        {0.0, 1.0, 2.0},
        [0.0] * (n - 1) + [None],
        [2**64] + [0] * (n - 1),  # beyond uint64: an object array
        (x for x in [0.0, 0.0, 0.0]),
        [0.1, "0.2", 0.3],
    ]


BAD_DTYPES = {3: _bad_dtype_values((3,))}
BAD_SHAPE_ACTIONS = [np.zeros(shape) for shape in [(), (0,), (1,), (2,), (4,), (1, 3), (3, 1)]]
BAD_SHAPE_ACTIONS += [0.5, 1, [0.0, 0.0], [0.0] * 4, [[0.0, 0.0, 0.0]], np.zeros((2, 3))]
RAGGED = [[0.1, [0.2, 0.3], 0.0], [[0.0], [0.0, 1.0], 0.0]]


def agent_action(rng: np.random.Generator, p_bad: float) -> tuple[Any, type | None]:
    """One agent's action and the error it must raise (None: valid)."""
    if rng.random() >= p_bad:
        return ok_values(rng, (3,)), None
    kind = pick(rng, ["value", "value", "shape", "dtype", "ragged"])
    if kind == "value":
        how = pick(rng, ["array", "array", "list", "f16", "uint64", "int"])
        base = unit_values(rng, 3)
        base[rng.integers(3)] = pick(rng, BAD_NUMBERS)
        if how == "f16":
            return F16_OVERFLOW.copy(), ERR_VALUE
        if how == "uint64":
            return np.array([2**63, 0, 0], dtype=np.uint64), ERR_VALUE
        if how == "int":
            return [0, pick(rng, [2, -2, 10**18]), 0], ERR_VALUE
        return (base.tolist() if how == "list" else base), ERR_VALUE
    if kind == "shape":
        return pick(rng, BAD_SHAPE_ACTIONS), ERR_VALUE
    if kind == "ragged":
        return pick(rng, RAGGED), ERR_VALUE
    return pick(rng, BAD_DTYPES[3]), ERR_TYPE


def action_dict(rng: np.random.Generator, p_bad: float) -> tuple[Any, set[type]]:
    """An action dict of the single env (or something else) and the errors it may raise
    (empty: valid)."""
    acts = {a: agent_action(rng, p_bad) for a in AGENTS}
    expected = {e for _, e in acts.values() if e is not None}
    values = {a: v for a, (v, _) in acts.items()}
    if rng.random() >= p_bad:
        how = pick(rng, ["dict", "dict", "reversed", "proxy", "ordered"])
        if how == "reversed":
            return dict(reversed(list(values.items()))), expected
        if how == "proxy":
            return types.MappingProxyType(values), expected
        if how == "ordered":
            return collections.OrderedDict(values), expected
        return values, expected
    # a wrong key set is an InvalidActionError; the values present may be checked first
    expected = {ERR_VALUE, *expected}
    c, r = values[CHASER], values[RUNNER]
    return pick(
        rng,
        [
            {RUNNER: r},
            {CHASER: c},
            {},
            {**values, "referee_0": c},
            {**values, "": 0},
            {CHASER: c, "runner_1": r},
            {0: c, RUNNER: r},
            None,
            0,
            "chaser_0",
            [c, r],
            np.zeros((2, 3)),
        ],
    ), expected


def batch_action(
    rng: np.random.Generator, n: int, p_bad: float
) -> tuple[Any, type | None, np.ndarray]:
    """One agent's ``(n, 3)`` batch, the error it must raise whatever the worlds do (None:
    none) and the worlds whose row has a bad value (an error only if that world steps)."""
    no_rows = np.zeros(n, dtype=bool)
    if rng.random() >= p_bad:
        return ok_values(rng, (n, 3)), None, no_rows
    kind = pick(rng, ["value", "value", "value", "shape", "dtype", "ragged"])
    if kind == "value":
        arr = unit_values(rng, 3 * n).reshape(n, 3)
        rows = rng.random(n) < 0.5
        rows[rng.integers(n)] = True
        for k in np.flatnonzero(rows):
            arr[k, rng.integers(3)] = pick(rng, BAD_NUMBERS)
        return (arr.tolist() if rng.random() < 0.3 else arr), None, rows
    if kind == "shape":
        shape = pick(rng, [(3,), (n,), (n, 2), (n, 4), (n + 1, 3), (n, 3, 1), (1, n, 3), ()])
        return np.zeros(shape), ERR_VALUE, no_rows
    if kind == "ragged":
        return [[0.0, 0.0, 0.0]] * (n - 1) + [[0.0, [0.0, 1.0], 0.0]], ERR_VALUE, no_rows
    if (n, 3) not in BAD_DTYPES:
        BAD_DTYPES[n, 3] = _bad_dtype_values((n, 3))
    return pick(rng, BAD_DTYPES[n, 3]), ERR_TYPE, no_rows


def vector_actions(rng: np.random.Generator, n: int, p_bad: float) -> tuple[Any, Any, set[type]]:
    """Actions of the raw vector env, the per-agent parts and the errors of the key set."""
    acts = [batch_action(rng, n, p_bad) for _ in AGENTS]
    values = {a: v[0] for a, v in zip(AGENTS, acts, strict=True)}
    if rng.random() >= p_bad:
        return values, acts, set()
    c, r = values[CHASER], values[RUNNER]
    bad = pick(rng, [{RUNNER: r}, {CHASER: c}, {}, {**values, "referee_0": c}, [c, r], None])
    return bad, acts, {ERR_VALUE}


def role_actions(
    rng: np.random.Generator, n: int, agent: str, p_bad: float
) -> tuple[Any, Any, set[type]]:
    value, err, rows = batch_action(rng, n, p_bad)
    if p_bad and rng.random() < p_bad / 3:  # the multi-agent dict form: wrong here
        value, err = {agent: value}, ERR_TYPE
    return value, [(value, err, rows)], set()


OPTION_KEYS = ["chaser_start", "runner_start", "runner_goal"]


def reset_options(rng: np.random.Generator) -> tuple[Any, bool]:
    """Reset options and whether they are valid."""
    how = pick(rng, ["none", "empty", "names", "names", "extra", "bad", "not_map"])
    if how == "none":
        return None, True
    if how == "empty":
        return {}, True
    keys = [k for k in OPTION_KEYS if rng.random() < 0.5]
    opts = {k: pick(rng, [*NAMES, None]) for k in keys}
    if how == "names":
        return opts, True
    if how == "extra":
        return {**opts, pick(rng, ["foo", "seed", "Runner_goal"]): 1}, True
    if how == "bad":
        bad = pick(rng, ["Z", "", "a", " A", 3, 3.0, b"A", ["A"], True])
        return {**opts, pick(rng, OPTION_KEYS): bad}, False
    return pick(rng, [[], ["A"], "A", 0, False, ("chaser_start", "A")]), False


def valid_seed(rng: np.random.Generator, n: int | None) -> Any:
    """A valid seed (None included); ``n``: of a vector env of ``n`` worlds."""

    def single() -> Any:
        return int(rng.integers(2**32)) if rng.random() < 0.8 else int(rng.integers(2**62)) ** 2

    how = pick(rng, ["none", "int", "int"] + (["np", "list"] if n else []))
    if how == "none":
        return None
    if how == "int":
        return single()
    if how == "np":
        return np.int64(rng.integers(2**62))
    return [None if rng.random() < 0.3 else single() for _ in range(n)]


def invalid_seed(rng: np.random.Generator, n: int | None) -> Any:
    """A seed that must be rejected (with a typed error)."""
    bad = [-1, -(2**40), 1.5, "7", math.nan]
    if n is None:
        return pick(rng, [*bad, [1, 2]])
    return pick(rng, [*bad, list(range(n + 1)), [*range(n - 1), pick(rng, bad)]])


# seeds that may be accepted or rejected (with a typed error): bools are ints to Python,
# numpy integers are not Python ints to Gymnasium's seeding
EITHER_SEEDS = [True, False, np.int64(3), np.uint8(1)]


def reset_call(rng: np.random.Generator, n: int | None) -> tuple[dict[str, Any], Any, bool]:
    """Keywords of a reset call, whether the seed is valid (True), invalid (False) or either
    (None), and whether the options are valid."""
    seed_ok: bool | None = True
    seed = valid_seed(rng, n)
    options, options_ok = reset_options(rng)
    how = pick(rng, ["none", "seed", "both", "both"])
    if rng.random() < 0.15:  # drawn last: the draws above do not depend on it
        seed_ok = None if rng.random() < 0.5 else False
        seed = invalid_seed(rng, n) if seed_ok is False else pick(rng, EITHER_SEEDS)
    if how == "none":
        return {}, True, True
    if how == "seed":
        return {"seed": seed}, seed_ok, True
    return {"seed": seed, "options": options}, seed_ok, options_ok


def reset_rejected(err: Any, seed_ok: bool | None, options_ok: bool) -> bool:
    """Check a reset's outcome against its input; True if it was (rightly) rejected."""
    seed = {True: "valid", None: "either", False: "invalid"}[seed_ok]
    outcome = "accepted" if err is None else "rejected"
    EVENTS[f"reset: {seed} seed, {'valid' if options_ok else 'invalid'} options, {outcome}"] += 1
    if seed_ok is None and err is not None and options_ok:
        assert_rejected(err, {PursuitEnvError})
        return True
    expected = set() if options_ok else {InvalidOptionError}
    if seed_ok is False:
        expected.add(PursuitEnvError)
    if seed_ok is None and not options_ok:
        expected.add(PursuitEnvError)
    if expected:
        assert_rejected(err, expected)
        return True
    assert_accepted(err)
    return False


def fully_seeded(seed: Any) -> bool:
    """Does this (valid) seed fix every world's random stream?"""
    if seed is None:
        return False
    if isinstance(seed, list):
        return all(s is not None for s in seed)
    return True


def drawn(make: Any, *args: Any) -> st.SearchStrategy[Any]:
    """``make(rng, *args)`` with a Generator seeded by one Hypothesis draw."""
    return seeds.map(lambda s: make(np.random.default_rng(s), *args))


CITY = load_city("bremen")  # a shared City: building one (validating it) takes ~10 ms
configs = st.fixed_dictionaries(
    {
        "city": st.sampled_from([CITY] * 15 + ["bremen"]),
        "max_cycles": st.sampled_from([1, 2, 3, 4, 6, 10, 28]),
        "speed": st.sampled_from([DEFAULT_SPEED, 0.2, 1.5, 1e-4]),
        "fov_deg": st.sampled_from([45.0, 10.0, 180.0, 360.0, 360.0]),  # 360: detections
        "view_range": st.sampled_from([math.inf, 0.25]),
        "runner_observes_chaser": st.booleans(),
        "chaser_gaze": st.sampled_from(["action", "oracle"]),
        "detection": st.sampled_from([True, True, False]),
        "goal_reward": st.sampled_from([0.0, 1.0, -2.5]),
    }
)

BAD_CONSTRUCTIONS: list[tuple[str, dict[str, Any], str | None]] = [
    # (form, keywords, KNOWN_BUGS entry that excludes it)
    ("parallel", {"max_cycles": 0}, None),
    ("parallel", {"speed": math.nan}, None),
    ("parallel", {"render_mode": "ansi"}, None),
    ("parallel", {"city": "atlantis"}, None),
    ("aec", {"fov_deg": 0.0}, None),
    ("aec", {"chaser_gaze": "psychic"}, None),
    ("vector", {"num_envs": 0}, None),
    ("vector", {"num_envs": 2.5}, None),
    ("vector", {"num_envs": 2, "render_mode": "rgb_array"}, None),
    ("vector", {"num_envs": 2, "autoreset_mode": "Disabled"}, None),
    ("role", {"num_envs": 2, "role": "chaser", "opponent": "nobody"}, None),
    ("role", {"num_envs": 2, "role": "runner", "render_mode": "rgb_array"}, None),
    ("vector", {"num_envs": 2, "autoreset_mode": "sometimes"}, None),
    ("role", {"num_envs": 2, "role": "referee"}, None),
    ("parallel", {"render_size": "big"}, None),
    ("parallel", {"render_mode": "rgb_array", "render_size": 8}, None),
]


# -- the four env forms ----------------------------------------------------------------------
class ParallelForm:
    """The parallel env, its model (started, live, t) and its twin (None: not in lockstep)."""

    form = "parallel"

    def __init__(self, cfg: dict[str, Any], render_size: int) -> None:
        self.cfg = cfg
        self.render_size = render_size
        self.new()

    def make(self) -> Any:
        return pursuit_v0.parallel_env(
            render_mode="rgb_array", render_size=self.render_size, **self.cfg
        )

    def new(self) -> None:
        self.env, err = call(self.form, "new", self.make)
        assert_accepted(err)
        self.twin: Any = None
        self.started = False
        self.live = False
        self.t = 0

    @property
    def raw(self) -> Any:
        return self.env

    def snapshot(self) -> Any:
        raw = self.raw
        world = raw._world
        return (
            list(raw.agents),
            raw.max_cycles,
            None if world is None else tuple(world),
            None if world is None else raw.state(),
            [list(trail) for trail in raw._screen.trails],
            # np_random is made from OS entropy on first use: made now or later is the same
            rng_state(raw.np_random),
        )

    # invariants after an accepted call
    def check_world(self) -> None:
        raw = self.raw
        world = raw.world
        assert world.t == self.t, f"t = {world.t}, expected {self.t}"
        assert 0 <= world.t <= raw.max_cycles
        check_positions(raw.city, world.positions)
        state = raw.state()
        assert state[ST_T] == self.t
        assert raw.state_space.contains(state), state

    def check_obs(self, obs: dict[str, np.ndarray]) -> None:
        assert list(obs) == list(AGENTS)
        for a in AGENTS:
            space = self.raw.observation_space(a)
            assert space.contains(obs[a]), (a, obs[a], space)
            assert obs[a][OBS_T] == self.t

    def check_flags(self, term: bool, trunc: bool) -> None:
        assert type(term) is bool and type(trunc) is bool
        assert not (term and trunc)
        assert trunc == (not term and self.t >= self.raw.max_cycles), (self.t, term, trunc)

    # calls
    def reset(self, kwargs: dict[str, Any], seed_ok: bool | None, options_ok: bool) -> None:
        before = self.snapshot()
        out, err = call(self.form, "reset", self.env.reset, **kwargs)
        if reset_rejected(err, seed_ok, options_ok):
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        self.started, self.live, self.t = True, True, 0
        obs, infos = out
        self.check_obs(obs)
        assert all(infos[a]["step"] == 0 for a in AGENTS)
        assert self.env.agents == list(AGENTS)
        self.check_world()
        self.sync_reset(kwargs, out)

    def sync_reset(self, kwargs: dict[str, Any], out: Any) -> None:
        if self.twin is None and fully_seeded(kwargs.get("seed")):
            self.twin = self.make()
            self.twin.max_cycles = self.env.max_cycles
        if self.twin is not None:
            assert_same(out, twin("reset", self.twin.reset, **kwargs))

    def step(self, actions: Any, expected: set[type]) -> None:
        before = self.snapshot()
        out, err = call(self.form, "step", self.env.step, actions)
        if not self.live:  # before reset, or after the episode ended
            when = "after the end" if self.started else "before reset"
            EVENTS[f"{self.form}: step {when}"] += 1
            expected = {ERR_ORDER}
        if expected:
            assert_rejected(err, expected)
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        self.t += 1
        obs, rewards, terms, truncs, infos = out
        ended = "terminated" if terms[CHASER] else "truncated" if truncs[CHASER] else "step"
        EVENTS[f"{self.form}: {ended}"] += 1
        self.check_obs(obs)
        assert terms[CHASER] == terms[RUNNER] and truncs[CHASER] == truncs[RUNNER]
        self.check_flags(terms[CHASER], truncs[CHASER])
        assert all(math.isfinite(r) for r in rewards.values())
        assert all(infos[a]["step"] == self.t for a in AGENTS)
        self.live = not (terms[CHASER] or truncs[CHASER])
        assert self.env.agents == (list(AGENTS) if self.live else [])
        self.check_world()
        if self.twin is not None:
            assert_same(out, twin("step", self.twin.step, actions))

    def render(self, args: tuple[Any, ...], ok: bool) -> None:
        before = self.snapshot()
        frame, err = call(self.form, "render", self.env.render, *args)
        if not self.started or not ok:
            assert_rejected(err, {StepOrderError} if ok else {PursuitEnvError})
        else:
            assert_accepted(err)
            assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
            assert frame.ndim == 3 and frame.shape[2] == 3
            assert max(frame.shape[:2]) == self.render_size, frame.shape
            if self.twin is not None:
                assert_same(frame, twin("render", self.twin.render, *args))
        assert_same(before, self.snapshot())

    def close(self) -> None:
        before = self.snapshot()
        _, err = call(self.form, "close", self.env.close)
        assert_accepted(err)
        assert_same(before, self.snapshot())
        if self.twin is not None:
            twin("close", self.twin.close)

    def set_max_cycles(self, value: Any, ok: bool) -> None:
        before = self.snapshot()

        def assign() -> None:
            self.env.max_cycles = value

        _, err = call(self.form, "max_cycles", assign)
        if self.live or not ok:
            assert_rejected(err, {StepOrderError} if self.live else {ConfigError})
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        assert self.raw.max_cycles == int(value)
        assert self.raw.observation_space(CHASER).high[OBS_T] == int(value)
        if self.twin is not None:
            self.twin.max_cycles = value

    def spaces(self, agent: str) -> None:
        for method in (self.raw.observation_space, self.raw.action_space):
            space, err = call(self.form, "space", method, agent)
            if agent in AGENTS:
                assert_accepted(err)
                assert isinstance(space, gymnasium.spaces.Box)
            else:
                assert_rejected(err, {PursuitEnvError})

    def state(self) -> None:
        s, err = call(self.form, "state", self.env.state)
        if not self.started:
            assert_rejected(err, {StepOrderError})
        else:
            assert_accepted(err)
            assert s.shape == (10,) and s[ST_T] == self.t


class AECForm(ParallelForm):
    """The AEC env (chaser, then runner; both done together, then removed by None steps)."""

    form = "aec"

    def make(self) -> Any:
        return pursuit_v0.env(render_mode="rgb_array", render_size=self.render_size, **self.cfg)

    def new(self) -> None:
        super().new()
        self.pending: set[type] = set()  # errors of the chaser's stored action

    @property
    def raw(self) -> Any:
        return self.env.unwrapped

    def snapshot(self) -> Any:
        base = super().snapshot()
        if not self.started:
            return base
        e = self.env
        return (
            base,
            list(e.agents),
            e.agent_selection,
            dict(e.terminations),
            dict(e.truncations),
            dict(e.rewards),
            sorted(e.env._actions),
        )

    def check_aec_obs(self) -> None:
        for a in self.env.agents:
            obs = self.env.observe(a)
            assert self.raw.observation_space(a).contains(obs), (a, obs)
            assert obs[OBS_T] == self.t
        if self.env.agents:
            obs, reward, term, trunc, info = self.env.last()
            assert math.isfinite(reward) and info["step"] == self.t

    def reset(self, kwargs: dict[str, Any], seed_ok: bool | None, options_ok: bool) -> None:
        before = self.snapshot()
        out, err = call(self.form, "reset", self.env.reset, **kwargs)
        if reset_rejected(err, seed_ok, options_ok):
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        assert out is None
        self.started, self.live, self.t, self.pending = True, True, 0, set()
        assert self.env.agents == list(AGENTS) and self.env.agent_selection == CHASER
        self.check_aec_obs()
        self.check_world()
        self.sync_reset(kwargs, None)
        self.twin_matches()

    def twin_matches(self) -> None:
        if self.twin is None:
            return
        assert_same(self.env.agents, self.twin.agents)
        assert_same(self.env.agent_selection, self.twin.agent_selection)
        assert_same(self.env.state(), self.twin.state())
        if self.env.agents:
            assert_same(self.env.last(), self.twin.last())

    def step(self, action: Any, expected: set[type]) -> None:
        if not self.started:
            before = self.snapshot()
            _, err = call(self.form, "step", self.env.step, action)
            assert_rejected(err, {StepOrderError})
            assert_same(before, self.snapshot())
            return
        agents = list(self.env.agents)
        sel = self.env.agent_selection
        dead = bool(agents) and (self.env.terminations[sel] or self.env.truncations[sel])
        before = self.snapshot()
        out, err = call(self.form, "step", self.env.step, action)
        if not agents:  # every agent removed: PettingZoo only logs a warning
            EVENTS["aec: step with every agent removed"] += 1
            assert_accepted(err)
            assert_same(before, self.snapshot())
        elif dead:
            if action is not None:
                assert_rejected(err, {PursuitEnvError})
                assert_same(before, self.snapshot())
                return
            assert_accepted(err)
            EVENTS["aec: dead step (None)"] += 1
            assert self.env.agents == [a for a in agents if a != sel]
        elif sel == CHASER:  # its action is stored; may be checked now or at the runner's step
            if err is not None:
                assert expected, f"a valid action was rejected: {err!r}"
                assert_rejected(err, expected)
                assert_same(before, self.snapshot())
                return
            self.pending = expected
            if expected:
                EVENTS["aec: bad chaser action stored (checked at the runner's step)"] += 1
            assert self.env.agent_selection == RUNNER
        else:
            must = self.pending | expected
            if self.pending:
                EVENTS["aec: runner step with a bad chaser action stored"] += 1
            if must:
                assert_rejected(err, must)
                assert_same(before, self.snapshot())
                return
            assert_accepted(err)
            self.t += 1
            term, trunc = self.env.terminations[CHASER], self.env.truncations[CHASER]
            EVENTS["aec: terminated" if term else "aec: truncated" if trunc else "aec: step"] += 1
            assert self.env.terminations[RUNNER] == term and self.env.truncations[RUNNER] == trunc
            self.check_flags(term, trunc)
            self.live = not (term or trunc)
            assert self.env.agents == list(AGENTS)
            assert self.env.agent_selection == CHASER
            assert self.raw.agents == (list(AGENTS) if self.live else [])
            self.check_aec_obs()
            self.check_world()
        assert out is None
        if self.twin is not None:
            twin("step", self.twin.step, action)
            self.twin_matches()

    def render(self, args: tuple[Any, ...], ok: bool) -> None:
        before = self.snapshot()
        frame, err = call(self.form, "render", self.env.render)
        if not self.started:
            assert_rejected(err, {StepOrderError})
        else:
            assert_accepted(err)
            assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
            assert max(frame.shape[:2]) == self.render_size
            if self.twin is not None:
                assert_same(frame, twin("render", self.twin.render))
        assert_same(before, self.snapshot())

    def state(self) -> None:
        s, err = call(self.form, "state", self.env.state)
        if not self.started:
            assert_rejected(err, {StepOrderError})
        else:
            assert_accepted(err)
            assert s.shape == (10,) and s[ST_T] == self.t


class VectorForm:
    """The raw batched env of ``n`` worlds; model: per-world t and autoreset flags."""

    form = "vector"

    def __init__(self, cfg: dict[str, Any], n: int, mode: str) -> None:
        self.cfg, self.n, self.mode = cfg, n, mode
        self.new()

    def make(self) -> Any:
        return pursuit_v0.vector_env(self.n, autoreset_mode=self.mode, **self.cfg)

    def new(self) -> None:
        self.env, err = call(self.form, "new", self.make)
        assert_accepted(err)
        self.twin: Any = None
        self.started = False
        self.t = np.zeros(self.n, dtype=np.int64)
        self.autoreset = np.zeros(self.n, dtype=bool)

    @property
    def max_cycles(self) -> int:
        return self.env.config.max_cycles

    def snapshot(self) -> Any:
        e = self.env
        w = e._w
        arrays = [w.pos, w.gaze, w.goal, w.goal_index, w.t, w.detected, w.at_goal, w.sees]
        arrays += [w.obs, w.rew, w.term, w.trunc, e._autoreset]
        s = e._streams
        streams = ([rng_state(g) for g in s.gens], list(s.seeds), s.buf.copy(), s.cur.copy())
        return [a.copy() for a in arrays], streams, list(e.agents)

    def check_worlds(self) -> None:
        e = self.env
        check_positions(e.city, e._w.pos)
        assert np.array_equal(e._w.t, self.t), (e._w.t, self.t)
        assert (self.t >= 0).all() and (self.t <= self.max_cycles).all()
        assert np.array_equal(e.state()[:, ST_T], self.t)

    def check_obs(self, obs: Any, infos: Any) -> None:
        assert list(obs) == list(AGENTS)
        for a in AGENTS:
            assert self.env.observation_spaces[a].contains(obs[a]), (a, obs[a])
            assert np.array_equal(obs[a][:, OBS_T], self.t)
            assert np.array_equal(infos[a]["step"], self.t)

    def stepping_errors(self, acts: Any, expected: set[type], stepping: np.ndarray) -> set[type]:
        out = set(expected)
        for _, err, rows in acts:
            if err is not None:
                out.add(err)
            elif (rows & stepping).any():
                out.add(ERR_VALUE)
            elif rows.any():
                EVENTS[f"{self.form}: bad values only in autoresetting worlds"] += 1
        return out

    def reset(self, kwargs: dict[str, Any], seed_ok: bool | None, options_ok: bool) -> None:
        before = self.snapshot()
        out, err = call(self.form, "reset", self.env.reset, **kwargs)
        if reset_rejected(err, seed_ok, options_ok):
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        self.started = True
        self.t[:] = 0
        self.autoreset[:] = False
        obs, infos = out
        self.check_obs(obs, infos)
        self.check_worlds()
        if self.twin is None and fully_seeded(kwargs.get("seed")):
            self.twin = self.make()
        if self.twin is not None:
            assert_same(out, twin("reset", self.twin.reset, **kwargs))

    def step(self, actions: Any, acts: Any, expected: set[type]) -> None:
        before = self.snapshot()
        out, err = call(self.form, "step", self.env.step, actions)
        if not self.started:
            must = {ERR_ORDER}
        else:
            resetting = self.autoreset if self.mode == "NextStep" else np.zeros(self.n, bool)
            must = self.stepping_errors(acts, expected, ~resetting)
        if must:
            assert_rejected(err, must)
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        obs, rewards, terms, truncs, infos = out
        self.after_step(rewards[CHASER], terms[CHASER], truncs[CHASER], infos[CHASER])
        for a in AGENTS:
            assert np.array_equal(terms[a], terms[CHASER])
            assert np.array_equal(truncs[a], truncs[CHASER])
        self.check_obs(obs, infos)
        self.check_worlds()
        if self.twin is not None:
            assert_same(out, twin("step", self.twin.step, actions))

    def after_step(self, rew: Any, term: Any, trunc: Any, info: dict[str, Any]) -> None:
        """Advance the model's t and autoreset flags; check the flags (either form)."""
        resetting = self.autoreset.copy() if self.mode == "NextStep" else np.zeros(self.n, bool)
        self.t[resetting] = 0
        self.t[~resetting] += 1
        assert term.dtype == bool and trunc.dtype == bool
        assert not (term & trunc).any()
        assert (rew[resetting] == 0).all() and not (term | trunc)[resetting].any()
        st_ = ~resetting
        assert np.array_equal(trunc[st_], ~term[st_] & (self.t[st_] >= self.max_cycles))
        assert np.isfinite(rew).all()
        done = term | trunc
        EVENTS[f"{self.form}: world steps"] += int((~resetting).sum())
        EVENTS[f"{self.form}: {self.mode} autoresets"] += int(
            resetting.sum() + (done.sum() if self.mode == "SameStep" else 0)
        )
        EVENTS[f"{self.form}: worlds terminated"] += int(term.sum())
        if self.mode == "SameStep" and not done.any():
            assert "final_obs" not in info
        elif self.mode == "SameStep":
            assert np.array_equal(info["_final_obs"], done)
            single = self.single_space()
            for k in range(self.n):
                fo = info["final_obs"][k]
                assert (fo is None) != bool(done[k])
                if fo is not None:
                    assert single.contains(fo) and fo[OBS_T] == self.t[k]
            assert np.array_equal(info["final_info"]["step"][done], self.t[done])
            self.t[done] = 0
        else:
            self.autoreset = done

    def single_space(self) -> Any:
        return self.env.single_observation_spaces[CHASER]

    def misc(self, what: str) -> None:
        before = self.snapshot()
        if what == "close":
            _, err = call(self.form, "close", self.env.close)
            assert_accepted(err)
            if self.twin is not None:
                twin("close", self.twin.close)
        else:
            s, err = call(self.form, "state", self.env.state)
            assert_accepted(err)
            assert s.shape == (self.n, 10) and s.dtype == np.float32
            if self.started:
                assert np.array_equal(s[:, ST_T], self.t)
        assert_same(before, self.snapshot())


class RoleForm(VectorForm):
    """The role form (a Gymnasium ``VectorEnv``) against a batched opponent."""

    form = "role"

    def __init__(self, cfg: dict[str, Any], n: int, mode: str, role: str, opponent: str) -> None:
        self.role, self.opponent = role, opponent
        super().__init__(cfg, n, mode)

    def make(self) -> Any:
        return pursuit_v0.vector_env(
            self.n, role=self.role, opponent=self.opponent, autoreset_mode=self.mode, **self.cfg
        )

    def snapshot(self) -> Any:
        e = self.env
        w = e._w
        arrays = [w.pos, w.gaze, w.goal, w.goal_index, w.t, w.detected, w.at_goal, w.sees]
        arrays += [w.obs, w.rew, w.term, w.trunc, e._autoreset]
        arrays += [*e._opp.greedy, e._opp.rand_acts, e._gens, e._has_gen]
        return [a.copy() for a in arrays], e._started

    def check_worlds(self) -> None:
        e = self.env
        check_positions(e.city, e._w.pos)
        assert np.array_equal(e._w.t, self.t), (e._w.t, self.t)
        assert (self.t >= 0).all() and (self.t <= self.max_cycles).all()

    def check_obs(self, obs: Any, infos: Any) -> None:
        e = self.env
        assert e.observation_space.contains(obs), obs
        assert np.array_equal(obs[:, OBS_T], self.t)
        assert np.array_equal(infos["step"], self.t)
        assert e.single_observation_space.contains(e.opponent_observations[0])

    def single_space(self) -> Any:
        return self.env.single_observation_space

    def step(self, actions: Any, acts: Any, expected: set[type]) -> None:
        before = self.snapshot()
        out, err = call(self.form, "step", self.env.step, actions)
        if not self.started:
            must = {ERR_ORDER}
        else:
            resetting = self.autoreset if self.mode == "NextStep" else np.zeros(self.n, bool)
            must = self.stepping_errors(acts, expected, ~resetting)
        if must:
            assert_rejected(err, must)
            assert_same(before, self.snapshot())
            return
        assert_accepted(err)
        obs, rew, term, trunc, infos = out
        self.after_step(rew, term, trunc, infos)
        self.check_obs(obs, infos)
        self.check_worlds()
        if self.twin is not None:
            assert_same(out, twin("step", self.twin.step, actions))

    def misc(self, what: str) -> None:
        before = self.snapshot()
        _, err = call(self.form, "close", self.env.close)
        assert_accepted(err)
        if self.twin is not None:
            twin("close", self.twin.close)
        assert_same(before, self.snapshot())


# -- the machine -----------------------------------------------------------------------------
P_BAD = 0.3  # probability of each bad component in a fuzzed call
RENDER_ARGS = [((), True), ((None,), True), (("rgb_array",), True)]
RENDER_ARGS += [(("human",), False), (("ansi",), False), ((3,), False)]
UNKNOWN_AGENTS = ["referee_0", "runner_1", ""]


# each rule draws one operation of its env form; the repetitions weight them
PAR_OPS = ("step",) * 6 + ("fuzz",) * 6 + ("reset",) * 4 + ("render", "close", "misc", "new")
VEC_OPS = ("step",) * 6 + ("fuzz",) * 6 + ("reset",) * 4 + ("close", "state", "new")
MAX_CYCLES_VALUES = st.one_of(
    st.tuples(st.integers(1, 6), st.just(True)),
    st.tuples(st.sampled_from([np.int64(3), 28]), st.just(True)),
    st.tuples(st.sampled_from([0, -1, 2.5, True, "5", None]), st.just(False)),
)


class EnvFuzz(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        ENTROPY[0] = np.random.default_rng(0)

    @initialize(
        cfg=configs,
        render_size=st.sampled_from([16, 40, 64]),
        n=st.integers(1, 4),
        mode=st.sampled_from(["NextStep", "SameStep"]),
        role=st.sampled_from(["chaser", "runner"]),
        opponent=st.sampled_from(["scripted", "random"]),
    )
    def setup(
        self, cfg: dict[str, Any], render_size: int, n: int, mode: str, role: str, opponent: str
    ) -> None:
        self.f_par = ParallelForm(cfg, render_size)
        self.f_aec = AECForm(cfg, render_size)
        self.f_vec = VectorForm(cfg, n, mode)
        self.f_rol = RoleForm(cfg, n, mode, role, opponent)

    def teardown(self) -> None:
        for f in ("f_par", "f_aec", "f_vec", "f_rol"):
            form = getattr(self, f, None)
            if form is not None:
                form.env.close()

    def single_env_op(self, form: ParallelForm, op: str, data: Any) -> None:
        if op in ("step", "fuzz"):
            p_bad = 0.0 if op == "step" else P_BAD
            if form is self.f_aec:
                form.step(*self.aec_action(data, p_bad))
            else:
                form.step(*data.draw(drawn(action_dict, p_bad)))
        elif op == "reset":
            form.reset(*data.draw(drawn(reset_call, None)))
        elif op == "render":
            form.render(*data.draw(st.sampled_from(RENDER_ARGS)))
        elif op == "close":
            form.close()
        elif op == "new":
            if data.draw(st.booleans()):
                form.new()
            else:
                self.bad_construction(data)
        else:
            what = data.draw(st.sampled_from(["max_cycles", "space", "state"]))
            if what == "max_cycles":
                form.set_max_cycles(*data.draw(MAX_CYCLES_VALUES))
            elif what == "space" and form is self.f_par:
                form.spaces(data.draw(st.sampled_from([*AGENTS, *UNKNOWN_AGENTS])))
            else:
                form.state()

    def aec_action(self, data: Any, p_bad: float) -> tuple[Any, set[type]]:
        env = self.f_aec.env
        if self.f_aec.started and env.agents:
            sel = env.agent_selection
            dead = env.terminations[sel] or env.truncations[sel]
            if dead and data.draw(st.floats(0, 1)) >= p_bad:
                return None, set()
        value, err = data.draw(drawn(agent_action, p_bad))
        return value, ({err} if err else set())

    def vector_op(self, form: VectorForm, op: str, data: Any) -> None:
        if op in ("step", "fuzz"):
            p_bad = 0.0 if op == "step" else P_BAD
            if form is self.f_vec:
                form.step(*data.draw(drawn(vector_actions, form.n, p_bad)))
            else:
                agent = form.env.agent
                form.step(*data.draw(drawn(role_actions, form.n, agent, p_bad)))
        elif op == "reset":
            form.reset(*data.draw(drawn(reset_call, form.n)))
        elif op == "new":
            if data.draw(st.booleans()):
                form.new()
            else:
                self.bad_construction(data)
        else:
            form.misc(op)

    @rule(op=st.sampled_from(PAR_OPS), data=st.data())
    def parallel(self, op: str, data: Any) -> None:
        self.single_env_op(self.f_par, op, data)

    @rule(op=st.sampled_from(PAR_OPS), data=st.data())
    def aec(self, op: str, data: Any) -> None:
        self.single_env_op(self.f_aec, op, data)

    @rule(op=st.sampled_from(VEC_OPS), data=st.data())
    def vector(self, op: str, data: Any) -> None:
        self.vector_op(self.f_vec, op, data)

    @rule(op=st.sampled_from(VEC_OPS), data=st.data())
    def role(self, op: str, data: Any) -> None:
        self.vector_op(self.f_rol, op, data)

    def bad_construction(self, data: Any) -> None:
        cases = [c for c in BAD_CONSTRUCTIONS if c[2] not in KNOWN_BUGS]
        form, kwargs, _ = data.draw(st.sampled_from(cases))
        kw = dict(kwargs)
        if form == "parallel":
            make: Any = pursuit_v0.parallel_env
        elif form == "aec":
            make = pursuit_v0.env
        else:
            n = kw.pop("num_envs")

            def make(**k: Any) -> Any:
                return pursuit_v0.vector_env(n, **k)

        _, err = call(form, "new", make, **kw)
        assert_rejected(err, {PursuitEnvError, UnknownOpponentError, CityError})


SHORT = settings(
    max_examples=40,
    stateful_step_count=50,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    print_blob=True,
)


_NP_RANDOM = gym_seeding.np_random
ENTROPY = [np.random.default_rng(0)]  # restarted by every machine


def deterministic_np_random(seed: Any = None) -> Any:
    """Gymnasium's ``seeding.np_random`` with "OS entropy" (``seed=None``) drawn from
    :data:`ENTROPY`: unseeded envs stay random-looking, but a machine replays exactly, as
    Hypothesis needs (what it draws depends on what the envs did)."""
    if seed is None:
        seed = int(ENTROPY[0].integers(2**63))
    return _NP_RANDOM(seed)


@pytest.fixture
def fuzz_setup(monkeypatch):
    """Deterministic entropy; and quiet PettingZoo, which logs a line per AEC step after the
    agents are gone."""
    monkeypatch.setattr(gym_seeding, "np_random", deterministic_np_random)
    EnvLogger.suppress_output()
    pz_logger = logging.getLogger("pettingzoo.utils.env_logger")
    level = pz_logger.level
    pz_logger.setLevel(logging.ERROR)
    CALLS.clear()
    EVENTS.clear()
    yield
    pz_logger.setLevel(level)
    EnvLogger.unsuppress_output()
    EnvLogger.flush()


def coverage() -> dict[str, Any]:
    by: collections.Counter[str] = collections.Counter()
    for (form, method, outcome), n in CALLS.items():
        by[f"{form}.{method}.{'ok' if outcome == 'ok' else 'rejected'}"] += n
    return dict(sorted(by.items()))


def test_fuzz_short(fuzz_setup):
    run_state_machine_as_test(EnvFuzz, settings=SHORT)
    cov = coverage()
    for form in ("parallel", "aec", "vector", "role"):  # the machine reached both outcomes
        assert cov.get(f"{form}.step.ok", 0) > 0 and cov.get(f"{form}.step.rejected", 0) > 0
        assert cov.get(f"{form}.reset.ok", 0) > 0 and cov.get(f"{form}.reset.rejected", 0) > 0


LONG_TARGET = 100_000


@pytest.mark.slow
def test_fuzz_long(fuzz_setup):
    start = time.perf_counter()
    rounds = 0
    # random (not derandomized); no shrinking, which can take many minutes on a 100-step
    # machine: rerun a failure's printed @reproduce_failure blob with SHORT's phases to shrink
    long = settings(
        SHORT,
        max_examples=100,
        stateful_step_count=100,
        derandomize=False,
        phases=[Phase.explicit, Phase.generate],
    )
    while fuzzed_calls() < LONG_TARGET:
        run_state_machine_as_test(EnvFuzz, settings=long)
        rounds += 1
    wall = time.perf_counter() - start
    errors: collections.Counter[str] = collections.Counter()
    for (form, _, outcome), n in CALLS.items():
        if outcome != "ok" and form != "twin":
            errors[f"{form}.{outcome}"] += n
    print(
        json.dumps(
            {
                "test": "test_fuzz_long",
                "fuzzed_calls": fuzzed_calls(),
                "twin_calls": sum(n for (f, _, _), n in CALLS.items() if f == "twin"),
                "rounds": rounds,
                "wall_s": round(wall, 1),
                "calls": coverage(),
                "errors": dict(sorted(errors.items())),
                "events": dict(sorted(EVENTS.items())),
            }
        )
    )
    assert fuzzed_calls() >= LONG_TARGET


# -- known bugs: minimal examples (each XPASS, a failure, says the bug is fixed); then the ----
# -- minimal examples of bugs fixed since (normal tests) ----------------------------------------
ZEROS = np.zeros(3)


def known(entry: str, raises: Any, reason: str) -> Any:
    assert entry in KNOWN_BUGS
    return pytest.mark.xfail(strict=True, raises=raises, reason=f"{entry}: {reason}")


@pytest.mark.parametrize("seed", [-1, 1.5, "7"])
def test_bad_seed_single_env(seed):
    """Formerly gymnasium.error.Error; now a project error that is still one."""
    with pytest.raises(PursuitEnvError) as caught:
        pursuit_v0.parallel_env().reset(seed=seed)
    assert isinstance(caught.value, (InvalidOptionError, gymnasium.error.Error))


def test_numpy_seed_single_env():
    """numpy integer seeds are accepted, as the vector env takes them."""
    env = pursuit_v0.parallel_env()
    assert_same(env.reset(seed=np.int64(3)), env.reset(seed=3))


@pytest.mark.parametrize("seed", [[1, 2], 1.5, True], ids=["short-list", "float", "bool"])
def test_bad_seed_vector_env(seed):
    """Formerly a bare ValueError/TypeError from _seed_list."""
    with pytest.raises(PursuitEnvError):
        pursuit_v0.vector_env(3).reset(seed=seed)


@pytest.mark.parametrize("role", [None, "chaser"])
def test_rejected_seed_list_reseeds_nothing(role):
    """The whole seed list is checked before any world is reseeded."""
    env, reference = pursuit_v0.vector_env(3, role=role), pursuit_v0.vector_env(3, role=role)
    env.reset(seed=0)
    reference.reset(seed=0)
    with pytest.raises(InvalidOptionError):
        env.reset(seed=[5, 6, -1])
    assert_same(env.reset(), reference.reset())  # worlds 0 and 1 not reseeded with 5 and 6


# formerly a known bug (aec_order): PettingZoo's OrderEnforcingWrapper asserts
@pytest.mark.parametrize("method", ["step", "render", "state", "observe"])
def test_aec_call_before_reset(method):
    aec = pursuit_v0.env(render_mode="rgb_array")
    args = {"step": (ZEROS,), "observe": (CHASER,)}.get(method, ())
    with pytest.raises(StepOrderError):
        getattr(aec, method)(*args)


# formerly a known bug (aec_failed_reset): OrderEnforcingWrapper marks itself reset first
def test_aec_rejected_first_reset():
    aec = pursuit_v0.env()
    with pytest.raises(InvalidOptionError):
        aec.reset(options={"runner_goal": "Z"})
    with pytest.raises(StepOrderError):
        aec.step(ZEROS)  # formerly AttributeError: no attribute 'agents'


def aec_after_episode() -> Any:
    aec = pursuit_v0.env(max_cycles=1)
    aec.reset(seed=0)
    aec.step(ZEROS)
    aec.step(ZEROS)
    assert aec.truncations == {CHASER: True, RUNNER: True} and aec.agent_selection == CHASER
    return aec


# formerly a known bug (aec_dead_step): parallel_to_aec_wrapper: `assert action is None`
def test_aec_dead_step_with_an_action_is_typed():
    with pytest.raises(StepOrderError):
        aec_after_episode().step(ZEROS)


# formerly a known bug (aec_dead_step): the rejected dead step already deleted the stored action
def test_aec_dead_step_with_an_action_leaves_the_env_usable():
    aec = aec_after_episode()
    with contextlib.suppress(Exception):
        aec.step(ZEROS)
    aec.step(None)  # formerly KeyError: 'chaser_0' (and so on every later step until reset)
    aec.step(None)
    assert aec.agents == []


# formerly a known bug (aec_max_cycles): OrderEnforcingWrapper keeps the attribute itself
def test_aec_max_cycles_assignment():
    aec = pursuit_v0.env()
    aec.max_cycles = 2
    assert aec.max_cycles == 2
    assert aec.unwrapped.max_cycles == 2  # formerly still 28: episodes ran 28 steps


# formerly a known bug (aec_max_cycles): the assignment bypasses validation
@pytest.mark.parametrize("value", [0, "5"])
def test_aec_max_cycles_assignment_is_validated(value):
    aec = pursuit_v0.env()
    with pytest.raises(ConfigError):
        aec.max_cycles = value


def test_render_with_another_mode():
    """Formerly a bare ValueError."""
    env = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=16)
    env.reset(seed=0)
    with pytest.raises(PursuitEnvError):
        env.render("human")


def test_small_render_size():
    """Formerly accepted at construction, then a bare ValueError from draw_frame."""
    with pytest.raises(ConfigError):
        pursuit_v0.parallel_env(render_mode="rgb_array", render_size=8)


@pytest.mark.parametrize(
    "make",
    [
        lambda: pursuit_v0.vector_env(2, role="referee"),
        lambda: pursuit_v0.vector_env(2, autoreset_mode="sometimes"),
        lambda: pursuit_v0.parallel_env(render_size="big"),
    ],
    ids=["role", "autoreset_mode", "render_size"],
)
def test_constructor_errors_are_typed(make):
    """Formerly bare ValueErrors."""
    with pytest.raises(ConfigError):
        make()


@pytest.mark.parametrize("method", ["observation_space", "action_space"])
def test_space_of_an_unknown_agent(method):
    """Formerly a bare ValueError; still a ValueError (and a KeyError)."""
    for env in (pursuit_v0.parallel_env(), pursuit_v0.vector_env(2)):
        with pytest.raises(PursuitEnvError) as caught:
            getattr(env, method)("referee_0")
        assert isinstance(caught.value, ValueError) and isinstance(caught.value, KeyError)


# formerly a known bug (aec_order): a bad action is checked one agent later, blocking the step
def test_aec_bad_action_does_not_block_the_step():
    """Formerly the chaser's NaN was stored without a check; the runner's step then failed,
    whatever the runner did, until reset.  Now the bad action is rejected at the chaser's own
    step, as the parallel env rejects it, and the env stays usable."""
    aec = pursuit_v0.env()
    aec.reset(seed=0)
    with pytest.raises(InvalidActionError):
        aec.step(np.array([np.nan, 0.0, 0.0]))
    assert aec.agent_selection == CHASER
    aec.step(ZEROS)
    aec.step(ZEROS)
    assert aec.state()[ST_T] == 1
