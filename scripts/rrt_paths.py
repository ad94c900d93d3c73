#!/usr/bin/env python
"""Fig. 1b of the paper: N sampled RRT paths between two landmarks, drawn over the map.

Each path is one sample of :class:`planners.rrt.PathSampler` (RRT, exact motion checks,
shortcutting, smoothing, constant-speed walk), drawn as a thin line with a dot per time step.
Usage::

    python scripts/rrt_paths.py --start A --goal I -n 100 --seed 0 --out results/rrt_paths.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planners.rrt import PathSampler, RRTConfig  # noqa: E402
from pursuit_env.city import City, load_city  # noqa: E402


def draw_paths(
    city: City, paths: list[np.ndarray], title: str, out: Path, dots: bool = True
) -> None:
    """Buildings in grey, landmarks labelled, paths as translucent lines; writes a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    for poly in city.buildings:
        x, y = poly.exterior.xy
        ax.fill(x, y, color="0.55", lw=0)
        for ring in poly.interiors:
            hx, hy = ring.xy
            ax.fill(hx, hy, color="white", lw=0)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, max(len(paths), 1)))
    for path, color in zip(paths, colors, strict=True):
        ax.plot(path[:, 0], path[:, 1], "-", color=color, lw=0.8, alpha=0.5)
        if dots:
            ax.plot(path[:, 0], path[:, 1], ".", color=color, ms=1.5, alpha=0.5)
    for name, (lx, ly) in city.landmarks.items():
        ax.plot(lx, ly, "o", color="crimson", ms=5)
        ax.annotate(name, (lx, ly), xytext=(4, 4), textcoords="offset points", fontsize=11)
    x0, y0, x1, y1 = city.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--start", default="A", help="start landmark (default A)")
    p.add_argument("--goal", default="I", help="goal landmark (default I)")
    p.add_argument("-n", "--n-paths", type=int, default=100, help="number of paths (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler (default 0)")
    p.add_argument("--speed", type=float, default=RRTConfig.speed, help="distance per step")
    p.add_argument("--no-dots", action="store_true", help="draw lines only, no per-step dots")
    p.add_argument(
        "--out", type=Path, default=Path("results/rrt_paths.png"), help="PNG file to write"
    )
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
    args = p.parse_args(argv)
    if args.n_paths < 1:
        p.error("--n-paths must be >= 1")
    city = load_city(args.city)
    for name in (args.start, args.goal):
        if name not in city.landmarks:
            p.error(f"unknown landmark {name!r}; known: {', '.join(city.landmark_names)}")
    sampler = PathSampler(city, RRTConfig(speed=args.speed), args.rrt_backend)
    rng = np.random.default_rng(args.seed)
    paths = sampler.sample_many(args.start, [args.goal] * args.n_paths, None, rng)
    steps = [len(path) - 1 for path in paths]
    title = (
        f"{args.n_paths} RRT paths {args.start} → {args.goal} ({city.name}); "
        f"steps {min(steps)}–{max(steps)}"
    )
    draw_paths(city, paths, title, args.out, dots=not args.no_dots)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
