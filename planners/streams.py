"""Random draws for a batch made of independent chunks, each with its own generator.

A sampler asked for ``n`` samples with a :class:`ChunkedGenerator` of chunk sizes
``(n_0, n_1, ...)`` (``sum = n``) draws, in one pass over arrays of all ``n`` rows, exactly what
it would draw when called once per chunk, for ``n_c`` samples with chunk ``c``'s own
``numpy.random.Generator``, and concatenated: rows ``n_0 + ... + n_{c-1}`` onwards are chunk
``c``'s.  Every draw of ``N`` rows (``N`` a multiple of ``n``: ``n`` plans, ``n L`` runner
samples, ...) gives chunk ``c`` its ``N n_c / n`` rows from its own generator, in chunk order.

Why: a fixed split of the work into seeded chunks keeps results independent of how many
workers draw them (each chunk is one unit of work), but calling a model once per chunk pays
its fixed cost per call once per chunk.  With a chunked generator one call draws all chunks
at once, bit for bit the same as the per-chunk calls, as long as the sampler

* draws only through :meth:`ChunkedGenerator.integers` (with a ``size``) and the path
  sampler (:meth:`planners.rrt.PathSampler.sample_many`, which seeds chunk ``c``'s rows from
  chunk ``c``'s generator, through :meth:`ChunkedGenerator.chunks`), and
* computes each row from its own inputs only (elementwise and per-row array operations).

The nested models of :mod:`planners.models` are such samplers.  A draw that cannot be split
(a scalar draw, or ``N`` not a multiple of ``n``) raises instead of changing the streams.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple, TypeAlias

import numpy as np

__all__ = ["ChunkedGenerator", "ChunkRows", "Rng"]


class ChunkRows(NamedTuple):
    """One chunk's share of a draw: its ``generator`` and its rows ``start:stop``."""

    generator: np.random.Generator
    start: int
    stop: int


class ChunkedGenerator:
    """Independent generators for consecutive chunks of a batch of ``sum(sizes)`` samples
    (chunk ``c`` holds ``sizes[c]`` of them); this module's docstring gives the contract."""

    def __init__(self, generators: Sequence[np.random.Generator], sizes: Sequence[int]) -> None:
        gens = tuple(generators)
        counts = tuple(sizes)
        if not gens:
            raise ValueError("ChunkedGenerator needs at least one chunk")
        if len(gens) != len(counts):
            raise ValueError(
                f"ChunkedGenerator got {len(gens)} generators for {len(counts)} chunk sizes"
            )
        for g in gens:
            if not isinstance(g, np.random.Generator):
                raise TypeError(
                    f"ChunkedGenerator's generators must be numpy.random.Generator, got "
                    f"{type(g).__name__}"
                )
        for s in counts:
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 1:
                raise ValueError(f"ChunkedGenerator's chunk sizes must be ints >= 1, got {s!r}")
        self.generators = gens
        self.sizes = tuple(int(s) for s in counts)
        self.n = sum(self.sizes)

    def __repr__(self) -> str:
        return f"ChunkedGenerator({len(self.sizes)} chunks, sizes={self.sizes})"

    def split(self, rows: int) -> tuple[int, ...]:
        """Each chunk's rows of a draw of ``rows`` rows (a multiple of :attr:`n`)."""
        if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)):
            raise TypeError(f"a chunked draw needs an int number of rows, got {rows!r}")
        per, rest = divmod(int(rows), self.n)
        if rest or per < 0:
            raise ValueError(
                f"a chunked draw of {rows} rows does not split over chunks of {self.sizes} "
                f"samples ({self.n} in all): the rows must be a multiple of {self.n}"
            )
        return tuple(per * s for s in self.sizes)

    def chunks(self, rows: int) -> Iterator[ChunkRows]:
        """Each chunk's generator and rows of a draw of ``rows`` rows, in chunk order."""
        start = 0
        for g, k in zip(self.generators, self.split(rows), strict=True):
            yield ChunkRows(g, start, start + k)
            start += k

    def integers(
        self,
        low: Any,
        high: Any = None,
        size: int | None = None,
        dtype: Any = np.int64,
        endpoint: bool = False,
    ) -> np.ndarray:
        """``Generator.integers`` over the chunks: chunk ``c``'s rows come from chunk ``c``'s
        generator, called with the same arguments and its share of ``size`` (required: a
        scalar draw has no rows to split)."""
        if size is None:
            raise TypeError("a chunked draw needs a size (one value per row of the batch)")
        parts = [
            c.generator.integers(low, high, size=c.stop - c.start, dtype=dtype, endpoint=endpoint)
            for c in self.chunks(size)
        ]
        return np.concatenate(parts)


Rng: TypeAlias = np.random.Generator | ChunkedGenerator
"""What a sampler of the nested models draws from: one generator, or one per chunk."""
