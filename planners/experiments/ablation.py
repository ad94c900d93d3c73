"""What moves the levels experiment's results: each ablation arm's effect on the paper's claims
(i) and (ii), with intervals.

An arm is a tournament (or the rows of one gaze rule in it) that changes one thing against the
pre-registered defaults: the acting chaser's gaze rule, the cone, the models' view range, alpha,
``M``.  For every arm, claim (i) compares the smart chaser against the naive and the smarter
runner, claim (ii) the smart and the smartest chaser against the smarter runner, paired by
restart (:func:`planners.experiments.levels.claims`): the two rates, their difference with the
adjusted-Wald 95% interval of a paired difference
(:func:`planners.experiments.stats.paired_difference_interval`), the exact McNemar p-value and
the verdict.  ``restarts`` keeps the restarts ``0 .. restarts - 1`` of every arm, so that arms
run on fewer restarts than the default's table are compared on the same ones.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from planners.experiments.levels import claims, levels_matrix

__all__ = ["Arm", "ablation_markdown", "ablation_table"]

Arm = tuple[str, Sequence[dict[str, Any]], str]
"""(name, episode rows, gaze rule of the rows to read)."""

_CHASERS, _RUNNERS = ("smart", "smartest"), ("naive", "smarter")


def ablation_table(arms: Iterable[Arm], restarts: int | None = None) -> list[dict[str, Any]]:
    """Per arm: ``arm``, ``gaze``, ``pairs`` (the fewest pairs of its two claims) and
    ``claims`` (the verdicts of claims (i) and (ii), as :func:`~planners.experiments.levels.
    claims` gives them, with ``difference`` and ``difference_95``)."""
    out = []
    for name, rows, gaze in arms:
        kept = [r for r in rows if restarts is None or int(r["restart"]) < restarts]
        matrix = levels_matrix(kept, _CHASERS, _RUNNERS, gaze)
        two = claims(matrix)[:2]
        pairs = min((c.get("pairs", 0) for c in two), default=0)
        out.append({"arm": name, "gaze": gaze, "pairs": pairs, "claims": two})
    return out


def _effect(c: dict[str, Any]) -> str:
    if c["verdict"] == "not run":
        return "not run | | |"
    lo, hi = c["difference_95"]
    return (
        f"{c['a_rate']:.2f} → {c['b_rate']:.2f} | {c['difference']:+.2f} [{lo:+.2f}, {hi:+.2f}] "
        f"| {c['p_value']:.3g} | {c['verdict']}"
    )


def ablation_markdown(table: Sequence[dict[str, Any]]) -> str:
    """One row per arm: claim (i) (smart chaser: naive → smarter runner) and claim (ii)
    (smarter runner: smart → smartest chaser), each as rates, difference [95%], McNemar p and
    verdict."""
    lines = [
        "| arm | pairs | (i) smart chaser: naive → smarter runner | difference [95%] | p | "
        "verdict | (ii) smarter runner: smart → smartest chaser | difference [95%] | p | "
        "verdict |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in table:
        one, two = e["claims"]
        lines.append(f"| {e['arm']} | {e['pairs']} | {_effect(one)} | {_effect(two)} |")
    return "\n".join(lines) + "\n"
