"""Plain helpers the tests import (``from helpers import ...``; pytest puts ``tests/`` on
``sys.path``, as this folder has no ``__init__.py``): the tiny hand-made cities' geometry, a
stand-in window for human rendering, the repository's paths and a script runner.  Fixtures
stay in ``conftest.py``, which pytest loads itself and no test imports."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from shapely.geometry import Polygon, box

__all__ = [
    "ROOT",
    "SCRIPTS",
    "SQUARE",
    "SMALL",
    "TINY_LANDMARKS",
    "FakeWindow",
    "digests_per_thread_count",
    "big_city",
    "city_named",
    "far_city",
    "holed_city",
    "run_script",
]

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"

SQUARE = Polygon([(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)])  # the central building
SMALL = Polygon([(0.1, 0.7), (0.2, 0.7), (0.2, 0.8), (0.1, 0.8)])  # a second, small one
TINY_LANDMARKS = {"W": (0.1, 0.5), "E": (0.9, 0.5), "S": (0.5, 0.1), "N": (0.5, 0.9)}


def holed_city():
    """A hand-made city with a courtyard: a square ring [0.2, 0.8]^2 around the hole
    [0.4, 0.6]^2, and a thin slab [0.05, 0.1] x [0.05, 0.9]."""
    from pursuit_env.city import City

    ring = Polygon(
        [(0.2, 0.2), (0.8, 0.2), (0.8, 0.8), (0.2, 0.8)],
        holes=[[(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)]],
    )
    return City(
        name="holed",
        buildings=(ring, box(0.05, 0.05, 0.1, 0.9)),
        landmarks={"A": (0.15, 0.1), "B": (0.9, 0.9), "C": (0.5, 0.5)},
    )


def far_city():
    """Bremen moved to x, y ~ 1000 and stretched 3 x 2: for margins that must be relative."""
    import shapely

    from pursuit_env.city import City, load_city

    town = load_city("bremen")

    def move(p):
        return shapely.affinity.affine_transform(p, [3.0, 0.0, 0.0, 2.0, 1000.0, 1000.0])

    return City(
        name="far",
        buildings=tuple(move(p) for p in town.buildings),
        landmarks={k: (1000.0 + 3.0 * x, 1000.0 + 2.0 * y) for k, (x, y) in town.landmarks.items()},
        bounds=(1000.0, 1000.0, 1003.0, 1002.0),
    )


def big_city():
    """Bremen scaled by 1e4 about its centre, which becomes the origin: long edges beside
    small coordinates, for tolerances that grow with the lengths."""
    import shapely

    from pursuit_env.city import City, load_city

    town = load_city("bremen")

    def scale(p):
        return shapely.affinity.affine_transform(p, [1e4, 0.0, 0.0, 1e4, -5e3, -5e3])

    return City(
        name="big",
        buildings=tuple(scale(p) for p in town.buildings),
        landmarks={k: (1e4 * x - 5e3, 1e4 * y - 5e3) for k, (x, y) in town.landmarks.items()},
        bounds=(-5e3, -5e3, 5e3, 5e3),
    )


def city_named(name: str, two_city):
    """``"bremen"``, ``"holed"`` (:func:`holed_city`), ``"far"`` (:func:`far_city`), ``"big"``
    (:func:`big_city`) or ``"two"`` (the ``two_city`` fixture, passed in)."""
    from pursuit_env.city import load_city

    make = {
        "bremen": lambda: load_city("bremen"),
        "holed": holed_city,
        "far": far_city,
        "big": big_city,
    }
    return two_city if name == "two" else make[name]()


class FakeWindow:
    """Stands in for render.HumanWindow where there is no display: records the frames."""

    frames: list = []

    def __init__(self, *args, **kwargs) -> None:
        pass

    def show(self, frame) -> None:
        FakeWindow.frames.append(frame)

    def close(self) -> None:
        pass


def run_script(name: str, *args: str, timeout: float = 600, cwd: str | None = None):
    """Run ``scripts/<name>`` as a subprocess of this interpreter, importing this checkout
    (PYTHONPATH = the repository root); returns the ``CompletedProcess`` (text output)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, str(SCRIPTS / name), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
    )


def digests_per_thread_count(child: str, threads: int = 4) -> list[str]:
    """Run ``child`` (Python source printing one ``<threads> <digest>`` line per numba thread
    count from 1 to ``NUMBA_NUM_THREADS``) in a fresh interpreter with ``NUMBA_NUM_THREADS =
    threads`` (a pool's size is fixed at import); returns the digests, checking that every
    count from 1 to ``threads`` printed one."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-c", child], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines()]
    assert [r[0] for r in rows] == [str(t) for t in range(1, threads + 1)]
    return [r[1] for r in rows]
