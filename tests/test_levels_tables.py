"""Small versions of every table of the levels experiment (slow tests; CI never runs the
experiment): each tournament command that ``results/README.md`` documents, at a tiny budget,
then the reports that read its folders."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest
from helpers import run_script

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow

# the budget flags of the documented commands, and their tiny values here
TINY = {"--restarts": "2", "-K": "3", "-L": "2", "--runner-path-seeds": "2"}


def documented(script: str) -> list[list[str]]:
    """The arguments of every ``python scripts/<script>`` command of the levels experiment's
    section of results/README.md (after the script's name)."""
    text = (ROOT / "results" / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## The levels experiment") : text.index("## Detection rates")]
    out = []
    at = section.find(f"python scripts/{script}")
    while at >= 0:
        command = section[at:].replace("\\\n", " ").split("\n", 1)[0]  # continuations joined
        out.append(shlex.split(command)[2:])
        at = section.find(f"python scripts/{script}", at + 1)
    return out


def documented_tournaments() -> list[list[str]]:
    return documented("tournament.py")


def tiny(argv: list[str], out: Path) -> list[str]:
    """``argv`` with its budget flags at :data:`TINY`, T = 4, ``--out`` in ``out`` and any
    learned agent ``ppo:results/NAME/model.zip`` read from ``out / NAME`` (where the tiny
    training of :func:`tiny_training` put it)."""
    args = [a.replace("ppo:results/", f"ppo:{out}/") for a in argv]
    for flag, value in TINY.items():
        if flag in args:
            args[args.index(flag) + 1] = value
    at = args.index("--out")
    args[at + 1] = str(out / Path(args[at + 1]).name)
    return [*args, "-T", "4"]


def tiny_training(argv: list[str], out: Path) -> list[str]:
    """A documented ``train_ppo.py`` command at a tiny budget, its ``--out`` in ``out``."""
    args = list(argv)
    args[args.index("--timesteps") + 1] = "64"
    at = args.index("--out")
    args[at + 1] = str(out / Path(args[at + 1]).name)
    budget = ["--n-envs", "1", "--vec", "dummy", "--n-steps", "32", "--batch-size", "32"]
    return [*args, *budget, "--eval-freq", "0", "--final-eval-episodes", "0", "-T", "4"]


def test_the_documented_commands_cover_every_table() -> None:
    outs = {a[a.index("--out") + 1] for a in documented_tournaments()}
    assert {
        "results/levels-core",
        "results/levels-deep-chasers",
        "results/levels-deep-runner",
        "results/levels-ppo-chaser",
        "results/levels-ppo-runner",
        "results/levels-paper-paths",
        "results/levels-ablation-gaze",
    } <= outs
    trained = {a[a.index("--out") + 1] for a in documented("train_ppo.py")}
    assert trained == {"results/ppo-levels-chaser", "results/ppo-levels-runner"}


def test_every_table_runs_small_and_its_reports_read_it(tmp_path: Path) -> None:
    for argv in documented("train_ppo.py"):  # table 3's learned agents, before its tournaments
        done = run_script("train_ppo.py", *tiny_training(argv, tmp_path), timeout=900)
        assert done.returncode == 0, (argv, done.stderr[-2000:])
    for argv in documented_tournaments():
        done = run_script("tournament.py", *tiny(argv, tmp_path), timeout=900)
        assert done.returncode == 0, (argv, done.stderr[-2000:])
    folders = {p.name: p for p in tmp_path.iterdir() if (p / "episodes.jsonl").exists()}
    core, chasers, runner = (
        folders["levels-core"], folders["levels-deep-chasers"], folders["levels-deep-runner"]
    )  # fmt: skip
    matrix = run_script(
        "levels_report.py", core, chasers, runner, "--chasers", "random", "naive", "smart",
        "smartest", "3", "--runners", "naive", "smarter", "2", "--into", tmp_path / "matrix",
    )  # fmt: skip
    assert matrix.returncode == 0, matrix.stderr
    cells = json.loads((tmp_path / "matrix" / "matrix.json").read_text())["cells"]
    assert len(cells) == 5 * 3
    paths = run_script("per_path_report.py", folders["levels-paper-paths"])
    assert paths.returncode == 0, paths.stderr
    ablation = run_script(
        "ablation_report.py", "--out", tmp_path / "ablation",
        "--arm", "default", core, "belief",
        "--arm", "gaze: mean", folders["levels-ablation-gaze"], "mean",
        "--arm", "gaze: oracle", folders["levels-ablation-gaze"], "oracle",
    )  # fmt: skip
    assert ablation.returncode == 0, ablation.stderr
    arms = json.loads((tmp_path / "ablation" / "ablation.json").read_text())["arms"]
    assert [a["pairs"] for a in arms] == [2, 2, 2]
