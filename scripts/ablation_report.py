#!/usr/bin/env python
"""The ablation table of the levels experiment: each arm's effect on claims (i) and (ii), with
95% intervals of the paired differences (what is computed: :mod:`planners.experiments.ablation`).

    python scripts/ablation_report.py --restarts 150 --out results/levels-ablation \\
        --arm default results/levels-core belief \\
        --arm "gaze: mean" results/levels-ablation-gaze mean \\
        --arm "alpha 2" results/levels-ablation-alpha2 belief

``--arm NAME FOLDER GAZE``: a tournament's output folder and the gaze rule of its rows to read
(repeat it, one per arm, in the table's order).  Writes ``ablation.md`` and ``ablation.json``
into ``--out`` and prints the table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.experiments.ablation import ablation_markdown, ablation_table
from planners.experiments.cli import ScriptError, add_debug_flag, run_cli
from planners.experiments.levels import read_rows
from planners.experiments.storage import atomic_write_json, atomic_write_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--arm", nargs=3, action="append", required=True, metavar=("NAME", "FOLDER", "GAZE"),
        help="one arm: its name, a tournament folder, the gaze rule of its rows",
    )  # fmt: skip
    p.add_argument("--restarts", type=int, default=None, help="keep restarts 0 .. N-1 of each arm")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    add_debug_flag(p)
    args = p.parse_args(argv)
    if args.restarts is not None and args.restarts < 1:
        raise ScriptError(f"--restarts must be >= 1, got {args.restarts}")
    arms = []
    for name, folder, gaze in args.arm:
        log = Path(folder) / "episodes.jsonl"
        if not log.is_file():
            raise ScriptError(f"arm {name!r}: no episodes.jsonl in {folder}")
        arms.append((name, read_rows(log), gaze))
    table = ablation_table(arms, args.restarts)
    md = ablation_markdown(table)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "ablation.md", md)
    atomic_write_json(args.out / "ablation.json", {"restarts": args.restarts, "arms": table})
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
