#!/usr/bin/env python
"""Explain a tournament's detection rates from its saved rollouts.

For every (chaser rollout, runner path) pairing of a tournament directory this replays the
two trajectories and counts, per step before the env's detection step (or all T steps when
undetected):

* ``los``: the runner is in the chaser's line of sight (no building between them, any range,
  any direction);
* ``los_out_of_cone``: in line of sight but outside the chaser's view cone (the gaze looked
  elsewhere) — the misses a better gaze would have turned into detections;
* ``near``: within 0.4 (the models' range) and in line of sight.

It also reports how far from the city centre (the centroid of the buildings) each kind of
agent is at each step, on average over its rollouts, and, per fixed runner path (paper protocol), the path's mean distance from the city
centre (the centroid of the buildings) and the detection rate, with their rank correlation.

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
