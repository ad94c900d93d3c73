"""Units of work: their seeds and where they run (in-process, a local process pool, Ray)."""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from planners.rrt import share_threads

__all__ = ["unit_seed", "run_units", "progress"]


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
    max_retries: int = 3,
) -> Iterator[tuple[tuple[Any, ...], Any]]:
    """Run ``fn(*unit)`` for every unit and yield ``(unit, result)`` as each one finishes.

    ``backend="local"``: in-process for ``workers == 1``, else a spawn-context process pool;
    a unit whose worker process died is run again in a fresh pool (up to ``max_retries``
    times; an exception raised *by* ``fn`` is not retried but raised).  On an error, Ctrl-C or
    when the caller stops iterating, the pool's workers are terminated.
    ``backend="ray"``: Ray tasks on whatever cluster ``ray.init()`` connects to (``RAY_ADDRESS``
    or a local instance).  Each unit carries its own seed, so results do not depend on the
    backend, the worker count or the completion order.
    """
    if not units:
        return
    if backend == "ray":
        yield from _run_ray(fn, units, desc, max_retries)
        return
    if backend != "local":
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    if workers <= 1:
        for u in progress(units, total=len(units), desc=desc):
            yield u, fn(*u)
        return
    yield from _run_pool(fn, units, workers, desc, max_retries)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the worker processes now (no orphans)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)
        if p.is_alive():  # pragma: no cover - a worker ignoring SIGTERM
            p.kill()
            p.join(timeout=5)


def _run_pool(
    fn: Callable[..., Any],
    units: list[tuple[Any, ...]],
    workers: int,
    desc: str,
    max_retries: int,
) -> Iterator[tuple[tuple[Any, ...], Any]]:
    """The process-pool backend: a worker that dies (killed, out of memory) breaks the pool;
    the units it lost are resubmitted to a fresh pool, each at most ``max_retries`` times."""
    todo = list(range(len(units)))
    lost = [0] * len(units)
    bar = progress(range(len(units)), total=len(units), desc=desc)
    ctx = mp.get_context("spawn")
    while todo:
        n_proc = min(workers, len(todo))
        pool = ProcessPoolExecutor(
            max_workers=n_proc,
            mp_context=ctx,
            initializer=share_threads,
            initargs=(n_proc,),
        )
        clean = False
        try:
            pending: dict[Future[Any], int] = {pool.submit(fn, *units[i]): i for i in todo}
            todo = []
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                broken = False
                for f in done:
                    i = pending.pop(f)
                    try:
                        result = f.result()
                    except BrokenProcessPool:
                        lost[i] += 1
                        if lost[i] > max_retries:
                            raise
                        todo.append(i)
                        broken = True
                        continue
                    next(bar, None)
                    yield units[i], result
                if broken:  # every unit still in the broken pool is redone in a fresh one
                    todo.extend(pending.values())
                    pending = {}
            clean = True
        finally:
            if clean:
                pool.shutdown(wait=True)
            else:  # an error, Ctrl-C or the consumer stopping early
                _stop_pool(pool)
    for _ in bar:
        pass


def _run_ray(
    fn: Callable[..., Any], units: list[tuple[Any, ...]], desc: str, max_retries: int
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
    # fn's module and this one (library modules, e.g. planners.experiments.tournament) travel
    # with the tasks by value, so the workers run the driver's code of them even where their
    # installed copy differs; what those modules import (planners, pursuit_env, numpy) must be
    # installed on the workers (a local Ray instance shares this environment).  A function
    # defined in a script (module "__main__") is pickled by value by cloudpickle anyway.
    from ray import cloudpickle

    for name in {fn.__module__, __name__}:
        module = sys.modules.get(name)
        if module is not None and name != "__main__":
            cloudpickle.register_pickle_by_value(module)
    remote = ray.remote(max_retries=max_retries)(fn)  # Ray reruns tasks whose worker died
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
