"""render_mode="human" on a machine without a display: frames are drawn off-screen, a
HeadlessRenderWarning says so once per process, render() returns None (as on a display), and
Gymnasium's check_env and PettingZoo's render_test pass.  No fake_display fixture here: the
display variables are removed, and one test runs in a fresh process that never had them."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import ROOT
from pettingzoo.test import render_test
from pettingzoo.utils.conversions import parallel_to_aec

from pursuit_env import HeadlessRenderWarning, pursuit_v0, render
from pursuit_env.config import AGENTS

IDS = ["pursuit_env/Chaser-v0", "pursuit_env/Runner-v0"]
DISPLAY_VARS = ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")


@pytest.fixture
def headless(monkeypatch):
    """No display variables; the once-per-process warning not yet given."""
    for var in DISPLAY_VARS:
        monkeypatch.delenv(var, raising=False)
    if render._display_problem() is None:  # matplotlib chose a GUI backend before the delenv
        pytest.skip("this process has a display (see test_fresh_headless_process)")
    monkeypatch.setattr(render, "_headless_warned", False)


def _headless_warnings(record) -> list:
    return [w for w in record if issubclass(w.category, HeadlessRenderWarning)]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_with_the_render_check(env_id, headless):
    env = gym.make(env_id)
    with pytest.warns(HeadlessRenderWarning) as record:
        check_env(env.unwrapped)  # skip_render_check=False: builds a "human" env too
    env.close()
    assert len(_headless_warnings(record)) == 1


def test_pettingzoo_render_test_aec_and_parallel(headless):
    with pytest.warns(HeadlessRenderWarning):
        render_test(pursuit_v0.env)
    render_test(lambda **kw: parallel_to_aec(pursuit_v0.parallel_env(**kw)))


def test_parallel_env_human_mode_draws_offscreen(headless):
    with pytest.warns(HeadlessRenderWarning, match="without a display"):
        env = pursuit_v0.parallel_env(render_mode="human", render_size=96)
    ref = pursuit_v0.parallel_env(render_mode="rgb_array", render_size=96)
    env.reset(seed=3)
    ref.reset(seed=3)
    for _ in range(3):
        acts = {a: env.action_space(a).sample() for a in AGENTS}
        env.step(acts)
        ref.step(acts)
    assert env.render() is None
    window = env._screen.window
    assert isinstance(window, render.OffscreenWindow)
    assert window.frames_shown == 1 + 3 + 1  # reset, steps, render()
    # off-screen, the frame is the one rgb_array mode returns
    frame = window.last_frame
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    np.testing.assert_array_equal(frame, ref.render())
    env.close()
    assert env._screen.window is None


@pytest.mark.parametrize("env_id", IDS)
def test_gym_make_human_mode(env_id, headless):
    with pytest.warns(HeadlessRenderWarning):
        env = gym.make(env_id, render_mode="human", opponent="scripted", max_cycles=4)
    env.reset(seed=0)
    done = False
    while not done:
        *_, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    assert env.render() is None
    window = env.unwrapped.parallel_env._screen.window
    assert isinstance(window, render.OffscreenWindow) and window.frames_shown >= 3
    env.close()


def test_warned_once_per_process(headless):
    with pytest.warns(HeadlessRenderWarning) as record:
        for _ in range(3):
            pursuit_v0.parallel_env(render_mode="human")
        gym.make(IDS[0], render_mode="human", opponent="scripted")
    assert len(_headless_warnings(record)) == 1
    (w,) = _headless_warnings(record)
    assert w.filename.endswith(os.path.join("pursuit_env", "pursuit_v0.py"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", HeadlessRenderWarning)
        pursuit_v0.parallel_env(render_mode="human")  # not again


def test_other_render_modes_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", HeadlessRenderWarning)
        pursuit_v0.parallel_env(render_mode="rgb_array")
        pursuit_v0.parallel_env()


def test_with_a_display_human_mode_is_unchanged(monkeypatch):
    shown: list = []

    class Window:  # records instead of opening a window
        def __init__(self, *args, **kwargs) -> None:
            pass

        def show(self, frame) -> None:
            shown.append(frame)

        def close(self) -> None:
            pass

    monkeypatch.setattr(render, "_display_problem", lambda: None)  # as if there were one
    monkeypatch.setattr(render, "HumanWindow", Window)
    with warnings.catch_warnings():
        warnings.simplefilter("error", HeadlessRenderWarning)
        assert render.check_human_display()
        render.require_display()
        env = pursuit_v0.parallel_env(render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    assert isinstance(env._screen.window, Window) and len(shown) == 2


def test_require_display_is_still_an_error(headless):
    with pytest.raises(render.RenderError, match="needs a display"):
        render.require_display()


SCRIPT = textwrap.dedent(
    """
    import warnings
    warnings.simplefilter("always")
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import render_test
    import pursuit_env
    from pursuit_env import pursuit_v0

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        for env_id in pursuit_env.ENV_IDS.values():
            env = gym.make(env_id)
            check_env(env.unwrapped)
            env.close()
        render_test(pursuit_v0.env)
    msgs = [str(w.message) for w in record
            if issubclass(w.category, pursuit_env.HeadlessRenderWarning)]
    print(len(msgs))
    print(msgs[0])
    """
)


def test_fresh_headless_process():
    """A process that never saw a display: check_env (both ids, render check included) and
    render_test pass, and the warning comes once."""
    env = {k: v for k, v in os.environ.items() if k not in DISPLAY_VARS}
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    count, message = proc.stdout.strip().splitlines()[-2:]
    assert count == "1"
    assert message.startswith("render_mode='human' without a display (matplotlib's backend is")
    assert "drawn off-screen" in message
