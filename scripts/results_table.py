#!/usr/bin/env python
"""The comparison table of ``results/README.md``: our detection rates beside the paper's
Table 1, from tournament summaries.

    python scripts/results_table.py --paper results/tournament-paper --general results/tournament-general

prints a Markdown table (protocol | scenario | paper | ours | 95% Wilson) followed by the exact
McNemar tests of the paper's two claims per protocol (a smarter runner evades the smart chaser
more than a naive one; the smartest chaser detects the smarter runner more than the smart one).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from planners.experiments.cli import add_debug_flag, run_cli
from planners.experiments.per_path import PAPER_TABLE1 as PAPER

CLAIMS = [
    ("smart chaser vs naive runner", "smart chaser vs smarter runner"),
    ("smart chaser vs smarter runner", "smartest chaser vs smarter runner"),
]


def tables(summary_dir: Path) -> list[dict[str, Any]]:
    return json.loads((summary_dir / "summary.json").read_text())["tables"]


def pick(ts: list[dict[str, Any]], protocol: str, gaze: str, view: str) -> dict[str, Any] | None:
    return next(
        (t for t in ts if (t["protocol"], t["gaze"], t["view"]) == (protocol, gaze, view)), None
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--paper", type=Path, help="tournament directory of --protocol paper")
    p.add_argument("--general", type=Path, help="tournament directory of --protocol general")
    add_debug_flag(p)
    args = p.parse_args(argv)
    rows = []
    if args.paper:
        ts = tables(args.paper)
        rows += [
            ("paper, oracle gaze, first path", pick(ts, "paper", "oracle", "first path")),
            ("paper, oracle gaze, all paths", pick(ts, "paper", "oracle", "all paths")),
            ("paper, belief gaze, first path", pick(ts, "paper", "belief", "first path")),
            ("paper, belief gaze, all paths", pick(ts, "paper", "belief", "all paths")),
        ]
    if args.general:
        rows.append(
            ("general, belief gaze", pick(tables(args.general), "general", "belief", "all paths"))
        )
    out = ["| protocol | scenario | paper | ours | 95% Wilson |", "|---|---|---|---|---|"]
    tests = [
        "",
        "| protocol | A | B | rate A | rate B | pairs | A only | B only | McNemar p |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, t in rows:
        if t is None:
            continue
        rates = {r["scenario"]: r for r in t["rates"]}
        for scen, (px, pn) in PAPER.items():
            r = rates.get(scen)
            if r is None:
                continue
            lo, hi = r["wilson95"]
            out.append(
                f"| {label} | {scen} | {px}/{pn} = {px / pn:.2f} | {r['detected']}/{r['n']} = {r['rate']:.2f} "
                f"| [{lo:.2f}, {hi:.2f}] |"
            )
        for a, b in CLAIMS:
            m = next((m for m in t["mcnemar"] if {m["a"], m["b"]} == {a, b}), None)
            if m is None:
                continue
            a_only, b_only = (
                (m["a_only"], m["b_only"]) if m["a"] == a else (m["b_only"], m["a_only"])
            )
            tests.append(
                f"| {label} | {a} | {b} | {rates[a]['rate']:.2f} | {rates[b]['rate']:.2f} | {m['pairs']} "
                f"| {a_only} | {b_only} | {m['p_value']:.3g} |"
            )
    print("\n".join(out + tests))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
