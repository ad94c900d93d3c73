"""Compiling ahead of use: numba kernels of the env and of the compiled planners, written into
the kernel cache (:mod:`pursuit_env.kernel_cache`) by a command or by a helper process.

A process's first plan compiles the kernels of the whole pipeline, one after another, on one
core. The env's step and the planners' visibility test come after it. On a machine with a
second core, the first compiled :class:`planners.rrt.PathSampler` of a process starts
``python -m planners.precompile --part helper`` beside it
(:func:`planners.compile_helper.start_helper`), unless the helper part has already run on this
kernel cache folder, or is running. The helper compiles the groups of :data:`HELPER_GROUPS`:
the kernels that a first plan meets late, and those that come after it. It writes them to the
cache, and numba hands them to the first plan when it gets there.

Either way the machine code is the same (the same sources, argument types and target), so
every result is the same bit for bit; only the wait changes. A kernel that both processes
reach first is compiled twice, which costs time, not correctness. numba writes its cache files
atomically.

``python -m planners.precompile`` compiles all of it and a whole plan, with nothing else
running (a container build step, a cluster's login node before its jobs).
``PURSUIT_PRECOMPILE=0`` turns the helper off. The test suite sets it, so that no test depends
on a helper's timing.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from planners.compile_helper import cache_dir, claim, compile_here, finish, hold, release
from planners.paths.fan import chord_ok, fan_scratch, make_fan
from planners.paths.simplify import smooth_path
from planners.paths.walk import escape_move, walk_on_path
from planners.rrt import PathSampler
from pursuit_env import load_city, pursuit_v0
from pursuit_env.geometry import isovist, visible

__all__ = ["HELPER_GROUPS", "PARTS", "main", "precompile"]

# The helper's groups in the order it compiles them: first what a first plan reaches soonest
# (its shortcut and smoothing, after the RRT), then the walk's chord fan (the leaf kernels the
# walk reaches after its first steps), the fallback walks it reaches near its end, then the
# env's step and the visibility test that follow it. The walk itself (walk_path) is not among
# them: a first plan reaches it before a helper could finish it, and both would compile it.
HELPER_GROUPS = ("smooth", "fan", "fallbacks", "env_step", "visible")
_ALL_ONLY = ("plan", "isovist")  # a whole plan through the sampler, the renderer's rays
PARTS = ("helper", "all")


def _groups() -> dict[str, Callable[[], None]]:
    """Each group: a call that compiles its kernels with the argument types that the env and
    the planners give them (through their own entry points where they have one)."""
    city = load_city("bremen")
    sampler = PathSampler(city, backend="compiled")
    bounds, ca = sampler._arrays
    params, iparams = sampler._params, sampler._iparams
    xy = np.array(city.landmark_xy[:2], dtype=np.float64)  # writable, as the pipeline's arrays
    speed = float(params[3])

    def smooth() -> None:
        u = np.full(4 * xy.shape[0], 0.5)
        smooth_path(xy, u, True, float(params[4]), int(iparams[2]), float(params[5]), ca)

    def fan() -> None:  # its leaf kernels, with the types walk_path gives them
        (x0, y0), _ = xy
        chord_ok(make_fan(float(x0), float(y0), speed, bounds, ca, fan_scratch(ca)), 0.0)

    def fallbacks() -> None:
        (x0, y0), (x1, y1) = xy
        escape_move(float(x0), float(y0), float(x1), float(y1), speed, bounds, ca)
        walk_on_path(xy, speed, ca)

    def env_step() -> None:
        env = pursuit_v0.parallel_env()
        env.reset(seed=0)
        env.step({agent: np.zeros(3, dtype=np.float32) for agent in env.agents})
        env.close()

    def vis() -> None:
        visible(city, xy[0], 0.0, xy[1:])

    def plan() -> None:  # through the sampler: its endpoint checks too
        sampler.sample_many(xy[:1], xy[1:], 4, np.random.default_rng(0))

    def isovist_rays() -> None:  # the renderer's view cone
        isovist(city, xy[0], 0.0)

    return {
        "smooth": smooth,
        "fan": fan,
        "fallbacks": fallbacks,
        "env_step": env_step,
        "visible": vis,
        "plan": plan,
        "isovist": isovist_rays,
    }


def precompile(part: str = "all", helper: bool = False) -> list[str]:
    """Compile the kernels of ``part`` into the kernel cache: ``"helper"`` the groups of
    :data:`HELPER_GROUPS`, ``"all"`` those, a whole plan through
    :meth:`planners.rrt.PathSampler.sample_many` and the renderer's isovist. Writes the part's
    stamp in the cache folder when done and returns the groups compiled; returns ``[]`` while
    another live process holds the part's lock. ``helper=True``: this process is the helper
    that a sampler claimed the lock for. Raises ``ValueError`` for an unknown part."""
    if part not in PARTS:
        raise ValueError(f"part must be one of {', '.join(PARTS)}, got {part!r}")
    cache = cache_dir()
    if helper:
        hold(cache, part, os.getpid())
    elif not claim(cache, part, os.getpid()):
        return []
    names = [*HELPER_GROUPS, *_ALL_ONLY] if part == "all" else list(HELPER_GROUPS)
    compile_here()  # its own sampler must not start a helper that compiles the same kernels
    try:
        calls = _groups()
        for name in names:
            calls[name]()
    except BaseException:
        release(cache, part)
        raise
    finish(cache, part)
    return names


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m planners.precompile",
        description="Compile the env's and the compiled planners' kernels into the kernel cache.",
    )
    parser.add_argument(
        "--part",
        default="all",
        choices=PARTS,
        help="all (default): everything; helper: what the helper beside a first plan compiles",
    )
    parser.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="the kernel cache folder the caller expects (the helper's parent passes its own); "
        "exit 2 if this process's differs",
    )
    args = parser.parse_args(argv)
    helper = args.part == "helper"
    if args.cache is not None and args.cache != cache_dir():
        if helper:  # a parent with other sources claimed the lock for us: give it back
            release(args.cache, args.part)
        print(f"error: this process's kernel cache is {cache_dir()}, not {args.cache}",
              file=sys.stderr)  # fmt: skip
        return 2
    names = precompile(args.part, helper=helper)
    if not names:
        print(f"another process is compiling the {args.part} part into {cache_dir()}")
    else:
        print(f"compiled {', '.join(names)} into {cache_dir()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
