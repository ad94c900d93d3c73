#!/usr/bin/env python
"""Explain a tournament's detection rates from its saved rollouts: line of sight, misses
outside the view cone and distances from the city centre per step and per runner path (what is
counted: :mod:`planners.experiments.analysis`).

    python scripts/analyze_tournament.py results/tournament-paper

writes ``analysis.json`` and ``analysis.md`` into the directory.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.experiments.analysis import analyze, markdown
from planners.experiments.cli import add_debug_flag, run_cli
from planners.experiments.storage import atomic_write_json, atomic_write_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("out", type=Path, help="a tournament output directory (scored-rollout mode)")
    p.add_argument(
        "--perimeter",
        type=float,
        default=0.28,
        help="runner paths whose mean distance from the centre is at least this count as "
        "'perimeter' routes (default 0.28: the gap between Bremen's two groups of E-I routes)",
    )
    add_debug_flag(p)
    args = p.parse_args(argv)
    a = analyze(args.out, args.perimeter)
    atomic_write_json(args.out / "analysis.json", a)
    md = markdown(a)
    atomic_write_text(args.out / "analysis.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
