"""planners.experiments.profiling: the perf map of numba's compiled functions, the demangler,
perf's absence as a clear error, and (slow, where perf can record) scripts/profile_kernels.py
end to end.  Nothing here measures speed."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from helpers import ROOT, SCRIPTS

from planners.errors import ExperimentConfigError
from planners.experiments import profiling
from planners.experiments.profiling import (
    compiled_functions,
    demangle,
    perf_libraries,
    perf_report,
    profile_window,
    write_perf_map,
)


def test_demangle_reads_numbas_length_prefixed_names() -> None:
    mangled = "_ZN11pursuit_env8geometry12segment_freeB3v29B38c8tJTIeFIjxEdddd"
    assert demangle(mangled) == "pursuit_env.geometry.segment_free"
    assert demangle("cfunc." + mangled) == "cfunc.pursuit_env.geometry.segment_free"
    local = "_ZN5numba7cpython8builtins6ol_min12_3clocals_3e4implB3v28B54c8"
    assert demangle(local) == "numba.cpython.builtins.ol_min.<locals>.impl"
    assert demangle("malloc") == "malloc"  # not numba's: unchanged
    assert demangle("_ZNfoo") == "_ZNfoo"  # no parts: unchanged


def _fresh_kernel():  # noqa: ANN202
    """A kernel compiled in this process (no cache), so that its module is kept."""

    @numba.njit(cache=False)
    def profiling_probe_kernel(x: np.ndarray) -> float:
        return float(x.sum() * 2.0)

    assert profiling_probe_kernel(np.arange(3.0)) == 6.0
    return profiling_probe_kernel


def test_the_perf_map_lists_freshly_compiled_functions(tmp_path: Path) -> None:
    kernel = _fresh_kernel()  # kept alive: the map lists live dispatchers
    rows = compiled_functions()
    assert any("profiling_probe_kernel" in name for _, _, name in rows)
    addresses = [a for a, _, _ in rows]
    assert addresses == sorted(addresses) and len(set(addresses)) == len(addresses)
    assert all(size > 0 for _, size, _ in rows)
    path = write_perf_map(tmp_path / "perf-1.map")
    lines = path.read_text().splitlines()
    assert len(lines) == len(rows)
    start, size, name = lines[0].split(" ", 2)
    assert int(start, 16) == rows[0][0] and int(size, 16) == rows[0][1] and name == rows[0][2]
    assert kernel(np.ones(2)) == 4.0


def test_without_perf_the_error_says_so(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(profiling.shutil, "which", lambda name: None)
    with pytest.raises(ExperimentConfigError, match="perf not found"):
        profile_window(lambda: None, tmp_path / "perf.data")
    with pytest.raises(ExperimentConfigError, match="perf not found"):
        perf_report(tmp_path / "perf.data")
    with pytest.raises(ExperimentConfigError, match="perf not found"):
        perf_libraries(tmp_path / "perf.data")


def test_a_sampling_rate_below_one_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ExperimentConfigError, match="frequency"):
        profile_window(lambda: None, tmp_path / "perf.data", frequency=0)


def _perf_can_record() -> bool:
    perf = shutil.which("perf")
    if perf is None:
        return False
    probe = subprocess.run(
        [perf, "record", "-q", "-o", os.devnull, "--", "true"], capture_output=True, timeout=60
    )
    return probe.returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="Linux perf")
def test_profile_kernels_script_names_the_compiled_kernels(tmp_path: Path) -> None:
    """The script compiles afresh, records the workload only, and names numba's functions."""
    if not _perf_can_record():
        pytest.skip("perf cannot record here")
    data = tmp_path / "plans.data"
    out = subprocess.run(
        [sys.executable, str(SCRIPTS / "profile_kernels.py"), "--plans", "300", "--repeat", "3"]
        + ["--data", str(data), "--top", "40"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout)
    assert result["workload"] == "plans" and result["units"] == 900
    assert data.exists() and result["us_per_unit"] > 0
    libraries = {row["library"]: row["percent"] for row in result["by_library"]}
    assert "[JIT]" in libraries and 0 < sum(libraries.values()) <= 100.5
    names = [row["symbol"] for row in result["top"]]
    assert any(n.startswith("pursuit_env.geometry.") for n in names), names
    assert any(n.startswith("planners.paths.") for n in names), names


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="Linux perf")
def test_the_benchmarks_plan_profile_groups_every_sample() -> None:
    """``plans_profile`` (the RRT benchmark's ``profile``) runs the script in a child and
    groups its samples by stage: every symbol falls in a stage, so the shares add up to the
    profile's, and the nearest-node search and the segment tests both hold samples."""
    if not _perf_can_record():
        assert "skipped" in profiling.plans_profile(30, 1, 0)
        return
    result = profiling.plans_profile(300, 3, 0)
    assert "skipped" not in result, result
    shares = result["stage_percent"]
    assert set(shares) == {name for name, _ in profiling.PLAN_STAGES} | {"other"}
    assert 95.0 < sum(shares.values()) <= 100.5
    assert shares["nearest_node"] > 0 and shares["segment_test"] > 0
    assert result["us_per_plan_under_perf"] > 0 and result["top"]


