"""One recorded episode: frames with the agents' overlays, written as a GIF or an mp4.

The loop is :func:`pursuit_env.evaluation.run_episode`; :class:`FrameRecorder` is its
``on_step`` hook.  Frame 0 shows the start; frame ``t + 1`` shows the state after step ``t``
with the overlays of the decisions taken at step ``t``.  ``scripts/play.py``,
``scripts/record_video.py`` and ``scripts/demo_scripted.py`` all record through it.

Timing: :class:`CompileClock` adds up numba's compile time (first runs, cache misses);
:class:`TimedAgent` and :class:`FrameRecorder` leave it out of the agents' and the
renderer's times, so :class:`EpisodeTiming` splits an episode into parts that add up to it.
"""

from __future__ import annotations

import importlib.util
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import PlannerError
from pursuit_env.kernel_cache import CompileTimer

__all__ = [
    "CompileClock",
    "TimedAgent",
    "EpisodeTiming",
    "episode_timing",
    "VideoFormatError",
    "FrameRecorder",
    "record_episode",
    "check_video_path",
    "write_video",
    "outcome_text",
]

VIDEO_FORMATS = (".gif", ".mp4")


class VideoFormatError(PlannerError, ValueError):
    """The requested video format cannot be written here."""


class CompileClock:
    """The seconds numba spends compiling (its ``numba:compile`` events: on-disk cache misses,
    nested compiles counted once) while this clock is entered as a context manager.

    ``seconds`` grows as each compile ends; :meth:`since` gives the compile time after an
    earlier reading.  Compiles in other processes (a worker pool's) are not seen: they count in
    the time of whoever waits for them.
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self._installed: Any = None

    def since(self, start: float) -> float:
        """Compile seconds since ``seconds`` read ``start``."""
        return self.seconds - start

    def __enter__(self) -> CompileClock:
        from numba.core import event

        self._installed = event.install_listener("numba:compile", _ClockTimer(self))
        self._installed.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        installed, self._installed = self._installed, None
        if installed is not None:
            installed.__exit__(*exc)


class _ClockTimer(CompileTimer):
    """Adds each outermost compile's seconds to a :class:`CompileClock`."""

    def __init__(self, clock: CompileClock) -> None:
        super().__init__()
        self.clock = clock

    def compiled(
        self, kernel: str, inclusive_s: float, exclusive_s: float, started_unix: float, nested: bool
    ) -> None:
        if not nested:
            self.clock.seconds += inclusive_s


class TimedAgent:
    """An agent wrapper that adds up the time spent in ``act`` (``seconds``, over ``calls``
    calls) and in ``reset`` (``reset_seconds``); other attributes pass through, so overlays
    and the decision record stay reachable.  With a :class:`CompileClock`, numba's compile time inside
    those calls is left out (it is the clock's)."""

    def __init__(self, agent: Any, clock: CompileClock | None = None) -> None:
        self.agent = agent
        self.clock = clock
        self.seconds = 0.0
        self.reset_seconds = 0.0
        self.calls = 0

    def _elapsed(self, t0: float, c0: float) -> float:
        dt = time.perf_counter() - t0
        return dt - (self.clock.since(c0) if self.clock is not None else 0.0)

    def _compiled(self) -> float:
        return self.clock.seconds if self.clock is not None else 0.0

    def reset(self, seed: Any = None) -> None:
        t0, c0 = time.perf_counter(), self._compiled()
        self.agent.reset(seed=seed)
        self.reset_seconds += self._elapsed(t0, c0)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        t0, c0 = time.perf_counter(), self._compiled()
        a = self.agent.act(observation, info)
        self.seconds += self._elapsed(t0, c0)
        self.calls += 1
        return a

    def __getattr__(self, name: str) -> Any:
        if name in ("agent", "clock"):
            raise AttributeError(name)
        return getattr(self.agent, name)


