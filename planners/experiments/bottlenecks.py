"""Which stage holds a missed speed target, read from the same benchmark run's breakdowns.

:func:`held_by` is what :func:`planners.experiments.benchmarks.check_targets` adds to the row
of each target the run missed (the JSON's ``targets.<name>.held_by``): the stage with the
largest share of the measured quantity, its share, what the target would need of it, and one
sentence saying so.  Everything comes from figures of that run's JSON (nothing measured here,
no number written down in advance): the plans' stage times and perf profile (``rrt``), the
decisions' split into plans, scoring and the rest (``agents``, ``smart``), the step's split
into the compiled step and the env's Python (``vector.step_split``), and the kernels' compile
times (``cold_start``).  A target whose breakdown was not run gets ``None``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["agent_run", "held_by"]


def _largest(parts: dict[str, float]) -> tuple[str, float]:
    total = sum(parts.values())
    name = max(parts, key=lambda k: parts[k])
    return name, (parts[name] / total if total > 0 else 0.0)


def _plans(results: dict[str, Any], target_plans_per_s: float) -> dict[str, Any] | None:
    """The plans' stages (timed alone) and profile against ``target_plans_per_s``."""
    rrt = results.get("rrt", {})
    stages = rrt.get("stages")
    compiled = rrt.get("backends", {}).get("compiled")
    if not stages or not compiled:
        return None
    parts = {
        "rrt": stages["rrt_us"],
        "simplification": stages["simplify_us"],
        "walk": stages["walk_us"],
    }
    stage, share = _largest(parts)
    measured_us = 1e6 / compiled["batch_plans_per_s"]
    needed_us = 1e6 / target_plans_per_s
    out: dict[str, Any] = {
        "stage": stage,
        "share": share,
        "us_per_plan": measured_us,
        "us_per_plan_needed": needed_us,
        "stage_us": parts,
    }
    why = (
        f"a plan costs {measured_us:.1f} µs in one batched call, the target needs "
        f"{needed_us:.1f} µs; its stages, timed alone: RRT {parts['rrt']:.1f}, "
        f"simplification {parts['simplification']:.1f}, walk {parts['walk']:.1f} µs"
    )
    profile = rrt.get("profile", {}).get("stage_percent")
    if profile:
        top, pct = max(profile.items(), key=lambda kv: kv[1])
        out["profile_top"] = {"stage": top, "percent": pct}
        why += f"; in the perf profile {top.replace('_', ' ')} takes the most samples, {pct:.1f}%"
    out["why"] = why
    return out


def _over_ompl(results: dict[str, Any], ratio: float) -> dict[str, Any] | None:
    """The compiled plans, against ``ratio`` times the OMPL backend's plans/s of the run."""
    ompl = results["rrt"]["backends"]["ompl"]["batch_plans_per_s"]
    return _plans(results, ratio * ompl)


def _decision(
    split: dict[str, float] | None, measured_s: float, target_s: float, threads: int
) -> dict[str, Any] | None:
    if not split:
        return None
    parts = {"plans": split["plans_s"], "scoring": split["scoring_s"], "rest": split["overhead_s"]}
    stage, share = _largest(parts)
    plans = split["plans_per_decision"]
    out: dict[str, Any] = {"stage": stage, "share": share, "stage_s": parts}
    why = (
        f"a decision takes {measured_s:.4g} s, the target {target_s:g} s: plans "
        f"{parts['plans']:.4g} s, scoring {parts['scoring']:.4g} s, the rest "
        f"{parts['rest']:.4g} s"
    )
    if plans > 0:
        per_plan = parts["plans"] * threads / plans * 1e6
        room = target_s - parts["scoring"] - parts["rest"]
        out["plans_per_decision"] = plans
        out["us_per_plan_per_thread"] = per_plan
        if room > 0:
            out["us_per_plan_needed"] = room * threads / plans * 1e6
            why += (
                f"; its {plans:.0f} plans cost {per_plan:.1f} µs each per thread, the target "
                f"leaves {out['us_per_plan_needed']:.1f} µs for them"
            )
        else:
            why += "; scoring and the rest alone exceed the target"
    out["why"] = why
    return out


def agent_run(results: dict[str, Any], threads: int) -> dict[str, Any] | None:
    """The ``agents`` run that the targets read: compiled backend, fresh paths (no path bank),
    one worker, ``threads`` numba threads (the last such run, if several); None if none."""
    found = None
    for block in results.get("agents", []):
        if block["rrt_backend"] != "compiled" or block["path_bank"] is not None:
            continue
        for run in block["runs"]:
            if run["workers"] == 1 and run["threads"] == threads:
                found = run
    return found


