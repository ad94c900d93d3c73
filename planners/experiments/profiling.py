"""Profiling the compiled kernels with Linux ``perf`` (``scripts/profile_kernels.py``).

``perf record`` samples machine addresses; code that numba compiled at run time has no symbols,
so ``perf report`` shows it as bare ``[JIT]`` addresses.  ``perf`` names such code from a
*perf map*, ``/tmp/perf-<pid>.map``: one line ``<start hex> <size hex> <name>`` per function.
:func:`write_perf_map` writes that map for every function numba compiled in this process.

numba keeps the LLVM module, and so the addresses, only of the functions it compiled in this
process, not of those it loaded from its on-disk cache: a profile starts from an empty kernel
cache (the script points ``$NUMBA_CACHE_DIR`` at a fresh folder before the kernels load).
Sizes are the distance to the next function's start, so a size may include padding.

:func:`profile_window` records only while a workload runs (``perf record -p <pid>``, started
after the compile and stopped when the workload returns), so the compile's own samples are not
in the profile.  Nothing here is used by tests to measure speed.
"""

from __future__ import annotations

import gc
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from planners.errors import ExperimentConfigError
from pursuit_env.config import DEFAULT_MAX_CYCLES

__all__ = [
    "PLAN_STAGES",
    "Workload",
    "compiled_functions",
    "demangle",
    "perf_libraries",
    "perf_report",
    "plans_profile",
    "plans_workload",
    "profile_window",
    "smart_workload",
    "stage_shares",
    "vector_workload",
    "write_perf_map",
]

_MAX_SIZE = 1 << 20  # a gap larger than this is not one function: write a nominal size
_NOMINAL_SIZE = 0x2000


def compiled_functions() -> list[tuple[int, int, str]]:
    """``(address, size, symbol)`` of every function numba compiled in this process, sorted by
    address (the defined functions of each compiled library's LLVM module)."""
    from numba.core.dispatcher import Dispatcher
    from numba.core.registry import cpu_target

    engine = cpu_target.target_context.codegen()._engine._ee
    addresses: dict[int, str] = {}
    for obj in gc.get_objects():
        try:
            if not isinstance(obj, Dispatcher):
                continue
        except ReferenceError:  # a weak proxy whose object is gone
            continue
        for cres in obj.overloads.values():
            module = getattr(getattr(cres, "library", None), "_final_module", None)
            if module is None:  # loaded from the on-disk cache: no module
                continue
            for fn in module.functions:
                if not fn.is_declaration:
                    address = engine.get_function_address(fn.name)
                    if address:
                        addresses[address] = fn.name
    items = sorted(addresses.items())
    out = []
    for i, (address, name) in enumerate(items):
        gap = items[i + 1][0] - address if i + 1 < len(items) else _NOMINAL_SIZE
        out.append((address, gap if 0 < gap < _MAX_SIZE else _NOMINAL_SIZE, name))
    return out


def write_perf_map(path: str | os.PathLike[str] | None = None) -> Path:
    """Write the perf map of :func:`compiled_functions` (default ``/tmp/perf-<pid>.map``, where
    ``perf report`` looks for it); returns its path."""
    target = Path(path) if path is not None else Path(f"/tmp/perf-{os.getpid()}.map")
    lines = [f"{a:x} {s:x} {n}\n" for a, s, n in compiled_functions()]
    target.write_text("".join(lines))
    return target


def demangle(symbol: str) -> str:
    """A numba symbol as a dotted Python name: ``_ZN11pursuit_env8geometry12segment_freeB3v29...``
    -> ``pursuit_env.geometry.segment_free`` (its length-prefixed parts, up to the
    specialization's suffix); other symbols unchanged."""
    prefix = "cfunc." if symbol.startswith("cfunc.") else ""
    body = symbol.removeprefix("cfunc.")
    if not body.startswith("_ZN"):
        return symbol
    s, i, parts = body[3:], 0, []
    while i < len(s) and s[i].isdigit():
        j = i
        while j < len(s) and s[j].isdigit():
            j += 1
        n = int(s[i:j])
        parts.append(s[j : j + n])
        i = j + n
    name = ".".join(p.replace("_3clocals_3e", "<locals>") for p in parts)
    return prefix + name if name else symbol


def _perf() -> str:
    perf = shutil.which("perf")
    if perf is None:
        raise ExperimentConfigError("perf not found on PATH (Linux perf is needed to profile)")
    return perf


