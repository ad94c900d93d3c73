"""The mutation harness itself (fast; the mutation run is ``scripts/mutation_score.py``): every
named mutant still applies to the current sources, and a mutation is applied and undone in a
throwaway copy, byte for byte, without touching the checkout."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import ROOT, run_script
from mutation import harness, mutants


def test_every_mutant_applies_exactly_once_to_the_current_sources() -> None:
    """A refactor that changes a mutated line makes its mutant stale: fix the mutant's text."""
    assert harness.check_mutants(ROOT, mutants.MUTANTS) == []
    names = [m.name for m in mutants.MUTANTS]
    assert len(names) == len(set(names))
    for module in {m.module for m in mutants.MUTANTS}:
        assert (ROOT / module).is_file()
    for group in {m.name.split("-")[0] for m in mutants.MUTANTS}:  # "core" spans three modules
        assert sum(m.name.startswith(f"{group}-") for m in mutants.MUTANTS) >= 8, group


def test_a_mutant_is_applied_and_restored_in_a_copy(tmp_path: Path) -> None:
    mutant = mutants.by_name(["core-detection-reward-signs"])[0]
    checkout = (ROOT / mutant.module).read_bytes()
    ws = harness.Workspace(ROOT, tmp_path)
    try:
        assert ws.root.is_relative_to(tmp_path)
        assert (ws.root / "pyproject.toml").is_file() and (
            ws.root / "tests" / "conftest.py"
        ).is_file()
        path = ws.root / mutant.module
        original, mtime = path.read_bytes(), path.stat().st_mtime_ns
        saved, saved_mtime = harness.apply_mutant(ws.root, mutant)
        assert (saved, saved_mtime) == (original, mtime)
        text = path.read_text(encoding="utf-8")
        assert mutant.new in text and text.count(mutant.old) == 0
        assert path.stat().st_mtime_ns != mtime  # numba's cache index sees the change
        harness.restore_file(path, saved, saved_mtime)
        assert path.read_bytes() == original and path.stat().st_mtime_ns == mtime
        assert (ROOT / mutant.module).read_bytes() == checkout  # the checkout is untouched
        # the copy's interpreter imports the packages from the copy, not the checkout
        where = ws.imported_from()
        assert all(Path(p).is_relative_to(ws.root) for p in where.values())
    finally:
        ws.cleanup()
    assert not ws.base.exists()


def test_a_mutant_must_occur_exactly_once(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text("x = 1\nx = 1\n")
    twice = harness.Mutant("twice", "m.py", "x = 1", "x = 2", "twice", ("tests/t.py",))
    with pytest.raises(ValueError, match="occurs 2 times"):
        harness.apply_mutant(tmp_path, twice)
    assert (tmp_path / "m.py").read_text() == "x = 1\nx = 1\n"
    problems = harness.check_mutants(tmp_path, [twice])
    assert any("occurs 2 times" in p for p in problems) and any(
        "no test file" in p for p in problems
    )


def test_outcomes_and_scores() -> None:
    assert [harness._status(c) for c in (0, 1, 2, 5, 4, None)] == [
        "survived", "killed", "killed", "error", "error", "timeout",
    ]  # fmt: skip

    def result(name: str, status: str, equivalent: str = "") -> harness.Result:
        return harness.Result(name, "a.py", "", status, 1.0, 0, [], [], equivalent)

    doc = harness.summarize(
        [
            result("k", "killed"),
            result("t", "timeout"),
            result("s", "survived"),
            result("e", "survived", "no observable change"),
            result("x", "error"),
        ]
    )
    m = doc["modules"]["a.py"]
    assert (m["total"], m["killed"], m["timeout"], m["survived"], m["error"]) == (5, 1, 1, 2, 1)
    assert m["score"] == 0.5 and m["score_non_equivalent"] == round(2 / 3, 4)
    assert doc["total"]["score"] == 0.5


def test_script_lists_the_mutants() -> None:
    res = run_script("mutation_score.py", "--list", timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{len(mutants.MUTANTS)} mutants" in res.stdout
    res = run_script("mutation_score.py", "--only", "no-such-mutant", "--list", timeout=120)
    assert res.returncode == 2 and "unknown mutants" in res.stderr.strip().splitlines()[-1]
