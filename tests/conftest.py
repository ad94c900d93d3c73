"""Shared fixtures: tiny hand-made cities whose geometry can be checked by hand (their
polygons and landmarks are in ``helpers.py``), a headless human display, and the planner
opponents' registration.  Tests import plain helpers from ``helpers.py``, never from here."""

from __future__ import annotations

import os

import pytest
from helpers import SMALL, SQUARE, TINY_LANDMARKS, FakeWindow

from pursuit_env import City

# No helper process beside the first plans (planners.precompile): no test depends on its timing,
# and the scripts the tests run inherit this (tests/test_precompile.py starts helpers itself).
os.environ.setdefault("PURSUIT_PRECOMPILE", "0")


@pytest.fixture(scope="session")
def square_city() -> City:
    """The unit square with one building [0.4, 0.6]^2 and four landmarks around it."""
    return City(name="square", buildings=(SQUARE,), landmarks=dict(TINY_LANDMARKS))


@pytest.fixture(scope="session")
def two_city() -> City:
    """Like ``square_city`` plus a small building [0.1, 0.2] x [0.7, 0.8]."""
    return City(name="two", buildings=(SQUARE, SMALL), landmarks=dict(TINY_LANDMARKS))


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
