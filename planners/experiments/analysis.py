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

``scripts/analyze_tournament.py DIR`` writes :func:`analyze`'s result as ``analysis.json`` and
:func:`markdown`'s as ``analysis.md`` into the directory.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def _rank(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    r = np.empty(len(x))
    r[order] = np.arange(len(x))
    # average ties
    for v in np.unique(x):
        m = x == v
        r[m] = r[m].mean()
    return r


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    if len(x) < 3 or np.all(x == x[0]) or np.all(y == y[0]):
        return math.nan
    return float(np.corrcoef(_rank(x), _rank(y))[0, 1])


def analyze(out: Path, perimeter: float = 0.28) -> dict[str, Any]:
    from pursuit_env import load_city
    from pursuit_env.evaluation import oracle_gaze
    from pursuit_env.geometry import in_view_cone, segments_blocked

    config = json.loads((out / "config.json").read_text())
    city = load_city(config["city"])
    fov = float(config["fov"])
    rows = [
        json.loads(line)
        for line in (out / "episodes.jsonl").read_text().splitlines()
        if line.strip()
    ]
    roll = out / "rollouts"
    centre = np.array(city.footprint.centroid.coords[0])

    def runner_file(r: dict[str, Any]) -> Path:
        from planners.experiments.options import AgentSpec

        name = AgentSpec("runner", r["runner"]).name
        if r["runner_path"] is None:
            return roll / f"runner-{name}-restart{r['restart']:04d}.npz"
        return roll / f"runner-{name}-path{r['runner_path']:04d}.npz"

    def chaser_file(r: dict[str, Any]) -> Path:
        from planners.experiments.options import AgentSpec

        return (
            roll / f"chaser-{AgentSpec('chaser', r['chaser']).name}-restart{r['restart']:04d}.npz"
        )

    cache: dict[Path, Any] = {}

    def load(f: Path) -> Any:
        if f not in cache:
            cache[f] = np.load(f)
        return cache[f]

    groups: dict[tuple[str, str], dict[str, list[float]]] = {}
    per_path: dict[tuple[str, str], dict[int, list[bool]]] = {}
    path_dist: dict[tuple[str, int], float] = {}
    for r in rows:
        c, rr = load(chaser_file(r)), load(runner_file(r))
        cp, cg, rp = c["positions"], c["gazes"], rr["positions"]
        n = min(len(cp), len(rp))
        end = r["detection_step"] if r["detected"] else n - 1
        steps = np.arange(1, end + 1)
        g = oracle_gaze(cp[:n], rp[:n], float(cg[0])) if r["gaze"] == "oracle" else cg[:n]
        los = ~segments_blocked(city, cp[steps], rp[steps])
        cone = in_view_cone(cp[steps], g[steps], rp[steps], fov)
        near = np.hypot(*(rp[steps] - cp[steps]).T) <= 0.4
        # the detection step itself is in view; count the steps before it
        before = steps < (r["detection_step"] or 10**9)
        k = (r["scenario"], r["gaze"])
        d = groups.setdefault(k, {"los": [], "los_out_of_cone": [], "near_los": [], "steps": []})
        d["los"].append(float((los & before).sum()))
        d["los_out_of_cone"].append(float((los & ~cone & before).sum()))
        d["near_los"].append(float((los & near & before).sum()))
        d["steps"].append(float(before.sum()))
        if r["runner_path"] is not None:
            per_path.setdefault(k, {}).setdefault(r["runner_path"], []).append(bool(r["detected"]))
            pk = (r["runner"], r["runner_path"])
            if pk not in path_dist:
                path_dist[pk] = float(np.hypot(*(rp - centre).T).mean())
    result: dict[str, Any] = {
        "centre": centre.tolist(),
        "perimeter_threshold": perimeter,
        "groups": [],
        "paths": [],
        "where": [],
    }
    # where the agents go: mean distance from the centre at each step, per agent type
    for kind in ("chaser", "runner"):
        by_name: dict[str, list[np.ndarray]] = {}
        for f in sorted(roll.glob(f"{kind}-*.npz")):
            name = f.name.split("-")[1]
            by_name.setdefault(name, []).append(np.hypot(*(load(f)["positions"] - centre).T))
        for name, ds in sorted(by_name.items()):
            n = min(len(d) for d in ds)
            m = np.mean([d[:n] for d in ds], axis=0)
            result["where"].append(
                {
                    "agent": f"{name} {kind}",
                    "rollouts": len(ds),
                    "mean_distance_from_centre_by_step": [round(float(x), 4) for x in m],
                }
            )
    for (scen, gaze), d in sorted(groups.items()):
        a = {k: np.array(v) for k, v in d.items()}
        result["groups"].append(
            {
                "scenario": scen,
                "gaze": gaze,
                "episodes": len(a["los"]),
                "mean_steps_before_detection": float(a["steps"].mean()),
                "mean_los_steps": float(a["los"].mean()),
                "mean_los_out_of_cone_steps": float(a["los_out_of_cone"].mean()),
                "episodes_with_los_out_of_cone": float((a["los_out_of_cone"] > 0).mean()),
                "mean_near_los_steps": float(a["near_los"].mean()),
            }
        )
    for (scen, gaze), by_path in sorted(per_path.items()):
        runner = next(r["runner"] for r in rows if r["scenario"] == scen)
        paths = sorted(by_path)
        rates = np.array([np.mean(by_path[j]) for j in paths])
        dist = np.array([path_dist[(runner, j)] for j in paths])
        result["paths"].append(
            {
                "scenario": scen,
                "gaze": gaze,
                "runner_paths": len(paths),
                "rate_mean_over_paths": float(rates.mean()),
                "rate_min": float(rates.min()),
                "rate_max": float(rates.max()),
                "spearman_rate_vs_distance_from_centre": spearman(dist, rates),
                "per_path": [
                    {"path": j, "rate": float(x), "mean_distance_from_centre": float(y)}
                    for j, x, y in zip(paths, rates, dist, strict=True)
                ],
                "by_route": {
                    cls: {
                        "paths": int(mask.sum()),
                        "detected": int(
                            sum(sum(by_path[j]) for j, k in zip(paths, mask, strict=True) if k)
                        ),
                        "episodes": int(
                            sum(len(by_path[j]) for j, k in zip(paths, mask, strict=True) if k)
                        ),
                    }
                    for cls, mask in (
                        ("central", dist < perimeter),
                        ("perimeter", dist >= perimeter),
                    )
                },
            }
        )
    return result


