"""scripts/play.py's timing line adds up (compile time and the env's share are parts of their
own: planners/experiments/episodes.py EpisodeTiming), and its argument errors name the option
and the value."""

from __future__ import annotations

import importlib.util
import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import SCRIPTS

from planners.experiments.episodes import (
    CompileClock,
    EpisodeTiming,
    FrameRecorder,
    TimedAgent,
    episode_timing,
)


def _play() -> Any:
    spec = importlib.util.spec_from_file_location("play_script", SCRIPTS / "play.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _parts(line: str) -> tuple[float, dict[str, float]]:
    m = re.match(r"episode (\d+\.\d) s: ([^;]*)", line)
    assert m, line
    parts = {k: float(v) for k, v in re.findall(r"([a-z]+) (\d+\.\d) s\b", m.group(2))}
    return float(m.group(1)), parts


def test_play_timing_line_adds_up(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("imageio")
    play = _play()
    gif = tmp_path / "demo.gif"
    argv = ["--chaser", "naive", "--runner", "naive", "-T", "3", "--size", "256"]
    assert play.main([*argv, "--gif", str(gif), "--seed", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    line = next(x for x in out if x.startswith("episode "))
    total, parts = _parts(line)
    assert set(parts) == {"chaser", "runner", "render", "compile", "env"}, line
    assert sum(parts.values()) == pytest.approx(total, abs=1e-9), line  # tenths add up exactly
    assert "GIF" in line.split(";", 1)[1] and "agents built in" in line  # outside the episode
    summary = json.loads(out[-1])
    keys = ("chaser_s", "runner_s", "render_s", "compile_s", "env_s")
    assert sum(summary[k] for k in keys) == pytest.approx(summary["runtime_s"], abs=0.003)
    assert min(summary[k] for k in keys) >= 0 and gif.exists()


def test_compile_time_is_its_own_part_not_the_agents() -> None:
    import numba

    class Compiles:
        """Compiles a fresh numba function in its first act, then sleeps 50 ms."""

        def reset(self, seed: Any = None) -> None:
            self.fn = numba.njit(lambda x: x * 2)

        def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
            assert self.fn(2) == 4
            time.sleep(0.05)
            return np.zeros(3)

    clock = CompileClock()
    agent = TimedAgent(Compiles(), clock)
    t0 = time.perf_counter()
    with clock:
        agent.reset(seed=0)
        agent.act(np.zeros(1), {})
        agent.act(np.zeros(1), {})
    wall = time.perf_counter() - t0
    assert clock.seconds > 0.0  # numba compiled inside the clock (no bound on how long)
    assert agent.seconds >= 0.1  # the two sleeps are the agent's time
    # the compile is not counted twice: the parts, measured inside the wall time, fit in it
    # (an accounting identity, no bound on how long anything took)
    assert agent.seconds + agent.reset_seconds + clock.seconds <= wall
    # outside the clock nothing is counted
    before = clock.seconds
    numba.njit(lambda x: x - 1)(1)
    assert clock.seconds == before


def test_episode_timing_rounds_parts_to_the_total() -> None:
    t = EpisodeTiming(
        total_s=0.24, chaser_s=0.05, runner_s=0.05, render_s=0.05, compile_s=0.05, chaser_steps=2
    )
    assert t.env_s == pytest.approx(0.04)
    total, parts = _parts(t.line())
    assert total == 0.2 and sum(parts.values()) == pytest.approx(0.2)
    t = EpisodeTiming(
        total_s=66.7, chaser_s=41.1, runner_s=0.04, render_s=0.8, compile_s=12.37, chaser_steps=28
    )
    total, parts = _parts(t.line())
    assert total == 66.7 and sum(parts.values()) == pytest.approx(66.7)
    assert parts["compile"] == 12.4 and parts["env"] == pytest.approx(12.4)


def test_episode_timing_from_the_recorders() -> None:
    class Result:
        runtime_s = 1.0

    clock = CompileClock()
    clock.seconds = 0.3
    c, r = TimedAgent(object(), clock), TimedAgent(object(), clock)
    c.seconds, c.reset_seconds, c.calls, r.seconds = 0.4, 0.1, 4, 0.05
    rec = FrameRecorder(render=False)
    rec.render_s = 0.1
    t = episode_timing(Result(), c, r, rec, clock)
    assert t.parts() == pytest.approx(
        {"chaser": 0.5, "runner": 0.05, "render": 0.1, "compile": 0.3, "env": 0.05}
    )
    assert "(0.10 s/step)" in t.line()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["-K", "-3"], "-K must be an integer >= 1, got -3"),
        (["-L", "0"], "-L must be an integer >= 1, got 0"),
        (["-T", "0"], "-T must be an integer >= 1, got 0"),
        (["--runner-candidates", "0"], "--runner-candidates must be an integer >= 1, got 0"),
        (["--workers", "-1"], "--workers must be an integer >= 1, got -1"),
    ],
)
def test_play_names_the_bad_option_and_its_value(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    play = _play()
    with pytest.raises(SystemExit) as exc:
        play.parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
