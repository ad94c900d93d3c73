"""Planner agents through the env API: every pairing runs, deterministically, at tiny budgets."""

from __future__ import annotations

import itertools
import pickle

import numpy as np
import pytest

from planners import make_agent
from planners.agent.overlays import decision_overlays
from planners.agents import Decision, parse_level
from planners.errors import (
    AgentConfigError,
    EnvMismatchError,
    ObservationError,
    PlannerError,
    UnknownOptionError,
)
from pursuit_env import pursuit_v0
from pursuit_env.evaluation import first_detection, rollout, run_episode

T = 6
TINY = {"K": 4, "L": 2, "n_candidates": 4, "max_cycles": T, "n_chunks": 2}
OPTS = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}


def agent(role: str, level: int, **kw: object):  # noqa: ANN201
    opts = {k: v for k, v in TINY.items() if role == "chaser" or k not in ("K", "L")}
    opts.update(kw)
    return make_agent(role, level, **opts)


def play(chaser_level: int, runner_level: int, seed: int, **env_kw: object):  # noqa: ANN201
    env = pursuit_v0.parallel_env(max_cycles=T, **env_kw)
    return run_episode(
        env, agent("chaser", chaser_level), agent("runner", runner_level), seed, OPTS
    )


@pytest.mark.parametrize(("c", "r"), list(itertools.product([0, 1, 2], [0, 1])))
def test_every_pairing_runs_and_is_deterministic(c: int, r: int) -> None:
    a = play(c, r, seed=11)
    b = play(c, r, seed=11)
    assert 1 <= a.steps <= T
    np.testing.assert_array_equal(a.chaser.positions, b.chaser.positions)
    np.testing.assert_array_equal(a.runner.positions, b.runner.positions)
    np.testing.assert_array_equal(a.chaser.gazes, b.chaser.gazes)
    assert a.detection_step == b.detection_step


def test_different_seeds_give_different_chaser_moves() -> None:
    a = play(1, 0, seed=1)
    b = play(1, 0, seed=2)
    n = min(len(a.chaser.positions), len(b.chaser.positions))
    assert not np.array_equal(a.chaser.positions[:n], b.chaser.positions[:n])


def test_act_twice_on_same_observation_does_not_advance() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 2)
    ch.reset(seed=5)
    a1 = ch.act(obs["chaser_0"], infos["chaser_0"])
    d1 = ch.decision
    a2 = ch.act(obs["chaser_0"], infos["chaser_0"])
    np.testing.assert_array_equal(a1, a2)
    assert d1 is not None and ch.decision is d1  # no new decision was made


def test_chaser_decision_fields() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 2, K=6, L=3)
    ch.reset(seed=0)
    ch.act(obs["chaser_0"], infos["chaser_0"])
    d = ch.decision
    assert d is not None
    assert d.step.particles.paths.shape == (6, T + 1, 2)
    runners = d.step.proposed.runners
    assert runners.paths.shape == (6, 3, T + 1, 2)
    assert runners.imagined_chasers.shape == (6, 3, 1, T + 1, 2)
    assert len(d.log_z) == 3  # the plans, their runner samples, those runners' chasers
    assert 1.0 <= d.ess[0] <= 6.0
    assert 0 < d.fractional_ess[0] <= 1
    assert np.isfinite(d.gaze)
    overlays = ch.overlays()
    assert overlays  # something to draw


def test_a_naive_agent_keeps_no_decision_record() -> None:
    obs, info = _first_obs()
    ch = agent("chaser", 0)
    ch.reset(seed=0)
    ch.act(obs, info)
    assert ch.decision is None and ch.overlays() == {}
    assert not hasattr(ch, "diagnostics")  # the typed record is the only one


def test_action_in_space_and_moves_at_speed() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 1)
    ch.reset(seed=0)
    a = ch.act(obs["chaser_0"], infos["chaser_0"])
    assert env.action_space("chaser_0").contains(a)
    assert np.hypot(a[0], a[1]) == pytest.approx(1.0, abs=1e-6)


