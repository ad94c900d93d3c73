"""The frames' legend (pursuit_env/render.py): it never covers a landmark, its letter, the goal
ring or the caption; it names the landmarks and the runner's heading tick; each swatch shows its
colour as the frame draws it; and it lists only what the frame draws."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import pytest
from shapely.geometry import Polygon

pytest.importorskip("PIL")

from pursuit_env import City, pursuit_v0, render  # noqa: E402
from pursuit_env.render import (  # noqa: E402
    BACKGROUND,
    Overlay,
    boxes_overlap,
    draw_frame,
    drawn_color,
    frame_layout,
)
from pursuit_env.state import WorldState  # noqa: E402


def _episode(size: int, seed: int, steps: int = 4) -> tuple[Any, list[np.ndarray], list[Any]]:
    """A smart chaser's real episode on Bremen with its overlays: frames and their layouts."""
    from planners import make_agent
    from planners.experiments.episodes import record_episode

    env = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=size, max_cycles=steps)
    chaser = make_agent("chaser", "smart", city=env.city, K=6, L=2, max_cycles=steps)
    runner = make_agent("runner", "naive", city=env.city, max_cycles=steps)
    layouts: list[Any] = []
    bare: list[np.ndarray] = []

    def on_frame(i: int) -> None:
        layouts.append(env.unwrapped.frame_layout())
        bare.append(render.draw_frame(**{**env.unwrapped._frame_args(), "legend": False}))

    _, rec = record_episode(env, chaser, runner, seed=seed, on_frame=on_frame)
    return rec, bare, layouts


_EPISODES: dict[int, Any] = {}


def _bremen(size: int) -> Any:
    """The seed-0 episode at ``size`` pixels (played once per module)."""
    if size not in _EPISODES:
        _EPISODES[size] = _episode(size, seed=0)
    return _EPISODES[size]


def _labels(layout: Any) -> list[str]:
    return [e.label for e in layout.legend_entries]


def _pixel_box(box: tuple[float, ...]) -> tuple[slice, slice]:
    x0, y0, x1, y1 = box
    return slice(int(np.floor(y0)), int(np.ceil(y1)) + 1), slice(
        int(np.floor(x0)), int(np.ceil(x1)) + 1
    )


@pytest.mark.parametrize("size", [512, 400])
def test_legend_never_covers_a_landmark_its_letter_the_goal_or_the_caption(size: int) -> None:
    rec, bare, layouts = _bremen(size)
    assert len(rec.frames) == len(layouts) >= 3
    for frame, plain, lay in zip(rec.frames, bare, layouts, strict=True):
        assert lay.legend is not None, "Bremen has room for the legend"
        keep = [*lay.landmarks.values(), *lay.landmark_labels.values(), lay.goal, lay.caption]
        for box in keep:
            assert not boxes_overlap(lay.legend, box), (lay.legend, box)
        # and in pixels: the legend changes nothing inside a landmark's or a letter's box
        changed = np.any(frame != plain, axis=2)
        x0, y0, x1, y1 = lay.legend
        assert changed.any()
        rows, cols = np.nonzero(changed)
        assert rows.min() >= y0 and rows.max() <= y1 and cols.min() >= x0 and cols.max() <= x1
        for box in [*lay.landmarks.values(), *lay.landmark_labels.values()]:
            assert not changed[_pixel_box(box)].any()


def test_legend_names_landmarks_and_the_runners_heading_tick() -> None:
    _, _, layouts = _bremen(512)
    for lay in layouts:
        kinds = {e.kind: e.label for e in lay.legend_entries}
        assert "landmark" in kinds["landmark"]
        assert "heading" in kinds["runner"] and "tick" in kinds["runner"]


def test_frame_zero_lists_only_what_it_draws() -> None:
    rec, bare, layouts = _bremen(512)
    cone = drawn_color(render.ISOVIST_COLOR, render.ISOVIST_ALPHA)
    first = _labels(layouts[0])
    # frame 0: each trail is one point (no line yet), no decision (no overlays), and this
    # episode's chaser starts facing a wall: its cone hides under its own marker
    assert first == [
        "chaser (tip: its gaze)",
        "runner (tick: its heading)",
        "runner's goal",
        "landmark (letter: its name)",
    ]
    assert np.all(bare[0] == cone, axis=2).sum() < 16
    later = _labels(layouts[1])
    for label in ("chaser's view cone", "chaser trail", "runner trail"):
        assert label in later
    assert np.all(bare[1] == cone, axis=2).sum() > 100
    assert len(later) > len(first) + 3  # the chaser's overlays once it has decided


