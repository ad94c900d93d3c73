"""Rendering of the pursuit env with pillow: a pure :func:`draw_frame` and agent overlays.

:func:`draw_frame` draws a city, a :class:`~pursuit_env.core.WorldState` and any number of
:class:`Overlay` objects (imagined paths, particle positions) onto an ``H x W x 3`` ``uint8``
array; it needs no env.  The env's ``render()`` calls it with the episode's trails and the
overlays set through ``env.unwrapped.set_overlay(key, overlay)``.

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
from pursuit_env.core import WorldState
from pursuit_env.geometry import isovist

__all__ = [
    "Overlay",
    "RenderError",
    "HeadlessRenderWarning",
    "draw_frame",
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


class RenderError(RuntimeError):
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
        Shown in the legend (top right) when non-empty.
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
    a heading tick), the overlays in order, ``caption`` (top left; one line per ``\\n``) and a
    legend (top right) naming what is drawn: the agents, the cone, the goal, the trails and
    every overlay with a ``label``.  ``legend=None`` draws it on frames of at least 256 pixels.
    ``size`` is the longer side in pixels.
    """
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

    def translucent(paint: Any, alpha: float) -> None:
        nonlocal img, draw
        layer = Image.new("RGBA", img.size, (0, 0, 0, 0))
        paint(ImageDraw.Draw(layer), int(round(255 * alpha)))
        img = Image.alpha_composite(img, layer)
        draw = ImageDraw.Draw(img)

    if state is not None:
        cpos = state.positions[0]
        poly = isovist(city, cpos, float(state.gaze[0]), fov_deg, view_range)

        def paint_isovist(d: Any, a: int) -> None:
            for part in _polygon_parts(poly):
                d.polygon(tf(np.asarray(part.exterior.coords)), fill=(*ISOVIST_COLOR, a))

        translucent(paint_isovist, ISOVIST_ALPHA)

    for b in city.buildings:
        draw.polygon(tf(np.asarray(b.exterior.coords)), fill=BUILDING_COLOR)
        for ring in b.interiors:
            draw.polygon(tf(np.asarray(ring.coords)), fill=BACKGROUND)

    r_lm = max(2.0, size / 200)
    for name, (x, y) in city.landmarks.items():
        ((px, py),) = tf(np.array([[x, y]]))
        draw.ellipse([px - r_lm, py - r_lm, px + r_lm, py + r_lm], fill=LANDMARK_COLOR)
        draw.text(
            (px + r_lm + 1, py - r_lm - 1), name, fill=LANDMARK_COLOR, font=small, anchor="lb"
        )

    if state is not None:
        ((gx, gy),) = tf(state.goal)
        rg = max(4.0, size / 70)
        draw.ellipse([gx - rg, gy - rg, gx + rg, gy + rg], outline=RUNNER_COLOR, width=2)

    if trails is not None:
        for trail, color in zip(trails, (CHASER_COLOR, RUNNER_COLOR), strict=True):
            pts = tf(trail)
            if len(pts) >= 2:
                draw.line(pts, fill=color, width=max(1, int(size) // 200))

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
        draw.ellipse(
            [rx - r_ag * 0.8, ry - r_ag * 0.8, rx + r_ag * 0.8, ry + r_ag * 0.8],
            fill=RUNNER_COLOR,
            outline=(0, 0, 0),
        )
        draw.line(
            [(rx, ry), (rx + 1.4 * r_ag * math.cos(h), ry - 1.4 * r_ag * math.sin(h))],
            fill=(0, 0, 0),
            width=1,
        )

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

    if legend is None:
        legend = int(size) >= 256
    if legend:
        entries: list[tuple[str, Any]] = []
        if state is not None:
            entries += [
                ("chaser (tip: its gaze)", "chaser"),
                ("runner", "runner"),
                ("chaser's view cone", "cone"),
                ("runner's goal", "goal"),
            ]
        if trails is not None:
            entries += [("chaser trail", ("line", CHASER_COLOR, 1.0))]
            entries += [("runner trail", ("line", RUNNER_COLOR, 1.0))]
        for ov in items:
            if ov.label:
                kind = "dot" if ov.points is not None and not ov.paths else "line"
                entries.append((ov.label, (kind, ov.color, max(float(ov.alpha), 0.6))))
        if entries:
            img = _draw_legend(img, entries, small, int(size))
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
    return np.asarray(img.convert("RGB"), dtype=np.uint8).copy()


def _draw_legend(img: Any, entries: list[tuple[str, Any]], font: Any, size: int) -> Any:
    """A translucent box in the top right corner: one swatch and label per entry."""
    Image, ImageDraw, _ = _pil()
    probe = ImageDraw.Draw(img)
    line_h = int(getattr(font, "size", 11)) + 4
    sw = max(14, line_h)  # swatch width
    text_w = max(int(probe.textlength(label, font=font)) for label, _ in entries)
    w, h = sw + 8 + text_w + 8, len(entries) * line_h + 6
    x0, y0 = img.size[0] - w - 4, 4
    layer = Image.new("RGBA", img.size, (0, 0, 0, 0))
    d = ImageDraw.Draw(layer)
    d.rectangle([x0, y0, x0 + w, y0 + h], fill=(255, 255, 255, 215), outline=(150, 150, 150, 255))
    r = max(3.0, size / 110)
    for i, (label, kind) in enumerate(entries):
        cx, cy = x0 + 4 + sw / 2, y0 + 3 + i * line_h + line_h / 2
        if kind == "chaser":
            d.polygon(
                [(cx + 1.6 * r, cy), (cx - r, cy - r), (cx - r, cy + r)],
                fill=(*CHASER_COLOR, 255),
                outline=(0, 0, 0, 255),
            )
        elif kind == "runner":
            d.ellipse(
                [cx - r, cy - r, cx + r, cy + r], fill=(*RUNNER_COLOR, 255), outline=(0, 0, 0, 255)
            )
        elif kind == "cone":
            d.polygon(
                [(cx - sw / 2, cy), (cx + sw / 2, cy - r * 1.2), (cx + sw / 2, cy + r * 1.2)],
                fill=(*ISOVIST_COLOR, int(255 * 0.6)),
            )
        elif kind == "goal":
            d.ellipse([cx - r, cy - r, cx + r, cy + r], outline=(*RUNNER_COLOR, 255), width=2)
        else:
            style, color, alpha = kind
            a = int(round(255 * alpha))
            if style == "dot":
                for dx in (-sw / 3, 0.0, sw / 3):
                    d.ellipse([cx + dx - 2, cy - 2, cx + dx + 2, cy + 2], fill=(*color, a))
            else:
                d.line([(cx - sw / 2, cy), (cx + sw / 2, cy)], fill=(*color, a), width=3)
        d.text((x0 + sw + 12, cy), label, fill=(0, 0, 0, 255), font=font, anchor="lm")
    return Image.alpha_composite(img, layer)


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
