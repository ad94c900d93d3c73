"""The helper process beside a first plan (:func:`start_helper`): when to start it, and the
stamp and lock files it keeps in the kernel cache folder. What it compiles, and the command it
runs, are in :mod:`planners.precompile`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba

from pursuit_env.kernel_cache import COMPILE_LOG_ENV

__all__ = [
    "PRECOMPILE_ENV",
    "cache_dir",
    "claim",
    "compile_here",
    "finish",
    "helper_log",
    "helper_wanted",
    "hold",
    "release",
    "start_helper",
]

PRECOMPILE_ENV = "PURSUIT_PRECOMPILE"  # "0": no helper process
_started = False  # this process has asked for a helper already (or compiles its kernels itself)


def cache_dir() -> Path:
    """numba's kernel cache folder now (:func:`pursuit_env.kernel_cache.use_kernel_cache`)."""
    return Path(str(numba.config.CACHE_DIR))  # type: ignore[attr-defined]


def _stamp(cache: Path, part: str) -> Path:
    return cache / f"precompiled-{part}"


def _lock(cache: Path, part: str) -> Path:
    return cache / f"precompile-{part}.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def claim(cache: Path, part: str, pid: int) -> bool:
    """Take the lock of ``part`` in ``cache`` for process ``pid`` (atomically: of two processes
    claiming at once, one wins); a lock left by a process that no longer runs is taken over.
    Returns whether the lock is now ``pid``'s."""
    cache.mkdir(parents=True, exist_ok=True)
    lock = _lock(cache, part)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                holder = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                holder = 0
            if holder == pid:
                return True
            if holder > 0 and _alive(holder):
                return False
            lock.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(pid))
        return True
    return False


def hold(cache: Path, part: str, pid: int) -> None:
    """Write ``pid`` into the lock of ``part`` in ``cache``, claimed or not (the helper, for the
    lock its parent claimed for it)."""
    cache.mkdir(parents=True, exist_ok=True)
    _lock(cache, part).write_text(str(pid))


def release(cache: Path, part: str) -> None:
    """Remove the lock of ``part`` in ``cache``."""
    _lock(cache, part).unlink(missing_ok=True)


def finish(cache: Path, part: str) -> None:
    """Mark ``part`` as compiled into ``cache`` (its stamp) and release its lock."""
    _stamp(cache, part).write_text("")
    release(cache, part)


def helper_log(log: str | os.PathLike[str]) -> str:
    """Where the helper writes its compile log when its parent writes one to ``log``
    (``$PURSUIT_COMPILE_LOG``): ``<log>.helper.json``."""
    return f"{os.fspath(log)}.helper.json"


def helper_wanted(cache: Path | None = None, cpus: int | None = None) -> bool:
    """Whether :func:`start_helper` would start a helper: ``$PURSUIT_PRECOMPILE`` is not
    ``0``, the system is POSIX, there are at least two cores, and the helper part (or ``all``)
    has not finished on ``cache`` (default: numba's kernel cache folder). A live helper's lock
    is checked when it is claimed."""
    if os.environ.get(PRECOMPILE_ENV, "1") == "0" or os.name != "posix":
        return False  # (the lock's liveness check, os.kill(pid, 0), is POSIX's)
    if (cpus if cpus is not None else _cpus()) < 2:
        return False
    cache = cache if cache is not None else cache_dir()
    return not (_stamp(cache, "helper").exists() or _stamp(cache, "all").exists())


def compile_here() -> None:
    """This process compiles the kernels itself (:mod:`planners.precompile`): its samplers
    start no helper."""
    global _started
    _started = True


def start_helper(cache: Path | None = None) -> subprocess.Popen[bytes] | None:
    """Start ``python -m planners.precompile --part helper --cache <cache>`` (output discarded,
    in a session of its own) when :func:`helper_wanted` and no live helper holds the lock,
    asking at most once per process (and never after :func:`compile_here`). Returns the
    process, or None (also where the cache folder cannot be written or the process cannot be
    started: the helper only saves time). The helper runs on after this process ends, until
    its kernels are cached."""
    global _started
    if _started:
        return None
    _started = True  # asked once: a later sampler of this process checks no files again
    if not helper_wanted(cache):
        return None
    cache = cache if cache is not None else cache_dir()
    try:
        if not claim(cache, "helper", os.getpid()):
            return None
    except OSError:  # a cache folder this process cannot write: no helper, numba warns
        return None
    env = {**os.environ, PRECOMPILE_ENV: "0", "NUMBA_CACHE_DIR": str(cache.parent)}
    log = env.pop(COMPILE_LOG_ENV, None)  # this process's compile log; the helper's beside it
    if log:
        env[COMPILE_LOG_ENV] = helper_log(log)
    try:
        return subprocess.Popen(
            [
                sys.executable,
                "-m",
                "planners.precompile",
                "--part",
                "helper",
                "--cache",
                str(cache),
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
    except OSError:
        release(cache, "helper")
        return None
