"""Smoke tests of the figure scripts at tiny budgets: budget sweep (Figs. 4-5, with resume),
heat maps (Fig. 2) and the episode animation (play.py)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
sys.path.insert(0, str(SCRIPTS))

import budget_sweep  # noqa: E402
import heatmaps  # noqa: E402
import play  # noqa: E402


def assert_png(path: Path) -> None:
    from PIL import Image

    assert path.exists(), path
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()


# -- --help ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("script", "options"),
    [
        ("budget_sweep.py", ["--budget", "--pairs", "--restarts", "--plot-only", "--backend"]),
        ("heatmaps.py", ["--start", "--goal", "--samples", "--panels", "--workers"]),
        ("play.py", ["--chaser", "--runner", "--gaze", "--gif", "--fps"]),
    ],
)
def test_help_explains_every_option(script: str, options: list[str]) -> None:
    res = subprocess.run(
        [sys.executable, str(SCRIPTS / script), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    for opt in [*options, "--seed", "--out" if script != "play.py" else "--city"]:
        assert opt in res.stdout


# -- pure pieces -------------------------------------------------------------------------------
def test_step_record_implements_both_log_z_formulas() -> None:
    """A real level-2 decision (K = 3, L = 2): log Z^C by the paper's sum over l and by the
    mean, read from the agent's typed record, agree with the formulas on its weights."""
    from planners import make_agent
    from pursuit_env import pursuit_v0

    alpha = 0.7
    env = pursuit_v0.parallel_env(max_cycles=4)
    obs, infos = env.reset(seed=0)
    agent = make_agent("chaser", 2, K=3, L=2, env=env, alpha=alpha, n_chunks=1)
    agent.reset(seed=0)
    agent.act(obs["chaser_0"], infos["chaser_0"])
    rec = budget_sweep.step_record(agent.decision)
    samples = agent.decision.step.proposed
    r_logw = samples.runners.log_weights
    joint = np.exp(r_logw + alpha * samples.visible_steps)  # w^C w^R per (k, l)
    assert rec["t"] == 0
    assert rec["log_zc_paper"] == pytest.approx(math.log(joint.sum() / 3))
    assert rec["log_zc"] == pytest.approx(math.log(joint.mean()))
    assert rec["log_zc_paper"] - rec["log_zc"] == pytest.approx(math.log(2))  # log L
    assert rec["log_zr"] == pytest.approx(math.log(np.exp(r_logw).mean()))
    w = joint.mean(axis=1)
    assert rec["chaser_ess"] == pytest.approx(w.sum() ** 2 / (w**2).sum() / 3)
    v = np.exp(r_logw).ravel()
    assert rec["runner_ess"] == pytest.approx(v.sum() ** 2 / (v**2).sum() / 6)
    np.testing.assert_allclose(rec["particle_log_weights"], np.log(w))


def test_density_counts_length_walked_not_time_standing() -> None:
    walk = np.array([[[0.1, 0.5], [0.3, 0.5], [0.5, 0.5], [0.5, 0.5], [0.5, 0.5]]])
    pts, w = heatmaps.path_points(walk, np.array([2.0]), spacing=0.01)
    assert w.sum() == pytest.approx(2.0 * 0.4)  # weight x length; standing still adds nothing
    assert pts[:, 0].min() > 0.1 and pts[:, 0].max() < 0.5
    d = heatmaps.density(walk, None, (0.0, 0.0, 1.0, 1.0), grid=20, smooth=0.0)
    assert d.sum() == pytest.approx(1.0)
    assert np.count_nonzero(d) == 8  # x cells 2..9 of row y = 0.5
    assert budget_sweep.default_pairs(2048) == [
        (2048, 1),
        (512, 4),
        (128, 16),
        (32, 64),
        (16, 128),
        (8, 256),
        (4, 512),
    ]


# -- the scripts end to end --------------------------------------------------------------------
def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]


