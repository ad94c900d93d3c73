"""Project-wide rules checked on the source: scripts and tests import the installed package,
never a path hack; every script ends in the shared one-line error handler."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.py"))


def test_no_sys_path_hacks_anywhere():
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for folder in ("scripts", "tests", "planners", "pursuit_env")
        for p in sorted((ROOT / folder).rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if re.search(r"sys\.path\.(insert|append)", line) and p.name != "test_layout.py"
    ]
    assert hits == []


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_script_reports_errors_in_one_line(script: Path):
    src = script.read_text()
    assert "run_cli(main)" in src and "add_debug_flag(" in src
