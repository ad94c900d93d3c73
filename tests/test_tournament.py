"""The tournament end to end at tiny budgets (library and script): both protocols, resume,
statistics, Ray, clean CLI errors."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import run_script

from planners.experiments import JsonlLog, mcnemar_exact, unit_seed, wilson_interval
from planners.experiments.options import PlannerOptions
from planners.experiments.storage import RunConfigError
from planners.experiments.tournament import TournamentConfig, run_tournament

TINY_ARGV = ["-K", "3", "-L", "2", "--runner-candidates", "3", "-T", "4"]
TINY_PLANNER = PlannerOptions(K=3, L=2, runner_candidates=3)
TINY: dict[str, Any] = {"planner": TINY_PLANNER, "T": 4}


def run(out: Path, **kw: Any) -> dict[str, Any]:
    return run_tournament(TournamentConfig(out=out, **{**TINY, **kw}))


def rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_general_protocol_pairs_scenarios(tmp_path: Path) -> None:
    out = tmp_path / "general"
    res = run_script("tournament.py", *TINY_ARGV, "--restarts", "3", "--out", out)
    assert res.returncode == 0, res.stderr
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
    # arguments keep their types in summary.json and config.json
    args = summary["args"]
    assert (
        args["restarts"] == 3
        and args["direct"] is False
        and args["chasers"]
        == [
            "smart",
            "smartest",
        ]
    )
    assert args["path_bank"] is None and args["fov"] == 45.0
    assert json.loads((out / "config.json").read_text())["K"] == 3


def test_paper_protocol_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    kw = dict(
        protocol="paper",
        restarts=2,
        runner_path_seeds=2,
        chasers=("smart",),
        runners=("naive", "smarter"),
    )
    run(out, **kw)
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
    run(out, **kw)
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
    run(out, restarts=1, chasers=("naive",), runners=("naive",))
    with pytest.raises(RunConfigError, match=r"other arguments \(K: 3 -> 5\)"):
        five = dataclasses.replace(TINY_PLANNER, K=5)
        run(out, restarts=1, planner=five, chasers=("naive",), runners=("naive",))
    run(out, restarts=2, workers=2, chasers=("naive",), runners=("naive",))  # may grow
    assert len(rows(out)) == 2


def test_a_failed_start_does_not_lock_the_output_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    bad = run_script(
        "tournament.py", *TINY_ARGV, "--city", tmp_path / "broken.geojson", "--out", out
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        f"error: city file not found: {tmp_path / 'broken.geojson'}"
    ]
    assert not out.exists()  # nothing half-written
    # a folder whose old run never finished a unit does not lock the corrected command
    out.mkdir()
    (out / "config.json").write_text(json.dumps({"city": "broken.geojson", "K": 99}))
    run(out, restarts=1, chasers=("naive",), runners=("naive",))
    assert json.loads((out / "config.json").read_text())["city"] == "bremen"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--chasers", "clever"], "unknown chaser level 'clever'"),
        (["-K", "0"], "K must be an integer >= 1, got 0"),
        (["--chasers", "ppo:/no/such/model.zip"], "no SB3 model at"),
        (["--protocol", "paper", "--city", "SQUARE"], "landmarks"),
    ],
)
def test_script_errors_are_one_line_with_status_2(
    tmp_path: Path, argv: list[str], message: str
) -> None:
    if "SQUARE" in argv:
        city = tmp_path / "square.geojson"
        city.write_text(
            json.dumps(
                {
                    "type": "FeatureCollection",
                    "features": [
                        {
                            "type": "Feature",
                            "properties": {"kind": "building"},
                            "geometry": {
                                "type": "Polygon",
                                "coordinates": [[[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.4]]],
                            },
                        },
                        *(
                            {
                                "type": "Feature",
                                "properties": {"kind": "landmark", "name": n},
                                "geometry": {"type": "Point", "coordinates": xy},
                            }
                            for n, xy in (("W", [0.1, 0.5]), ("E", [0.9, 0.5]))
                        ),
                    ],
                }
            )
        )
        argv = [str(city) if a == "SQUARE" else a for a in argv]
    out = tmp_path / "out"
    res = run_script("tournament.py", *TINY_ARGV, "--restarts", "1", *argv, "--out", out)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not out.exists()
    debug = run_script("tournament.py", *TINY_ARGV, *argv, "--out", out, "--debug")
    assert debug.returncode == 1 and "Traceback" in debug.stderr


def test_path_bank_option(tmp_path: Path) -> None:
    out = tmp_path / "bank"
    run(out, restarts=1, chasers=("smart",), runners=("naive",), path_bank=2)
    assert (out / "path_bank_M2_T4.npz").exists()
    assert len(rows(out)) == 1


def test_deeper_levels_and_the_runner_risk_options(tmp_path: Path) -> None:
    """Levels by number beyond the named ones (a level-3 chaser, a level-2 runner), the
    runner's M and the chaser model's inner_M reach the agents and the run's config."""
    out = tmp_path / "deep"
    summary = run(
        out,
        restarts=1,
        chasers=("3",),
        runners=("2",),
        planner=PlannerOptions(K=2, L=1, runner_candidates=3, M=2, inner_M=2, alpha=0.5),
        T=3,
    )
    assert len(rows(out)) == 1
    args = summary["args"]
    assert (args["M"], args["inner_M"], args["alpha"], args["rrt_backend"]) == (
        2,
        2,
        0.5,
        "compiled",
    )
    row = rows(out)[0]
    assert "level-3 chaser" in row["scenario"] and (row["M"], row["inner_M"]) == (2, 2)
    with pytest.raises(ValueError, match="M must be"):
        PlannerOptions(M=0)
    with pytest.raises(ValueError, match="rrt_backend"):
        PlannerOptions(rrt_backend="fast")


