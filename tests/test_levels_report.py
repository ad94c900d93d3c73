"""The levels experiment's report (planners.experiments.levels, scripts/levels_report.py):
matrix, neighbour McNemar tests and the claims' verdicts on hand-made paired rows."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from planners.experiments.levels import (
    claims,
    levels_matrix,
    matrix_markdown,
    neighbour_tests,
    plot_matrix,
    plot_rate_vs_cost,
    read_rows,
    strength_per_cost,
)
from planners.experiments.stats import wilson_interval

ROOT = Path(__file__).resolve().parents[1]


def rows_of(outcomes: dict[tuple[str, str], list[bool]], gaze: str = "belief") -> list[dict]:
    return [
        {"chaser": c, "runner": r, "restart": i, "gaze": gaze, "detected": d}
        for (c, r), ds in outcomes.items()
        for i, d in enumerate(ds)
    ]


CHASERS, RUNNERS = ("naive", "smart", "smartest"), ("naive", "smarter")


def test_matrix_counts_rates_and_wilson_intervals() -> None:
    rows = rows_of({("smart", "naive"): [True] * 7 + [False] * 3, ("naive", "naive"): [False] * 4})
    rows += rows_of({("smart", "naive"): [True] * 99}, gaze="oracle")  # another rule: ignored
    m = levels_matrix(rows, CHASERS, RUNNERS)
    assert set(m) == {("smart", "naive"), ("naive", "naive")}
    cell = m[("smart", "naive")]
    assert (cell["detected"], cell["n"], cell["rate"]) == (7, 10, 0.7)
    assert cell["wilson"] == wilson_interval(7, 10)
    assert m[("naive", "naive")]["rate"] == 0.0


def test_neighbour_tests_pair_consecutive_levels_on_common_restarts() -> None:
    rows = rows_of(
        {
            ("naive", "naive"): [False] * 10,
            ("smart", "naive"): [True] * 10,
            ("smartest", "naive"): [True] * 8,  # restarts 0..7 only
            ("smart", "smarter"): [True] * 10,
        }
    )
    m = levels_matrix(rows, CHASERS, RUNNERS)
    tests = {(t["a"], t["b"]): t for t in neighbour_tests(m, CHASERS, RUNNERS)}
    assert set(tests) == {
        (("naive", "naive"), ("smart", "naive")),
        (("smart", "naive"), ("smartest", "naive")),
        (("smart", "naive"), ("smart", "smarter")),
    }
    t = tests[(("naive", "naive"), ("smart", "naive"))]
    assert (t["pairs"], t["a_only"], t["b_only"]) == (10, 0, 10)
    assert t["p_value"] == pytest.approx(2 * 0.5**10)
    assert tests[(("smart", "naive"), ("smartest", "naive"))]["pairs"] == 8


@pytest.mark.parametrize(
    ("smart_vs_smarter", "verdict"),
    [([False] * 20, "holds"), ([True] * 20, "not resolved")],
)
def test_claim_i_verdicts(smart_vs_smarter: list[bool], verdict: str) -> None:
    rows = rows_of({("smart", "naive"): [True] * 20, ("smart", "smarter"): smart_vs_smarter})
    got = {c["claim"][:4]: c for c in claims(levels_matrix(rows, CHASERS, RUNNERS))}
    assert got["(i) "]["verdict"] == verdict
    assert got["(ii)"]["verdict"] == "not run"  # no smartest chaser rows


def test_claim_ii_opposite_and_claim_iii_for_deeper_levels() -> None:
    rows = rows_of(
        {
            ("smart", "smarter"): [True] * 20,
            ("smartest", "smarter"): [False] * 20,  # the smartest chaser does worse: opposite
            ("smartest", "naive"): [False] * 20,
            ("3", "naive"): [True] * 20,  # level 3 beats the smartest against the naive runner
            ("3", "smarter"): [False] * 20,
        }
    )
    cl = claims(levels_matrix(rows, (*CHASERS, "3"), RUNNERS))
    by = {c["claim"]: c["verdict"] for c in cl}
    assert (
        by["(ii) the smartest chaser detects the smarter runner more often than the smart one"]
        == "opposite"
    )
    assert (
        by["(iii) a level-3 chaser detects the naive runner more often than the smartest"]
        == "holds"
    )
    assert (
        by["(iii) a level-3 chaser detects the smarter runner more often than the smartest"]
        == "not resolved"
    )


def test_claim_iii_names_the_levels_not_their_tokens() -> None:
    """The level-2 runner and the level-3 chaser are named as the matrix names them (the
    runner's ``smartest``, the chaser's ``level-3``), never by the command-line tokens."""
    rows = rows_of(
        {
            ("smartest", "2"): [False] * 10,
            ("3", "2"): [True] * 10,
            ("3", "smarter"): [True] * 10,
        }
    )
    names = [c["claim"] for c in claims(levels_matrix(rows, ("smartest", "3"), ("smarter", "2")))]
    assert (
        "(iii) a level-3 chaser detects the smartest runner more often than the smartest" in names
    )
    assert (
        "(iii) a level-2 runner is detected by the level-3 chaser less often than the smarter"
        in names
    )
    assert not any(" 2 runner" in n or " 3 chaser" in n for n in names)


def test_markdown_plot_and_script_end_to_end(tmp_path: Path) -> None:
    rows = rows_of(
        {
            (c, r): [i % (k + 2) == 0 for i in range(12)]
            for k, c in enumerate(CHASERS)
            for r in RUNNERS
        }
    )
    log = tmp_path / "episodes.jsonl"
    log.write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"torn": ', encoding="utf-8")
    assert read_rows(log) == rows  # the torn last line is skipped
    m = levels_matrix(rows, CHASERS, RUNNERS)
    md = matrix_markdown(m, CHASERS, RUNNERS)
    assert "| smartest |" in md and "(i) the smart chaser" in md
    png = plot_matrix(m, CHASERS, RUNNERS, tmp_path / "m.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "levels_report.py"), str(tmp_path)],
        env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "episodes.jsonl").write_text("", encoding="utf-8")
    bad = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "levels_report.py"), str(empty)],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2 and bad.stderr.strip().startswith("error: no episodes")
    out = json.loads((tmp_path / "matrix.json").read_text())
    assert len(out["cells"]) == 6 and (tmp_path / "matrix.png").exists()
    assert (tmp_path / "matrix.md").read_text(encoding="utf-8") == md
    assert "strength_per_cost" in out and (tmp_path / "rate_vs_cost.png").exists()
    assert (tmp_path / "cost.md").read_text(encoding="utf-8").startswith("| role | level |")


def test_strength_per_cost_rates_and_time_per_step_by_hand(tmp_path: Path) -> None:
    """Costs against the first listed opponent only; steps = detection_step or T."""

    def row(c: str, r: str, i: int, detected: bool, runtime: float, step: int | None) -> dict:
        return {"chaser": c, "runner": r, "restart": i, "gaze": "belief", "detected": detected,
                "detection_step": step, "T": 28, "runtime_s": runtime}  # fmt: skip

    rows = [
        row("smart", "naive", 0, True, 10.0, 10),  # 1.0 s per step
        row("smart", "naive", 1, False, 56.0, None),  # 2.0 s per step
        row("smart", "smarter", 0, False, 999.0, None),  # not timed: not the first runner
        row("naive", "naive", 0, False, 2.8, None),  # 0.1 s per step
        row("naive", "smarter", 0, False, 28.0, None),  # the smarter runner: 1.0 s per step
        row("naive", "smarter", 1, True, 0.0, 0),  # a step-0 detection counts one step
    ]
    got = {
        (e["role"], e["level"]): e
        for e in strength_per_cost(rows, ["naive", "smart"], ["naive", "smarter"])
    }
    smart = got[("chaser", "smart")]
    assert smart["rate"] == 1 / 3 and smart["n"] == 3 and smart["n_cost"] == 2
    assert smart["s_per_step"] == pytest.approx(1.5) and smart["s_per_episode"] == pytest.approx(
        33.0
    )
    assert got[("chaser", "naive")]["rate"] == 1 / 3
    smarter = got[("runner", "smarter")]
    assert smarter["rate"] == 1 - 1 / 3 and smarter["n_cost"] == 2
    assert smarter["s_per_step"] == pytest.approx(0.5)
    assert got[("runner", "naive")]["rate"] == 1 - 1 / 3
    assert got[("runner", "naive")]["s_per_step"] == pytest.approx(0.1)
    png = plot_rate_vs_cost(list(got.values()), tmp_path / "c.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_script_reads_several_folders_paired_and_refuses_conflicts(tmp_path: Path) -> None:
    """The core table and cells added later, in two folders, make one matrix; a cell that both
    hold with different outcomes is refused in one line."""
    core = rows_of({("smart", "naive"): [True] * 6, ("smart", "smarter"): [False] * 6})
    deep = rows_of({("3", "naive"): [True] * 6, ("smart", "naive"): [True] * 6})  # same cell twice
    a, b, into = tmp_path / "core", tmp_path / "deep", tmp_path / "matrix"
    for folder, rows in ((a, core), (b, deep)):
        folder.mkdir()
        (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    script = str(ROOT / "scripts" / "levels_report.py")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, script, str(a), str(b), "--chasers", "smart", "3", "--into", str(into)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    cells = {
        (c["chaser"], c["runner"]): c
        for c in json.loads((into / "matrix.json").read_text())["cells"]
    }
    assert cells[("3", "naive")]["n"] == 6 and cells[("smart", "naive")]["n"] == 6
    assert not (a / "matrix.json").exists()  # written --into, not into the inputs
    (b / "episodes.jsonl").write_text(
        "".join(json.dumps(r) + "\n" for r in rows_of({("smart", "naive"): [False] * 6}))
    )
    bad = subprocess.run([sys.executable, script, str(a), str(b)], env=env, capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.strip().startswith("error: ")
    assert "differs from an earlier folder" in bad.stderr


# -- the paper protocol: pairs by restart and runner path; per-path rates ----------------------
def paper_rows(cells: dict[tuple[str, str], list[list[bool]]], gaze: str = "oracle") -> list[dict]:
    """Rows of a paper-protocol tournament: ``cells[(chaser, runner)][path][restart]``."""
    return [
        {
            "chaser": c,
            "runner": r,
            "scenario": f"{c} chaser vs {r} runner",
            "restart": i,
            "runner_path": j,
            "gaze": gaze,
            "detected": d,
        }  # fmt: skip
        for (c, r), by_path in cells.items()
        for j, ds in enumerate(by_path)
        for i, d in enumerate(ds)
    ]


def test_paper_protocol_pairs_by_restart_and_path() -> None:
    """Two paths x three restarts: six pairings per cell, not three (restarts repeat across
    paths), and the McNemar test counts the discordant pairings of both paths."""
    rows = paper_rows(
        {
            ("smart", "smarter"): [[True, True, False], [False, False, False]],
            ("smartest", "smarter"): [[True, True, True], [True, True, False]],
        }
    )
    m = levels_matrix(rows, ("smart", "smartest"), ("smarter",), gaze="oracle")
    assert m[("smart", "smarter")]["n"] == 6 and m[("smartest", "smarter")]["detected"] == 5
    (test,) = neighbour_tests(m, ("smart", "smartest"), ("smarter",))
    assert (test["pairs"], test["a_only"], test["b_only"]) == (6, 0, 3)
    from planners.experiments.levels import CROSSED_CAVEAT, matrix_markdown

    chasers, runners = ("smart", "smartest"), ("smarter",)
    assert CROSSED_CAVEAT in matrix_markdown(m, chasers, runners, crossed=True)
    assert CROSSED_CAVEAT not in matrix_markdown(m, chasers, runners)


def test_per_path_table_pools_paths_and_keeps_each_path_s_rate(tmp_path: Path) -> None:
    from planners.experiments.per_path import per_path_markdown, per_path_table, plot_per_path

    rows = paper_rows({("smart", "naive"): [[True] * 4, [True, False, False, False], [False] * 4]})
    (e,) = per_path_table(rows)
    assert (e["detected"], e["n"], e["rate"]) == (5, 12, 5 / 12)
    assert e["wilson"] == list(wilson_interval(5, 12))
    assert [p["rate"] for p in e["paths"]] == [1.0, 0.25, 0.0]
    assert (e["path_rate_min"], e["path_rate_median"], e["path_rate_max"]) == (0.0, 0.25, 1.0)
    assert "| smart chaser vs naive runner | oracle | 49/50 = 0.98 | 5/12 = 0.42 |" in (
        per_path_markdown([e])
    )
    assert plot_per_path([e], tmp_path / "p.png").stat().st_size > 0
    assert "crossed" not in e and "two-way" not in per_path_markdown([e])
    # with the bootstrap: the three paths' rates (1, 1/4, 0) are so far apart that a
    # replicate's rate, over its draw of paths and restarts, spreads over most of [0, 1]
    import numpy as np

    (b,) = per_path_table(rows, 2000, np.random.default_rng(0))
    lo, hi = b["crossed"]
    assert 0.0 <= lo < 5 / 12 < hi <= 1.0 and hi - lo > 0.5  # far wider than Wilson's
    assert "two-way bootstrap" in per_path_markdown([b])
    with pytest.raises(ValueError, match="runner_path"):
        per_path_table(rows_of({("smart", "naive"): [True]}))


def test_per_path_report_script(tmp_path: Path) -> None:
    folder = tmp_path / "t"
    folder.mkdir()
    rows = paper_rows({("smart", "naive"): [[True, False], [False, False]]})
    (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "per_path_report.py"), str(folder)],
        capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert {"per_path.md", "per_path.json", "per_path.png"} <= {p.name for p in folder.iterdir()}
    report = json.loads((folder / "per_path.json").read_text())
    assert report["table"][0]["n"] == 4 and report["crossed"] == []  # one scenario: no pair
    empty = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "per_path_report.py"), str(tmp_path)],
        capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300,
    )  # fmt: skip
    assert empty.returncode == 2 and empty.stderr.startswith("error: no episodes.jsonl")


def test_crossed_bootstrap_difference_by_hand_and_bad_input() -> None:
    import numpy as np

    from planners.experiments.stats import crossed_bootstrap_difference

    rng = np.random.default_rng(0)
    res = crossed_bootstrap_difference(np.zeros((3, 4)), np.ones((3, 4)), 200, rng)
    assert res["difference"] == 1.0 and res["interval"] == [1.0, 1.0]  # every replicate: 1
    # b - a differs by row only: rows (+1, 0): a replicate's difference is the share of its
    # row draws that hit row 0, k / 2 with k ~ Bin(2, 1/2), so the interval is [0, 1]
    a = np.zeros((2, 5))
    b = np.array([[1.0] * 5, [0.0] * 5])
    res = crossed_bootstrap_difference(a, b, 2000, np.random.default_rng(1))
    assert res["difference"] == 0.5 and res["interval"] == [0.0, 1.0]
    same = [crossed_bootstrap_difference(a, b, 50, np.random.default_rng(7)) for _ in range(2)]
    assert same[0] == same[1]  # one seed, one answer
    with pytest.raises(ValueError, match="2-D"):
        crossed_bootstrap_difference(np.zeros(3), np.zeros(3), 10, rng)
    with pytest.raises(ValueError, match="n_boot"):
        crossed_bootstrap_difference(a, b, 0, rng)


def test_crossed_bootstrap_covers_a_null_difference_where_cells_share_their_draws() -> None:
    """Seeded: 200 grids of 20 restarts x 20 paths whose outcomes share a strong restart effect
    and path effect (as the paper protocol's do), two scenarios of the same law.  The two-way
    interval must cover the true difference 0 in at least 95% - 3 sd = 0.904 of them (sd of a
    binomial share over 200: 0.0154); an interval that took the 400 cells for independent
    pairs (Bonett-Price over the cells) covers it far less often here, which is why the
    crossed one exists."""
    import numpy as np

    from planners.experiments.stats import crossed_bootstrap_difference, paired_difference_interval

    rng = np.random.default_rng(2026)
    n_sim, n = 200, 20
    covered = naive_covered = 0
    for _ in range(n_sim):
        grids = []
        for _scenario in range(2):
            u = rng.normal(0.0, 1.5, size=(n, 1))  # restart effect
            v = rng.normal(0.0, 1.5, size=(1, n))  # path effect
            grids.append(rng.random((n, n)) < 1.0 / (1.0 + np.exp(-(u + v))))
        a, b = grids
        lo, hi = crossed_bootstrap_difference(a, b, 400, rng)["interval"]
        covered += lo <= 0.0 <= hi
        nlo, nhi = paired_difference_interval(int((a & ~b).sum()), int((b & ~a).sum()), n * n)
        naive_covered += nlo <= 0.0 <= nhi
    assert covered / n_sim >= 0.904, covered
    assert naive_covered < covered, (naive_covered, covered)


def test_crossed_comparisons_verdicts_and_the_report_table(tmp_path: Path) -> None:
    import numpy as np

    from planners.experiments.per_path import crossed_comparisons, crossed_markdown

    # smart detects the naive runner always and the smarter one never, on 3 paths x 4 restarts:
    # claim (i) holds with every replicate at -1
    rows = paper_rows(
        {
            ("smart", "naive"): [[True] * 4] * 3,
            ("smart", "smarter"): [[False] * 4] * 3,
            ("smartest", "smarter"): [[False] * 4] * 3,
        }
    )
    out = crossed_comparisons(rows, 100, np.random.default_rng(0))
    by_claim = {c["claim"][:4]: c for c in out if c["claim"]}
    assert by_claim["(i) "]["verdict"] == "holds"
    assert by_claim["(i) "]["difference"] == -1.0 and by_claim["(i) "]["interval"] == [-1.0, -1.0]
    assert (by_claim["(i) "]["restarts"], by_claim["(i) "]["paths"]) == (4, 3)
    assert by_claim["(ii)"]["verdict"] == "not shown"  # equal grids: an interval of [0, 0]
    assert len(out) == 2  # the smartest chaser vs the naive runner has no rows
    md = crossed_markdown(out)
    assert "4 x 3" in md and "**holds**" in md and "**not shown**" in md
    with pytest.raises(ValueError, match="runner_path"):
        crossed_comparisons(rows_of({("smart", "naive"): [True]}), 10, np.random.default_rng(0))


# -- the ablation table ---------------------------------------------------------------------
def test_paired_difference_interval_hand_computed() -> None:
    from planners.experiments.stats import paired_difference_interval

    # a_only 2, b_only 6 of 20: p12 = 3/22, p21 = 7/22, d = 4/22,
    # se = sqrt((10/22 - (4/22)^2) / 22) = 0.138415
    lo, hi = paired_difference_interval(2, 6, 20)
    assert lo == pytest.approx(4 / 22 - 1.959964 * 0.138415, abs=1e-5)
    assert hi == pytest.approx(4 / 22 + 1.959964 * 0.138415, abs=1e-5)
    assert paired_difference_interval(0, 0, 0) == (-1.0, 1.0)
    assert paired_difference_interval(0, 50, 50)[1] == 1.0  # clipped


def test_ablation_table_reads_each_arm_s_claims_on_the_same_restarts(tmp_path: Path) -> None:
    from planners.experiments.ablation import ablation_markdown, ablation_table

    base = {
        ("smart", "naive"): [True] * 8 + [False] * 2 + [True] * 5,
        ("smart", "smarter"): [True] * 2 + [False] * 8 + [False] * 5,
        ("smartest", "smarter"): [True] * 9 + [False] * 1 + [True] * 5,
    }
    table = ablation_table([("default", rows_of(base), "belief")], restarts=10)
    ((e,),) = [table]
    one, two = e["claims"]
    assert e["pairs"] == 10  # restarts 10..14 left out
    assert (one["a_rate"], one["b_rate"], one["verdict"]) == (0.8, 0.2, "holds")
    assert (two["a_rate"], two["b_rate"], two["verdict"]) == (0.2, 0.9, "holds")
    assert one["difference"] == pytest.approx(-0.6)
    lo, hi = two["difference_95"]
    assert lo < 0.7 < hi
    assert "| default | 10 | 0.80 → 0.20 | -0.60 [" in ablation_markdown(table)
    folder = tmp_path / "arm"
    folder.mkdir()
    (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows_of(base)))
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "ablation_report.py"), "--out", str(tmp_path),
         "--arm", "default", str(folder), "belief", "--restarts", "10"],
        capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "ablation.json").read_text())["arms"][0]["pairs"] == 10
