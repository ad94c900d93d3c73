"""The first-run compile notice (planners/compile_notice.py ``announce_compile``): it stands on a
line of its own while a tqdm bar is drawn (this process's bar, or a bar another process drew on
the same terminal line), it is printed once per process, and a bar that has not moved yet
shows that kernels compile and starts its clock when compiling ends.

The listener is driven directly (and once by a real numba compile of a tiny function): a
subprocess on an empty NUMBA_CACHE_DIR takes minutes (that one is the slow test in
tests/test_rrt_equivalence.py)."""

from __future__ import annotations

import io
import multiprocessing
import sys

import pytest

from planners import compile_notice
from planners.compile_notice import COMPILE_NOTICE

tqdm = pytest.importorskip("tqdm").tqdm


def screen(text: str) -> list[str]:
    """What a terminal shows for ``text``: ``\\r`` returns to column 0 (later characters
    overwrite), ``\\x1b[K`` erases to the end of the line, ``\\n`` starts a new line."""
    lines: list[list[str]] = [[]]
    col = 0
    i = 0
    while i < len(text):
        if text.startswith("\x1b[K", i):
            del lines[-1][col:]
            i += 3
            continue
        ch = text[i]
        i += 1
        if ch == "\r":
            col = 0
        elif ch == "\n":
            lines.append([])
            col = 0
        else:
            line = lines[-1]
            if col < len(line):
                line[col] = ch
            else:
                line.append(ch)
            col += 1
    return ["".join(line).rstrip() for line in lines]


class FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> None:
    """The notice not yet given in this process."""
    monkeypatch.setattr(compile_notice, "_announced", False)


def test_notice_gets_its_own_line_under_this_processs_bar(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    bar = tqdm(total=28, file=sys.stderr, desc="smart chaser vs naive runner", mininterval=0)
    try:
        notice = compile_notice._CompileNotice()
        notice.on_start(None)
        notice.on_start(None)  # a nested compile (a kernel's callee)
        assert bar.postfix is not None and "compiling" in bar.postfix
        bar.start_t -= 60.0  # a minute of compiling
        notice.on_end(None)
        assert "compiling" in bar.postfix  # the outer compile goes on
        notice.on_end(None)
        assert not bar.postfix  # back to what it was
        assert bar.format_dict["elapsed"] < 5  # the clock started when compiling ended
        bar.update(1)
    finally:
        bar.close()
    shown = screen(err.getvalue())
    assert COMPILE_NOTICE in shown, shown  # a line of its own, not glued to the bar
    assert err.getvalue().count(COMPILE_NOTICE) == 1


def test_a_bar_that_has_moved_keeps_its_clock_and_the_notice_is_given_once(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    bar = tqdm(total=28, file=sys.stderr, mininterval=0)
    try:
        bar.update(3)
        start = bar.start_t
        for _ in range(2):  # two compiles in one process: one notice, the postfix each time
            notice = compile_notice._CompileNotice()
            notice.on_start(None)
            assert "compiling" in bar.postfix
            notice.on_end(None)
        assert bar.start_t == start and bar.n == 3
    finally:
        bar.close()
    assert err.getvalue().count(COMPILE_NOTICE) == 1


def test_notice_overwrites_a_bar_another_process_drew_on_the_terminal_line(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    err = FakeTTY()
    err.write("\rtournament:   0%|          | 0/28 [00:00<?, ?it/s]")  # the parent's bar
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(compile_notice._CompileNotice, "_live_bars", staticmethod(lambda: []))
    notice = compile_notice._CompileNotice()
    notice.on_start(None)
    notice.on_end(None)
    assert screen(err.getvalue())[0] == COMPILE_NOTICE


def test_notice_in_a_worker_process_writing_to_a_file_starts_a_new_line(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    err = io.StringIO()
    err.write("\rtournament:   0%|          | 0/28")  # the parent's bar, in the same log file
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(compile_notice._CompileNotice, "_live_bars", staticmethod(lambda: []))
    monkeypatch.setattr(multiprocessing, "parent_process", lambda: object())
    notice = compile_notice._CompileNotice()
    notice.on_start(None)
    notice.on_end(None)
    assert err.getvalue().endswith("0/28\n" + COMPILE_NOTICE + "\n")


def test_notice_alone_is_one_plain_line(fresh: None, monkeypatch: pytest.MonkeyPatch) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(compile_notice._CompileNotice, "_live_bars", staticmethod(lambda: []))
    notice = compile_notice._CompileNotice()
    notice.on_start(None)
    notice.on_end(None)
    assert err.getvalue() == COMPILE_NOTICE + "\n"


def test_real_numba_compiles_after_the_first_announce_compile(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    import numba
    from numba.core import event

    earlier = compile_notice._notice  # a listener an earlier test of this process registered
    if earlier is not None:
        event.unregister("numba:compile", earlier)
    monkeypatch.setattr(compile_notice, "_listening", True)  # as before the first sample call
    monkeypatch.setattr(compile_notice, "_notice", None)
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    bar = tqdm(total=5, file=sys.stderr, mininterval=0)
    try:
        with compile_notice.announce_compile():
            assert numba.njit(lambda x: x + 1)(1) == 2  # not cached: numba compiles it now
        assert not bar.postfix
        assert COMPILE_NOTICE in screen(err.getvalue())
        assert not compile_notice._listening  # later calls do nothing
        # a kernel first compiled after the first call still shows on the bar
        shown: list[str] = []
        bar.set_postfix_str = lambda text, refresh=True: shown.append(text)  # type: ignore[method-assign]
        assert numba.njit(lambda x: x + 2)(1) == 3
        assert shown == [compile_notice._CompileNotice.POSTFIX]
        assert err.getvalue().count(COMPILE_NOTICE) == 1  # the line once per process
    finally:
        bar.close()
        if compile_notice._notice is not None:
            event.unregister("numba:compile", compile_notice._notice)
        if earlier is not None:
            event.register("numba:compile", earlier)
