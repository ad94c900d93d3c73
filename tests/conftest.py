"""Shared fixtures: tiny hand-made cities whose geometry can be checked by hand."""

from __future__ import annotations

import pytest
from shapely.geometry import Polygon

from pursuit_env import City

SQUARE = Polygon([(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)])  # the central building
SMALL = Polygon([(0.1, 0.7), (0.2, 0.7), (0.2, 0.8), (0.1, 0.8)])  # a second, small one
TINY_LANDMARKS = {"W": (0.1, 0.5), "E": (0.9, 0.5), "S": (0.5, 0.1), "N": (0.5, 0.9)}


@pytest.fixture(scope="session")
def square_city() -> City:
    """The unit square with one building [0.4, 0.6]^2 and four landmarks around it."""
    return City(name="square", buildings=(SQUARE,), landmarks=dict(TINY_LANDMARKS))


@pytest.fixture(scope="session")
def two_city() -> City:
    """Like ``square_city`` plus a small building [0.1, 0.2] x [0.7, 0.8]."""
    return City(name="two", buildings=(SQUARE, SMALL), landmarks=dict(TINY_LANDMARKS))


class FakeWindow:
    """Stands in for render.HumanWindow where there is no display: records the frames."""

    frames: list = []

    def __init__(self, *args, **kwargs) -> None:
        pass

    def show(self, frame) -> None:
        FakeWindow.frames.append(frame)

    def close(self) -> None:
        pass


@pytest.fixture
def fake_display(monkeypatch):
    """Make render_mode="human" work headless; yields the list of frames it 'showed'."""
    from pursuit_env import render

    monkeypatch.setattr(render, "require_display", lambda: None)
    monkeypatch.setattr(render, "HumanWindow", FakeWindow)
    FakeWindow.frames = []
    yield FakeWindow.frames


def _register_planner_opponents() -> None:
    """The planner opponents come from the entry point ``pursuit_env.opponents`` of the
    installed project; a checkout run through PYTHONPATH against an install made before the
    entry point existed lacks it, so register them by hand then (tests/test_opponents.py checks
    the entry point itself where the metadata has it)."""
    import importlib.metadata

    from pursuit_env import opponents

    names = {ep.name for ep in importlib.metadata.entry_points(group=opponents.ENTRY_POINT_GROUP)}
    if "planners" not in names:
        from planners.opponents import register

        register(opponents.REGISTRY)


_register_planner_opponents()


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"


def run_script(name: str, *args: str, timeout: float = 600, cwd: str | None = None):
    """Run ``scripts/<name>`` as a subprocess of this interpreter, importing this checkout
    (PYTHONPATH = the repository root); returns the ``CompletedProcess`` (text output)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, str(SCRIPTS / name), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
    )