def test_each_listed_overlay_is_drawn_and_unlabelled_or_empty_ones_are_not_listed(
    square_city: City,
) -> None:
    state = WorldState(
        positions=np.array([[0.1, 0.5], [0.9, 0.5]]),
        gaze=np.array([0.0, np.pi]),
        goal=np.array([0.9, 0.5]),
        goal_name="E",
        t=1,
        detected=False,
        at_goal=False,
    )
    ovs = {
        "a": Overlay(points=np.array([[0.2, 0.2]]), label="dots"),
        "b": Overlay(paths=(np.array([[0.2, 0.8], [0.3, 0.9]]),), label="paths"),
        "c": Overlay(points=np.array([[0.3, 0.3]])),  # no label
        "d": Overlay(points=np.zeros((0, 2)), label="nothing to draw"),
    }
    trails = (np.array([[0.1, 0.5]]), np.array([[0.8, 0.5], [0.9, 0.5]]))
    lay = frame_layout(square_city, state, trails=trails, overlays=ovs, size=300, legend=True)
    labels = _labels(lay)
    assert "dots" in labels and "paths" in labels and "nothing to draw" not in labels
    assert "chaser trail" not in labels and "runner trail" in labels  # one point: no line
    assert "chaser's view cone" in labels  # the chaser looks along the open corridor
    kinds = {e.label: e.kind for e in lay.legend_entries}
    assert kinds["dots"] == "dot" and kinds["paths"] == "line"
    # no state, no trails: only the landmarks are listed
    assert _labels(frame_layout(square_city, size=300, legend=True)) == [
        "landmark (letter: its name)"
    ]


def _empty_spot(plain: np.ndarray, tf: Any, city: City, r: int = 6) -> np.ndarray:
    """A map point whose pixel neighbourhood is bare background in ``plain``."""
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = city.bounds
    for _ in range(10_000):
        p = rng.uniform([x0, y0], [x1, y1])
        ((px, py),) = tf(p)
        i, j = int(round(py)), int(round(px))
        patch = plain[i - r : i + r + 1, j - r : j + r + 1]
        if patch.shape[:2] == (2 * r + 1, 2 * r + 1) and np.all(patch == BACKGROUND):
            return p
    raise AssertionError("no empty spot")


def _open_state(size: int) -> WorldState:
    """Bremen's seed-0 start with the chaser turned to where its cone is largest (only drawn)."""
    from pursuit_env.evaluation import episode_seeds
    from pursuit_env.geometry import isovist

    env = pursuit_v0.parallel_env(render_size=size)
    env.reset(seed=episode_seeds(0)[0])
    w = env.unwrapped.world
    best = max(
        np.linspace(-np.pi, np.pi, 24, endpoint=False),
        key=lambda g: isovist(env.city, w.positions[0], float(g), 45.0, np.inf).area,
    )
    return w._replace(gaze=np.array([best, w.gaze[1]]))


def test_swatches_show_the_colours_as_drawn() -> None:
    rec, _, layouts = _bremen(512)
    frame, lay = rec.frames[2], layouts[2]
    city = pursuit_v0.parallel_env().city
    tf = render._Transform(city.bounds, 512)
    # every swatch's centre pixel shows the entry's colour
    for e in lay.legend_entries:
        if e.kind in ("goal", "landmark"):  # a ring; a dot beside a letter: the centre is blank
            continue
        x0, y0, x1, y1 = e.swatch
        cx, cy = int((x0 + x1) / 2), int((y0 + y1) / 2)
        if e.kind == "runner":  # its heading tick starts at the centre: look just left of it
            cx -= 2
        assert tuple(frame[cy, cx]) == e.color, (e.label, tuple(frame[cy, cx]), e.color)
    by_label = {e.label: e for e in lay.legend_entries}
    # the belief dots: a dot on bare background is drawn in the dot swatch's colour
    belief = by_label["chaser's believed runner positions"]
    assert belief.kind == "dot" and belief.color == (218, 98, 215)
    plain = draw_frame(city, size=512, legend=False)
    p = _empty_spot(plain, tf, city)
    ov = Overlay(points=p[None], color=(200, 0, 200), label=belief.label)  # agents.py's colours
    dotted = draw_frame(city, size=512, overlays=[ov], legend=False)
    ((px, py),) = tf(p)
    assert tuple(dotted[int(round(py)), int(round(px))]) == belief.color
    # the cone: where it covers bare background it has the cone swatch's colour
    cone = by_label["chaser's view cone"]
    assert cone.color == (249, 229, 155)
    with_state = draw_frame(city, _open_state(512), size=512, legend=False)
    newly = np.any(with_state != plain, axis=2) & np.all(plain == BACKGROUND, axis=2)
    colours = Counter(map(tuple, with_state[newly]))
    assert colours.most_common(1)[0][0] == cone.color and colours[cone.color] > 100


def test_legend_moves_off_a_crowded_corner_and_is_left_out_where_nothing_is_free() -> None:
    building = Polygon([(0.47, 0.47), (0.53, 0.47), (0.53, 0.53), (0.47, 0.53)])
    corner = {f"T{i}": (0.7 + 0.03 * i, 0.95) for i in range(10)}  # the top right is taken
    city = City(name="corner", buildings=(building,), landmarks={**corner, "Z": (0.1, 0.1)})
    lay = frame_layout(city, size=400, legend=True)
    assert lay.legend is not None
    for box in [*lay.landmarks.values(), *lay.landmark_labels.values()]:
        assert not boxes_overlap(lay.legend, box)
    # a grid of landmarks everywhere: no free place, no legend (rather than one over letters)
    grid = {
        f"{chr(65 + i)}{j}": (0.05 + 0.1 * i, 0.05 + 0.1 * j) for i in range(10) for j in range(10)
    }
    crowded = City(name="crowded", buildings=(building,), landmarks=grid)
    lay = frame_layout(crowded, size=300, legend=True)
    assert lay.legend is None and lay.legend_entries == ()
    assert np.array_equal(
        draw_frame(crowded, size=300, legend=True), draw_frame(crowded, size=300, legend=False)
    )
