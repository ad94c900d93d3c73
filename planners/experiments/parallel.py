"""Shared pieces of the experiment scripts: resumable JSONL output, seeds, statistics, the
local/Ray backends."""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "JsonlLog",
    "unit_seed",
    "wilson_interval",
    "mcnemar_exact",
    "run_units",
    "progress",
]


class JsonlLog:
    """An append-only JSONL file of result rows, keyed for resuming.

    Each row is written and flushed (and fsync'd) as soon as it is known, so an interrupted run
    loses nothing it finished; a torn last line (killed mid-write) is ignored on reading.
    """

    def __init__(self, path: Path, key: Callable[[dict[str, Any]], tuple[Any, ...]]) -> None:
        self.path = Path(path)
        self.key = key
        self.rows: list[dict[str, Any]] = []
        self.keys: set[tuple[Any, ...]] = set()
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # torn final line of an interrupted run
                self.rows.append(row)
                self.keys.add(self.key(row))
            # rewrite without a torn tail so that appends start on a fresh line
            self.path.write_text("".join(json.dumps(r) + "\n" for r in self.rows))

    def __contains__(self, key: tuple[Any, ...]) -> bool:
        return key in self.keys

    def append(self, row: dict[str, Any]) -> None:
        k = self.key(row)
        if k in self.keys:
            raise ValueError(f"row {k} written twice")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.rows.append(row)
        self.keys.add(k)


def unit_seed(base: int, *key: int | str) -> int:
    """A 63-bit seed for one unit of work, from the run's seed and the unit's key (stable
    across processes, machines and backends: no hashing of Python objects)."""
    words = [base]
    for k in key:
        words.extend(k.encode() if isinstance(k, str) else [int(k)])
    return int(
        np.random.SeedSequence(words).generate_state(2, np.uint32).view(np.uint64)[0]
        >> np.uint64(1)
    )


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_exact(a: Iterable[bool], b: Iterable[bool]) -> dict[str, Any]:
    """Exact (binomial) two-sided McNemar test on paired outcomes.

    Returns the discordant counts ``b_only`` (a False, b True) and ``a_only`` and the p-value
    ``P(X <= min | X ~ Bin(n_discordant, 1/2))`` doubled (capped at 1).
    """
    a_, b_ = list(a), list(b)
    if len(a_) != len(b_):
        raise ValueError("paired outcomes must have equal length")
    a_only = sum(1 for x, y in zip(a_, b_, strict=True) if x and not y)
    b_only = sum(1 for x, y in zip(a_, b_, strict=True) if y and not x)
    n = a_only + b_only
    if n == 0:
        return {"a_only": 0, "b_only": 0, "p_value": 1.0}
    k = min(a_only, b_only)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return {"a_only": a_only, "b_only": b_only, "p_value": min(1.0, 2 * tail)}


def progress(iterable: Iterable[Any], total: int | None = None, desc: str = "") -> Iterator[Any]:
    """tqdm when installed (and stderr is a terminal or CI wants it), else plain iteration."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the plot/dev extras
        yield from iterable
        return
    yield from tqdm(iterable, total=total, desc=desc, mininterval=1.0, dynamic_ncols=True)


def run_units(
    fn: Callable[..., Any],
    units: list[tuple[Any, ...]],
    workers: int,
    backend: str = "local",
    desc: str = "",
) -> Iterator[tuple[tuple[Any, ...], Any]]:
    """Run ``fn(*unit)`` for every unit and yield ``(unit, result)`` as each one finishes.

    ``backend="local"``: in-process for ``workers == 1``, else a spawn-context process pool.
    ``backend="ray"``: Ray tasks on whatever cluster ``ray.init()`` connects to (``RAY_ADDRESS``
    or a local instance).  Each unit carries its own seed, so results do not depend on the
    backend, the worker count or the completion order.
    """
    if not units:
        return
    if backend == "ray":
        yield from _run_ray(fn, units, desc)
        return
    if backend != "local":
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    if workers <= 1:
        for u in progress(units, total=len(units), desc=desc):
            yield u, fn(*u)
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        pending: dict[Future[Any], tuple[Any, ...]] = {pool.submit(fn, *u): u for u in units}
        bar = progress(range(len(units)), total=len(units), desc=desc)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                u = pending.pop(f)
                next(bar, None)
                yield u, f.result()
        for _ in bar:
            pass


def _run_ray(
    fn: Callable[..., Any], units: list[tuple[Any, ...]], desc: str
) -> Iterator[tuple[tuple[Any, ...], Any]]:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise SystemExit(
            "--backend ray needs the optional extra: pip install 'pursuit[ray]'"
        ) from exc
    if not ray.is_initialized():
        ray.init(
            address=os.environ.get("RAY_ADDRESS"), include_dashboard=False, log_to_driver=False
        )
    # the scripts are not an installed package: ship their code to the workers by value
    from ray import cloudpickle

    for name in {fn.__module__, __name__}:
        module = sys.modules.get(name)
        if module is not None and name != "__main__":
            cloudpickle.register_pickle_by_value(module)
    remote = ray.remote(fn)
    refs = {remote.remote(*u): u for u in units}
    bar = progress(range(len(units)), total=len(units), desc=desc)
    while refs:
        done, _ = ray.wait(list(refs), num_returns=1)
        for r in done:
            u = refs.pop(r)
            next(bar, None)
            yield u, ray.get(r)
    for _ in bar:
        pass
