#!/usr/bin/env python
"""The paper's scenario over many fixed runner paths, from a paper-protocol tournament's folder:
pooled detection rates beside the paper's one-path Table 1, the spread of the per-path rates,
and a figure of them (what is computed: :mod:`planners.experiments.per_path`).

    python scripts/per_path_report.py results/levels-paper-paths

writes ``per_path.md``, ``per_path.json`` and ``per_path.png`` into the folder (or ``--into``).
``per_path.md`` ends with the neighbour comparisons and claims (i)-(ii) under the crossed design:
each chaser restart meets every path, so the differences get a two-way bootstrap over restarts
and paths (``--n-boot`` replicates, ``--seed``).  McNemar's tests over the pairings, which
treat them as independent, come from ``scripts/levels_report.py FOLDER --chasers smart
smartest --gaze oracle`` (and ``belief``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from planners.experiments.cli import ScriptError, add_debug_flag, run_cli
from planners.experiments.levels import read_rows
from planners.experiments.per_path import (
    crossed_comparisons,
    crossed_markdown,
    per_path_markdown,
    per_path_table,
    plot_per_path,
)
from planners.experiments.storage import atomic_write_json, atomic_write_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("folder", type=Path, help="a paper-protocol tournament's output directory")
    p.add_argument("--into", type=Path, default=None, help="output folder (default: the folder)")
    p.add_argument("--n-boot", type=int, default=10_000, help="bootstrap replicates (10000)")
    p.add_argument("--seed", type=int, default=0, help="the bootstrap's seed (0)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    if args.n_boot < 1:
        raise ScriptError(f"--n-boot must be >= 1, got {args.n_boot}")
    log = args.folder / "episodes.jsonl"
    if not log.is_file():
        raise ScriptError(f"no episodes.jsonl in {args.folder}")
    rows = read_rows(log)
    rng = np.random.default_rng(args.seed)
    table = per_path_table(rows, args.n_boot, rng)
    if not table:
        raise ScriptError(f"no episodes in {log}")
    out = args.into if args.into is not None else args.folder
    out.mkdir(parents=True, exist_ok=True)
    crossed = crossed_comparisons(rows, args.n_boot, rng)
    md = per_path_markdown(table) + "\n" + crossed_markdown(crossed)
    atomic_write_text(out / "per_path.md", md)
    atomic_write_json(
        out / "per_path.json",
        {"table": table, "crossed": crossed, "n_boot": args.n_boot, "seed": args.seed},
    )
    n_paths = max(len(e["paths"]) for e in table)
    plot_per_path(table, out / "per_path.png", title=f"paper protocol, {n_paths} runner paths")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