class FrameRecorder:
    """``on_step`` hook of :func:`~pursuit_env.evaluation.run_episode` that renders a frame
    after reset and after every step.

    ``agents`` maps a key prefix (``"chaser"``, ``"runner"``) to an agent; before each frame
    the overlays of every agent with an ``overlays()`` method are set on the env (prefixed,
    and removed when the agent stops reporting them).  ``render=False`` only calls
    ``on_frame`` (a progress bar, for instance) and keeps no frames.  ``render_s`` adds up
    the time spent setting overlays and rendering, without the compile time of ``clock``.
    """

    def __init__(
        self,
        agents: Mapping[str, Any] | None = None,
        render: bool = True,
        on_frame: Any = None,
        clock: CompileClock | None = None,
    ) -> None:
        self.agents = dict(agents or {})
        self.render = render
        self.on_frame = on_frame
        self.clock = clock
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
            t0, c0 = time.perf_counter(), self.clock.seconds if self.clock is not None else 0.0
            self._set_overlays(env)
            self.frames.append(env.render())
            self.render_s += time.perf_counter() - t0
            if self.clock is not None:
                self.render_s -= self.clock.since(c0)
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
    clock: CompileClock | None = None,
) -> tuple[Any, FrameRecorder]:
    """Play one episode of the parallel ``env`` (``render_mode="rgb_array"`` when
    ``render``), as :func:`~pursuit_env.evaluation.run_episode` plays it with ``seed``.

    ``overlays``: True draws both agents' overlays, False none, a mapping ``{prefix: agent}``
    those agents'.  ``clock``: the recorder's ``render_s`` leaves out its compile time (enter
    the clock around the call and wrap the agents in :class:`TimedAgent` with it to split the
    episode's time with :func:`episode_timing`).  Returns ``(EpisodeResult, FrameRecorder)``;
    the recorder holds the frames.
    """
    from pursuit_env.evaluation import run_episode

    if overlays is True:
        drawn: Mapping[str, Any] = {"chaser": chaser, "runner": runner}
    elif overlays is False:
        drawn = {}
    else:
        drawn = overlays
    rec = FrameRecorder(drawn, render=render, on_frame=on_frame, clock=clock)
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


@dataclass(frozen=True)
class EpisodeTiming:
    """An episode's wall time split into parts that add up to it (seconds).

    ``chaser_s``/``runner_s``: the agents' ``act`` and ``reset`` calls (a worker pool's time
    included); ``render_s``: overlays and frames; ``compile_s``: numba compiling in this
    process (first runs); ``env_s``: the rest, the env's reset and steps and the loop.
    ``chaser_steps``: the chaser's ``act`` calls (for its time per step).
    """

    total_s: float
    chaser_s: float
    runner_s: float
    render_s: float
    compile_s: float
    chaser_steps: int = 0
    chaser_act_s: float = 0.0

    @property
    def env_s(self) -> float:
        return self.total_s - (self.chaser_s + self.runner_s + self.render_s + self.compile_s)

    def parts(self) -> dict[str, float]:
        """``{name: seconds}`` in the order of :meth:`line`; they sum to ``total_s``."""
        return {
            "chaser": self.chaser_s,
            "runner": self.runner_s,
            "render": self.render_s,
            "compile": self.compile_s,
            "env": self.env_s,
        }

    def line(self) -> str:
        """``episode 9.2 s: chaser 7.0 s (1.17 s/step), runner 0.1 s, render 0.4 s, compile
        0.0 s, env 1.7 s``: tenths rounded so that the parts add up to the total as printed."""
        parts = self.parts()
        shown = _tenths(list(parts.values()), self.total_s)
        items = []
        for (name, _), tenths in zip(parts.items(), shown, strict=True):
            item = f"{name} {tenths / 10:.1f} s"
            if name == "chaser" and self.chaser_steps:
                item += f" ({self.chaser_act_s / self.chaser_steps:.2f} s/step)"
            items.append(item)
        return f"episode {round(self.total_s * 10) / 10:.1f} s: " + ", ".join(items)


def _tenths(values: list[float], total: float) -> list[int]:
    """``values`` (>= 0, summing to ``total``) in whole tenths that sum to ``total`` rounded
    to a tenth: floors, and one more tenth each for the largest remainders."""
    scaled = [max(v, 0.0) * 10 for v in values]
    floors = [math.floor(v) for v in scaled]
    short = max(round(max(total, 0.0) * 10) - sum(floors), 0)
    order = sorted(range(len(values)), key=lambda i: floors[i] - scaled[i])
    for i in order[:short]:
        floors[i] += 1
    return floors


def episode_timing(
    result: Any,
    chaser: TimedAgent,
    runner: TimedAgent,
    recorder: FrameRecorder,
    clock: CompileClock,
) -> EpisodeTiming:
    """The :class:`EpisodeTiming` of an episode played by :func:`record_episode` with
    ``clock`` entered around it, both agents wrapped in :class:`TimedAgent` with the clock."""
    total = float(result.runtime_s)
    parts = [
        chaser.seconds + chaser.reset_seconds,
        runner.seconds + runner.reset_seconds,
        recorder.render_s,
        clock.seconds,
    ]
    # timer resolution aside the parts lie inside the episode's time; never a negative rest
    total = max(total, sum(parts))
    return EpisodeTiming(
        total_s=total,
        chaser_s=parts[0],
        runner_s=parts[1],
        render_s=parts[2],
        compile_s=parts[3],
        chaser_steps=chaser.calls,
        chaser_act_s=chaser.seconds,
    )
