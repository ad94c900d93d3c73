"""One recorded episode: frames with the agents' overlays, written as a GIF or an mp4.

The loop is :func:`pursuit_env.evaluation.run_episode`; :class:`FrameRecorder` is its
``on_step`` hook.  Frame 0 shows the start; frame ``t + 1`` shows the state after step ``t``
with the overlays of the decisions taken at step ``t``.  ``scripts/play.py``,
``scripts/record_video.py`` and ``scripts/demo_scripted.py`` all record through it.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "TimedAgent",
    "VideoFormatError",
    "FrameRecorder",
    "record_episode",
    "check_video_path",
    "write_video",
    "outcome_text",
]

VIDEO_FORMATS = (".gif", ".mp4")


class VideoFormatError(ValueError):
    """The requested video format cannot be written here."""


class TimedAgent:
    """An agent wrapper that adds up the time spent in ``act`` (other attributes pass
    through, so overlays and diagnostics stay reachable)."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.seconds = 0.0
        self.calls = 0

    def reset(self, seed: Any = None) -> None:
        self.agent.reset(seed=seed)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        t0 = time.perf_counter()
        a = self.agent.act(observation, info)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return a

    def __getattr__(self, name: str) -> Any:
        if name == "agent":
            raise AttributeError(name)
        return getattr(self.agent, name)


class FrameRecorder:
    """``on_step`` hook of :func:`~pursuit_env.evaluation.run_episode` that renders a frame
    after reset and after every step.

    ``agents`` maps a key prefix (``"chaser"``, ``"runner"``) to an agent; before each frame
    the overlays of every agent with an ``overlays()`` method are set on the env (prefixed,
    and removed when the agent stops reporting them).  ``render=False`` only calls
    ``on_frame`` (a progress bar, for instance) and keeps no frames.
    """

    def __init__(
        self,
        agents: Mapping[str, Any] | None = None,
        render: bool = True,
        on_frame: Any = None,
    ) -> None:
        self.agents = dict(agents or {})
        self.render = render
        self.on_frame = on_frame
        self.frames: list[np.ndarray] = []
        self.render_s = 0.0
        self.calls = 0
        self._shown: set[str] = set()

    def _set_overlays(self, env: Any) -> None:
        now: dict[str, Any] = {}
        for prefix, agent in self.agents.items():
            get = getattr(agent, "overlays", None)
            if callable(get):
                now.update({f"{prefix}:{k}": v for k, v in get().items()})
        u = env.unwrapped
        for k in self._shown - set(now):
            u.set_overlay(k, None)
        for k, v in now.items():
            u.set_overlay(k, v)
        self._shown = set(now)

    def __call__(self, env: Any, observations: Any, infos: Any) -> None:
        if self.render:
            t0 = time.perf_counter()
            self._set_overlays(env)
            self.frames.append(env.render())
            self.render_s += time.perf_counter() - t0
        if self.on_frame is not None:
            self.on_frame(self.calls)
        self.calls += 1


def record_episode(
    env: Any,
    chaser: Any,
    runner: Any,
    seed: int,
    options: dict[str, Any] | None = None,
    overlays: bool | Mapping[str, Any] = True,
    render: bool = True,
    on_frame: Any = None,
) -> tuple[Any, FrameRecorder]:
    """Play one episode of the parallel ``env`` (``render_mode="rgb_array"`` when
    ``render``), as :func:`~pursuit_env.evaluation.run_episode` plays it with ``seed``.

    ``overlays``: True draws both agents' overlays, False none, a mapping ``{prefix: agent}``
    those agents'.  Returns ``(EpisodeResult, FrameRecorder)``; the recorder holds the frames.
    """
    from pursuit_env.evaluation import run_episode

    if overlays is True:
        drawn: Mapping[str, Any] = {"chaser": chaser, "runner": runner}
    elif overlays is False:
        drawn = {}
    else:
        drawn = overlays
    rec = FrameRecorder(drawn, render=render, on_frame=on_frame)
    result = run_episode(env, chaser, runner, seed, options, on_step=rec)
    return result, rec


def check_video_path(path: str | Path) -> str:
    """The format of ``path`` (``"gif"`` or ``"mp4"``); raises :class:`VideoFormatError` when it
    cannot be written here (checked before an episode is played)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in VIDEO_FORMATS:
        raise VideoFormatError(f"a video file must end in .gif or .mp4, got {path.name!r}")
    if importlib.util.find_spec("imageio") is None:
        raise VideoFormatError('writing videos needs imageio: pip install -e ".[plot]"')
    if ext == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise VideoFormatError(
            "writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
            "or write a GIF instead: " + str(path.with_suffix(".gif"))
        )
    return ext[1:]


def write_video(path: str | Path, frames: list[Any], fps: float, hold_s: float = 0.0) -> None:
    """Write ``frames`` (``H x W x 3`` uint8) to ``path`` as GIF or mp4 (by extension),
    atomically; the last frame stays on screen ``hold_s`` seconds longer."""
    import imageio.v2 as imageio

    from planners.experiments.storage import atomic_write_bytes

    path = Path(path)
    fmt = check_video_path(path)
    if not frames:
        raise ValueError("no frames to write")
    if fps <= 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    frames = list(frames) + [frames[-1]] * int(round(hold_s * fps))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part" + path.suffix)
    try:
        if fmt == "gif":
            # pillow's GIF writer takes the frame duration in milliseconds; loop=0: forever
            imageio.mimsave(tmp, frames, format="GIF", duration=1000.0 / fps, loop=0)
        else:
            h, w = frames[0].shape[:2]
            # yuv420p (playable everywhere) needs even sizes: pad by one pixel row/column
            ph, pw = h % 2, w % 2
            if ph or pw:
                frames = [np.pad(f, ((0, ph), (0, pw), (0, 0)), mode="edge") for f in frames]
            imageio.mimsave(
                tmp,
                frames,
                format="FFMPEG",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                macro_block_size=1,
            )
        atomic_write_bytes(path, tmp.read_bytes())
    finally:
        tmp.unlink(missing_ok=True)


def outcome_text(result: Any) -> str:
    """``"DETECTED at step n"`` or ``"not detected in n steps"``."""
    if result.detected:
        return f"DETECTED at step {result.detection_step}"
    return f"not detected in {result.steps} steps"
