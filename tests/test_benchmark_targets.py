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