def test_the_vector_workload_steps_the_batched_env() -> None:
    """The batched env's workload steps ``vector_env(n)`` ``steps`` times; its units are env
    steps."""
    load = profiling.vector_workload(8, 5, 0)
    assert load.units == 40
    load.warm()
    load.work()


@pytest.mark.parametrize("flag", ["--envs", "--steps"])
def test_profile_kernels_refuses_a_vector_size_below_one(flag: str) -> None:
    out = subprocess.run(
        [sys.executable, str(SCRIPTS / "profile_kernels.py"), "--workload", "vector", flag, "0"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert out.returncode == 2 and f"{flag} must be >= 1" in out.stderr


def test_stage_shares_group_a_plans_symbols_by_stage() -> None:
    """The benchmark's breakdown of a plan's profile: the nearest-node search before the rest
    of the RRT's kernel, libm by its library, reference counts apart from other NRT calls,
    and every other symbol in ``other``; the shares add up to the rows'."""
    rows = [
        (20.0, "planners.paths.rrt_kernel._scan_nearest"),
        (5.0, "planners.paths.rrt_kernel._grid_nearest"),
        (15.0, "planners.paths.rrt_kernel._grow"),
        (2.0, "planners.paths.rng.uniform01"),
        (18.0, "pursuit_env.geometry._segment_blocked_by"),
        (12.0, "pursuit_env.clearance.grid_verdict"),
        (4.0, "planners.paths.simplify._partial_shortcut"),
        (5.0, "planners.paths.walk.walk_path"),
        (1.0, "planners.paths.fan.fill_arcs"),
        (1.0, "planners.paths.argsort.quick_argsort"),
        (5.0, "__sincos_fma (libm.so.6)"),
        (2.0, "NRT_incref"),
        (1.0, "NRT_MemInfo_alloc_aligned (_nrt_python.cpython-311-x86_64-linux-gnu.so)"),
        (1.0, "malloc (libc.so.6)"),
        (3.0, "_PyEval_EvalFrameDefault (libpython3.11.so.1.0)"),
    ]
    shares = profiling.stage_shares(rows)
    assert shares == {
        "nearest_node": 25.0,
        "rrt_loop": 17.0,
        "segment_test": 30.0,
        "simplify": 4.0,
        "walk": 7.0,
        "batch": 0.0,
        "libm": 5.0,
        "reference_counts": 2.0,
        "allocation": 2.0,
        "other": 3.0,
    }
    assert sum(shares.values()) == pytest.approx(sum(p for p, _ in rows))


def test_every_path_kernel_module_has_a_stage() -> None:
    """Each module of ``planners/paths/`` is named by a stage of the plan's breakdown, so that a
    new kernel module's samples do not fall into ``other``."""
    from pathlib import Path

    import planners.paths

    folder = Path(planners.paths.__file__).parent
    modules = {f"planners.paths.{p.stem}." for p in folder.glob("*.py") if p.stem != "__init__"}
    named = {prefix for _, prefixes in profiling.PLAN_STAGES for prefix in prefixes}
    assert modules - named == set()