def _smartest(threads: int) -> Callable[[dict[str, Any], float], dict[str, Any] | None]:
    def held(results: dict[str, Any], target: float) -> dict[str, Any] | None:
        run = agent_run(results, threads)
        if run is None:
            return None
        return _decision(run.get("split_per_decision"), run["decision_s"], target, threads)

    return held


def _episode(results: dict[str, Any], target: float) -> dict[str, Any] | None:
    run = agent_run(results, 2)
    if run is None or not run.get("episode_s") or not run.get("episode_steps"):
        return None
    steps = run["episode_steps"]
    per = run["episode_s"] / steps
    inner = _decision(run.get("split_per_decision"), run["decision_s"], target / steps, 2)
    out: dict[str, Any] = {
        "stage": "decisions",
        "share": None,
        "s_per_step": per,
        "s_per_step_needed": target / steps,
    }
    why = (
        f"the episode's {steps} steps take {per:.4g} s each, the target leaves "
        f"{target / steps:.4g} s; each step is a smartest decision"
    )
    if inner is not None:
        out["decision"] = inner
        why += f" ({inner['why']}; the first decision, split)"
    out["why"] = why
    return out


def _smart(results: dict[str, Any], target_ms: float) -> dict[str, Any] | None:
    smart = results.get("smart")
    if not smart:
        return None
    return _decision(
        smart.get("split_per_decision"), smart["decision_ms"] / 1e3, target_ms / 1e3, 1
    )


def _vector(results: dict[str, Any], _target: float) -> dict[str, Any] | None:
    split = results.get("vector", {}).get("step_split")
    if not split:
        return None
    parts = {"compiled step": split["compiled_us"], "the env's Python": split["python_us"]}
    stage, share = _largest(parts)
    return {
        "stage": stage,
        "share": share,
        "step_us": parts,
        "why": (
            f"at N = {split['num_envs']} on {split['threads']} thread(s) a step takes "
            f"{split['step_us']:.0f} µs: the compiled step of every world "
            f"{split['compiled_us']:.0f} µs, the env's Python around it (validation, "
            f"copies, infos, reset draws) {split['python_us']:.0f} µs"
        ),
    }


def _cold_start(results: dict[str, Any], target_s: float) -> dict[str, Any] | None:
    cold = results.get("cold_start")
    if not cold or "cold_compile_s" not in cold:
        return None
    total, compiling = cold["cold_s"], cold["cold_compile_s"]
    top = cold.get("cold_compile_share_by_kernel", [])[:3]
    names = ", ".join(f"{r['kernel'].rsplit('.', 1)[-1]} {r['exclusive_s']:.1f} s" for r in top)
    return {
        "stage": "compiling",
        "share": compiling / total if total > 0 else None,
        "compile_s": compiling,
        "top_kernels": [r["kernel"] for r in top],
        "why": (
            f"the command takes {total:.1f} s, the target {target_s:g} s; its own process "
            f"compiles {cold.get('cold_kernels_compiled', 0)} kernels for {compiling:.1f} s"
            + (f", the largest {names}" if names else "")
            + f"; warm, it takes {cold.get('warm_s', float('nan')):.1f} s"
        ),
    }


_HELD_BY: dict[str, Callable[[dict[str, Any], float], dict[str, Any] | None]] = {
    "vector_env_steps_per_s_at_1024": _vector,
    "vector_1024_over_single": _vector,
    "rrt_compiled_plans_per_s": _plans,
    "rrt_compiled_over_ompl": _over_ompl,
    "smartest_decision_1_core_s": _smartest(1),
    "smartest_decision_2_cores_s": _smartest(2),
    "smartest_episode_2_cores_s": _episode,
    "smart_decision_ms": _smart,
    "cold_start_s": _cold_start,
}


def held_by(name: str, target: float, results: dict[str, Any]) -> dict[str, Any] | None:
    """For target ``name`` (of :data:`~planners.experiments.benchmarks.TARGETS`, goal
    ``target``), missed in the benchmark run ``results``: the stage that holds it (``stage``,
    ``share`` of the measured quantity, stage figures, ``why``), from that run's breakdowns;
    None where the run has no breakdown for it (or the target has none, as the env's own)."""
    rule = _HELD_BY.get(name)
    if rule is None:
        return None
    try:
        return rule(results, target)
    except (KeyError, TypeError, ZeroDivisionError):  # a partial run: no breakdown to read
        return None