def test_workers_do_not_change_the_episode() -> None:
    """Particles evaluated in a 2-process pool give the same episode, bit for bit."""
    env_kw = {"max_cycles": T}
    res = []
    for w in (1, 2):
        ch = agent("chaser", 2, workers=w)
        env = pursuit_v0.parallel_env(**env_kw)
        res.append(run_episode(env, ch, agent("runner", 0), 3, OPTS))
        ch.close()
    np.testing.assert_array_equal(res[0].chaser.positions, res[1].chaser.positions)
    np.testing.assert_array_equal(res[0].chaser.gazes, res[1].chaser.gazes)


def test_agent_pickles_and_continues_identically() -> None:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    ch = agent("chaser", 1)
    ch.reset(seed=4)
    ch.act(obs["chaser_0"], infos["chaser_0"])
    clone = pickle.loads(pickle.dumps(ch))
    obs, _, _, _, infos = env.step(
        {
            "chaser_0": ch.act(obs["chaser_0"], infos["chaser_0"]),
            "runner_0": np.zeros(3, np.float32),
        }
    )
    np.testing.assert_array_equal(
        ch.act(obs["chaser_0"], infos["chaser_0"]), clone.act(obs["chaser_0"], infos["chaser_0"])
    )


@pytest.mark.parametrize("gaze", ["action", "oracle"])
@pytest.mark.parametrize("runner_level", [0, 1])
@pytest.mark.parametrize(("backend", "robust"), [("ompl", False), ("compiled", True)])
def test_scored_rollouts_match_direct_episodes(
    gaze: str, runner_level: int, backend: str, robust: bool
) -> None:
    """The tournament's shortcut: one chaser rollout and one runner rollout, scored with the
    env's detection rule, give the direct episode's detection step.

    Exact only while the runner follows its plan: a planned move that grazes a building corner
    can be stopped at the corner by the env (the action is float32), and the runner then
    replans with what it saw of the chaser, which a rollout without the chaser cannot
    reproduce.  The compiled backend's paths hit that case in these seeds (seed 0, the smarter
    runner: stopped at a corner at step 7), the OMPL backend's do not.  With
    ``robust_actions`` (:mod:`planners.agent.moves`) the agents choose float32 actions that the
    env carries out as planned, and the shortcut is exact on that case too."""
    env_kw = {"max_cycles": 12, "chaser_gaze": gaze}
    city = pursuit_v0.parallel_env(**env_kw).unwrapped.city
    opts = {"max_cycles": 12, "rrt_backend": backend, "robust_actions": robust}
    for seed in range(4):
        direct = run_episode(
            pursuit_v0.parallel_env(**env_kw),
            make_agent("chaser", 1, K=4, L=2, **opts),
            make_agent("runner", runner_level, n_candidates=4, **opts),
            seed,
            OPTS,
        )
        factory = lambda **kw: pursuit_v0.parallel_env(**{**env_kw, "chaser_gaze": "action"}, **kw)  # noqa: E731
        c = rollout(factory, make_agent("chaser", 1, K=4, L=2, **opts), "chaser", seed, OPTS)
        r = rollout(
            factory,
            make_agent("runner", runner_level, n_candidates=4, **opts),
            "runner",
            seed,
            OPTS,
        )
        n = direct.steps + 1
        np.testing.assert_array_equal(c.positions[:n], direct.chaser.positions)
        np.testing.assert_array_equal(r.positions[:n], direct.runner.positions)
        step = first_detection(city, c, r.positions, gaze_rule=gaze)
        assert step == direct.detection_step


def test_parse_level() -> None:
    assert parse_level("chaser", "smartest") == 2
    assert parse_level("runner", "smarter") == 1
    assert parse_level("chaser", 3) == 3
    assert parse_level("runner", "2") == 2


# -- bad input (issue 12): typed errors naming the problem ---------------------------------------
@pytest.mark.parametrize(
    ("role", "level", "match"),
    [
        ("referee", 0, "role must be 'chaser' or 'runner'"),
        ("chaser", "genius", "unknown chaser level 'genius'"),
        ("runner", "smart", "unknown runner level 'smart'"),
        ("chaser", -1, "level must be >= 0"),
        ("chaser", 1.5, "level must be an int >= 0 or a name"),
        ("chaser", None, "level must be an int >= 0 or a name"),
    ],
)
def test_bad_role_or_level(role: str, level: object, match: str) -> None:
    with pytest.raises(AgentConfigError, match=match):
        make_agent(role, level, max_cycles=T)  # type: ignore[arg-type]


