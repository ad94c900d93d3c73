"""The compile helper (planners/compile_helper.py) and the precompile command
(planners/precompile.py): when a helper starts, its lock, and that it compiles the kernels with
the argument types the pipeline gives them (a kernel compiled for other types is a different
specialization, and the first plan would compile its own)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numba
import pytest
from numba import types

from planners import compile_helper
from planners.compile_helper import (
    PRECOMPILE_ENV,
    claim,
    finish,
    helper_wanted,
    release,
    start_helper,
)
from pursuit_env.kernel_cache import COMPILE_LOG_ENV

REPO = Path(__file__).resolve().parents[1]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_helper_is_wanted_only_with_two_cores_and_no_stamp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    assert helper_wanted(tmp_path, cpus=2)
    assert not helper_wanted(tmp_path, cpus=1)
    monkeypatch.setenv(PRECOMPILE_ENV, "0")
    assert not helper_wanted(tmp_path, cpus=2)
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    for part in ("helper", "all"):
        finish(tmp_path, part)
        assert not helper_wanted(tmp_path, cpus=2), part
        (tmp_path / f"precompiled-{part}").unlink()
    assert helper_wanted(tmp_path, cpus=2)


def test_the_lock_is_exclusive_and_a_dead_holders_lock_is_taken_over(tmp_path: Path) -> None:
    me, parent = os.getpid(), os.getppid()
    assert claim(tmp_path, "helper", me)
    assert claim(tmp_path, "helper", me)  # its own lock
    assert not claim(tmp_path, "helper", parent)  # held by a live process
    release(tmp_path, "helper")
    assert claim(tmp_path, "helper", parent)
    (tmp_path / "precompile-helper.lock").write_text(str(_dead_pid()))
    assert claim(tmp_path, "helper", me)
    assert (tmp_path / "precompile-helper.lock").read_text() == str(me)


class _FakePopen:
    calls: list[dict[str, Any]] = []

    def __init__(self, cmd: list[str], **kwargs: Any) -> None:
        _FakePopen.calls.append({"cmd": cmd, **kwargs})


def test_start_helper_starts_one_quiet_helper_per_process(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "kernels-0123"
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    monkeypatch.setenv(COMPILE_LOG_ENV, str(tmp_path / "log.json"))
    monkeypatch.setattr(compile_helper, "_cpus", lambda: 2)
    monkeypatch.setattr(compile_helper, "_started", False)
    monkeypatch.setattr(subprocess, "Popen", _FakePopen)
    _FakePopen.calls = []
    assert isinstance(start_helper(cache), _FakePopen)
    (call,) = _FakePopen.calls
    assert call["cmd"] == [
        sys.executable, "-m", "planners.precompile", "--part", "helper", "--cache", str(cache)
    ]  # fmt: skip
    assert call["env"][PRECOMPILE_ENV] == "0"  # the helper starts no helper
    assert call["env"]["NUMBA_CACHE_DIR"] == str(tmp_path)  # the same kernel folder
    # the parent's compile log is its own; the helper's goes beside it
    assert call["env"][COMPILE_LOG_ENV] == str(tmp_path / "log.json") + ".helper.json"
    assert call["stdout"] == call["stderr"] == subprocess.DEVNULL
    assert call["start_new_session"]
    assert (cache / "precompile-helper.lock").read_text() == str(os.getpid())
    assert start_helper(cache) is None  # once per process
    # a process that found no helper wanted asks no more (no files checked again)
    monkeypatch.setattr(compile_helper, "_started", False)
    monkeypatch.setenv(PRECOMPILE_ENV, "0")
    assert start_helper(tmp_path / "other") is None
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    assert start_helper(tmp_path / "other") is None
    assert not (tmp_path / "other").exists()
    # another process's live helper holds the lock: none is started
    monkeypatch.setattr(compile_helper, "_started", False)
    (cache / "precompile-helper.lock").write_text(str(os.getppid()))
    assert start_helper(cache) is None
    assert len(_FakePopen.calls) == 1


def test_no_helper_and_no_error_where_the_cache_cannot_be_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the cache's parent folder should be
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    monkeypatch.setattr(compile_helper, "_cpus", lambda: 2)
    monkeypatch.setattr(compile_helper, "_started", False)
    monkeypatch.setattr(subprocess, "Popen", _FakePopen)
    _FakePopen.calls = []
    assert start_helper(blocked / "kernels-0123") is None
    assert _FakePopen.calls == []


def test_a_helper_for_another_kernel_folder_gives_its_lock_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planners.precompile import main

    claim(tmp_path, "helper", os.getppid())  # as a parent would have, for its own folder
    assert main(["--part", "helper", "--cache", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error: this process's kernel cache is ")
    assert not (tmp_path / "precompile-helper.lock").exists()


def test_precompile_all_stamps_its_folder_and_yields_to_a_live_holder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """(The kernels go to this session's cache; the stamps and locks to ``tmp_path``.)"""
    from planners import precompile as pc

    monkeypatch.setattr(pc, "cache_dir", lambda: tmp_path)
    # where a helper would be wanted: the sampler precompile builds must not start one
    monkeypatch.setattr(compile_helper, "cache_dir", lambda: tmp_path / "helper-folder")
    monkeypatch.setattr(compile_helper, "_started", False)
    monkeypatch.setattr(compile_helper, "_cpus", lambda: 2)
    monkeypatch.setenv(PRECOMPILE_ENV, "1")
    monkeypatch.setattr(subprocess, "Popen", _FakePopen)
    _FakePopen.calls = []
    claim(tmp_path, "all", os.getppid())  # a live process compiles it
    assert pc.main([]) == 0
    assert "another process is compiling the all part" in capsys.readouterr().out
    release(tmp_path, "all")
    assert pc.precompile("all") == [*pc.HELPER_GROUPS, "plan", "isovist"]
    assert (tmp_path / "precompiled-all").exists()
    assert not list(tmp_path.glob("*.lock"))
    assert not helper_wanted(tmp_path, cpus=2)  # "all" covers the helper's part
    # it compiled the kernels itself: its sampler started no helper, and none starts now
    assert _FakePopen.calls == []
    assert not (tmp_path / "helper-folder").exists()
    assert start_helper(tmp_path / "kernels-other") is None
    assert _FakePopen.calls == []


def test_precompile_rejects_an_unknown_part() -> None:
    from planners.precompile import precompile

    with pytest.raises(ValueError, match="'nope'"):
        precompile("nope")


def test_the_helpers_kernels_have_the_pipelines_argument_types() -> None:
    """The helper calls the kernels from Python: with the types of the arrays and scalars that
    sample_rows passes them (C-contiguous writable float64 paths and uniforms, float64 and
    int64 scalars, the sampler's bounds and its CityArrays with writable scratch), or the first
    plan would not find them in the cache."""
    from planners.paths.simplify import smooth_path
    from planners.paths.walk import escape_move, walk_on_path
    from planners.precompile import _groups
    from planners.rrt import PathSampler

    groups = _groups()
    bounds, ca = PathSampler("bremen")._arrays
    path = types.Array(types.float64, 2, "C")
    city = numba.typeof(ca)
    assert numba.typeof(ca.touches) == types.Array(types.float64, 1, "C")  # writable
    f8 = types.float64
    expected = {
        smooth_path: (path, types.Array(f8, 1, "C"), types.boolean, f8, types.int64, f8, city),
        escape_move: (f8, f8, f8, f8, f8, numba.typeof(bounds), city),
        walk_on_path: (path, f8, city),
    }
    before = {kernel: set(kernel.signatures) for kernel in expected}
    groups["smooth"]()
    groups["fallbacks"]()
    for kernel, sig in expected.items():
        assert sig in kernel.signatures, (kernel, kernel.signatures)
        assert set(kernel.signatures) - before[kernel] <= {sig}, kernel.signatures


@pytest.mark.slow
def test_a_first_plan_after_the_helper_compiles_none_of_its_kernels(tmp_path: Path) -> None:
    """End to end, in fresh processes on an empty kernel cache: ``python -m planners.precompile
    --part helper``, then a first plan and an env step, which compile none of the helper's
    kernels again (numba's compile log)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), PRECOMPILE_ENV: "0"}
    done = subprocess.run(
        [sys.executable, "-m", "planners.precompile", "--part", "helper"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "compiled smooth, fan, fallbacks, env_step, visible" in done.stdout
    assert list((tmp_path / "numba").glob("*/precompiled-helper"))
    assert not list((tmp_path / "numba").glob("*/precompile-*.lock"))
    log = tmp_path / "log.json"
    first = (
        "import numpy as np\n"
        "from planners.rrt import PathSampler\n"
        "from pursuit_env import pursuit_v0\n"
        "s = PathSampler('bremen')\n"
        "s.sample_many(['A', 'B'], ['C', 'D'], 8, np.random.default_rng(0))\n"
        "e = pursuit_v0.parallel_env()\n"
        "e.reset(seed=0)\n"
        "e.step({a: np.zeros(3, dtype=np.float32) for a in e.agents})\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", first],
        cwd=REPO,
        env={**env, COMPILE_LOG_ENV: str(log)},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    compiled = {row["kernel"].rsplit(".", 1)[-1] for row in json.loads(log.read_text())}
    helpers = {
        "_reduce_vertices",
        "_partial_shortcut",
        "_cut_corners",
        "escape_move",
        "walk_on_path",
        "fill_arcs",
        "chord_ok",
        "fan_scratch",
        "transition_kernel",
    }
    assert "sample_rows" in compiled  # the plan itself was compiled here
    assert not compiled & helpers, compiled & helpers
