"""Mutation score of the test suite: hand-written, named mutants of the env's rules, the
geometry, the inference core, the compiled path kernels and the nested models
(``tests/mutation/mutants.py``), each applied in a throwaway copy of the checkout and tested
with its relevant test files (``tests/mutation/harness.py``).  The checkout is never written.

A mutant is *killed* when its tests fail, *survived* when they pass, *timeout* (counted as
killed, reported separately) past ``--timeout``; *error* when pytest could not run them.  Each
mutant recompiles the numba kernels it touches (20-60 s; the path kernels' take longest), so a
full run takes an hour or more on one core; it is not part of the default test run.  While it
runs, the outcomes so far are in ``<out stem>.partial.json``.  Usage::

    python scripts/mutation_score.py --list
    python scripts/mutation_score.py --out results/mutation.json
    python scripts/mutation_score.py --only pk-step-cap-doubled --merge --out results/mutation.json
    python scripts/mutation_score.py --modules step_kernels geometry --jobs 2
    python scripts/mutation_score.py --rescore results/mutation.json

Prints one line per mutant; the JSON has per-module scores (``score`` = killed + timeouts
over the mutants that ran, ``score_non_equivalent`` without the survivors marked
equivalent in mutants.py), the survivors with their descriptions, and every mutant's outcome.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from planners.experiments.cli import ScriptError, add_debug_flag, run_cli

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "pursuit_mutation"  # the name tests/mutation is loaded under here


def load_harness() -> tuple[ModuleType, ModuleType]:
    """``tests/mutation`` as a package (by its path: the tests folder is no package)."""
    if PACKAGE not in sys.modules:
        folder = ROOT / "tests" / "mutation"
        spec = importlib.util.spec_from_file_location(
            PACKAGE, folder / "__init__.py", submodule_search_locations=[str(folder)]
        )
        if spec is None or spec.loader is None:
            raise ScriptError(f"cannot load the mutation harness from {folder}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[PACKAGE] = module
        spec.loader.exec_module(module)
    return (
        importlib.import_module(f"{PACKAGE}.harness"),
        importlib.import_module(f"{PACKAGE}.mutants"),
    )


def _short(module: str) -> str:
    return Path(module).stem


def select(mutants: Any, modules: list[str] | None, only: list[str] | None) -> list[Any]:
    """Mutants by name (``only``, in the given order) or by module (path or stem)."""
    try:
        chosen = list(mutants.by_name(only)) if only else list(mutants.MUTANTS)
    except KeyError as exc:  # an unknown --only name is the user's: one line, exit status 2
        raise ScriptError(str(exc.args[0])) from None
    if modules:
        known = {m.module for m in mutants.MUTANTS}
        wanted = set()
        for name in modules:
            hits = {k for k in known if name in (k, _short(k))}
            if not hits:
                stems = ", ".join(sorted(_short(k) for k in known))
                raise ScriptError(f"no mutants of module {name!r}; modules: {stems}")
            wanted |= hits
        chosen = [m for m in chosen if m.module in wanted]
    if not chosen:
        raise ScriptError("no mutants selected")
    return chosen


def _git(*args: str) -> str:
    res = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
    return res.stdout.strip() if res.returncode == 0 else ""


def _line(i: int, n: int, r: Any) -> str:
    what = f" {r.failures[0]}" if r.failures else ""
    return f"[{i:>2}/{n}] {r.status.upper():<8} {r.name:<36} {r.seconds:>6.1f} s{what}"


def _rescore(harness: Any, mutants: Any, path: Path, out: Path) -> dict[str, Any]:
    """Recompute the scores of a report with the current ``equivalent`` annotations."""
    doc = json.loads(path.read_text(encoding="utf-8"))
    notes = {m.name: m.equivalent for m in mutants.MUTANTS}
    fields = harness.Result.__dataclass_fields__
    results = []
    for row in doc["mutants"]:
        row = {k: v for k, v in row.items() if k in fields}
        row["equivalent"] = notes.get(row["name"], row.get("equivalent", ""))
        results.append(harness.Result(**row))
    base = doc.get("baseline")
    baseline = harness.Result(**{k: v for k, v in base.items() if k in fields}) if base else None
    meta = {k: doc[k] for k in doc if k not in _DERIVED}
    return harness.write_report(out, results, baseline, doc.get("imported_from", {}), meta)


_DERIVED = {
    "imported_from",
    "baseline",
    "modules",
    "total",
    "before_reruns",
    "survivors",
    "errors",
    "mutants",
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--modules",
        nargs="+",
        metavar="MODULE",
        help="only the mutants of these modules (path or stem: core, geometry, inference, ...)",
    )
    p.add_argument("--only", nargs="+", metavar="NAME", help="only these mutants, by name")
    p.add_argument("--list", action="store_true", help="list the mutants and exit")
    p.add_argument(
        "--out", type=Path, default=ROOT / "results" / "mutation.json", help="JSON report"
    )
    p.add_argument("--jobs", type=int, default=1, help="mutants run at once (one copy each)")
    p.add_argument(
        "--timeout", type=float, default=600.0, help="seconds per mutant (then: timeout, killed)"
    )
    p.add_argument(
        "--no-baseline",
        action="store_true",
        help="skip the run of the relevant tests without any mutation (it must pass)",
    )
    p.add_argument(
        "--merge",
        action="store_true",
        help="merge into the report at --out: replace the mutants run now, keep the others",
    )
    p.add_argument(
        "--rescore",
        type=Path,
        metavar="REPORT",
        help="recompute the scores of REPORT with the current equivalence notes (no run)",
    )
    add_debug_flag(p)
    args = p.parse_args(argv)
    harness, mutants = load_harness()

    if args.rescore is not None:
        doc = _rescore(harness, mutants, args.rescore, args.out)
        _print_summary(doc)
        return 0
    chosen = select(mutants, args.modules, args.only)
    if args.list:
        for m in chosen:
            print(f"{m.name:<36} {m.module:<26} {m.description}")
        print(f"{len(chosen)} mutants")
        return 0
    if args.jobs < 1:
        raise ScriptError("--jobs must be >= 1")
    problems = harness.check_mutants(ROOT, chosen)
    if problems:
        raise ScriptError("stale mutants: " + "; ".join(problems))

    started = time.time()
    # the checkout the copy is made of (the copy is taken at the start of the run)
    commit = _git("rev-parse", "HEAD")
    changes = _git("status", "--porcelain", "--", *harness.COPIED).splitlines()
    n = len(chosen)
    so_far: list[Any] = []
    base_so_far: list[Any] = []
    partial = args.out.with_name(args.out.stem + ".partial.json")

    def report(r: Any) -> None:
        if r.name == "<baseline>":
            base_so_far.append(r)
            print(f"baseline: {r.status} ({r.seconds:.1f} s, {len(r.tests)} test files)")
        else:
            so_far.append(r)
            print(_line(len(so_far), n, r))
            # the outcomes so far, in case the run is stopped (the final report replaces it)
            harness.write_report(
                partial,
                so_far,
                base_so_far[0] if base_so_far else None,
                {},
                {"complete": False, "runtime_s": round(time.time() - started, 1)},
            )
        sys.stdout.flush()

    print(f"{n} mutants, {args.jobs} job(s), timeout {args.timeout:g} s per mutant", flush=True)
    results, baseline, where = harness.run_mutants(
        ROOT,
        chosen,
        jobs=args.jobs,
        timeout=args.timeout,
        baseline=not args.no_baseline,
        report=report,
    )
    print(f"the copy imported planners from {where['planners']}")
    meta = {
        "command": " ".join(["python", "scripts/mutation_score.py", *(argv or [])]),
        "commit": commit,
        "uncommitted_changes": changes,
        "python": platform.python_version(),
        "numba": _version("numba"),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(started)),
        "runtime_s": round(time.time() - started, 1),
        "jobs": args.jobs,
        "timeout_s": args.timeout,
        "pytest_args": list(harness.PYTEST_ARGS),
    }
    if args.merge and args.out.exists():
        old = json.loads(args.out.read_text(encoding="utf-8"))
        fields = harness.Result.__dataclass_fields__
        new = {r.name: r for r in results}
        notes = {m.name: m.equivalent for m in mutants.MUTANTS}
        merged = []
        for row in old["mutants"]:
            if row["name"] in new:
                r = new.pop(row["name"])
                r.previous = {k: row[k] for k in ("status", "failures", "seconds") if k in row}
                merged.append(r)
            else:
                kept = harness.Result(**{k: v for k, v in row.items() if k in fields})
                kept.equivalent = notes.get(kept.name, kept.equivalent)  # the current notes
                merged.append(kept)
        results = merged + list(new.values())
        meta = {
            **{k: old[k] for k in old if k not in _DERIVED},
            "merged": [*old.get("merged", []), meta],
        }
        baseline = baseline or (
            harness.Result(**{k: v for k, v in old["baseline"].items() if k in fields})
            if old.get("baseline")
            else None
        )
    doc = harness.write_report(args.out, results, baseline, where, meta)
    partial.unlink(missing_ok=True)
    _print_summary(doc)
    print(f"wrote {args.out} (this run: {time.time() - started:.0f} s)")
    return 0


def _version(name: str) -> str:
    try:
        return str(importlib.import_module(name).__version__)
    except ImportError:  # pragma: no cover
        return ""


def _print_summary(doc: dict[str, Any]) -> None:
    print(f"{'module':<26} {'killed':>6} {'timeout':>7} {'survived':>8} {'error':>5}  score")
    for name, m in [*doc["modules"].items(), ("total", doc["total"])]:
        score = "-" if m["score"] is None else f"{m['score']:.2f}"
        non_eq = m["score_non_equivalent"]
        extra = "" if non_eq is None or non_eq == m["score"] else f" ({non_eq:.2f} non-equivalent)"
        print(
            f"{name:<26} {m['killed']:>6} {m['timeout']:>7} {m['survived']:>8} {m['error']:>5}  "
            f"{score}{extra}"
        )
    for s in doc["survivors"]:
        tag = " [equivalent]" if s["equivalent"] else ""
        print(f"  survived: {s['name']}{tag}: {s['description']}")


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