def test_unknown_option_names_it_and_lists_the_valid_ones() -> None:
    with pytest.raises(UnknownOptionError) as err:
        make_agent("chaser", 1, k=3, colour="red")
    msg = str(err.value)
    assert "['colour', 'k']" in msg
    assert "did you mean 'K'?" in msg
    for valid in ("K", "L", "M", "n_candidates", "alpha", "max_cycles", "speed", "env", "model"):
        assert f" {valid}," in msg or msg.endswith(f" {valid}")
    assert isinstance(err.value, TypeError) and isinstance(err.value, PlannerError)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"K": 0}, "K must be an int >= 1, got 0"),
        ({"L": 0}, "L must be an int >= 1, got 0"),
        ({"L": -2}, "L must be an int >= 1"),
        ({"M": 0}, "M must be an int >= 1, got 0"),
        ({"M": 2.0}, "M must be an int >= 1"),
        ({"n_candidates": 0}, "n_candidates must be an int >= 1"),
        ({"inner_M": 0}, "inner_M must be an int >= 1"),
        ({"inner_L": True}, "inner_L must be an int >= 1"),
        ({"alpha": float("nan")}, "alpha must be finite"),
        ({"view_range": 0.0}, "view_range must be in"),
        ({"gaze": "sideways"}, "gaze must be one of"),
        ({"model_gaze": "sideways"}, "model_gaze must be one of"),
        ({"replan_every": 0}, "replan_every must be an int >= 1"),
        ({"workers": -3}, "workers must be an int >= 1"),
        ({"runner_path_bank": 0}, "runner_path_bank must be an int >= 1"),
        ({"max_cycles": 0}, "max_cycles must be an integer >= 1"),
        ({"speed": -1.0}, "speed must be finite and > 0"),
        ({"model": {"alpha": 1}}, "model must be a ModelConfig"),
        ({"rrt": "fast"}, "rrt must be None or an RRTConfig"),
        ({"env": "bremen"}, "env must be a pursuit_env.EnvConfig or a pursuit env"),
    ],
)
def test_bad_option_values(options: dict[str, object], match: str) -> None:
    with pytest.raises(AgentConfigError, match=match):
        make_agent("chaser", 1, **options)


def test_unknown_runner_start_landmark() -> None:
    with pytest.raises(KeyError, match="unknown landmark"):
        make_agent("chaser", 1, runner_start="Z", max_cycles=T)


