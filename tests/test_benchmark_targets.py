"""The speed targets are one table, planners.experiments.benchmarks.TARGETS: the benchmark's
JSON checks against it, the README's table is its rendering, and the env's own target is
checked in the JSON of scripts/benchmark.py and scripts/bench_env.py.  Nothing here measures
or asserts a speed."""

from __future__ import annotations

import importlib.util
import json
from typing import Any

import pytest
from helpers import ROOT, SCRIPTS

from planners.experiments.benchmarks import TARGETS, check_target, check_targets, targets_markdown


def test_the_readme_targets_table_is_targets() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Benchmarks") :]
    assert targets_markdown() in section
    rows = targets_markdown().splitlines()[2:]
    assert [r.split(" | ")[0] for r in rows] == [f"| `{name}`" for name in TARGETS]
    # the values as the README writes them
    assert TARGETS["env_steps_per_s"].text() == "≥ 10,000 steps/s"
    assert TARGETS["smartest_decision_1_core_s"].text() == "≤ 0.16 s"
    assert TARGETS["rrt_compiled_over_ompl"].text() == "≥ 8×"


def test_check_targets_reads_every_target_from_the_json() -> None:
    results: dict[str, Any] = {
        "env": {"steps_per_s": 12_000.0},
        "vector": {"env_steps_per_s_at_1024": 9e5, "ratio_1024_over_single": 41.0},
        "rrt": {"backends": {"compiled": {"batch_plans_per_s": 21_000.0}, "ompl": {}}},
        "smart": {"decision_ms": 2.5},
    }
    results["rrt"]["compiled_over_ompl_batch"] = 7.0
    out = check_targets(results)
    assert list(out) == list(TARGETS)
    met = {name: row["met"] for name, row in out.items()}
    assert met["env_steps_per_s"] is True
    assert met["vector_env_steps_per_s_at_1024"] is False and met["vector_1024_over_single"]
    assert met["rrt_compiled_plans_per_s"] is True and met["rrt_compiled_over_ompl"] is False
    assert met["smart_decision_ms"] is False and met["cold_start_s"] is None  # not run
    assert out["env_steps_per_s"] == {"target": ">= 10000", "measured": 12_000.0, "met": True}
    # without its own block, the env target reads the vector section's single env
    alone = check_targets({"vector": {"single_env": {"steps_per_s": 9_000.0}}})
    assert alone["env_steps_per_s"]["met"] is False
    assert check_target("cold_start_s", 13.0)["met"] is False


