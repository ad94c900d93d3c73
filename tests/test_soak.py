"""Soak: no leaked file descriptors, worker processes or OMPL objects; bounded memory (slow)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _run_soak(*args: str) -> tuple[dict, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "soak.py"), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=3000,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), proc.stderr


def test_soak_small_leaks_nothing() -> None:
    out, stderr = _run_soak("--env-steps", "3000", "--decisions", "40", "--workers", "2")
    assert out["env_steps"] == 3000 and out["decisions"] == 40
    assert out["open_fds_after"] == out["open_fds_before"]
    assert out["child_processes_after"] == 0
    assert "leak" not in stderr.lower()


@pytest.mark.slow
def test_soak_full_memory_is_flat() -> None:
    out, stderr = _run_soak("--env-steps", "1000000", "--decisions", "2000", "--workers", "2")
    assert out["env"]["rss_growth"] < 0.05
    assert out["planner"]["rss_growth"] < 0.05
    assert out["planner"]["workers_rss_growth"] < 0.05
    assert out["open_fds_after"] == out["open_fds_before"]
    assert out["child_processes_after"] == 0
    assert "leak" not in stderr.lower()
