"""The on-disk kernel cache folder is keyed by the kernels' sources."""

from __future__ import annotations

from pathlib import Path

import numba
import pytest

import pursuit_env
from pursuit_env.kernel_cache import kernel_cache_dir


def test_folder_changes_with_any_source_and_honours_numba_cache_dir(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    first = kernel_cache_dir(pkg)
    assert first.parent == tmp_path / "cache" and first.name.startswith("kernels-")
    assert kernel_cache_dir(pkg) == first  # deterministic
    (pkg / "a.py").write_text("x = 2\n")
    assert kernel_cache_dir(pkg) != first  # an edited kernel file: a fresh folder
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "b.py").write_text("")
    assert kernel_cache_dir(pkg) != first  # a new file too
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert kernel_cache_dir(pkg).parent == tmp_path / "xdg" / "pursuit"


def test_the_packages_kernels_use_a_source_keyed_folder() -> None:
    import planners  # noqa: F401  (sets the folder for the planners' kernels)

    folder = Path(numba.config.CACHE_DIR)  # type: ignore[attr-defined]
    assert folder.name.startswith("kernels-")
    planners_dir = Path(planners.__file__).parent
    keyed = (Path(pursuit_env.__file__).parent, planners_dir, planners_dir / "paths")
    assert folder == kernel_cache_dir(*keyed)
    # every folder holding compiled kernels is in the key (the key hashes a folder's own files)
    with_kernels = {
        p.parent
        for d in keyed[:2]
        for p in d.rglob("*.py")
        if "numba.njit" in p.read_text(encoding="utf-8")
    }
    assert with_kernels <= set(keyed)


def test_compile_times_are_recorded_per_kernel(tmp_path):
    """$PURSUIT_COMPILE_LOG: every compile of the process (a cache miss) is written at exit,
    with inclusive and exclusive seconds (the callee's compile counted in the caller's
    inclusive time only)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from pursuit_env.kernel_cache import COMPILE_LOG_ENV

    child = (
        "import pursuit_env, numba\n"
        "@numba.njit\n"
        "def inner(x):\n    return x + 1\n"
        "@numba.njit\n"
        "def outer(x):\n    return inner(x) * 2\n"
        "assert outer(1) == 4\n"
    )
    log = tmp_path / "compile.json"
    env = {
        **os.environ,
        COMPILE_LOG_ENV: str(log),
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "PYTHONPATH": str(Path(__file__).resolve().parents[1]),
    }
    done = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = {r["kernel"]: r for r in json.loads(log.read_text())}
    # every row carries its start on the wall clock (no bound on any time is asserted)
    assert all(isinstance(r["started_unix"], float) for r in rows.values())
    assert {"__main__.inner", "__main__.outer"} <= set(rows)
    inner, outer = rows["__main__.inner"], rows["__main__.outer"]
    assert 0 < inner["exclusive_s"] <= inner["inclusive_s"]
    assert outer["inclusive_s"] >= outer["exclusive_s"] + inner["inclusive_s"] - 1e-9
