"""A small mutation-testing harness for the project's compiled kernels.

Each mutant (:class:`Mutant`, listed in :mod:`mutants`) names one module file, a piece of its
source that occurs exactly once, the replacement, a one-line description and the test files
(pytest arguments: files or node ids) relevant to it.  The harness copies the checkout's
current files (``pursuit_env/``, ``planners/``, ``tests/``, ``scripts/``, ``pyproject.toml``:
the tracked and the untracked non-ignored ones) into a throwaway folder, and for each mutant
writes the mutated file there, runs the relevant tests against the copy (``PYTHONPATH`` = the
copy, its own ``NUMBA_CACHE_DIR``) and restores the file byte for byte (and its mtime, which
numba's cache index checks).  The checkout itself is never written.

Why not mutmut or cosmic-ray: their rewriting (mutmut 3's trampolines, cosmic-ray's AST
operators applied at import) does not reliably reach functions compiled by numba with
``cache=True``; a mutation written into the source file does, because
:mod:`pursuit_env.kernel_cache` keys the kernels' cache folder by a hash of the sources, so
every mutant recompiles against its own sources.

Outcomes: ``killed`` (the tests failed: pytest exit 1, or 2 for a collection error the mutant
caused), ``timeout`` (ran past the per-mutant limit; counted as killed, reported separately),
``survived`` (the tests passed), ``error`` (pytest could not run them: no tests collected,
usage or internal error; not counted in the score).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

__all__ = [
    "COPIED",
    "Mutant",
    "Result",
    "Workspace",
    "apply_mutant",
    "restore_file",
    "check_mutants",
    "run_mutants",
    "summarize",
]

COPIED = ("pursuit_env", "planners", "tests", "scripts", "pyproject.toml")
"""What the throwaway copy holds (paths relative to the repository root)."""

PYTEST_ARGS = ("-x", "-q", "-p", "no:cacheprovider")
DEFAULT_TIMEOUT = 600.0

# pytest exit codes (pytest.ExitCode)
_OK, _FAILED, _INTERRUPTED, _INTERNAL, _USAGE, _NO_TESTS = 0, 1, 2, 3, 4, 5


@dataclass(frozen=True)
class Mutant:
    """One named, hand-written mutation.

    ``old`` must occur exactly once in ``module`` (a path relative to the repository root);
    ``tests`` are pytest arguments (test files or node ids, relative to the root).
    ``equivalent`` is empty, or the reason why the mutant cannot change any observable
    behaviour (such a survivor is left out of the non-equivalent score).
    """

    name: str
    module: str
    old: str
    new: str
    description: str
    tests: tuple[str, ...]
    equivalent: str = ""

    def __post_init__(self) -> None:
        if self.old == self.new:
            raise ValueError(f"mutant {self.name}: the replacement equals the original")
        if not self.tests:
            raise ValueError(f"mutant {self.name}: no tests")


@dataclass
class Result:
    """The outcome of one mutant (see the module docstring for ``status``)."""

    name: str
    module: str
    description: str
    status: str
    seconds: float
    returncode: int | None
    tests: list[str]
    failures: list[str] = field(default_factory=list)
    equivalent: str = ""
    previous: dict[str, Any] | None = None  # the outcome before a re-run (--merge)


# -- the copy --------------------------------------------------------------------------------
def _listed_files(root: Path, paths: Sequence[str]) -> list[str]:
    """Tracked and untracked non-ignored files under ``paths`` that exist in the working tree."""
    out = subprocess.run(
        ["git", "-C", str(root), "ls-files", "-z", "-co", "--exclude-standard", "--", *paths],
        check=True,
        capture_output=True,
    ).stdout.decode()
    names = sorted({n for n in out.split("\0") if n})
    return [n for n in names if (root / n).is_file()]


class Workspace:
    """A throwaway copy of the checkout's current files, with its own numba cache root."""

    def __init__(self, source_root: Path, base: Path | None = None) -> None:
        self.source_root = Path(source_root).resolve()
        self._tmp = tempfile.mkdtemp(prefix="mutation-", dir=base)
        self.base = Path(self._tmp)
        self.root = self.base / "checkout"
        self.cache = self.base / "numba-cache"
        self.root.mkdir()
        self.cache.mkdir()
        self.files = _listed_files(self.source_root, COPIED)
        for name in self.files:
            dst = self.root / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(self.source_root / name, dst)

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(self.root)
        env["NUMBA_CACHE_DIR"] = str(self.cache)
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env.pop("PYTEST_ADDOPTS", None)
        env.pop("PYTEST_XDIST_AUTO_NUM_WORKERS", None)
        return env

    def imported_from(self) -> dict[str, str]:
        """Where the copy's interpreter imports the packages from (must be inside the copy)."""
        code = "import planners, pursuit_env; print(planners.__file__); print(pursuit_env.__file__)"
        out = subprocess.run(
            [sys.executable, "-c", code],
            cwd=self.root,
            env=self.env(),
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
        found = {"planners": out[-2], "pursuit_env": out[-1]}
        for pkg, path in found.items():
            if not Path(path).resolve().is_relative_to(self.root.resolve()):
                raise RuntimeError(f"{pkg} imports from {path}, not from the copy {self.root}")
        return found

    def cleanup(self) -> None:
        shutil.rmtree(self.base, ignore_errors=True)


# -- applying and restoring ------------------------------------------------------------------
def apply_mutant(root: Path, mutant: Mutant) -> tuple[bytes, int]:
    """Write ``mutant`` into ``root / mutant.module``; returns the original bytes and mtime
    (ns) for :func:`restore_file`.  Raises ``ValueError`` unless ``old`` occurs exactly once."""
    path = Path(root) / mutant.module
    original = path.read_bytes()
    mtime = path.stat().st_mtime_ns
    text = original.decode("utf-8")
    count = text.count(mutant.old)
    if count != 1:
        raise ValueError(f"mutant {mutant.name}: source text occurs {count} times in {path}")
    path.write_bytes(text.replace(mutant.old, mutant.new, 1).encode("utf-8"))
    # a new mtime even on a coarse clock, so numba's cache index sees a changed file
    os.utime(path, ns=(time.time_ns(), max(time.time_ns(), mtime + 1_000_000_000)))
    return original, mtime


def restore_file(path: Path, original: bytes, mtime_ns: int) -> None:
    """Put back ``original`` (and its mtime) and check it byte for byte."""
    path = Path(path)
    path.write_bytes(original)
    os.utime(path, ns=(mtime_ns, mtime_ns))
    if path.read_bytes() != original:
        raise RuntimeError(f"{path} was not restored byte for byte")


def check_mutants(root: Path, mutants: Iterable[Mutant]) -> list[str]:
    """Problems with the mutant list against the sources under ``root``: source texts that do
    not occur exactly once, missing modules or test files, duplicate names."""
    problems: list[str] = []
    seen: set[str] = set()
    for m in mutants:
        if m.name in seen:
            problems.append(f"{m.name}: duplicate name")
        seen.add(m.name)
        path = Path(root) / m.module
        if not path.is_file():
            problems.append(f"{m.name}: no module {m.module}")
            continue
        count = path.read_text(encoding="utf-8").count(m.old)
        if count != 1:
            problems.append(f"{m.name}: source text occurs {count} times in {m.module}")
        for t in m.tests:
            if not (Path(root) / t.split("::")[0]).is_file():
                problems.append(f"{m.name}: no test file {t}")
    return problems


# -- running ---------------------------------------------------------------------------------
_FAIL_LINE = re.compile(r"^(FAILED|ERROR) (.*)$", re.MULTILINE)


def _run_pytest(
    ws: Workspace, tests: Sequence[str], timeout: float
) -> tuple[int | None, str, float]:
    """Run pytest on ``tests`` in the copy; (exit code or None on timeout, output, seconds)."""
    cmd = [sys.executable, "-m", "pytest", *PYTEST_ARGS, *tests]
    t0 = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        cwd=ws.root,
        env=ws.env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # its own process group: a timeout ends it and its children
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
        code: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        code = None
    return code, out or "", time.monotonic() - t0


def _status(code: int | None) -> str:
    if code is None:
        return "timeout"
    if code == _OK:
        return "survived"
    if code in (_FAILED, _INTERRUPTED):
        return "killed"
    return "error"


def _cache_folders(ws: Workspace) -> set[str]:
    return {p.name for p in ws.cache.iterdir()}


def run_one(ws: Workspace, mutant: Mutant, timeout: float = DEFAULT_TIMEOUT) -> Result:
    """Apply ``mutant`` in the copy, run its tests, restore the file."""
    before = _cache_folders(ws)
    path = ws.root / mutant.module
    original, mtime = apply_mutant(ws.root, mutant)
    try:
        code, out, seconds = _run_pytest(ws, mutant.tests, timeout)
    finally:
        restore_file(path, original, mtime)
        # the mutant's kernel cache folders are of no further use
        for name in _cache_folders(ws) - before:
            shutil.rmtree(ws.cache / name, ignore_errors=True)
    status = _status(code)
    failures = [f"{kind} {what}"[:300] for kind, what in _FAIL_LINE.findall(out)][:5]
    if status == "error":
        failures = failures or out.strip().splitlines()[-5:]
    return Result(
        mutant.name,
        mutant.module,
        mutant.description,
        status,
        round(seconds, 1),
        code,
        list(mutant.tests),
        failures,
        mutant.equivalent,
    )


def run_baseline(ws: Workspace, mutants: Sequence[Mutant], timeout: float) -> Result:
    """The union of the mutants' tests on the unmutated copy (must pass)."""
    tests = sorted({t for m in mutants for t in m.tests})
    code, out, seconds = _run_pytest(ws, tests, timeout)
    failures = [f"{kind} {what}"[:300] for kind, what in _FAIL_LINE.findall(out)][:5]
    if code != _OK:
        failures = failures or out.strip().splitlines()[-10:]
    status = "passed" if code == _OK else ("timeout" if code is None else "failed")
    return Result("<baseline>", "", "", status, round(seconds, 1), code, tests, failures)


def run_mutants(
    source_root: Path,
    mutants: Sequence[Mutant],
    *,
    jobs: int = 1,
    timeout: float = DEFAULT_TIMEOUT,
    baseline: bool = True,
    report: Callable[[Result], None] | None = None,
    base: Path | None = None,
) -> tuple[list[Result], Result | None, dict[str, str]]:
    """Run every mutant in its own copy of ``source_root`` (one copy per job); returns the
    results (in the order of ``mutants``), the baseline result (None when skipped) and where
    the copy imported the packages from.  Raises ``RuntimeError`` when the baseline fails."""
    jobs = max(1, min(jobs, len(mutants) or 1))
    spaces = [Workspace(source_root, base) for _ in range(jobs)]
    try:
        problems = check_mutants(spaces[0].root, mutants)
        if problems:
            raise ValueError("stale mutants:\n  " + "\n  ".join(problems))
        where = spaces[0].imported_from()
        base_result = None
        if baseline:
            base_result = run_baseline(spaces[0], mutants, timeout=max(timeout, 1800.0))
            if report:
                report(base_result)
            if base_result.status != "passed":
                raise RuntimeError(
                    "the relevant tests fail without any mutation:\n  "
                    + "\n  ".join(base_result.failures)
                )
        results: list[Result | None] = [None] * len(mutants)
        if jobs == 1:
            for i, m in enumerate(mutants):
                results[i] = run_one(spaces[0], m, timeout)
                if report:
                    report(results[i])  # type: ignore[arg-type]
        else:
            free = list(spaces)

            def work(i: int) -> None:
                ws = free.pop()
                try:
                    results[i] = run_one(ws, mutants[i], timeout)
                finally:
                    free.append(ws)
                if report:
                    report(results[i])  # type: ignore[arg-type]

            with ThreadPoolExecutor(jobs) as pool:
                list(pool.map(work, range(len(mutants))))
        return [r for r in results if r is not None], base_result, where
    finally:
        for ws in spaces:
            ws.cleanup()


def summarize(results: Sequence[Result]) -> dict[str, Any]:
    """Per-module counts and scores; ``score`` = (killed + timeout) / counted, where counted
    leaves out errors, and ``score_non_equivalent`` also leaves out the survivors marked
    equivalent."""
    modules: dict[str, dict[str, Any]] = {}
    for r in results:
        m = modules.setdefault(
            r.module,
            {"total": 0, "killed": 0, "timeout": 0, "survived": 0, "error": 0, "equivalent": 0},
        )
        m["total"] += 1
        m[r.status] += 1
        if r.status == "survived" and r.equivalent:
            m["equivalent"] += 1
    totals = {k: sum(m[k] for m in modules.values()) for k in next(iter(modules.values()), {})}
    for m in [*modules.values(), totals]:
        counted = m.get("total", 0) - m.get("error", 0)
        dead = m.get("killed", 0) + m.get("timeout", 0)
        m["score"] = round(dead / counted, 4) if counted else None
        non_eq = counted - m.get("equivalent", 0)
        m["score_non_equivalent"] = round(dead / non_eq, 4) if non_eq else None
    return {"modules": modules, "total": totals}


def write_report(
    path: Path,
    results: Sequence[Result],
    baseline: Result | None,
    where: dict[str, str],
    meta: dict[str, Any],
) -> dict[str, Any]:
    """Write the JSON report (per-module scores, survivors, every mutant) and return it."""
    summary = summarize(results)
    before: dict[str, Any] = {}
    if any(r.previous for r in results):  # the scores before the mutants re-run (--merge)
        earlier = [replace(r, status=r.previous["status"]) if r.previous else r for r in results]
        before = {"before_reruns": summarize(earlier)}
    doc = {
        **meta,
        "imported_from": where,
        "baseline": None if baseline is None else asdict(baseline),
        **summary,
        **before,
        "survivors": [
            {
                "name": r.name,
                "module": r.module,
                "description": r.description,
                "tests": r.tests,
                "equivalent": r.equivalent,
            }
            for r in results
            if r.status == "survived"
        ],
        "errors": [asdict(r) for r in results if r.status == "error"],
        "mutants": [asdict(r) for r in results],
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc
