"""One copy of each rule (issue 13): the evaluation helpers, the geometry helpers and the env
share the env's compiled rules, including at their edge cases."""

from __future__ import annotations

import math

import numpy as np

from pursuit_env import CHASER, RUNNER, City, agent, config, evaluation, geometry, pursuit_v0
from pursuit_env.evaluation import Trajectory, first_detection, oracle_gaze
from pursuit_env.step_kernels import oracle_gaze_step


def _step_both(env, vc, vr):  # type: ignore[no-untyped-def]
    a = {CHASER: np.array([*vc, 0.0], np.float32), RUNNER: np.array([*vr, 0.0], np.float32)}
    return env.step(a)


def test_oracle_gaze_when_the_agents_coincide_follows_the_chasers_motion() -> None:
    """The edge where the two copies used to disagree: the chaser steps exactly onto the
    runner's point.  The env (and so evaluation.oracle_gaze) gazes along the chaser's motion,
    not at atan2(0, 0) = 0."""
    from helpers import SQUARE

    city = City(
        name="coincide",
        buildings=(SQUARE,),
        landmarks={"A": (0.25, 0.25), "B": (0.25, 0.75), "C": (0.75, 0.75)},
    )
    env = pursuit_v0.parallel_env(city=city, chaser_gaze="oracle", oracle_range=0.4, speed=0.5)
    _, infos = env.reset(options={"chaser_start": "A", "runner_start": "B", "runner_goal": "C"})
    c0, r0, g0 = infos[CHASER]["position"], infos[RUNNER]["position"], infos[CHASER]["gaze"]
    *_, infos = _step_both(env, (0.0, 1.0), (0.0, 0.0))
    c1, r1 = infos[CHASER]["position"], infos[RUNNER]["position"]
    assert np.array_equal(c1, r1), "the set-up must make the agents coincide"
    assert infos[CHASER]["gaze"] == math.pi / 2  # along its motion (north)
    g = oracle_gaze(np.array([c0, c1]), np.array([r0, r1]), g0, 0.4)
    assert g[1] == infos[CHASER]["gaze"]
    assert oracle_gaze_step(*c0, *c1, *r1, g0, 0.4) == math.pi / 2


def test_first_detection_with_the_oracle_rule_matches_direct_episodes() -> None:
    rng = np.random.default_rng(0)
    env = pursuit_v0.parallel_env(chaser_gaze="oracle")
    for seed in range(6):
        _, infos = env.reset(seed=seed)
        cp, rp, gz = [infos[CHASER]["position"]], [infos[RUNNER]["position"]], []
        gz.append(infos[CHASER]["gaze"])
        detected_at = None
        while env.agents:
            a = {x: rng.uniform(-1, 1, 3).astype(np.float32) for x in (CHASER, RUNNER)}
            _, _, term, _, infos = env.step(a)
            cp.append(infos[CHASER]["position"])
            rp.append(infos[RUNNER]["position"])
            gz.append(infos[CHASER]["gaze"])
            if term[CHASER]:
                detected_at = infos[CHASER]["step"]
        traj = Trajectory(np.array(cp), np.array(gz))
        np.testing.assert_array_equal(oracle_gaze(traj.positions, np.array(rp), gz[0]), gz)
        assert first_detection(env.city, traj, np.array(rp), gaze_rule="oracle") == detected_at


def test_max_free_fraction_is_the_envs_wall_bisection(square_city) -> None:
    """geometry.max_free_fraction and the env's blocked move share free_fraction_bisect."""
    a, b = np.array([0.2, 0.5]), np.array([0.6, 0.5])
    f = geometry.max_free_fraction(square_city, a, b, iters=40)
    touches = np.empty(square_city.edges.shape[0] + 2)
    lo = geometry.free_fraction_bisect(
        a[0], a[1], *(b - a), square_city.edges, square_city.building_edge_start,
        square_city.building_bboxes, touches, 40,
    )  # fmt: skip
    assert f == lo and abs(f - 0.5) < 1e-9


def test_names_and_agent_protocol_are_defined_once() -> None:
    assert evaluation.CHASER is config.CHASER and evaluation.RUNNER is config.RUNNER
    assert evaluation.Policy is agent.Agent
    assert isinstance(evaluation.StandStill(), agent.Agent)
