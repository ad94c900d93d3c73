"""Where numba keeps the compiled kernels on disk: a folder keyed by the kernels' sources.

numba's own cache (``cache=True``) is invalidated only when the *file of the cached function*
changes, not when a compiled function it calls in another module does: after an update, a
kernel could run stale machine code of its callees.  :func:`use_kernel_cache` points numba at
``<root>/kernels-<hash>``, where the hash covers every source file of the given packages, so
any change of any kernel gives a fresh folder.  ``<root>`` is ``$NUMBA_CACHE_DIR`` when set,
else ``$XDG_CACHE_HOME/pursuit`` (``~/.cache/pursuit``).  It applies to the functions decorated
after the call; ``pursuit_env`` calls it for itself on import, and packages with kernels that
call ours (a planning package) call it again with their own folder added.  Old folders can be deleted
at any time; they are only caches.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any

import numba
import numba.core.event

__all__ = [
    "COMPILE_LOG_ENV",
    "CompileTimer",
    "LEAF",
    "kernel_cache_dir",
    "record_compile_times",
    "use_kernel_cache",
]

COMPILE_LOG_ENV = "PURSUIT_COMPILE_LOG"  # a JSON path: record every kernel's compile time there

# The options of a *leaf kernel*: ``@numba.njit(**LEAF)``.  A leaf allocates nothing and returns
# no array (nor a tuple holding one): it reads and writes arrays its caller owns and returns
# scalars.  It is compiled without numba's reference counting (``_nrt=False``): every call of a
# kernel with array arguments otherwise increments and decrements each array's count (atomic
# operations) on entry and exit: pure overhead for a kernel that keeps no reference.  The
# arithmetic is the same, so the results are the same bit for bit.  numba refuses to compile
# a leaf that allocates; returning an array from one would hand its caller a reference that was
# never counted, so a leaf's return annotation names scalars only (tests/test_layout.py checks).
LEAF: dict[str, Any] = {"cache": True, "_nrt": False}


def kernel_cache_dir(*package_dirs: str | os.PathLike[str]) -> Path:
    """The cache folder for kernels whose sources are the ``*.py`` files of ``package_dirs``."""
    h = hashlib.sha256(numba.__version__.encode())
    for d in package_dirs:
        for f in sorted(Path(d).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "pursuit",
    )
    return Path(root) / f"kernels-{h.hexdigest()[:16]}"


def use_kernel_cache(*package_dirs: str | os.PathLike[str]) -> Path:
    """Cache the kernels decorated from now on in :func:`kernel_cache_dir` of ``package_dirs``."""
    path = kernel_cache_dir(*package_dirs)
    numba.config.CACHE_DIR = str(path)  # type: ignore[attr-defined]
    return path


class CompileTimer(numba.core.event.Listener):  # type: ignore[misc]
    """A listener for numba's ``numba:compile`` events (each a cache miss) that times every
    compile, inclusive and exclusive of the compiles it triggers (a kernel compiles the kernels
    it calls first), and hands each to :meth:`compiled` as it ends.  Subclasses keep what they
    need: :func:`record_compile_times` a row per kernel, a compile clock a running total of
    the outermost compiles."""

    def __init__(self) -> None:
        self.stack: list[list[Any]] = []

    def on_start(self, event: Any) -> None:
        disp = (event.data or {}).get("dispatcher")
        name = getattr(getattr(disp, "py_func", None), "__qualname__", str(disp))
        module = getattr(getattr(disp, "py_func", None), "__module__", "")
        self.stack.append([f"{module}.{name}", time.perf_counter(), 0.0, time.time()])

    def on_end(self, event: Any) -> None:
        if not self.stack:  # installed while a compile was under way
            return
        name, t0, children, started = self.stack.pop()
        took = time.perf_counter() - t0
        if self.stack:
            self.stack[-1][2] += took
        self.compiled(name, took, took - children, started, nested=bool(self.stack))

    def compiled(
        self, kernel: str, inclusive_s: float, exclusive_s: float, started_unix: float, nested: bool
    ) -> None:
        """One compile ended: ``kernel``'s qualified name, its seconds with and without the
        compiles it triggered, when it started (Unix time: the rows of two processes line up)
        and whether it ran inside another compile."""


class _CompileTimes(CompileTimer):
    """Each compile as a row (kernel, inclusive and exclusive seconds, start as Unix time)."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, Any]] = []

    def compiled(
        self, kernel: str, inclusive_s: float, exclusive_s: float, started_unix: float, nested: bool
    ) -> None:
        self.rows.append(
            {
                "kernel": kernel,
                "inclusive_s": inclusive_s,
                "exclusive_s": exclusive_s,
                "started_unix": started_unix,
            }
        )


def record_compile_times(path: str | os.PathLike[str]) -> None:
    """From now on, record each numba compile of this process (kernel, inclusive and exclusive
    seconds, start as Unix time) and write them to ``path`` as JSON at exit.  ``pursuit_env``
    calls it on import when ``$PURSUIT_COMPILE_LOG`` names a file (the cold-start benchmark
    does)."""
    listener = _CompileTimes()
    numba.core.event.register("numba:compile", listener)

    def write() -> None:
        Path(path).write_text(json.dumps(listener.rows), encoding="utf-8")

    atexit.register(write)
