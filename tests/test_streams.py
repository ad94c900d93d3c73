"""Chunked generators (:mod:`planners.streams`): one call over all chunks draws, bit for bit, what
one call per chunk with that chunk's generator draws, concatenated: the draws themselves, the
path sampler's rows, the nested models at every level and option, and the chaser evaluator."""

from __future__ import annotations

import importlib.util
from typing import Any

import numpy as np
import pytest

from planners.agent.config import AgentConfig
from planners.agent.evaluator import ChaserEvaluator, _chunk_sizes, _concat
from planners.inference import importance_sample
from planners.models import LandmarkPathBank, ModelConfig, PlanningModel, Situation
from planners.rrt import PathSampler, RRTConfig
from planners.streams import ChunkedGenerator
from pursuit_env.city import City, load_city

SIZES = (3, 1, 2)  # uneven on purpose: a chunk's rows must not depend on the others' sizes


def gens(seed: int, sizes: tuple[int, ...] = SIZES) -> list[np.random.Generator]:
    return [np.random.default_rng([seed, c]) for c in range(len(sizes))]


def chunked(seed: int, sizes: tuple[int, ...] = SIZES) -> ChunkedGenerator:
    return ChunkedGenerator(gens(seed, sizes), sizes)


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Equal bit for bit: arrays (values, NaN/inf positions, dtype, shape) and NamedTuples of
    them, field by field."""
    if a is None or b is None:
        assert a is None and b is None, where
    elif isinstance(a, tuple):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        x, y = np.asarray(a), np.asarray(b)
        assert x.dtype == y.dtype and x.shape == y.shape, (
            where,
            x.dtype,
            y.dtype,
            x.shape,
            y.shape,
        )
        assert x.tobytes() == y.tobytes(), where


# -- the generator ---------------------------------------------------------------------------
def test_integers_are_each_chunks_own_draws_in_order() -> None:
    cg = chunked(1)
    got = [cg.integers(0, 10, size=6), cg.integers(0, 2**40, size=12, dtype=np.uint64)]
    per_chunk = gens(1)
    want0 = np.concatenate(
        [g.integers(0, 10, size=k) for g, k in zip(per_chunk, SIZES, strict=True)]
    )
    want1 = np.concatenate(
        [
            g.integers(0, 2**40, size=2 * k, dtype=np.uint64)
            for g, k in zip(per_chunk, SIZES, strict=True)
        ]
    )
    assert_same(got[0], want0)
    assert_same(got[1], want1)


def test_split_and_chunks() -> None:
    cg = chunked(0)
    assert (
        cg.n == 6
        and cg.split(6) == SIZES
        and cg.split(18) == (9, 3, 6)
        and cg.split(0) == (0, 0, 0)
    )
    assert [(c.start, c.stop) for c in cg.chunks(12)] == [(0, 6), (6, 8), (8, 12)]


@pytest.mark.parametrize("rows", [5, 7, -6])
def test_a_draw_that_does_not_split_raises(rows: int) -> None:
    with pytest.raises(ValueError, match="multiple of 6"):
        chunked(0).integers(0, 3, size=rows)


def test_a_scalar_draw_raises() -> None:
    with pytest.raises(TypeError, match="needs a size"):
        chunked(0).integers(0, 3)


@pytest.mark.parametrize(
    ("generators", "sizes", "error", "match"),
    [
        ([], [], ValueError, "at least one chunk"),
        ([np.random.default_rng(0)], [1, 2], ValueError, "1 generators for 2"),
        ([np.random.default_rng(0)], [0], ValueError, "ints >= 1"),
        ([np.random.default_rng(0)], [1.5], ValueError, "ints >= 1"),
        ([np.random.RandomState(0)], [1], TypeError, "numpy.random.Generator"),
    ],
)
def test_bad_construction_is_named(generators: Any, sizes: Any, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        ChunkedGenerator(generators, sizes)


def test_importance_sample_passes_a_chunked_generator_and_refuses_other_objects() -> None:
    def sampler(n: int, rng: Any) -> tuple[np.ndarray, np.ndarray]:
        x = rng.integers(0, 100, size=n)
        return x, -x.astype(np.float64)

    out = importance_sample(sampler, 6, chunked(3))
    assert_same(
        out.samples,
        np.concatenate([g.integers(0, 100, size=k) for g, k in zip(gens(3), SIZES, strict=True)]),
    )
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        importance_sample(sampler, 6, object())  # type: ignore[arg-type]


# -- the path sampler ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bremen() -> City:
    return load_city("bremen")


@pytest.fixture(scope="module")
def sampler(bremen: City) -> PathSampler:
    return PathSampler(bremen, RRTConfig())


def _pairs(bremen: City, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xy = bremen.landmark_xy
    i = rng.integers(0, len(xy), size=n)
    j = (i + 1 + rng.integers(0, len(xy) - 1, size=n)) % len(xy)
    return xy[i], xy[j]


def test_sample_many_rows_are_the_per_chunk_calls(bremen: City, sampler: PathSampler) -> None:
    a, b = _pairs(bremen, 12, 5)
    got = sampler.sample_many(a, b, 20, chunked(7))
    per = [sampler.sample_many(a[c.start : c.stop], b[c.start : c.stop], 20, c.generator)
           for c in ChunkedGenerator(gens(7), SIZES).chunks(12)]  # fmt: skip
    assert_same(got, np.concatenate(per))
    lists = sampler.sample_many(a, b, None, chunked(7))
    per_lists = [p for c in chunked(7).chunks(12) for p in
                 sampler.sample_many(a[c.start : c.stop], b[c.start : c.stop], None, c.generator)]  # fmt: skip
    assert len(lists) == 12
    for x, y in zip(lists, per_lists, strict=True):
        assert_same(x, y)
    raw = sampler.plan_raw(a, b, chunked(7))
    per_raw = [sampler.plan_raw(a[c.start : c.stop], b[c.start : c.stop], c.generator)
               for c in chunked(7).chunks(12)]  # fmt: skip
    assert_same(raw.iterations, np.concatenate([p.iterations for p in per_raw]))
    for x, y in zip(raw.paths, [q for p in per_raw for q in p.paths], strict=True):
        assert_same(x, y)


def test_a_chunked_generator_keeps_a_plain_generators_batch(
    bremen: City, sampler: PathSampler
) -> None:
    """One chunk is the plain batch: one seed, streams 0 .. N-1."""
    a, b = _pairs(bremen, 9, 6)
    one = ChunkedGenerator([np.random.default_rng(11)], [9])
    assert_same(
        sampler.sample_many(a, b, 15, one), sampler.sample_many(a, b, 15, np.random.default_rng(11))
    )


@pytest.mark.skipif(importlib.util.find_spec("ompl") is None, reason="OMPL not installed")
def test_the_ompl_backend_takes_the_chunks_one_by_one(bremen: City) -> None:
    ompl = PathSampler(bremen, RRTConfig(), backend="ompl")
    a, b = _pairs(bremen, 6, 8)
    got = ompl.sample_many(a, b, 12, chunked(2))
    per = [ompl.sample_many(a[c.start : c.stop], b[c.start : c.stop], 12, c.generator)
           for c in chunked(2).chunks(6)]  # fmt: skip
    assert_same(got, np.concatenate(per))


# -- the nested models -----------------------------------------------------------------------
HORIZON = 12


def _model(bremen: City, sampler: PathSampler, bank: bool = False, **kw: Any) -> PlanningModel:
    cfg = ModelConfig(**kw)
    path_bank = LandmarkPathBank.build(bremen, sampler, HORIZON, size=4, seed=1) if bank else None
    return PlanningModel(bremen, sampler, cfg, HORIZON, path_bank)


def _situation(bremen: City, t: int) -> Situation:
    start = bremen.landmark_xy[2]
    past = np.repeat(start[None], t + 1, axis=0)
    return Situation(t, past)


CASES = [
    ("chaser", 1, {}),
    ("chaser", 2, {}),
    ("chaser", 1, {"condition_undetected": True, "model_gaze": "motion"}),
    ("chaser", 2, {"inner_M": 2, "view_range": float("inf")}),
    ("chaser", 1, {"bank": True}),
    ("chaser", 3, {"inner_L": 2}),
    ("runner", 1, {}),
    ("runner", 2, {"inner_L": 2, "inner_M": 2}),
]


@pytest.mark.parametrize(("role", "level", "options"), CASES)
def test_one_model_call_over_the_chunks_is_the_per_chunk_calls(
    bremen: City, sampler: PathSampler, role: str, level: int, options: dict[str, Any]
) -> None:
    opts = dict(options)
    bank = bool(opts.pop("bank", False))
    m = _model(bremen, sampler, bank, **opts)
    sit = _situation(bremen, 3)
    L = 2
    if role == "chaser":
        got = m.chaser(sit, level, sum(SIZES), L, chunked(4))
        per = [m.chaser(sit, level, k, L, g) for g, k in zip(gens(4), SIZES, strict=True)]
    else:
        got = m.runner(sit, level, sum(SIZES), chunked(4))
        per = [m.runner(sit, level, k, g) for g, k in zip(gens(4), SIZES, strict=True)]
    assert_same(got, _concat(per), f"{role} level {level} {options}")


@pytest.mark.parametrize(("K", "n_chunks"), [(16, 8), (5, 8), (7, 3)])
def test_the_evaluator_with_one_worker_is_the_per_chunk_draw(
    bremen: City, sampler: PathSampler, K: int, n_chunks: int
) -> None:
    """The one-worker path (one model call) draws the particles that one model call per chunk
    draws: the chunks' seeds, their sizes and their order are those of the process pool."""
    config = AgentConfig(K=K, L=3, n_chunks=n_chunks)
    m = _model(bremen, sampler)
    sit = _situation(bremen, 2)
    got = ChaserEvaluator(bremen, config, m).samples(sit, 1, np.random.default_rng(9))
    sizes = _chunk_sizes(K, n_chunks)
    seeds = np.random.SeedSequence(np.random.default_rng(9).integers(0, 2**63)).spawn(len(sizes))
    per = [
        m.chaser(sit, 1, k, 3, np.random.default_rng(s)) for k, s in zip(sizes, seeds, strict=True)
    ]
    assert_same(got, _concat(per))