def test_budget_sweep_resumes_without_recomputing(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    common = ["--pairs", "4x2", "2x4", "-T", "3", "--seed", "5", "--out", str(out)]
    assert budget_sweep.main([*common, "--restarts", "1"]) == 0  # "interrupted" after restart 0
    first = {f.name: f.stat().st_mtime_ns for f in (out / "units").glob("*.npz")}
    assert sorted(first) == ["2x4-r0.npz", "4x2-r0.npz"]

    assert budget_sweep.main([*common, "--restarts", "2"]) == 0  # resume: only restart 1 runs
    units = {f.name: f.stat().st_mtime_ns for f in (out / "units").glob("*.npz")}
    assert sorted(units) == ["2x4-r0.npz", "2x4-r1.npz", "4x2-r0.npz", "4x2-r1.npz"]
    assert all(units[n] == first[n] for n in first)  # finished units were not recomputed
    rows = _rows(out)
    assert sorted((r["K"], r["L"], r["restart"]) for r in rows) == [
        (2, 4, 0),
        (2, 4, 1),
        (4, 2, 0),
        (4, 2, 1),
    ]
    # paired design: a restart has the same chaser start and seed for every (K, L)
    by_restart = {}
    for r in rows:
        by_restart.setdefault(r["restart"], set()).add((r["chaser_start"], r["seed"]))
    assert all(len(v) == 1 for v in by_restart.values())

    # a unit lost in a crash is recomputed (identically: seeded), its row not duplicated
    lost = out / "units" / "2x4-r1.npz"
    before = budget_sweep.load_unit(lost)
    lost.unlink()
    # and a row lost between the file's rename and the append is restored from the file
    kept = [r for r in rows if (r["K"], r["L"], r["restart"]) != (4, 2, 1)]
    (out / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in kept))
    mtime_421 = (out / "units" / "4x2-r1.npz").stat().st_mtime_ns
    assert budget_sweep.main([*common, "--restarts", "2"]) == 0
    rows = _rows(out)
    assert len(rows) == 4 and len({(r["K"], r["L"], r["restart"]) for r in rows}) == 4
    assert (out / "units" / "4x2-r1.npz").stat().st_mtime_ns == mtime_421
    after = budget_sweep.load_unit(lost)
    for k in ("log_zc", "log_zr", "chaser_ess", "runner_log_weights", "positions"):
        np.testing.assert_array_equal(after[k], before[k])

    # the unit files hold what the figures need, with the documented shapes
    u = budget_sweep.load_unit(out / "units" / "2x4-r0.npz")
    assert u["particle_log_weights"].shape == (3, 2)
    assert u["runner_log_weights"].shape == (3, 2, 4)
    np.testing.assert_allclose(u["log_zc_paper"] - u["log_zc"], math.log(4))
    assert np.all((u["chaser_ess"] > 0) & (u["chaser_ess"] <= 1 + 1e-12))
    for f in ("fig4_logz_ess.png", "fig5_boxplots.png"):
        assert_png(out / f)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["pairs"]) == {"4x2", "2x4"}
    e = summary["pairs"]["4x2"]
    assert len(e["log_zc"]) == 3 and e["restarts"] == [0, 1]
    assert {"log_zc", "log_zr", "chaser_ess"} <= set(e["trends"])

    # a resumed run must not change what units compute; --plot-only re-plots
    with pytest.raises(SystemExit):
        budget_sweep.main([*common, "--restarts", "2", "--seed", "6"])
    (out / "fig4_logz_ess.png").unlink()
    assert budget_sweep.main(["--plot-only", "--box-of", "restarts", "--out", str(out)]) == 0
    assert_png(out / "fig4_logz_ess.png")


def test_heatmaps_writes_all_panels_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "hm"
    argv = ["-K", "4", "-L", "2", "-T", "6", "--t", "3", "--samples", "16", "--batches", "1"]
    argv += ["--grid", "40", "--out", str(out)]
    assert heatmaps.main(argv) == 0
    assert_png(out / "fig2_heatmaps.png")
    for p, name in heatmaps.PANELS.items():
        assert_png(out / f"fig2{p}_{name}.png")
    with np.load(out / "panels" / "e.npz") as z:
        assert z["paths"].shape == (2, 7, 2)  # the drawn particle's L runner paths, T + 1 points
        assert z["density"].shape == (40, 40)
        assert z["density"].sum() == pytest.approx(1.0)
    mtimes = {f.name: f.stat().st_mtime_ns for f in (out / "panels").glob("*.npz")}
    assert heatmaps.main(argv) == 0  # resume: every panel re-used
    assert mtimes == {f.name: f.stat().st_mtime_ns for f in (out / "panels").glob("*.npz")}


def test_play_writes_gif_and_json_summary(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from PIL import Image

    gif = tmp_path / "demo.gif"
    argv = ["--chaser", "smart", "--runner", "naive", "-K", "4", "-L", "2", "-T", "4"]
    assert play.main([*argv, "--seed", "1", "--gif", str(gif), "--size", "160"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["chaser"] == "smart" and summary["runner"] == "naive"
    assert 1 <= summary["steps"] <= 4
    assert summary["detected"] == (summary["detection_step"] is not None)
    with Image.open(gif) as im:
        assert im.format == "GIF"
        assert im.n_frames >= summary["steps"] + 1
    assert summary["frames"] == summary["steps"] + 1


def test_play_levels_by_int_and_oracle_gaze(capsys: pytest.CaptureFixture) -> None:
    argv = ["--chaser", "2", "--runner", "smarter", "-K", "2", "-L", "2", "-T", "3"]
    argv += ["--runner-candidates", "4", "--gaze", "oracle", "--chaser-start", "I"]
    argv += ["--runner-start", "E", "--runner-goal", "I", "--known-runner-start"]
    assert play.main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["chaser"] == "smartest" and summary["runner"] == "smarter"
    assert (summary["chaser_start"], summary["runner_start"], summary["runner_goal"]) == (
        "I",
        "E",
        "I",
    )
    assert summary["gif"] is None
