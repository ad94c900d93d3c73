"""Crash-safe experiment output: atomic files, a resumable JSONL log, the run folder's config.

Every file an experiment writes is either complete or absent: a temporary file in the same
folder, flushed and fsync'd, then renamed over the target.  Rows of ``*.jsonl`` logs are
appended and fsync'd one by one; a torn last line (a process killed mid-write) is dropped on
reading and its unit redone.
"""

from __future__ import annotations

import functools
import json
import math
import os
import subprocess
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import PlannerError

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_write_json",
    "save_npz_atomic",
    "npz_complete",
    "JsonlLog",
    "RunConfigError",
    "check_run_config",
    "write_run_config",
    "jsonable",
    "project_commit",
]


@functools.lru_cache(maxsize=1)
def project_commit() -> str | None:
    """The git commit of the checkout the library runs from (``+dirty`` when its packages have
    uncommitted changes), recorded in every experiment row; None outside a git checkout."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    head = git("rev-parse", "HEAD")
    if not head:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "planners", "pursuit_env")
    return head + ("+dirty" if dirty else "")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that the file is either complete or absent."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: str | os.PathLike[str], obj: Any, indent: int | None = 2) -> None:
    """:func:`atomic_write_text` of ``json.dumps(jsonable(obj))``."""
    atomic_write_text(path, json.dumps(jsonable(obj), indent=indent) + "\n")


def save_npz_atomic(path: str | os.PathLike[str], **arrays: Any) -> None:
    """``numpy.savez`` so that the file is either complete or absent."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def npz_complete(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a readable npz (every array loads); a damaged one (half-written,
    truncated) is deleted, so that its unit is redone."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                z[k]
        return True
    except Exception:
        path.unlink(missing_ok=True)
        return False


def jsonable(x: Any, finite: bool = True) -> Any:
    """``x`` with JSON-native types: paths as strings, tuples and arrays as lists, numpy
    scalars as Python numbers (types kept, never stringified); with ``finite``, NaN and
    infinities become None (strict JSON)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v, finite) for k, v in x.items()}
    if isinstance(x, (list, tuple, set, frozenset)):
        return [jsonable(v, finite) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist(), finite)
    if isinstance(x, np.generic):
        return jsonable(x.item(), finite)
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if finite and isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class JsonlLog:
    """An append-only JSONL file of result rows, keyed for resuming.

    Each row is written, flushed and fsync'd as soon as it is known, so an interrupted run
    loses nothing it finished.  On opening, a torn last line (killed mid-write) is dropped and
    the file rewritten atomically without it, so appends start on a fresh line; a key written
    twice is an error.
    """

    def __init__(self, path: str | os.PathLike[str], key: Callable[[dict[str, Any]], Any]) -> None:
        self.path = Path(path)
        self.key = key
        self.rows: list[dict[str, Any]] = []
        self.keys: set[Any] = set()
        self.dropped_lines = 0
        if self.path.exists():
            text = self.path.read_text()
            for line in text.splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    self.dropped_lines += 1  # torn final line of an interrupted run
                    continue
                k = self.key(row)
                if k in self.keys:
                    self.dropped_lines += 1
                    continue
                self.rows.append(row)
                self.keys.add(k)
            clean = "".join(json.dumps(r) + "\n" for r in self.rows)
            if clean != text:
                atomic_write_text(self.path, clean)

    def __contains__(self, key: Any) -> bool:
        return key in self.keys

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: dict[str, Any]) -> None:
        k = self.key(row)
        if k in self.keys:
            raise ValueError(f"row {k} written twice")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as f:
            f.write(json.dumps(jsonable(row, finite=False)) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.rows.append(row)
        self.keys.add(k)

    def retain(self, keep: Callable[[dict[str, Any]], bool]) -> int:
        """Drop the rows for which ``keep(row)`` is false (rewriting the file atomically);
        returns how many were dropped."""
        rows = [r for r in self.rows if keep(r)]
        dropped = len(self.rows) - len(rows)
        if dropped:
            self.rows = rows
            self.keys = {self.key(r) for r in rows}
            atomic_write_text(self.path, "".join(json.dumps(r) + "\n" for r in rows))
        return dropped


class RunConfigError(PlannerError, ValueError):
    """An output folder holds a run with other arguments."""


def check_run_config(
    out: str | os.PathLike[str],
    config: Mapping[str, Any],
    ignore: Iterable[str] = (),
    started: bool = True,
    defaults: Mapping[str, Any] | None = None,
) -> None:
    """Refuse to resume a run in ``out`` whose ``config.json`` differs from ``config`` in any
    key outside ``ignore``.

    ``started=False`` says that no unit of the old run finished: its config is then no claim on
    the folder (a failed start never locks ``--out``).  ``defaults`` are the values of options
    added since an old run was made: a key of ``config`` that the old ``config.json`` lacks
    counts as holding its default there.
    """
    cfg_file = Path(out) / "config.json"
    if not cfg_file.exists() or not started:
        return
    try:
        old = json.loads(cfg_file.read_text())
    except json.JSONDecodeError:
        return  # written atomically since; an unreadable one is no claim
    skip = set(ignore)
    new = jsonable(config)
    if isinstance(old, dict):  # an option the old run predates: its default
        assumed = {k: v for k, v in jsonable(dict(defaults or {})).items() if k in new}
        old = {**assumed, **old}
    diff = {
        k: (old.get(k), new.get(k))
        for k in sorted(set(old) | set(new))
        if k not in skip and old.get(k) != new.get(k)
    }
    if diff:
        shown = ", ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in diff.items())
        raise RunConfigError(
            f"{out} holds a run with other arguments ({shown}); use another --out, or the "
            "old arguments to resume it"
        )


def write_run_config(out: str | os.PathLike[str], config: Mapping[str, Any]) -> None:
    """Write ``out/config.json`` (atomically) for a run that has started."""
    atomic_write_json(Path(out) / "config.json", config)