def profile_window(
    workload: Callable[[], Any], data: str | os.PathLike[str], frequency: int = 999
) -> float:
    """Run ``workload()`` while ``perf record`` samples this process at ``frequency`` Hz into
    ``data``; returns the workload's wall seconds.  Call it after the compile (a warm-up) and
    after :func:`write_perf_map`."""
    if frequency < 1:
        raise ExperimentConfigError(f"frequency must be >= 1 Hz, got {frequency}")
    cmd = [_perf(), "record", "-q", "-F", str(frequency), "-p", str(os.getpid()), "-o", str(data)]
    rec = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(0.5)  # perf attaches
    if rec.poll() is not None:
        err = rec.stderr.read().decode(errors="replace").strip() if rec.stderr else ""
        raise ExperimentConfigError(f"perf record failed: {err.splitlines()[-1] if err else '?'}")
    t0 = time.perf_counter()
    try:
        workload()
    finally:
        took = time.perf_counter() - t0
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
    return took


def _report_rows(data: str | os.PathLike[str], sort: str) -> list[list[str]]:
    """The sample rows of ``perf report --sort <sort>`` on ``data``: [percent, field, ...]."""
    cmd = [_perf(), "report", "-i", str(data), "--no-children", "--sort", sort]
    cmd += ["--stdio", "--field-separator=|"]
    text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rows = []
    for line in text.splitlines():
        fields = [f.strip() for f in line.split("|")]
        if not line.startswith("#") and len(fields) >= 2 and fields[0].endswith("%"):
            rows.append(fields)
    return rows


def perf_libraries(data: str | os.PathLike[str]) -> list[tuple[float, str]]:
    """Each library's share of the samples of ``data``, ``(percent, library)``, largest first;
    numba's compiled code is ``[JIT]`` (the Python interpreter, numpy and libm beside it say how
    much of a workload is not compiled)."""
    out: dict[str, float] = {}
    for fields in _report_rows(data, "dso"):
        name = "[JIT]" if fields[1].startswith("[JIT]") else fields[1]
        out[name] = out.get(name, 0.0) + float(fields[0].rstrip("%"))
    return sorted(((pct, name) for name, pct in out.items()), reverse=True)


def perf_report(data: str | os.PathLike[str], top: int = 25) -> list[tuple[float, str]]:
    """The ``top`` symbols of ``data`` by share of its samples, ``(percent, name)``: numba's
    names demangled (:func:`demangle`), unnamed JIT addresses as ``[JIT]``, others as
    ``name (library)``."""
    rows = []
    for fields in _report_rows(data, "dso,symbol"):
        if len(fields) < 3:
            continue
        dso, symbol = fields[1], re.sub(r"^\[[.k]\]\s*", "", fields[2])
        if dso.startswith("[JIT]"):
            name = "[JIT]" if symbol.startswith("0x") else demangle(symbol)
        else:
            name = f"{symbol} ({dso})"
        rows.append((float(fields[0].rstrip("%")), name))
    return rows[:top]


# What each symbol of a plan's profile is part of, for the benchmark's breakdown: the first
# stage with a matching prefix wins (the nearest-node search before the rest of the RRT's
# kernel; the scan of trees below 24 nodes is inlined into the RRT's loop, ``_grow``).
PLAN_STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "nearest_node",
        ("planners.paths.rrt_kernel._scan_nearest", "planners.paths.rrt_kernel._grid_nearest"),
    ),
    ("rrt_loop", ("planners.paths.rrt_kernel.", "planners.paths.rng.")),
    ("segment_test", ("pursuit_env.geometry.", "pursuit_env.clearance.")),
    ("simplify", ("planners.paths.simplify.",)),
    (
        "walk",
        (
            "planners.paths.walk.",
            "planners.paths.fan.",
            "planners.paths.argsort.",
            "planners.paths.polyline.",
        ),
    ),
    ("batch", ("planners.paths.batch.",)),
    ("libm", ("(libm",)),
    ("reference_counts", ("NRT_incref", "NRT_decref")),
    ("allocation", ("NRT_", "malloc", "_int_malloc", "_int_free", "cfree", "free (")),
)


def stage_shares(rows: list[tuple[float, str]]) -> dict[str, float]:
    """The percent of a profile's samples in each of :data:`PLAN_STAGES` (and ``other``), from
    :func:`perf_report`'s ``(percent, name)`` rows; a symbol's library counts for the libm
    stage (``name (libm.so.6)``)."""
    out = {name: 0.0 for name, _ in PLAN_STAGES}
    out["other"] = 0.0
    for pct, name in rows:
        for stage, prefixes in PLAN_STAGES:
            if any(name.startswith(p) or (p.startswith("(") and p in name) for p in prefixes):
                out[stage] += pct
                break
        else:
            out["other"] += pct
    return {name: round(pct, 2) for name, pct in out.items()}


def plans_profile(n_plans: int, repeat: int, seed: int, timeout_s: float = 900.0) -> dict[str, Any]:
    """Where a plan's time goes, for the benchmark's breakdown: ``scripts/profile_kernels.py
    --workload plans`` in a child process (it compiles the kernels afresh, so that perf can
    name them), its samples grouped by :func:`stage_shares` (``stage_percent``: the
    nearest-node search's share among them), its µs per plan under the profiler and its top
    symbols.  ``{"skipped": reason}`` where perf cannot record (not installed, not permitted)
    or the child fails."""
    script = Path(__file__).resolve().parents[2] / "scripts" / "profile_kernels.py"
    cmd = [sys.executable, str(script), "--workload", "plans", "--plans", str(n_plans)]
    cmd += ["--repeat", str(repeat), "--seed", str(seed), "--top", "1000"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"skipped": f"the profile did not finish in {timeout_s:.0f} s"}
    if res.returncode != 0:
        lines = res.stderr.strip().splitlines()
        return {"skipped": lines[-1] if lines else f"exit status {res.returncode}"}
    result = json.loads(res.stdout)
    rows = [(row["percent"], row["symbol"]) for row in result["top"]]
    return {
        "command": " ".join(["python", "scripts/profile_kernels.py", *cmd[2:]]),
        "us_per_plan_under_perf": result["us_per_unit"],
        "stage_percent": stage_shares(rows),
        "jit_percent": next(
            (r["percent"] for r in result["by_library"] if r["library"] == "[JIT]"), 0.0
        ),
        "top": [{"percent": pct, "symbol": name} for pct, name in rows[:12]],
    }


# -- the workloads of scripts/profile_kernels.py ----------------------------------------------
class Workload(NamedTuple):
    """A workload to profile: ``warm()`` compiles (call it before :func:`write_perf_map`),
    ``work()`` is what :func:`profile_window` records, ``units`` how many plans or decisions
    ``work()`` makes."""

    warm: Callable[[], Any]
    work: Callable[[], Any]
    units: int


def plans_workload(n_plans: int, repeat: int, seed: int) -> Workload:
    """``repeat`` batched ``sample_many`` calls of ``n_plans`` plans between random Bremen
    landmark pairs (the RRT benchmark's pairs), one numba thread."""
    import numba
    import numpy as np

    from planners.experiments.rrt_benchmark import landmark_pairs
    from planners.rrt import PathSampler
    from pursuit_env.city import load_city

    numba.set_num_threads(1)
    town = load_city("bremen")
    pairs = landmark_pairs(n_plans, np.random.default_rng(seed), len(town.landmark_names))
    starts, goals = town.landmark_xy[pairs[:, 0]], town.landmark_xy[pairs[:, 1]]
    sampler = PathSampler(town)
    rng = np.random.default_rng(seed)

    def warm() -> None:
        sampler.sample_many(starts[:4], goals[:4], DEFAULT_MAX_CYCLES, rng)

    def work() -> None:
        for _ in range(repeat):
            sampler.sample_many(starts, goals, DEFAULT_MAX_CYCLES, rng)

    return Workload(warm, work, n_plans * repeat)


def smart_workload(decisions: int, seed: int) -> Workload:
    """``decisions`` first decisions of a smart chaser at the Gym opponents' RL budget
    (:data:`planners.opponents.RL_BUDGET`'s K and L), each after a reset with its own seed,
    one worker and one numba thread."""
    import numba

    from planners import make_agent
    from planners.opponents import RL_BUDGET
    from pursuit_env import pursuit_v0

    numba.set_num_threads(1)
    agent = make_agent(
        "chaser",
        "smart",
        K=RL_BUDGET["K"],
        L=RL_BUDGET["L"],
        max_cycles=DEFAULT_MAX_CYCLES,
        workers=1,
    )
    env = pursuit_v0.parallel_env(max_cycles=DEFAULT_MAX_CYCLES)
    obs, infos = env.reset(seed=seed)

    def warm() -> None:
        agent.reset(seed=seed)
        agent.act(obs["chaser_0"], infos["chaser_0"])

    def work() -> None:
        for k in range(decisions):
            agent.reset(seed=seed + 1 + k)
            agent.act(obs["chaser_0"], infos["chaser_0"])

    return Workload(warm, work, decisions)


def vector_workload(n_envs: int, steps: int, seed: int) -> Workload:
    """``steps`` steps of ``pursuit_v0.vector_env(n_envs)`` (the raw multi-agent form, both
    agents) with random actions from a fixed pool, as the batched benchmark steps it; units are
    env steps (``n_envs`` per call)."""
    import numpy as np

    from planners.experiments.benchmarks import random_joint_actions
    from pursuit_env import pursuit_v0

    venv = pursuit_v0.vector_env(n_envs)
    venv.reset(seed=seed)
    pool = random_joint_actions(n_envs, np.random.default_rng(seed))

    def warm() -> None:
        venv.step(pool[0])

    def work() -> None:
        for k in range(steps):
            venv.step(pool[k % len(pool)])

    return Workload(warm, work, n_envs * steps)
