#!/usr/bin/env python
"""The levels experiment's report from a tournament's output folder: the chaser x runner matrix
of detection rates (95% Wilson intervals), exact McNemar tests between neighbouring levels, the
paper's claims (i)-(iii) and a heat map with the numbers in its cells (what is computed:
:mod:`planners.experiments.levels`).

    python scripts/levels_report.py results/levels-core --chasers naive smart smartest \\
        --runners naive smarter

writes ``matrix.md``, ``matrix.json`` and ``matrix.png`` into the folder, and the strength per
CPU-second (each level's rate beside its wall time per step) as ``cost.md`` and
``rate_vs_cost.png``.  The order of
``--chasers`` / ``--runners`` is the order of the levels (neighbours are compared); a level-3
chaser is ``3`` and a level-2 runner ``2``, as given to the tournament.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.experiments.cli import ScriptError, add_debug_flag, run_cli
from planners.experiments.levels import (
    claims,
    cost_markdown,
    levels_matrix,
    matrix_markdown,
    neighbour_tests,
    plot_matrix,
    plot_rate_vs_cost,
    read_rows,
    strength_per_cost,
)
from planners.experiments.storage import atomic_write_json, atomic_write_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("out", type=Path, help="a tournament output directory")
    p.add_argument("--chasers", nargs="+", default=["naive", "smart", "smartest"])
    p.add_argument("--runners", nargs="+", default=["naive", "smarter"])
    p.add_argument("--gaze", default="belief", help="the gaze rule's rows to read")
    add_debug_flag(p)
    args = p.parse_args(argv)
    rows = read_rows(args.out / "episodes.jsonl")
    matrix = levels_matrix(rows, args.chasers, args.runners, args.gaze)
    if not matrix:
        raise ScriptError(f"no episodes of those chasers and runners in {args.out}")
    md = matrix_markdown(matrix, args.chasers, args.runners)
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
