#!/usr/bin/env python
"""The levels experiment's report from a tournament's output folder: the chaser x runner matrix
of detection rates (95% Wilson intervals), exact McNemar tests between neighbouring levels, the
paper's claims (i)-(iii) and a heat map with the numbers in its cells (what is computed:
:mod:`planners.experiments.levels`).

    python scripts/levels_report.py results/levels-core --chasers naive smart smartest \\
        --runners naive smarter

Several folders (tournaments of the same protocol and seed, e.g. the core table and the cells
added later) are read together, paired by restart (a restart's start and goal depend only on
the run's seed and the restart's index); ``--into`` names the output folder (default: the
first one).  A cell that two folders both hold with different outcomes is refused.

writes ``matrix.md``, ``matrix.json`` and ``matrix.png`` into the output folder, and the strength per
CPU-second (each level's rate beside its wall time per step) as ``cost.md`` and
``rate_vs_cost.png``.  The order of
``--chasers`` / ``--runners`` is the order of the levels (neighbours are compared); a level-3
chaser is ``3`` and a level-2 runner ``2``, as given to the tournament.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planners.experiments.cli import ScriptError, add_debug_flag, run_cli
from planners.experiments.levels import (
    claims,
    cost_markdown,
    levels_matrix,
    matrix_markdown,
    neighbour_tests,
    pairing_key,
    plot_matrix,
    plot_rate_vs_cost,
    read_rows,
    strength_per_cost,
)
from planners.experiments.storage import atomic_write_json, atomic_write_text


def merged_rows(folders: list[Path]) -> list[dict[str, Any]]:
    """The rows of every folder's ``episodes.jsonl``; a (chaser, runner, restart, gaze) that two
    folders hold with different outcomes is an error (the same outcome is kept once)."""
    seen: dict[tuple[str, str, Any, str], bool] = {}
    rows: list[dict[str, Any]] = []
    for folder in folders:
        log = folder / "episodes.jsonl"
        if not log.is_file():
            raise ScriptError(f"no episodes.jsonl in {folder}")
        for r in read_rows(log):
            key = (str(r["chaser"]), str(r["runner"]), pairing_key(r), str(r.get("gaze")))
            if key in seen:
                if seen[key] != bool(r["detected"]):
                    raise ScriptError(f"{folder}: episode {key} differs from an earlier folder's")
                continue
            seen[key] = bool(r["detected"])
            rows.append(r)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("folders", type=Path, nargs="+", help="tournament output directories")
    p.add_argument("--into", type=Path, default=None, help="output folder (default: the first)")
    p.add_argument("--chasers", nargs="+", default=["naive", "smart", "smartest"])
    p.add_argument("--runners", nargs="+", default=["naive", "smarter"])
    p.add_argument("--gaze", default="belief", help="the gaze rule's rows to read")
    add_debug_flag(p)
    args = p.parse_args(argv)
    rows = merged_rows(args.folders)
    args.out = args.into if args.into is not None else args.folders[0]
    args.out.mkdir(parents=True, exist_ok=True)
    matrix = levels_matrix(rows, args.chasers, args.runners, args.gaze)
    if not matrix:
        where = ", ".join(str(f) for f in args.folders)
        raise ScriptError(f"no episodes of those chasers and runners in {where}")
    crossed = any(r.get("runner_path") is not None for r in rows)
    md = matrix_markdown(matrix, args.chasers, args.runners, crossed)
    costs = strength_per_cost(rows, args.chasers, args.runners, args.gaze)
    atomic_write_text(args.out / "cost.md", cost_markdown(costs, args.chasers, args.runners))
    plot_rate_vs_cost(costs, args.out / "rate_vs_cost.png", title=f"{args.gaze} gaze")
    atomic_write_text(args.out / "matrix.md", md)
    atomic_write_json(
        args.out / "matrix.json",
        {
            "cells": [
                {"chaser": c, "runner": r, **{k: v for k, v in x.items() if k != "outcomes"}}
                for (c, r), x in matrix.items()
            ],
            "neighbour_tests": neighbour_tests(matrix, args.chasers, args.runners),
            "claims": claims(matrix),
            "strength_per_cost": costs,
        },
    )
    n = min(x["n"] for x in matrix.values())
    plot_matrix(matrix, args.chasers, args.runners, args.out / "matrix.png",
                title=f"detection rate, {args.gaze} gaze, >= {n} paired restarts")  # fmt: skip
    print(md)
    print(cost_markdown(costs, args.chasers, args.runners))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