def test_the_env_s_own_agents_play_too(tmp_path: Path) -> None:
    """random and scripted (AgentSpec's named agents) play in a tournament; the scripted runner
    reacts to the chaser, so the episodes are played directly."""
    out = tmp_path / "named"
    run(out, restarts=1, chasers=("random",), runners=("naive", "scripted"))
    assert {(r["scenario"], r["mode"]) for r in rows(out)} == {
        ("random chaser vs naive runner", "direct"),
        ("random chaser vs scripted runner", "direct"),
    }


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


def test_jsonl_log_drops_a_torn_line_and_duplicates(tmp_path: Path) -> None:
    f = tmp_path / "r.jsonl"
    f.write_text('{"k": 1}\n{"k": 2}\n{"k": 1}\n{"k": 3')
    log = JsonlLog(f, key=lambda r: (r["k"],))
    assert [r["k"] for r in log.rows] == [1, 2] and log.dropped_lines == 2
    assert f.read_text() == '{"k": 1}\n{"k": 2}\n'  # rewritten: appends start on a fresh line
    log.append({"k": 3})
    assert len(JsonlLog(f, key=lambda r: (r["k"],))) == 3


def test_ray_backend_gives_the_local_results(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    base = dict(restarts=2, chasers=("smart",), runners=("naive", "smarter"))
    run(tmp_path / "local", **base)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        run(tmp_path / "ray", backend="ray", **base)
    finally:
        ray.shutdown()
    key = lambda r: (r["scenario"], r["restart"], r["gaze"], r["detected"], r["detection_step"])  # noqa: E731
    assert sorted(map(key, rows(tmp_path / "local"))) == sorted(map(key, rows(tmp_path / "ray")))


def test_help() -> None:
    res = run_script("tournament.py", "--help")
    assert res.returncode == 0 and "--debug" in res.stdout and "--protocol" in res.stdout


def test_the_ablation_options_reach_the_agents_and_the_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The gaze rule 'mean', the models' view range and cone: in every row, and the mean
    rule is what the acting chaser uses (only in its own episodes)."""
    import planners.agent.chaser as chaser_part

    calls = {"mean": 0, "belief": 0}
    for name in calls:
        real = getattr(chaser_part, f"{name}_gaze")

        def spy(*a: Any, _real: Any = real, _name: str = name, **k: Any) -> Any:
            calls[_name] += 1
            return _real(*a, **k)

        monkeypatch.setattr(chaser_part, f"{name}_gaze", spy)
    out = tmp_path / "arms"
    run(
        out,
        restarts=1,
        chasers=("smart",),
        runners=("naive",),
        gaze=("mean",),
        direct=True,
        model_view_range=float("inf"),
        model_fov=40.0,
        robust_actions=True,
    )
    (row,) = rows(out)
    assert (row["gaze"], row["model_view_range"], row["model_fov"]) == ("mean", float("inf"), 40.0)
    assert row["robust_actions"] is True
    assert calls["mean"] > 0 and calls["belief"] == 0
    with pytest.raises(ValueError, match="needs direct episodes"):
        TournamentConfig(out=tmp_path / "x", gaze=("mean",))
    with pytest.raises(ValueError, match="model_view_range"):
        TournamentConfig(out=tmp_path / "x", model_view_range=0.0)
    with pytest.raises(ValueError, match="model_fov"):
        TournamentConfig(out=tmp_path / "x", model_fov=400.0)


def test_runs_at_the_default_model_options_keep_the_old_format(tmp_path: Path) -> None:
    """model_view_range / model_fov at their defaults are in neither config.json nor the rows
    (the format of the runs made before them, which resume); other values are, and a resume
    with another value is refused."""
    out = tmp_path / "old"
    run(out, restarts=1, chasers=("naive",), runners=("naive",))
    cfg = json.loads((out / "config.json").read_text())
    assert not {"model_view_range", "model_fov"} & (set(cfg) | set(rows(out)[0]))
    run(out, restarts=2, chasers=("naive",), runners=("naive",))
    assert len(rows(out)) == 2
    with pytest.raises(RunConfigError, match=r"model_view_range: 0.4 -> 1.0"):
        run(out, restarts=2, chasers=("naive",), runners=("naive",), model_view_range=1.0)


def test_scored_rollouts_play_the_pairings_whose_runner_left_its_plan(tmp_path: Path) -> None:
    """A smarter runner that leaves its plan (stopped at a corner) re-plans from what it saw of
    the chaser, which stood still in its rollout: the scored shortcut then plays the pairings
    whose detection it cannot vouch for (none before the re-plan), and every row equals the
    played pairing of the two rollouts.  Seed 1 was found by search to hold such a runner path
    (path 3 re-plans at step 10) and a pairing where scoring alone would be wrong."""
    from planners.experiments.tournament import (
        _base_opts,
        _chaser_opts,
        _episode_list,
        _runner_opts,
        direct_unit,
        runner_replan_step,
    )
    from pursuit_env import load_city
    from pursuit_env.evaluation import Trajectory, first_detection

    cfg = TournamentConfig(
        out=tmp_path / "s",
        protocol="paper",
        chasers=("smart",),
        runners=("smarter",),
        restarts=2,
        runner_path_seeds=4,
        T=15,
        planner=PlannerOptions(K=4, L=2, runner_candidates=8),
        seed=1,
    )
    run_tournament(cfg)
    roll = cfg.out / "rollouts"
    replan = {j: runner_replan_step(roll / f"runner-smarter-path{j:04d}.npz") for j in range(4)}
    assert [j for j, t in replan.items() if t is not None] == [3]
    got = {(r["restart"], r["runner_path"], r["gaze"]): r for r in rows(cfg.out)}
    (c,), (r,) = cfg.agents()
    base = _base_opts(cfg)
    chaser = {i: np.load(roll / f"chaser-smart-restart{i:04d}.npz") for i in range(2)}
    scoring_alone_wrong = 0
    for restart, path, opts, c_seed, r_seed in _episode_list(cfg):
        for gaze in cfg.gaze:
            row = got[(restart, path, gaze)]
            assert row["mode"] == ("played-pairing" if path == 3 else "scored-rollouts")
            if path != 3:
                continue
            rule = "oracle" if gaze == "oracle" else "action"
            ek = {"city": cfg.city, "max_cycles": cfg.T, "fov_deg": cfg.fov, "chaser_gaze": rule}
            played = direct_unit(
                c.spec, r.spec, (c_seed, r_seed), opts,
                _chaser_opts(cfg, base, c), _runner_opts(cfg, base, r), ek,
            )  # fmt: skip
            assert row["detection_step"] == played["detection_step"]
            z = chaser[restart]
            runner_path = np.load(roll / "runner-smarter-path0003.npz")["positions"]
            alone = first_detection(
                load_city(cfg.city), Trajectory(z["positions"], z["gazes"]), runner_path,
                cfg.fov, float("inf"), rule,
            )  # fmt: skip
            scoring_alone_wrong += alone != played["detection_step"]
    assert scoring_alone_wrong >= 1
