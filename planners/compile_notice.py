"""The first-call compile notice: while numba compiles kernels (its on-disk cache missed), say
so once per process on stderr and on the progress bars (:func:`announce_compile`, used by
:class:`planners.rrt.PathSampler`'s compiled backend).
"""

from __future__ import annotations

import contextlib
import sys
from typing import Any

from numba.core import event as _numba_event

__all__ = ["COMPILE_NOTICE", "announce_compile"]

COMPILE_NOTICE = "compiling planner kernels (first run only)…"
_announced = False


class _CompileNotice(_numba_event.Listener):
    """Prints :data:`COMPILE_NOTICE` to stderr once per process when numba actually compiles
    (numba fires ``numba:compile`` only after its on-disk cache missed), on a line of its own
    while tqdm progress bars are drawn, and tells those bars: while numba compiles, their
    postfix says so, and a bar that has not moved yet starts its clock when compiling ends.

    The line: through ``tqdm.write`` where this process draws bars (it clears them and draws
    them again below the line); else, on a terminal, after a carriage return and an erase to
    the end of the line (a bar that another process, the pool's parent, has drawn on the
    current line is overwritten, not glued to); else, in a worker process, after a newline.
    """

    POSTFIX = "compiling kernels…"

    def __init__(self) -> None:
        self._depth = 0  # compiles nest (a kernel compiles the kernels it calls)
        self._bars: list[tuple[Any, Any]] = []  # (bar, its postfix before) while compiling

    @staticmethod
    def _live_bars() -> list[Any]:
        tqdm_module = sys.modules.get("tqdm")  # bars exist only where tqdm was imported
        if tqdm_module is None:
            return []
        instances = getattr(getattr(tqdm_module, "tqdm", None), "_instances", ())
        return [bar for bar in list(instances) if not getattr(bar, "disable", True)]

    @staticmethod
    def _say(bars: list[Any]) -> None:
        if bars:
            sys.modules["tqdm"].tqdm.write(COMPILE_NOTICE, file=sys.stderr)
            sys.stderr.flush()
            return
        import multiprocessing

        stream = sys.stderr
        isatty = getattr(stream, "isatty", None)
        if callable(isatty) and isatty():
            lead = "\r\x1b[K"
        elif multiprocessing.parent_process() is not None:
            lead = "\n"
        else:
            lead = ""
        print(lead + COMPILE_NOTICE, file=stream, flush=True)

    def on_start(self, event: Any) -> None:
        global _announced
        self._depth += 1
        if self._depth > 1:
            return
        bars = self._live_bars()
        if not _announced:
            _announced = True
            self._say(bars)
        self._bars = [(bar, getattr(bar, "postfix", None)) for bar in bars]
        for bar, _ in self._bars:
            bar.set_postfix_str(self.POSTFIX, refresh=True)

    def on_end(self, event: Any) -> None:
        self._depth = max(self._depth - 1, 0)
        if self._depth:
            return
        bars, self._bars = self._bars, []
        for bar, postfix in bars:
            if getattr(bar, "disable", True):  # closed meanwhile
                continue
            bar.postfix = postfix
            if bar.n == 0:  # its clock starts now: the compile is not the first item's time
                bar.start_t = bar.last_print_t = bar._time()
            bar.refresh()


def announce_compile() -> Any:
    """Context manager (a no-op one): its first use registers :class:`_CompileNotice` for the
    rest of the process, so that from then on a numba compile (a cache miss) prints
    :data:`COMPILE_NOTICE` to stderr, once per process, and shows on the progress bars while
    it lasts; the compiles of the first call and of the kernels later calls meet first (a
    level-1 chaser's first decisions compile for tens of seconds after its first path sample)
    are all seen.  numba calls the listener only when it compiles, so the hot path pays
    nothing for it."""
    global _listening, _notice
    if _listening:
        _listening = False
        _notice = _CompileNotice()
        _numba_event.register("numba:compile", _notice)
    return contextlib.nullcontext()


_listening = True
_notice: _CompileNotice | None = None  # the registered listener (tests unregister it)
