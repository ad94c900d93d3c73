"""Rendering of the pursuit env with pillow: a pure :func:`draw_frame` and agent overlays.

:func:`draw_frame` draws a city, a :class:`~pursuit_env.state.WorldState` and any number of
:class:`Overlay` objects (imagined paths, particle positions) onto an ``H x W x 3`` ``uint8``
array; it needs no env.  :func:`frame_layout` says where it put the landmarks, their letters,
the caption and the legend (which never covers a landmark, a letter or the caption).  The
env's ``render()`` calls it with the episode's trails and the overlays set through
``env.unwrapped.set_overlay(key, overlay)``.

Pillow (and matplotlib for ``render_mode="human"``) are optional dependencies (the ``plot``
extra); they are imported only when something is drawn.

``render_mode="human"`` shows frames in a matplotlib window (:class:`HumanWindow`) where
:func:`require_display` passes.  Without a display (no ``DISPLAY``, a non-interactive
matplotlib backend, or no matplotlib) the env draws every frame off-screen into an
:class:`OffscreenWindow` instead, and :func:`check_human_display` says so once per process
with a :class:`HeadlessRenderWarning`; ``render()`` returns None either way.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pursuit_env.city import City
from pursuit_env.errors import PursuitEnvError
from pursuit_env.geometry import isovist
from pursuit_env.state import WorldState

__all__ = [
    "Overlay",
    "RenderError",
    "HeadlessRenderWarning",
    "draw_frame",
    "frame_layout",
    "FrameLayout",
    "LegendEntry",
    "drawn_color",
    "boxes_overlap",
    "require_display",
    "check_human_display",
    "HumanWindow",
    "OffscreenWindow",
]

BACKGROUND = (246, 244, 238)
BOUNDS_COLOR = (160, 160, 160)
BUILDING_COLOR = (92, 96, 104)
LANDMARK_COLOR = (40, 40, 40)
CHASER_COLOR = (30, 90, 220)
RUNNER_COLOR = (220, 40, 40)
ISOVIST_COLOR = (255, 200, 0)
ISOVIST_ALPHA = 0.35
_PAD = 0.03  # fraction of the map's extent drawn around the bounds


class RenderError(PursuitEnvError, RuntimeError):
    """Rendering is impossible here (no pillow; :func:`require_display`: no display)."""


class HeadlessRenderWarning(UserWarning):
    """``render_mode="human"`` found no display: frames are drawn off-screen, not shown.

    Issued once per process (by :func:`check_human_display`); silence it with
    ``warnings.simplefilter("ignore", HeadlessRenderWarning)``.
    """


def _as_xy(value: Any, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what} must be an array of shape (n, 2), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} contains NaN or inf")
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Overlay:
    """Something an agent wants drawn on top of the frame (its beliefs, its plans).

    Attributes
    ----------
    paths:
        Polylines, each an array ``(n, 2)`` of map coordinates (e.g. imagined trajectories).
    points:
        Points ``(m, 2)`` (e.g. particle positions), or None.
    color:
        RGB, each 0-255.
    label:
        Shown in the legend when non-empty (and the overlay has something to draw).
    alpha:
        Opacity in ``[0, 1]``; many translucent paths make a heat map.
    line_width, point_radius:
        In pixels.
    """

    paths: tuple[np.ndarray, ...] = ()
    points: np.ndarray | None = None
    color: tuple[int, int, int] = (200, 0, 200)
    label: str = ""
    alpha: float = 0.6
    line_width: int = 1
    point_radius: float = 2.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if isinstance(self.paths, np.ndarray) and self.paths.ndim == 2:
            raise TypeError("Overlay.paths must be a sequence of (n, 2) arrays; wrap one in (p,)")
        set_(
            self, "paths", tuple(_as_xy(p, f"Overlay.paths[{i}]") for i, p in enumerate(self.paths))
        )
        if self.points is not None:
            set_(self, "points", _as_xy(self.points, "Overlay.points"))
        color = tuple(int(c) for c in self.color)
        if len(color) != 3 or not all(0 <= c <= 255 for c in color):
            raise ValueError(f"Overlay.color must be three ints in 0..255, got {self.color!r}")
        set_(self, "color", color)
        if not (0.0 <= float(self.alpha) <= 1.0):
            raise ValueError(f"Overlay.alpha must be in [0, 1], got {self.alpha}")
        if int(self.line_width) < 1 or not float(self.point_radius) > 0:
            raise ValueError("Overlay.line_width must be >= 1 and point_radius > 0")


def _pil() -> Any:
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as exc:  # pragma: no cover - pillow is in the dev/plot extras
        raise RenderError(
            "rendering needs pillow: pip install pillow (or the package's 'plot' extra)"
        ) from exc
    return Image, ImageDraw, ImageFont


class _Transform:
    """Map coordinates (y up) to pixel coordinates (y down)."""

    def __init__(self, bounds: tuple[float, float, float, float], size: int) -> None:
        x0, y0, x1, y1 = bounds
        pad = _PAD * max(x1 - x0, y1 - y0)
        self.x0, self.y1 = x0 - pad, y1 + pad
        w, h = (x1 - x0) + 2 * pad, (y1 - y0) + 2 * pad
        self.scale = size / max(w, h)
        self.width = max(1, round(w * self.scale))
        self.height = max(1, round(h * self.scale))

    def __call__(self, xy: np.ndarray) -> list[tuple[float, float]]:
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        px = (p[:, 0] - self.x0) * self.scale
        py = (self.y1 - p[:, 1]) * self.scale
        return list(zip(px.tolist(), py.tolist(), strict=True))


def _polygon_parts(geom: Any) -> list[Any]:
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon" and not g.is_empty]


def _font(image_font: Any, size: int) -> Any:
    try:
        return image_font.load_default(size=size)
    except TypeError:  # pragma: no cover - pillow < 10.1
        return image_font.load_default()


Box = tuple[float, float, float, float]
"""A pixel rectangle ``(x0, y0, x1, y1)``: left, top, right, bottom (y grows downward)."""

_MIN_CONE_PIXELS = (
    16  # a cone with fewer visible pixels (hidden by walls, the marker) is not listed
)
_LEGEND_MARGIN = 2.0  # pixels kept clear between the legend and a landmark or the caption
_LEGEND_EDGE = 4  # pixels between the legend and the frame's edge
_TWO_COLUMN_PENALTY = 40.0  # pixels nearer a corner that a two-column legend must be to win


@dataclass(frozen=True)
class LegendEntry:
    """One row of the legend.

    Attributes
    ----------
    label:
        The text.
    kind:
        The swatch: ``"chaser"``, ``"runner"``, ``"cone"``, ``"goal"``, ``"landmark"``,
        ``"line"`` or ``"dot"``.
    color:
        The RGB the swatch shows: the colour as the frame draws it on the map's background
        (translucent overlays and the cone blended with their alpha), so the swatch and the
        thing it names look the same.
    swatch:
        The swatch's box in pixels (set once the legend is placed).
    """

    label: str
    kind: str
    color: tuple[int, int, int]
    swatch: Box = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FrameLayout:
    """Where :func:`draw_frame` put things in a frame (pixels, y down); see :func:`frame_layout`.

    Attributes
    ----------
    width, height:
        The frame's size.
    landmarks:
        ``{name: box}`` of each landmark's marker (its dot).
    landmark_labels:
        ``{name: box}`` of each landmark's letter.
    goal:
        The runner's goal ring's box, or None (no state drawn).
    caption:
        The caption's box (top left), or None.
    legend:
        The legend's box, or None (no legend: switched off, nothing to list, or no place
        in the frame that keeps clear of every landmark, letter, the goal ring and the
        caption).
    legend_entries:
        The legend's rows, top to bottom (column by column when it has two).
    """

    width: int
    height: int
    landmarks: dict[str, Box]
    landmark_labels: dict[str, Box]
    goal: Box | None
    caption: Box | None
    legend: Box | None
    legend_entries: tuple[LegendEntry, ...]


def boxes_overlap(a: Box, b: Box, margin: float = 0.0) -> bool:
    """Do the pixel boxes ``a`` and ``b`` (edges included) come closer than ``margin``?"""
    return (
        a[0] <= b[2] + margin
        and b[0] <= a[2] + margin
        and a[1] <= b[3] + margin
        and b[1] <= a[3] + margin
    )


def drawn_color(
    color: tuple[int, int, int], alpha: float, under: tuple[int, int, int] = BACKGROUND
) -> tuple[int, int, int]:
    """The RGB a frame shows where ``color`` is drawn with opacity ``alpha`` over ``under``
    (the same compositing, and so the same rounding, as the frame's translucent layers)."""
    Image, _, _ = _pil()
    base = Image.new("RGBA", (1, 1), (*under, 255))
    top = Image.new("RGBA", (1, 1), (*color, int(round(255 * alpha))))
    r, g, b, _ = Image.alpha_composite(base, top).getpixel((0, 0))
    return (int(r), int(g), int(b))


def draw_frame(
    city: City,
    state: WorldState | None = None,
    *,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
    trails: tuple[np.ndarray, np.ndarray] | None = None,
    overlays: Iterable[Overlay] | Mapping[str, Overlay] = (),
    size: int = 512,
    caption: str | None = None,
    legend: bool | None = None,
) -> np.ndarray:
    """Draw ``city`` (and, when given, ``state``) to an ``H x W x 3`` uint8 RGB array.

    Layers from bottom to top: bounds, the chaser's isovist (translucent yellow), buildings,
    landmarks with labels, the runner's goal (red ring), the trails ``(chaser (n, 2), runner
    (m, 2))``, both agents (chaser: blue triangle pointing along its gaze; runner: red disc with
    a tick along its heading), the overlays in order, a legend and ``caption`` (top left; one
    line per ``\\n``).  The legend names what the frame draws, and only that: the agents, the
    cone (when any of it shows), the goal, the landmarks, the trails (once they have a length)
    and every overlay with a ``label`` that has something to draw; each swatch shows its
    colour as drawn on the map's background.  It goes in the free place nearest a corner (top
    right first) that keeps clear of every landmark, letter, the goal ring and the caption (with
    room for one more caption line, so that a status line does not move it), in one column or
    two (whichever is nearer a corner); where none is free it is left out.  ``legend=None`` draws it on frames of at
    least 256 pixels.  ``size`` is the longer side in pixels.  :func:`frame_layout` returns
    where each of these went.
    """
    frame = _render(
        city, state, fov_deg, view_range, trails, overlays, size, caption, legend, image=True
    )[0]
    assert frame is not None
    return frame


def frame_layout(
    city: City,
    state: WorldState | None = None,
    *,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
    trails: tuple[np.ndarray, np.ndarray] | None = None,
    overlays: Iterable[Overlay] | Mapping[str, Overlay] = (),
    size: int = 512,
    caption: str | None = None,
    legend: bool | None = None,
) -> FrameLayout:
    """The :class:`FrameLayout` of the frame :func:`draw_frame` draws from the same arguments:
    the boxes of the landmarks, their letters, the caption and the legend, and the legend's
    entries (for tests, and for anyone placing their own annotations)."""
    return _render(
        city, state, fov_deg, view_range, trails, overlays, size, caption, legend, image=False
    )[1]


def _render(
    city: City,
    state: WorldState | None,
    fov_deg: float,
    view_range: float,
    trails: tuple[np.ndarray, np.ndarray] | None,
    overlays: Iterable[Overlay] | Mapping[str, Overlay],
    size: int,
    caption: str | None,
    legend: bool | None,
    *,
    image: bool,
) -> tuple[np.ndarray | None, FrameLayout]:
    if int(size) < 16:
        raise ValueError(f"size must be >= 16 pixels, got {size}")
    Image, ImageDraw, ImageFont = _pil()
    tf = _Transform(city.bounds, int(size))
    img = Image.new("RGBA", (tf.width, tf.height), (*BACKGROUND, 255))
    draw = ImageDraw.Draw(img)
    (bx0, by0), (bx1, by1) = tf(
        np.array([[city.bounds[0], city.bounds[1]], [city.bounds[2], city.bounds[3]]])
    )
    draw.rectangle([bx0, by1, bx1, by0], outline=BOUNDS_COLOR, width=1)
    small = _font(ImageFont, max(9, int(size) // 45))
    entries: list[LegendEntry] = []  # what this frame draws, in the legend's order

    def translucent(paint: Any, alpha: float) -> None:
        nonlocal img, draw
        layer = Image.new("RGBA", img.size, (0, 0, 0, 0))
        paint(ImageDraw.Draw(layer), int(round(255 * alpha)))
        img = Image.alpha_composite(img, layer)
        draw = ImageDraw.Draw(img)

    cone_mask: Any = None  # the cone's pixels that stay visible (walls and markers cut out)
    mask_draw: Any = None
    if state is not None:
        cpos = state.positions[0]
        poly = isovist(city, cpos, float(state.gaze[0]), fov_deg, view_range)
        cone_mask = Image.new("L", img.size, 0)
        mask_draw = ImageDraw.Draw(cone_mask)

        def paint_isovist(d: Any, a: int) -> None:
            for part in _polygon_parts(poly):
                xy = tf(np.asarray(part.exterior.coords))
                d.polygon(xy, fill=(*ISOVIST_COLOR, a))
                mask_draw.polygon(xy, fill=255)

        translucent(paint_isovist, ISOVIST_ALPHA)

    for b in city.buildings:
        outer = tf(np.asarray(b.exterior.coords))
        draw.polygon(outer, fill=BUILDING_COLOR)
        if cone_mask is not None:
            mask_draw.polygon(outer, fill=0)
        for ring in b.interiors:
            draw.polygon(tf(np.asarray(ring.coords)), fill=BACKGROUND)  # also paints over the cone

    r_lm = max(2.0, size / 200)
    rg = max(4.0, size / 70)  # the goal ring's radius
    marker_boxes: dict[str, Box] = {}
    label_boxes: dict[str, Box] = {}
    for name, (x, y) in city.landmarks.items():
        ((px, py),) = tf(np.array([[x, y]]))
        draw.ellipse([px - r_lm, py - r_lm, px + r_lm, py + r_lm], fill=LANDMARK_COLOR)
        xy = (px + r_lm + 1, py - r_lm - 1)
        draw.text(xy, name, fill=LANDMARK_COLOR, font=small, anchor="lb")
        marker_boxes[name] = (px - r_lm, py - r_lm, px + r_lm, py + r_lm)
        label_boxes[name] = tuple(
            float(v) for v in draw.textbbox(xy, name, font=small, anchor="lb")
        )  # type: ignore[assignment]
        if cone_mask is not None:
            mask_draw.ellipse([px - r_lm, py - r_lm, px + r_lm, py + r_lm], fill=0)

    goal_box: Box | None = None
    if state is not None:
        ((gx, gy),) = tf(state.goal)
        draw.ellipse([gx - rg, gy - rg, gx + rg, gy + rg], outline=RUNNER_COLOR, width=2)
        goal_box = (gx - rg, gy - rg, gx + rg, gy + rg)

    trail_drawn = [False, False]
    if trails is not None:
        for i, (trail, color) in enumerate(zip(trails, (CHASER_COLOR, RUNNER_COLOR), strict=True)):
            pts = tf(trail)
            if len(pts) >= 2:
                draw.line(pts, fill=color, width=max(1, int(size) // 200))
                p = np.asarray(pts)
                trail_drawn[i] = float(np.abs(np.diff(p, axis=0)).max()) >= 1.0

    if state is not None:
        r_ag = max(4.0, size / 70)
        ((cx, cy),) = tf(state.positions[0])
        g = float(state.gaze[0])
        tip = (cx + 1.6 * r_ag * math.cos(g), cy - 1.6 * r_ag * math.sin(g))
        left = (cx + r_ag * math.cos(g + 2.5), cy - r_ag * math.sin(g + 2.5))
        right = (cx + r_ag * math.cos(g - 2.5), cy - r_ag * math.sin(g - 2.5))
        draw.polygon([tip, left, right], fill=CHASER_COLOR, outline=(0, 0, 0))
        ((rx, ry),) = tf(state.positions[1])
        h = float(state.gaze[1])
        disc = [rx - r_ag * 0.8, ry - r_ag * 0.8, rx + r_ag * 0.8, ry + r_ag * 0.8]
        draw.ellipse(disc, fill=RUNNER_COLOR, outline=(0, 0, 0))
        draw.line(
            [(rx, ry), (rx + 1.4 * r_ag * math.cos(h), ry - 1.4 * r_ag * math.sin(h))],
            fill=(0, 0, 0),
            width=1,
        )
        mask_draw.polygon([tip, left, right], fill=0)
        mask_draw.ellipse(disc, fill=0)
        cone_pixels = int(np.count_nonzero(np.asarray(cone_mask)))
        entries += [
            LegendEntry("chaser (tip: its gaze)", "chaser", CHASER_COLOR),
            LegendEntry("runner (tick: its heading)", "runner", RUNNER_COLOR),
        ]
        if cone_pixels >= _MIN_CONE_PIXELS:
            entries.append(
                LegendEntry("chaser's view cone", "cone", drawn_color(ISOVIST_COLOR, ISOVIST_ALPHA))
            )
        entries.append(LegendEntry("runner's goal", "goal", RUNNER_COLOR))
    if city.landmarks:
        entries.append(LegendEntry("landmark (letter: its name)", "landmark", LANDMARK_COLOR))
    if trail_drawn[0]:
        entries.append(LegendEntry("chaser trail", "line", CHASER_COLOR))
    if trail_drawn[1]:
        entries.append(LegendEntry("runner trail", "line", RUNNER_COLOR))

    items = list(overlays.values()) if isinstance(overlays, Mapping) else list(overlays)
    for ov in items:

        def paint_overlay(d: Any, a: int, ov: Overlay = ov) -> None:
            for path in ov.paths:
                pts = tf(path)
                if len(pts) >= 2:
                    d.line(pts, fill=(*ov.color, a), width=int(ov.line_width))
                elif pts:
                    (px, py) = pts[0]
                    d.point((px, py), fill=(*ov.color, a))
            if ov.points is not None:
                rp = float(ov.point_radius)
                for px, py in tf(ov.points):
                    d.ellipse([px - rp, py - rp, px + rp, py + rp], fill=(*ov.color, a))

        translucent(paint_overlay, float(ov.alpha))
        shown = any(len(p) for p in ov.paths) or (ov.points is not None and len(ov.points) > 0)
        if ov.label and shown:
            kind = "dot" if ov.points is not None and len(ov.points) and not ov.paths else "line"
            entries.append(LegendEntry(ov.label, kind, drawn_color(ov.color, float(ov.alpha))))

    caption_box: Box | None = None
    if caption:
        bbox = draw.multiline_textbbox((5, 4), caption, font=small, spacing=3, stroke_width=2)
        caption_box = tuple(float(v) for v in bbox)  # type: ignore[assignment]

    if legend is None:
        legend = int(size) >= 256
    legend_box: Box | None = None
    placed: tuple[LegendEntry, ...] = ()
    if legend and entries:
        obstacles = [*marker_boxes.values(), *label_boxes.values()]
        if goal_box is not None:
            obstacles.append(goal_box)
        if caption_box is not None:  # and room for one more caption line (a status line)
            line = float(getattr(small, "size", 11)) + 3
            x0, y0, x1, y1 = caption_box
            obstacles.append((x0, y0, max(x1, x0 + 8 * line), y1 + line))
        img, legend_box, placed = _draw_legend(img, entries, small, int(size), obstacles)
        draw = ImageDraw.Draw(img)
    if caption:
        draw.multiline_text(
            (5, 4),
            caption,
            fill=(0, 0, 0),
            font=small,
            spacing=3,
            stroke_width=2,
            stroke_fill=BACKGROUND,
        )
    layout = FrameLayout(
        width=tf.width,
        height=tf.height,
        landmarks=marker_boxes,
        landmark_labels=label_boxes,
        goal=goal_box,
        caption=caption_box,
        legend=legend_box,
        legend_entries=placed,
    )
    frame = np.asarray(img.convert("RGB"), dtype=np.uint8).copy() if image else None
    return frame, layout


def _legend_place(
    w: float, h: float, width: int, height: int, obstacles: list[Box]
) -> tuple[float, float, float] | None:
    """``(x0, y0, distance)``: the top-left corner of a ``w x h`` legend at the free place
    (clear of ``obstacles`` by :data:`_LEGEND_MARGIN`) nearest a corner of the frame (top right
    first), and its distance in pixels from that corner; None where no place is free."""
    e = _LEGEND_EDGE
    hi_x, hi_y = width - 1 - e - w, height - 1 - e - h
    if hi_x < e or hi_y < e:
        return None
    xs = np.unique(np.append(np.arange(e, hi_x, 2.0), hi_x))
    ys = np.unique(np.append(np.arange(e, hi_y, 2.0), hi_y))
    px, py = np.meshgrid(xs, ys)
    free = np.ones(px.shape, dtype=bool)
    m = _LEGEND_MARGIN
    for a0, b0, a1, b1 in obstacles:
        free &= ~((px <= a1 + m) & (px + w >= a0 - m) & (py <= b1 + m) & (py + h >= b0 - m))
    if not free.any():
        return None
    to_right, to_bottom = hi_x - px, hi_y - py
    to_left, to_top = px - e, py - e
    # nearest corner wins; the small offsets only break ties (top right, bottom right, ...)
    score = np.minimum.reduce(
        [
            np.hypot(to_right, to_top),
            np.hypot(to_right, to_bottom) + 0.25,
            np.hypot(to_left, to_bottom) + 0.5,
            np.hypot(to_left, to_top) + 0.75,
        ]
    )
    score[~free] = np.inf
    i = np.unravel_index(int(np.argmin(score)), score.shape)
    return float(px[i]), float(py[i]), float(score[i])


def _draw_legend(
    img: Any, entries: list[LegendEntry], font: Any, size: int, obstacles: list[Box]
) -> tuple[Any, Box | None, tuple[LegendEntry, ...]]:
    """A translucent box with one swatch and label per entry, placed by :func:`_legend_place`
    in one column, or in two where that puts it nearer a corner (by more than
    :data:`_TWO_COLUMN_PENALTY` pixels).  Returns the image, the box and the placed entries
    (none where no place is free)."""
    Image, ImageDraw, _ = _pil()
    probe = ImageDraw.Draw(img)
    line_h = int(getattr(font, "size", 11)) + 4
    sw = max(14, line_h)  # swatch width
    text_w = [int(probe.textlength(e.label, font=font)) for e in entries]
    best: tuple[float, float, float, list[list[int]], list[int], float, float] | None = None
    for n_cols in (1, 2) if len(entries) > 1 else (1,):
        rows = -(-len(entries) // n_cols)
        cols = [list(range(c * rows, min((c + 1) * rows, len(entries)))) for c in range(n_cols)]
        cols = [col for col in cols if col]
        col_w = [sw + 8 + max(text_w[i] for i in col) + 8 for col in cols]
        w, h = float(sum(col_w)), float(rows * line_h + 6)
        spot = _legend_place(w, h, img.size[0], img.size[1], obstacles)
        if spot is not None:
            score = spot[2] + _TWO_COLUMN_PENALTY * (n_cols - 1)
            if best is None or score < best[0]:
                best = (score, spot[0], spot[1], cols, col_w, w, h)
    if best is None:
        return img, None, ()
    _, x0, y0, cols, col_w, w, h = best
    layer = Image.new("RGBA", img.size, (0, 0, 0, 0))
    d = ImageDraw.Draw(layer)
    d.rectangle([x0, y0, x0 + w, y0 + h], fill=(255, 255, 255, 215), outline=(150, 150, 150, 255))
    r = max(3.0, size / 110)
    placed: list[LegendEntry] = []
    col_x = x0
    for col, cw in zip(cols, col_w, strict=False):
        for row, i in enumerate(col):
            e = entries[i]
            cx, cy = col_x + 4 + sw / 2, y0 + 3 + row * line_h + line_h / 2
            _draw_swatch(d, e, cx, cy, sw, r, font)
            d.text((col_x + sw + 12, cy), e.label, fill=(0, 0, 0, 255), font=font, anchor="lm")
            box = (cx - sw / 2, cy - line_h / 2 + 1, cx + sw / 2, cy + line_h / 2 - 1)
            placed.append(LegendEntry(e.label, e.kind, e.color, box))
        col_x += cw
    return Image.alpha_composite(img, layer), (x0, y0, x0 + w, y0 + h), tuple(placed)


def _draw_swatch(
    d: Any, e: LegendEntry, cx: float, cy: float, sw: float, r: float, font: Any
) -> None:
    """One legend swatch centred at ``(cx, cy)``, opaque, in the entry's colour as drawn."""
    c = (*e.color, 255)
    black = (0, 0, 0, 255)
    if e.kind == "chaser":
        d.polygon([(cx + 1.6 * r, cy), (cx - r, cy - r), (cx - r, cy + r)], fill=c, outline=black)
    elif e.kind == "runner":
        d.ellipse([cx - r, cy - r, cx + r, cy + r], fill=c, outline=black)
        d.line([(cx, cy), (cx + 1.75 * r, cy)], fill=black, width=1)
    elif e.kind == "cone":
        d.polygon(
            [(cx - sw / 2, cy), (cx + sw / 2, cy - r * 1.2), (cx + sw / 2, cy + r * 1.2)], fill=c
        )
    elif e.kind == "goal":
        d.ellipse([cx - r, cy - r, cx + r, cy + r], outline=c, width=2)
    elif e.kind == "landmark":
        rl = max(2.0, r * 0.7)
        d.ellipse([cx - sw / 2 + 1, cy - rl, cx - sw / 2 + 1 + 2 * rl, cy + rl], fill=c)
        d.text((cx - sw / 2 + 3 + 2 * rl, cy), "A", fill=c, font=font, anchor="lm")
    elif e.kind == "dot":
        for dx in (-sw / 3, 0.0, sw / 3):
            d.ellipse([cx + dx - 2, cy - 2, cx + dx + 2, cy + 2], fill=c)
    else:
        d.line([(cx - sw / 2, cy), (cx + sw / 2, cy)], fill=c, width=3)


# -- human mode ------------------------------------------------------------------------------
_NON_INTERACTIVE = {"agg", "pdf", "ps", "svg", "pgf", "cairo", "template"}


def _display_problem() -> tuple[str, str] | None:
    """None where matplotlib can open a window here, else ``(reason, error message)``."""
    try:
        import matplotlib
    except ImportError:
        return (
            "matplotlib is not installed",
            "render_mode='human' needs matplotlib (pip install matplotlib); "
            "use render_mode='rgb_array' to get frames as arrays",
        )
    backend = str(matplotlib.get_backend()).lower()
    if backend in _NON_INTERACTIVE:
        return (
            f"matplotlib's backend is {backend!r}",
            f"render_mode='human' needs a display, but matplotlib's backend is {backend!r} "
            "(no display found; set MPLBACKEND or DISPLAY); use render_mode='rgb_array' to get "
            "frames as arrays",
        )
    return None


def require_display() -> None:
    """Raise :class:`RenderError` unless matplotlib can open a window here."""
    problem = _display_problem()
    if problem is not None:
        raise RenderError(problem[1])


_headless_warned = False  # HeadlessRenderWarning is issued once per process


def check_human_display() -> bool:
    """True where :func:`require_display` passes (frames go to a :class:`HumanWindow`).

    Otherwise False (frames go to an :class:`OffscreenWindow`), with a
    :class:`HeadlessRenderWarning` the first time in the process.
    """
    global _headless_warned
    try:
        require_display()
    except RenderError as exc:
        if not _headless_warned:
            _headless_warned = True
            problem = _display_problem()
            reason = problem[0] if problem is not None else str(exc)
            warnings.warn(
                f"render_mode='human' without a display ({reason}): frames are drawn "
                "off-screen and not shown; set DISPLAY (or MPLBACKEND to an interactive "
                "backend) to see them, or use render_mode='rgb_array' to get them as arrays "
                "(this warning is shown once per process)",
                HeadlessRenderWarning,
                stacklevel=2,
            )
        return False
    return True


class OffscreenWindow:
    """Stands in for :class:`HumanWindow` without a display: keeps the last frame drawn.

    Attributes
    ----------
    last_frame:
        The frame of the last :meth:`show` (``H x W x 3`` uint8), or None.
    frames_shown:
        How many frames :meth:`show` received.
    """

    def __init__(self, title: str = "pursuit_v0", fps: float = 4.0) -> None:
        self.title = title
        self.fps = fps
        self.last_frame: np.ndarray | None = None
        self.frames_shown = 0

    def show(self, frame: np.ndarray) -> None:
        self.last_frame = frame
        self.frames_shown += 1

    def close(self) -> None:
        self.last_frame = None


class HumanWindow:
    """A matplotlib window that shows frames (created at the first :meth:`show`)."""

    def __init__(self, title: str = "pursuit_v0", fps: float = 4.0) -> None:
        self.title = title
        self.fps = fps
        self._fig: Any = None
        self._im: Any = None

    def show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self._fig is None or not plt.fignum_exists(self._fig.number):
            plt.ion()
            self._fig, ax = plt.subplots(num=self.title)
            ax.set_axis_off()
            self._im = ax.imshow(frame)
            self._fig.tight_layout()
        else:
            self._im.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
