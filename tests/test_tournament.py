"""The tournament script end to end at tiny budgets: both protocols, resume, statistics, Ray."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import tournament  # noqa: E402
from experiment_utils import JsonlLog, mcnemar_exact, unit_seed, wilson_interval  # noqa: E402

TINY = ["-K", "3", "-L", "2", "--runner-candidates", "3", "-T", "4"]


def rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_general_protocol_pairs_scenarios(tmp_path: Path) -> None:
    out = tmp_path / "general"
    assert tournament.main([*TINY, "--restarts", "3", "--out", str(out)]) == 0
    rs = rows(out)
    assert len(rs) == 4 * 3
    by_restart: dict[int, set[tuple[str, str, str]]] = {}
    for r in rs:
        by_restart.setdefault(r["restart"], set()).add(
            (r["chaser_start"], r["runner_start"], r["runner_goal"])
        )
    assert all(len(v) == 1 for v in by_restart.values())  # paired: same draws in every scenario
    summary = json.loads((out / "summary.json").read_text())
    table = summary["tables"][0]
    assert {r["scenario"] for r in table["rates"]} == {
        "smart chaser vs naive runner",
        "smart chaser vs smarter runner",
        "smartest chaser vs naive runner",
        "smartest chaser vs smarter runner",
    }
    assert len(table["mcnemar"]) == 6
    assert "| scenario |" in (out / "summary.md").read_text()


def test_paper_protocol_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    args = [
        *TINY,
        "--protocol",
        "paper",
        "--restarts",
        "2",
        "--runner-path-seeds",
        "2",
        "--chasers",
        "smart",
        "--runners",
        "naive",
        "smarter",
        "--out",
        str(out),
    ]
    assert tournament.main(args) == 0
    first = rows(out)
    assert len(first) == 2 * 2 * 2 * 2  # runners x paths x restarts x gaze rules
    assert {r["runner_start"] for r in first} == {"E"} and {r["chaser_start"] for r in first} == {
        "I"
    }
    rollouts = sorted((out / "rollouts").glob("*.npz"))
    mtimes = {f: f.stat().st_mtime_ns for f in rollouts}
    # interrupted run: a rollout lost and the last rows torn off (one half-written)
    victim = next(f for f in rollouts if "chaser" in f.name)
    victim.unlink()
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text("\n".join(lines[:-3]) + "\n" + lines[-3][:10])
    assert tournament.main(args) == 0
    again = rows(out)
    key = lambda r: (r["scenario"], r["restart"], r["runner_path"], r["gaze"])  # noqa: E731
    assert sorted(map(key, again)) == sorted(map(key, first))  # nothing lost, nothing twice
    for f, m in mtimes.items():
        if f != victim:
            assert f.stat().st_mtime_ns == m  # finished rollouts were not recomputed
    assert victim.exists()
    assert {key(r): r["detected"] for r in again} == {key(r): r["detected"] for r in first}
    md = (out / "summary.md").read_text()
    assert "first path" in md and "per fixed runner path" in md


def test_changed_arguments_refuse_to_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert (
        tournament.main(
            [
                *TINY,
                "--restarts",
                "1",
                "--chasers",
                "naive",
                "--runners",
                "naive",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    with pytest.raises(SystemExit, match="other arguments"):
        tournament.main(
            [
                *TINY,
                "--restarts",
                "1",
                "-K",
                "5",
                "--chasers",
                "naive",
                "--runners",
                "naive",
                "--out",
                str(out),
            ]
        )


def test_path_bank_option(tmp_path: Path) -> None:
    out = tmp_path / "bank"
    assert (
        tournament.main(
            [
                *TINY,
                "--restarts",
                "1",
                "--chasers",
                "smart",
                "--runners",
                "naive",
                "--path-bank",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert (out / "path_bank_M2_T4.npz").exists()
    assert len(rows(out)) == 1


def test_wilson_interval_known_values() -> None:
    lo, hi = wilson_interval(49, 50)
    assert lo == pytest.approx(0.8950, abs=1e-3) and hi == pytest.approx(0.9965, abs=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_mcnemar_exact() -> None:
    # 10 discordant pairs, all one way: p = 2 * 0.5**10
    a = [True] * 10 + [False] * 5
    b = [False] * 10 + [False] * 5
    assert mcnemar_exact(a, b)["p_value"] == pytest.approx(2 * 0.5**10)
    assert mcnemar_exact(a, a)["p_value"] == 1.0
    with pytest.raises(ValueError):
        mcnemar_exact([True], [True, False])


def test_unit_seed_is_stable() -> None:
    assert unit_seed(0, "chaser", 3) == unit_seed(0, "chaser", 3)
    assert unit_seed(0, "chaser", 3) != unit_seed(0, "chaser", 4) != unit_seed(1, "chaser", 3)
    assert 0 <= unit_seed(7, "x") < 2**63


def test_jsonl_log_refuses_duplicates(tmp_path: Path) -> None:
    log = JsonlLog(tmp_path / "r.jsonl", key=lambda r: (r["k"],))
    log.append({"k": 1})
    with pytest.raises(ValueError, match="twice"):
        log.append({"k": 1})
    assert (1,) in JsonlLog(tmp_path / "r.jsonl", key=lambda r: (r["k"],))


def test_ray_backend_gives_the_local_results(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    base = [*TINY, "--restarts", "2", "--chasers", "smart", "--runners", "naive", "smarter"]
    assert tournament.main([*base, "--out", str(tmp_path / "local")]) == 0
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert tournament.main([*base, "--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    finally:
        ray.shutdown()
    key = lambda r: (r["scenario"], r["restart"], r["gaze"], r["detected"], r["detection_step"])  # noqa: E731
    assert sorted(map(key, rows(tmp_path / "local"))) == sorted(map(key, rows(tmp_path / "ray")))


def test_help() -> None:
    with pytest.raises(SystemExit) as e:
        tournament.main(["--help"])
    assert e.value.code == 0