def _first_obs(role: str = "chaser_0") -> tuple[np.ndarray, dict]:
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    return obs[role], infos[role]


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros(13, np.float32), r"shape \(14,\), got \(13,\)"),
        (np.zeros((2, 14), np.float32), r"shape \(14,\), got \(2, 14\)"),
        ("fourteen floats", "numeric array"),
    ],
)
def test_act_on_a_wrong_shaped_observation(bad: object, match: str) -> None:
    ch = agent("chaser", 0)
    ch.reset(seed=0)
    with pytest.raises(ObservationError, match=match):
        ch.act(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_act_on_a_non_finite_observation(value: float) -> None:
    obs, info = _first_obs()
    obs = obs.copy()
    obs[0] = value
    ch = agent("chaser", 1)
    ch.reset(seed=0)
    with pytest.raises(ObservationError, match=r"non-finite entries at indices \[0\]"):
        ch.act(obs, info)


def test_act_on_the_other_roles_observation() -> None:
    obs, info = _first_obs("runner_0")
    ch = agent("chaser", 0)
    ch.reset(seed=0)
    with pytest.raises(ObservationError, match="a chaser agent was given the runner's"):
        ch.act(obs, info)


def test_act_out_of_step_order() -> None:
    obs, info = _first_obs()
    obs = obs.copy()
    obs[4] = 3.0  # OBS_T: step 3 before any step was seen
    ch = agent("chaser", 0)
    ch.reset(seed=0)
    with pytest.raises(ObservationError, match="observation at step 3 but the agent last acted"):
        ch.act(obs, info)


def test_agent_shorter_horizon_than_the_env_is_detected() -> None:
    """An agent built for T = 3 in an env of 6 steps fails at step 4, it does not go on
    planning for the wrong horizon."""
    env = pursuit_v0.parallel_env(max_cycles=T)
    with pytest.raises(
        EnvMismatchError, match="observation at step 4 but the agent's horizon is 3"
    ):
        run_episode(env, make_agent("chaser", 0, max_cycles=3), agent("runner", 0), 0, OPTS)


def test_agent_slower_than_the_env_is_detected() -> None:
    """An agent built for a speed below the env's sees itself move farther than it can."""
    env = pursuit_v0.parallel_env(max_cycles=T)
    slow = make_agent("chaser", 0, max_cycles=T, speed=0.03)
    with pytest.raises(EnvMismatchError, match="moved 0.0583 in one step but its speed is 0.03"):
        run_episode(env, slow, agent("runner", 0), 0, OPTS)


def test_env_gives_horizon_and_speed() -> None:
    env = pursuit_v0.parallel_env(max_cycles=7, speed=0.05)
    a = make_agent("runner", 1, env=env, n_candidates=4)
    assert (a.config.max_cycles, a.config.speed) == (7, 0.05)
    assert a.model.horizon == 7 and a.model.sampler.config.speed == 0.05
    assert a.city is env.unwrapped.config.resolved_city
    b = make_agent("chaser", 0, env=env.unwrapped.config, max_cycles=7)  # agreeing: fine
    assert b.config.env is env.unwrapped.config
    with pytest.raises(EnvMismatchError, match="max_cycles=28 contradicts the env's max_cycles=7"):
        make_agent("chaser", 0, env=env, max_cycles=28)
    with pytest.raises(EnvMismatchError, match="speed=0.0583 contradicts the env's speed=0.05"):
        make_agent("chaser", 0, env=env, speed=0.0583)


def test_flat_options_map_onto_the_composed_config() -> None:
    from planners.agents import agent_options
    from planners.models import ModelConfig
    from planners.rrt import RRTConfig
    from pursuit_env.config import DEFAULT_SPEED, EnvConfig

    a = make_agent(
        "chaser",
        1,
        K=5,
        L=3,
        M=2,
        alpha=2.0,
        inner_M=4,
        max_cycles=T,
        model=ModelConfig(view_range=0.3, alpha=0.5),
        rrt=RRTConfig(range=0.04, speed=0.1),
    )
    cfg = a.config
    assert (cfg.K, cfg.L, cfg.M) == (5, 3, 2)
    assert cfg.model == ModelConfig(view_range=0.3, alpha=2.0, inner_M=4)  # flat overrides
    assert cfg.rrt_config().range == 0.04
    assert cfg.rrt_config().speed == DEFAULT_SPEED == EnvConfig().speed  # the env's speed
    again = make_agent("chaser", 1, **agent_options(cfg))
    assert agent_options(again.config) == agent_options(cfg)


def test_all_agent_errors_are_planner_errors() -> None:
    for exc in (AgentConfigError, UnknownOptionError, ObservationError, EnvMismatchError):
        assert issubclass(exc, PlannerError)
    assert issubclass(AgentConfigError, ValueError) and issubclass(ObservationError, ValueError)


# -- the typed decision record ---------------------------------------------------------------------
def test_chaser_decision_is_a_typed_smc_record() -> None:
    from planners.inference import SMCStep, ess, log_mean_exp

    obs, info = _first_obs()
    ch = agent("chaser", 2, K=6, L=3)
    ch.reset(seed=0)
    ch.act(obs, info)
    d = ch.decision
    assert isinstance(d, Decision) and isinstance(d.step, SMCStep)
    assert (d.role, d.level, d.t) == ("chaser", 2, 0)
    p = d.step.proposed
    assert p.paths.shape == (6, T + 1, 2) and p.runners.log_weights.shape == (6, 3)
    assert d.step.particles.paths.shape == (6, T + 1, 2)
    np.testing.assert_array_equal(d.step.particles.paths, p.paths[d.step.ancestors])
    assert d.chosen == d.step.ancestors[0]
    assert d.log_z[0] == pytest.approx(log_mean_exp(p.log_weights))
    assert d.log_z[1] == pytest.approx(log_mean_exp(p.runners.log_weights.ravel()))
    imagined = p.runners.imagined_log_weights  # level-1 runners' imagined level-0 chasers
    assert imagined.shape == (6, 3, 1) and np.all(imagined == 0)
    assert d.log_z[2] == 0.0
    assert d.ess == pytest.approx((ess(p.log_weights), ess(p.runners.log_weights.ravel()), 18))
    assert d.n_weights == (6, 18, 18)
    assert d.fractional_ess == pytest.approx((d.ess[0] / 6, d.ess[1] / 18, 1.0))
    # the overlays are drawn from the record alone
    assert set(ch.overlays()) == {"belief", "imagined_runners", "plans"}
    _assert_same_overlays(ch.overlays(), decision_overlays(d))


def test_runner_weighs_each_candidate_over_M_imagined_chasers() -> None:
    """The acting runner's weights are the risk estimator over its M chasers, per candidate."""
    env = pursuit_v0.parallel_env(max_cycles=T)
    obs, infos = env.reset(seed=0, options=OPTS)
    r = agent("runner", 1, M=3)
    r.reset(seed=1)
    r.act(obs["runner_0"], infos["runner_0"])
    d = r.decision
    assert d is not None and d.role == "runner"
    c = d.step.proposed
    assert c.imagined_chasers.shape == (4, 3, T + 1, 2)  # n_candidates x M
    expect = r.model.risk_log_weights(c.paths, c.imagined_chasers, c.imagined_log_weights)
    np.testing.assert_array_equal(d.step.log_weights, expect)
    assert d.n_weights == (4, 12)
    assert d.step.ancestors.shape == (1,) and d.chosen == d.step.ancestors[0]
    assert set(r.overlays()) == {"imagined_chasers"}
    _assert_same_overlays(r.overlays(), decision_overlays(d))
    assert len(r.overlays()["imagined_chasers"].paths) == 12  # n_candidates x M


def _assert_same_overlays(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].label == b[key].label and a[key].color == b[key].color
        for pa, pb in zip(a[key].paths, b[key].paths, strict=True):
            np.testing.assert_array_equal(pa, pb)
        if a[key].points is None:
            assert b[key].points is None
        else:
            np.testing.assert_array_equal(a[key].points, b[key].points)


def test_runner_path_bank_option() -> None:
    a = play_with_bank = agent("chaser", 1, runner_path_bank=2)
    assert a.model.bank is not None and a.model.bank.paths.shape[2] == 2
    env = pursuit_v0.parallel_env(max_cycles=T)
    res = run_episode(env, play_with_bank, agent("runner", 0), 0, OPTS)
    assert res.steps >= 1
    with pytest.raises(AgentConfigError, match="runner_path_bank"):
        make_agent("chaser", 1, runner_path_bank=0)


def test_path_bank_cache_is_keyed_on_the_geometry() -> None:
    """Two cities with one name and one building count but different buildings (or
    landmarks) get different banks; the same geometry under another name shares one."""
    from shapely.geometry import Polygon

    from planners.agents import agent_config, get_path_bank, make_path_sampler
    from pursuit_env import City

    marks = {"W": (0.1, 0.5), "E": (0.9, 0.5), "S": (0.5, 0.1), "N": (0.5, 0.9)}
    low = Polygon([(0.4, 0.3), (0.6, 0.3), (0.6, 0.45), (0.4, 0.45)])
    high = Polygon([(0.4, 0.55), (0.6, 0.55), (0.6, 0.7), (0.4, 0.7)])
    a = City(name="twin", buildings=(low,), landmarks=dict(marks))
    b = City(name="twin", buildings=(high,), landmarks=dict(marks))
    moved = City(name="twin", buildings=(low,), landmarks={**marks, "N": (0.5, 0.95)})
    same_as_a = City(name="other name", buildings=(low,), landmarks=dict(marks))

    def bank(city: City):  # noqa: ANN202
        cfg = agent_config(city, max_cycles=T, runner_path_bank=2)
        return get_path_bank(city, cfg, make_path_sampler(city, cfg))

    ba, bb, bm = bank(a), bank(b), bank(moved)
    assert ba is not bb and ba is not bm and bb is not bm
    assert not np.array_equal(ba.paths, bb.paths)
    assert bank(a) is ba and bank(same_as_a) is ba


@pytest.mark.parametrize(("level", "M"), [(1, 4), (2, 2)])
def test_runner_with_many_imagined_chasers_plays_deterministically(level: int, M: int) -> None:
    env_kw = {"max_cycles": T}
    res = [
        run_episode(
            pursuit_v0.parallel_env(**env_kw),
            agent("chaser", 0),
            agent("runner", level, M=M, inner_L=2),
            5,
            OPTS,
        )
        for _ in range(2)
    ]
    np.testing.assert_array_equal(res[0].runner.positions, res[1].runner.positions)
    assert res[0].steps >= 1


def test_every_config_field_is_a_documented_option() -> None:
    """AGENT_OPTIONS (and so the README's table) covers the composed config's fields."""
    from dataclasses import fields

    from planners.agents import AGENT_OPTIONS, AgentConfig
    from planners.models import ModelConfig

    own = {f.name for f in fields(AgentConfig)}
    model = {f.name for f in fields(ModelConfig)}
    assert own | model | {"max_cycles", "speed"} == set(AGENT_OPTIONS)
    for name, (home, _) in AGENT_OPTIONS.items():
        expected = "ModelConfig" if name in model else "AgentConfig" if name in own else "EnvConfig"
        assert home == expected, name


def test_mean_gaze_is_the_weighted_mean_direction() -> None:
    """Hand-computable: unit vectors to the samples, weighted; None where they cancel."""
    from planners.agent.chaser import mean_gaze

    at = np.array([0.5, 0.5])
    east_north = at + np.array([[0.2, 0.0], [0.0, 0.1]])  # distances differ: directions count
    assert mean_gaze(at, east_north, np.log([1.0, 1.0])) == pytest.approx(np.pi / 4)
    assert mean_gaze(at, east_north, np.log([3.0, 1.0])) == pytest.approx(np.arctan2(1, 3))
    assert mean_gaze(at, east_north, np.array([0.0, -np.inf])) == pytest.approx(0.0)
    opposite = at + np.array([[0.1, 0.0], [-0.3, 0.0]])
    assert mean_gaze(at, opposite, np.zeros(2)) is None
    assert mean_gaze(at, np.array([at, at]), np.zeros(2)) is None  # no direction at all


def test_robust_actions_carry_out_moves_that_graze_a_corner() -> None:
    """Moves along lines that touch the square building only at its corner (0.4, 0.4): the
    plain float32 action is stopped by the env in about half of them; the robust one in none,
    and it ends within a few float32 ulps of the planned position.  Free moves keep their
    action."""
    import shapely

    from planners.agent.moves import env_move_end, robust_velocity
    from pursuit_env import City
    from pursuit_env.geometry import segments_blocked

    city = City(
        name="square",
        buildings=(shapely.box(0.4, 0.4, 0.6, 0.6),),
        landmarks={"A": (0.1, 0.1), "B": (0.9, 0.9)},
    )
    speed = 0.0583
    rng = np.random.default_rng(0)
    stopped = 0
    for _ in range(300):
        th = rng.uniform(-np.pi / 2 + 0.1, -0.1)  # down-right: the line touches only the corner
        d = np.array([np.cos(th), np.sin(th)])
        pos = np.array([0.4, 0.4]) - rng.uniform(0.1, 0.9) * speed * d
        target = pos + speed * d
        assert not segments_blocked(city, pos, target)  # the planned move is free
        v = ((target - pos) / speed).astype(np.float32)
        plain = env_move_end(pos, v[None], speed, city.bounds)[0]
        stopped += bool(segments_blocked(city, pos, plain))
        robust = robust_velocity(city, pos, target, v, speed)
        end = env_move_end(pos, robust[None], speed, city.bounds)[0]
        assert not segments_blocked(city, pos, end)
        assert np.hypot(*(end - target)) < 1e-8
        if not segments_blocked(city, pos, plain):
            np.testing.assert_array_equal(robust, v)
    assert 60 < stopped < 240  # about half: float32 rounding falls on either side
