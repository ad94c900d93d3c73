#!/usr/bin/env python
"""The paper's scenario over many fixed runner paths, from a paper-protocol tournament's folder:
pooled detection rates beside the paper's one-path Table 1, the spread of the per-path rates,
and a figure of them (what is computed: :mod:`planners.experiments.per_path`).

    python scripts/per_path_report.py results/levels-paper-paths

writes ``per_path.md``, ``per_path.json`` and ``per_path.png`` into the folder (or ``--into``).
The matrix and the claims' McNemar tests, paired by restart and path, come from
``scripts/levels_report.py FOLDER --chasers smart smartest --gaze oracle`` (and ``belief``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.experiments.cli import ScriptError, add_debug_flag, run_cli
from planners.experiments.levels import read_rows
from planners.experiments.per_path import per_path_markdown, per_path_table, plot_per_path
from planners.experiments.storage import atomic_write_json, atomic_write_text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("folder", type=Path, help="a paper-protocol tournament's output directory")
    p.add_argument("--into", type=Path, default=None, help="output folder (default: the folder)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    log = args.folder / "episodes.jsonl"
    if not log.is_file():
        raise ScriptError(f"no episodes.jsonl in {args.folder}")
    table = per_path_table(read_rows(log))
    if not table:
        raise ScriptError(f"no episodes in {log}")
    out = args.into if args.into is not None else args.folder
    out.mkdir(parents=True, exist_ok=True)
    md = per_path_markdown(table)
    atomic_write_text(out / "per_path.md", md)
    atomic_write_json(out / "per_path.json", {"table": table})
    n_paths = max(len(e["paths"]) for e in table)
    plot_per_path(table, out / "per_path.png", title=f"paper protocol, {n_paths} runner paths")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
