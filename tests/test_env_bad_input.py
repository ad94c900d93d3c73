"""Bad input: each case raises a clear error naming the agent and the problem, and leaves the
env unchanged and usable (the next valid step gives exactly what it would have given)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env import (
    ActionTypeError,
    ConfigError,
    InvalidActionError,
    InvalidOptionError,
    PursuitEnvError,
    StepOrderError,
    pursuit_v0,
)
from pursuit_env.config import CHASER, RUNNER

GOOD = {
    CHASER: np.array([0.5, -0.2, 0.1], dtype=np.float32),
    RUNNER: np.array([-0.3, 0.4, 0.0], dtype=np.float32),
}


def started(seed=3):
    env = pursuit_v0.parallel_env()
    env.reset(seed=seed)
    env.step(GOOD)
    return env


def assert_rejected_then_usable(bad_actions, exc, match):
    env, reference = started(), started()
    before = env.state().copy()
    with pytest.raises(exc, match=match):
        env.step(bad_actions)
    np.testing.assert_array_equal(env.state(), before)  # unchanged
    assert env.agents == [CHASER, RUNNER]
    got, want = env.step(GOOD), reference.step(GOOD)  # usable, as if nothing happened
    for g, w in zip(got, want, strict=True):
        for a in (CHASER, RUNNER):
            if isinstance(g[a], dict):
                np.testing.assert_array_equal(g[a]["position"], w[a]["position"])
            else:
                np.testing.assert_array_equal(g[a], w[a])


def with_chaser(action):
    return {CHASER: action, RUNNER: GOOD[RUNNER]}


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nan_and_inf_actions(value):
    assert_rejected_then_usable(
        with_chaser(np.array([0.1, value, 0.0])), InvalidActionError, "'chaser_0'.*NaN or inf"
    )


@pytest.mark.parametrize("shape", [(2,), (4,), (1, 3), (3, 1), ()])
def test_wrong_shape(shape):
    assert_rejected_then_usable(
        with_chaser(np.zeros(shape)), InvalidActionError, r"'chaser_0'.*shape \(3,\)"
    )


def test_ragged_action():
    assert_rejected_then_usable(with_chaser([0.1, [0.2, 0.3]]), InvalidActionError, "'chaser_0'")


@pytest.mark.parametrize(
    "action",
    [
        np.array(["a", "b", "c"]),
        np.array([0.1, 0.2, 0.3], dtype=object),
        ["0.1", "0.2", "0.3"],
        np.array([True, False, True]),
        np.array([0.1, 0.2, 0.3], dtype=complex),
        None,
        "up",
    ],
    ids=["str", "object", "str-list", "bool", "complex", "None", "scalar-str"],
)
def test_non_numeric_dtype(action):
    assert_rejected_then_usable(
        with_chaser(action), ActionTypeError, "'chaser_0' must be real numbers"
    )


@pytest.mark.parametrize(
    "action",
    [
        np.array([1, 0, -1]),
        np.array([1, 0, -1], dtype=np.int8),
        np.array([1, 0, 0], dtype=np.uint16),
        np.array([0.5, 0.5, 0.5], dtype=np.float16),
        np.array([0.5, 0.5, 0.5], dtype=np.float64),
        [0.5, -0.5, 1.0],
        (0, 0, 0),
    ],
)
def test_any_real_numeric_dtype_is_accepted(action):
    env = started()
    env.step({CHASER: action, RUNNER: action})


@pytest.mark.parametrize("value", [1.0001, -1.5, 7.0])
def test_outside_the_action_space(value):
    assert_rejected_then_usable(
        with_chaser(np.array([0.0, 0.0, value])),
        InvalidActionError,
        "'chaser_0'.*outside the action space",
    )
    runner_bad = {CHASER: GOOD[CHASER], RUNNER: np.array([value, 0.0, 0.0])}
    assert_rejected_then_usable(runner_bad, InvalidActionError, "'runner_0'.*outside")


def test_missing_agent_key():
    assert_rejected_then_usable(
        {CHASER: GOOD[CHASER]}, InvalidActionError, "missing action for 'runner_0'"
    )


def test_unknown_agent_key():
    bad = {**GOOD, "referee_0": GOOD[CHASER]}
    assert_rejected_then_usable(bad, InvalidActionError, "unknown agent 'referee_0'")
    swapped = {CHASER: GOOD[CHASER], "runner_1": GOOD[RUNNER]}
    assert_rejected_then_usable(
        swapped, InvalidActionError, "missing action for 'runner_0'; unknown agent 'runner_1'"
    )


def test_actions_not_a_dict():
    assert_rejected_then_usable([GOOD[CHASER], GOOD[RUNNER]], InvalidActionError, "dict")


def test_step_before_reset():
    env = pursuit_v0.parallel_env()
    with pytest.raises(StepOrderError, match="before reset"):
        env.step(GOOD)
    with pytest.raises(StepOrderError, match="before reset"):
        env.state()
    env.reset(seed=0)
    env.step(GOOD)  # usable


def run_to_end(env):
    while env.agents:
        env.step(GOOD)


def test_step_after_the_episode_ended():
    env = started()
    run_to_end(env)
    before = env.state().copy()
    for actions in (GOOD, {}):
        with pytest.raises(StepOrderError, match="episode ended"):
            env.step(actions)
    np.testing.assert_array_equal(env.state(), before)
    env.reset(seed=1)
    env.step(GOOD)


def test_empty_action_dict_mid_episode():
    assert_rejected_then_usable({}, InvalidActionError, "missing action for 'chaser_0', 'runner_0'")


@pytest.mark.parametrize("key", ["chaser_start", "runner_start", "runner_goal"])
def test_unknown_landmark_names_in_options(key):
    env = started()
    before = env.state().copy()
    with pytest.raises(
        InvalidOptionError, match=f"{key}='Z'.*valid landmarks: A, B, C, D, E, F, G, H, I, J"
    ):
        env.reset(seed=0, options={key: "Z"})
    np.testing.assert_array_equal(env.state(), before)  # the running episode is untouched
    env.step(GOOD)
    with pytest.raises(InvalidOptionError, match="landmark name"):
        env.reset(options={key: 3})
    env.reset(options={key: "A"})


def test_rejected_seeded_reset_does_not_reseed():
    env, reference = started(), started()
    with pytest.raises(InvalidOptionError):
        env.reset(seed=99, options={"runner_goal": "nowhere"})
    np.testing.assert_array_equal(env.reset()[0][RUNNER], reference.reset()[0][RUNNER])


def test_options_not_a_mapping():
    env = pursuit_v0.parallel_env()
    with pytest.raises(InvalidOptionError, match="dict"):
        env.reset(options=["A"])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_cycles": 0}, "max_cycles"),
        ({"max_cycles": 2.5}, "max_cycles"),
        ({"max_cycles": True}, "max_cycles"),
        ({"speed": -0.1}, "speed"),
        ({"speed": math.inf}, "speed"),
        ({"speed": "fast"}, "speed"),
        ({"fov_deg": 0.0}, "fov_deg"),
        ({"fov_deg": 400.0}, "fov_deg"),
        ({"view_range": 0.0}, "view_range"),
        ({"view_range": math.nan}, "view_range"),
        ({"runner_observes_chaser": "yes"}, "runner_observes_chaser"),
        ({"detection": 1}, "detection"),
        ({"chaser_gaze": "psychic"}, "chaser_gaze"),
        ({"oracle_range": -1.0}, "oracle_range"),
        ({"goal_reward": math.inf}, "goal_reward"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
def test_bad_constructor_options(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        pursuit_v0.parallel_env(**kwargs)


def test_unknown_constructor_option():
    with pytest.raises(TypeError, match="colour"):
        pursuit_v0.parallel_env(colour="red")


def test_invalid_city_file(tmp_path):
    from pursuit_env import CityError

    bad = tmp_path / "bad.geojson"
    bad.write_text("{}", encoding="utf-8")
    with pytest.raises(CityError, match="FeatureCollection"):
        pursuit_v0.parallel_env(city=bad)
    with pytest.raises(CityError, match="not found"):
        pursuit_v0.parallel_env(city=tmp_path / "missing.geojson")


def test_max_cycles_cannot_change_mid_episode():
    env = started()
    with pytest.raises(StepOrderError, match="between episodes"):
        env.max_cycles = 5
    assert env.max_cycles == 28
    env.step(GOOD)


def test_error_hierarchy():
    assert issubclass(InvalidActionError, ValueError)
    assert issubclass(InvalidOptionError, ValueError)
    assert issubclass(ConfigError, ValueError)
    assert issubclass(ActionTypeError, TypeError)
    assert issubclass(StepOrderError, RuntimeError)
    for cls in (
        InvalidActionError,
        InvalidOptionError,
        ConfigError,
        ActionTypeError,
        StepOrderError,
    ):
        assert issubclass(cls, PursuitEnvError)