def markdown(a: dict[str, Any]) -> str:
    lines = [
        "| scenario | gaze | episodes | steps before detection | in line of sight | in sight but outside the cone | episodes with such a miss | within 0.4 and in sight |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in a["groups"]:
        lines.append(
            f"| {g['scenario']} | {g['gaze']} | {g['episodes']} | {g['mean_steps_before_detection']:.1f} | "
            f"{g['mean_los_steps']:.2f} | {g['mean_los_out_of_cone_steps']:.2f} | "
            f"{g['episodes_with_los_out_of_cone']:.2f} | {g['mean_near_los_steps']:.2f} |"
        )
    if a["paths"]:
        lines += [
            "",
            "| scenario | gaze | paths | mean rate over paths | min | max | Spearman(rate, distance from centre) |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in a["paths"]:
            lines.append(
                f"| {p['scenario']} | {p['gaze']} | {p['runner_paths']} | {p['rate_mean_over_paths']:.2f} | "
                f"{p['rate_min']:.2f} | {p['rate_max']:.2f} | {p['spearman_rate_vs_distance_from_centre']:.2f} |"
            )
    if a["paths"]:
        lines += [
            "",
            f"Routes by mean distance from the centre (perimeter: >= {a['perimeter_threshold']}):",
            "",
            "| scenario | gaze | central paths | detected | perimeter paths | detected |",
            "|---|---|---|---|---|---|",
        ]
        for p in a["paths"]:
            cells = []
            for cls in ("central", "perimeter"):
                c = p["by_route"][cls]
                rate = (
                    f"{c['detected']}/{c['episodes']} = {c['detected'] / c['episodes']:.2f}"
                    if c["episodes"]
                    else "-"
                )
                cells += [str(c["paths"]), rate]
            lines.append(f"| {p['scenario']} | {p['gaze']} | " + " | ".join(cells) + " |")
    if a["where"]:
        steps = len(a["where"][0]["mean_distance_from_centre_by_step"])
        pick = sorted({0, steps // 4, steps // 2, (3 * steps) // 4, steps - 1})
        lines += [
            "",
            "| agent | rollouts | " + " | ".join(f"t={t}" for t in pick) + " |",
            "|---|---|" + "---|" * len(pick),
        ]
        for w in a["where"]:
            d = w["mean_distance_from_centre_by_step"]
            lines.append(
                f"| {w['agent']} | {w['rollouts']} | "
                + " | ".join(f"{d[t]:.3f}" for t in pick if t < len(d))
                + " |"
            )
    return "\n".join(lines) + "\n"
