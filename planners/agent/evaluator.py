"""The level >= 1 chaser's particle evaluator: its ``K`` weighted plans drawn in a fixed number
of chunks (``n_chunks``), each from a child seed spawned deterministically from the agent's
generator, in this process (``workers=1``: all chunks in one model call, through a
:class:`~planners.streams.ChunkedGenerator`) or in a process pool with one planning model per
worker process, one chunk per task (each worker takes its share of the sampler's threads,
:func:`planners.rrt.share_threads`).  The chunks and their seeds do not depend on ``workers``,
so the particles are the same, bit for bit, for any number of workers."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from typing import Any, cast

import numpy as np

from planners.agent.config import AgentConfig
from planners.agent.paths import make_path_sampler
from planners.models import ChaserSamples, LandmarkPathBank, PlanningModel, Situation
from planners.rrt import share_threads
from planners.streams import ChunkedGenerator
from pursuit_env.city import City

__all__ = ["ChaserEvaluator"]

# -- process pool: one planning model per worker process --------------------------------------
_WORKER_MODEL: PlanningModel | None = None


def _build_model(city: City, config: AgentConfig, bank: LandmarkPathBank | None) -> PlanningModel:
    return PlanningModel(
        city, make_path_sampler(city, config), config.model, config.max_cycles, bank
    )


def _init_worker(city: City, config: AgentConfig, bank: LandmarkPathBank | None) -> None:
    global _WORKER_MODEL
    share_threads(config.workers)
    _WORKER_MODEL = _build_model(city, config, bank)


def _chaser_chunk(
    sit: Situation, level: int, n: int, L: int, seed: np.random.SeedSequence
) -> ChaserSamples:
    assert _WORKER_MODEL is not None, "worker not initialised"
    return _WORKER_MODEL.chaser(sit, level, n, L, np.random.default_rng(seed))


def _concat(parts: list[Any]) -> Any:
    """Concatenate particle collections (arrays, or NamedTuples of them) along the first axis."""
    first = parts[0]
    if first is None:
        return None
    if isinstance(first, tuple):
        return type(first)(*(_concat([p[i] for p in parts]) for i in range(len(first))))
    return np.concatenate(parts)


def _chunk_sizes(n: int, n_chunks: int) -> list[int]:
    n_chunks = min(n, n_chunks)
    base, extra = divmod(n, n_chunks)
    return [base + (i < extra) for i in range(n_chunks)]


class ChaserEvaluator:
    """Draws the ``K`` weighted plans of a level-``level`` chaser (``L`` runner samples each)
    with ``model`` in this process, or with ``config.workers`` worker processes, started on
    first use and shut down by :meth:`close` (also at garbage collection).  Pickling keeps the
    configuration, not the pool."""

    def __init__(self, city: City, config: AgentConfig, model: PlanningModel) -> None:
        self.city = city
        self.config = config
        self.model = model
        self._pool: ProcessPoolExecutor | None = None

    def samples(self, sit: Situation, level: int, rng: np.random.Generator) -> ChaserSamples:
        """``K`` weighted plans in :class:`~planners.models.ChaserSamples`: one draw from
        ``rng`` (the root seed of the chunks), then the chunks, concatenated in order (with one
        worker, one model call over all chunks: the same particles, bit for bit)."""
        cfg = self.config
        sizes = _chunk_sizes(cfg.K, cfg.n_chunks)
        seeds = np.random.SeedSequence(rng.integers(0, 2**63)).spawn(len(sizes))
        if cfg.workers == 1:
            chunked = ChunkedGenerator([np.random.default_rng(s) for s in seeds], sizes)
            return self.model.chaser(sit, level, cfg.K, cfg.L, chunked)
        pool = self._get_pool()
        futs = [
            pool.submit(_chaser_chunk, sit, level, n, cfg.L, s)
            for n, s in zip(sizes, seeds, strict=True)
        ]
        return cast(ChaserSamples, _concat([f.result() for f in futs]))

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.config.workers,
                mp_context=mp.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.city, self.config, self.model.bank),
            )
        return self._pool

    def close(self) -> None:
        """Shut the worker pool down (a later draw starts a new one)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_pool"] = None
        return state