def test_bench_env_checks_the_env_target(capsys: pytest.CaptureFixture[str]) -> None:
    spec = importlib.util.spec_from_file_location("bench_env_script", SCRIPTS / "bench_env.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--seconds", "0.05"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["target"]["target"] == ">= 10000"
    assert result["target"]["measured"] == result["steps_per_s"]
    assert isinstance(result["target"]["met"], bool)


def test_benchmark_help_lists_the_targets() -> None:
    from helpers import run_script

    res = run_script("benchmark.py", "--help", timeout=120)
    assert res.returncode == 0, res.stderr
    for name, t in TARGETS.items():
        assert f"{name} ({t.benchmark}): {t.what}: {t.text()}" in res.stdout


def _run_with_breakdowns() -> dict[str, Any]:
    """A benchmark run's JSON, cut to the figures the breakdowns read, with round numbers."""
    split = {"plans_s": 0.18, "scoring_s": 0.01, "overhead_s": 0.01, "plans_per_decision": 4000.0}
    return {
        "vector": {
            "env_steps_per_s_at_1024": 1.0e6,
            "ratio_1024_over_single": 20.0,
            "step_split": {
                "num_envs": 1024,
                "threads": 2,
                "steps": 100,
                "step_us": 1000.0,
                "compiled_us": 800.0,
                "python_us": 200.0,
            },
        },
        "rrt": {
            "backends": {
                "compiled": {"batch_plans_per_s": 10_000.0},
                "ompl": {"batch_plans_per_s": 2_000.0},
            },
            "compiled_over_ompl_batch": 5.0,
            "stages": {"rrt_us": 60.0, "simplify_us": 10.0, "walk_us": 30.0},
            "profile": {"stage_percent": {"nearest_node": 20.0, "segment_test": 30.0}},
        },
        "agents": [
            {
                "rrt_backend": "compiled",
                "path_bank": None,
                "runs": [
                    {
                        "workers": 1,
                        "threads": 1,
                        "decision_s": 0.2,
                        "split_per_decision": split,
                    },
                    {
                        "workers": 1,
                        "threads": 2,
                        "decision_s": 0.1,
                        "episode_s": 2.8,
                        "episode_steps": 28,
                        "split_per_decision": {**split, "plans_s": 0.08},
                    },
                ],
            }
        ],
        "smart": {
            "decision_ms": 5.0,
            "split_per_decision": {
                "plans_s": 0.004,
                "scoring_s": 0.0005,
                "overhead_s": 0.0005,
                "plans_per_decision": 80.0,
            },
        },
        "cold_start": {
            "cold_s": 20.0,
            "cold_start_s": 20.0,
            "warm_s": 2.0,
            "cold_compile_s": 15.0,
            "cold_kernels_compiled": 70,
            "cold_compile_share_by_kernel": [
                {"kernel": "planners.paths.batch.sample_rows", "exclusive_s": 3.0},
                {"kernel": "planners.paths.walk.walk_path", "exclusive_s": 2.0},
            ],
        },
    }


def test_a_missed_target_names_the_stage_that_holds_it() -> None:
    out = check_targets(_run_with_breakdowns())
    plans = out["rrt_compiled_plans_per_s"]["held_by"]
    # 10,000 plans/s = 100 µs a plan against the 50 µs that 20,000 plans/s allow; the RRT's 60
    # of the stages' 100 µs
    assert plans["stage"] == "rrt" and plans["share"] == pytest.approx(0.6)
    assert plans["us_per_plan"] == pytest.approx(100.0)
    assert plans["us_per_plan_needed"] == pytest.approx(50.0)
    assert plans["profile_top"] == {"stage": "segment_test", "percent": 30.0}
    # 8x OMPL's 2,000 plans/s: 16,000 plans/s, 62.5 µs a plan
    assert out["rrt_compiled_over_ompl"]["held_by"]["us_per_plan_needed"] == pytest.approx(62.5)
    one = out["smartest_decision_1_core_s"]["held_by"]
    # 0.18 s of 0.2 s are plans: 45 µs for each of 4,000; 0.16 s less 0.02 s leaves 35 µs
    assert one["stage"] == "plans" and one["share"] == pytest.approx(0.9)
    assert one["us_per_plan_per_thread"] == pytest.approx(45.0)
    assert one["us_per_plan_needed"] == pytest.approx(35.0)
    two = out["smartest_decision_2_cores_s"]["held_by"]  # two threads: 0.08 s x 2 / 4,000
    assert two["us_per_plan_per_thread"] == pytest.approx(40.0)
    assert two["us_per_plan_needed"] == pytest.approx(35.0)  # (0.09 - 0.02) x 2 / 4,000
    assert out["smartest_episode_2_cores_s"]["met"] is True  # 2.8 s
    assert "held_by" not in out["smartest_episode_2_cores_s"]
    smart = out["smart_decision_ms"]["held_by"]  # 2 ms less 1 ms leaves 12.5 µs a plan
    assert smart["us_per_plan_needed"] == pytest.approx(12.5)
    vector = out["vector_env_steps_per_s_at_1024"]["held_by"]
    assert vector["stage"] == "compiled step" and vector["share"] == pytest.approx(0.8)
    assert out["vector_1024_over_single"]["held_by"] == vector
    cold = out["cold_start_s"]["held_by"]
    assert cold["stage"] == "compiling" and cold["share"] == pytest.approx(0.75)
    assert cold["top_kernels"] == [
        "planners.paths.batch.sample_rows",
        "planners.paths.walk.walk_path",
    ]
    for row in out.values():
        if row["met"] is False:
            assert row["held_by"]["why"]


def test_scoring_beyond_the_target_and_runs_without_breakdowns() -> None:
    run = _run_with_breakdowns()
    run["smart"]["split_per_decision"]["overhead_s"] = 0.003  # the rest alone exceeds 2 ms
    held = check_targets(run)["smart_decision_ms"]["held_by"]
    assert "us_per_plan_needed" not in held and "exceed the target" in held["why"]
    # an episode over its target is held by its decisions
    run["agents"][0]["runs"][1]["episode_s"] = 5.6
    episode = check_targets(run)["smartest_episode_2_cores_s"]["held_by"]
    assert episode["stage"] == "decisions" and episode["s_per_step"] == pytest.approx(0.2)
    # a run without the breakdowns: the targets are checked, nothing names a stage
    bare = check_targets(
        {"vector": {"env_steps_per_s_at_1024": 1e6}, "smart": {"decision_ms": 5.0}}
    )
    assert bare["vector_env_steps_per_s_at_1024"]["held_by"] is None
    assert bare["smart_decision_ms"]["held_by"] is None
    assert "held_by" not in bare["rrt_compiled_plans_per_s"]  # not run: None, not missed


def test_vector_step_split_adds_up() -> None:
    from planners.experiments.benchmarks import vector_step_split

    split = vector_step_split(8, 0.05, 0)
    assert split["num_envs"] == 8 and split["steps"] >= 50 and split["threads"] >= 1
    assert 0.0 < split["compiled_us"] < split["step_us"]
    assert split["python_us"] == pytest.approx(split["step_us"] - split["compiled_us"])


def test_bench_vector_refuses_bad_sizes_and_thread_counts_before_running() -> None:
    from planners.errors import ExperimentConfigError
    from planners.experiments.benchmarks import bench_vector

    with pytest.raises(ExperimentConfigError, match="sizes must be >= 1"):
        bench_vector(0.01, 0, sizes=(4,), role_sizes=(4,), planner_sizes=(0,))
    with pytest.raises(ExperimentConfigError, match="thread counts"):
        bench_vector(0.01, 0, sizes=(4,), thread_counts=(0,))
