"""Weights of the nested models on hand-made situations (straight-line paths, one building)."""

from __future__ import annotations

from itertools import product

import numpy as np
import pytest
from shapely.geometry import Polygon

from planners.models import ModelConfig, PlanningModel, Situation, motion_gaze
from pursuit_env.city import City


def square(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


@pytest.fixture(scope="module")
def block_city() -> City:
    """A unit square with one central building and a landmark near each corner."""
    return City(
        name="block",
        buildings=(square(0.4, 0.4, 0.6, 0.6),),
        landmarks={"SW": (0.1, 0.1), "SE": (0.9, 0.1), "NE": (0.9, 0.9), "NW": (0.1, 0.9)},
    )


class StraightSampler:
    """Straight lines at constant speed (ignores buildings): paths we can reason about by hand."""

    def __init__(self, speed: float = 0.1) -> None:
        self.speed = speed

    def sample_many(self, starts, goals, n_steps, rng):  # noqa: ANN001 - test double
        starts = np.broadcast_to(
            np.asarray(starts, float), np.broadcast_shapes(np.shape(starts), np.shape(goals))
        )
        goals = np.broadcast_to(np.asarray(goals, float), starts.shape)
        d = goals - starts
        dist = np.hypot(d[:, 0], d[:, 1])
        s = np.minimum(np.arange(n_steps)[None, :] * self.speed, dist[:, None])
        unit = np.divide(d, dist[:, None], out=np.zeros_like(d), where=dist[:, None] > 0)
        return starts[:, None, :] + s[..., None] * unit[:, None, :]


def model(city: City, **kw) -> PlanningModel:
    horizon = kw.pop("horizon", 8)
    cfg = ModelConfig(view_range=kw.pop("view_range", 2.0), **kw)
    return PlanningModel(city, StraightSampler(), cfg, horizon)


def hold(p, n):  # noqa: ANN001, ANN201
    return np.repeat(np.asarray(p, float)[None], n, axis=0)


def test_runner_in_plain_sight_weighs_less_than_behind_building(block_city: City) -> None:
    m = model(block_city, horizon=4)
    chaser = hold((0.1, 0.5), 5)  # west of the building
    in_sight = np.linspace((0.1, 0.1), (0.1, 0.9), 5)  # walks along the west side
    hidden = np.linspace((0.9, 0.1), (0.9, 0.9), 5)  # walks along the east side
    lw = m.runner_log_weights(np.stack([in_sight, hidden]), chaser[None])
    assert lw[0] == pytest.approx(-5.0)  # seen at all 5 time points, alpha = 1
    assert lw[1] == pytest.approx(-2.0)  # seen only at the two ends (y = 0.1, 0.9 corners open)
    assert lw[0] < lw[1]


def test_visible_counts_respect_range_and_first_step(block_city: City) -> None:
    m = model(block_city, horizon=4, view_range=0.3)
    chaser = hold((0.1, 0.2), 5)
    runner = np.linspace((0.1, 0.1), (0.1, 0.9), 5)  # y = 0.1, 0.3, 0.5, 0.7, 0.9
    assert m.visible_counts(chaser, runner, 0) == 3  # distances 0.1, 0.1, 0.3
    assert m.visible_counts(chaser, runner, 2) == 1  # only y = 0.5 from step 2 on


def test_motion_gaze_model_needs_the_cone(block_city: City) -> None:
    m = model(block_city, horizon=2, model_gaze="motion")
    chaser = np.array([(0.1, 0.1), (0.2, 0.1), (0.3, 0.1)])  # walks east
    ahead = hold((0.35, 0.1), 3)
    behind = hold((0.0, 0.1), 3)
    assert m.visible_counts(chaser, ahead, 1) == 2
    assert m.visible_counts(chaser, behind, 1) == 0


def test_motion_gaze_holds_heading_when_still() -> None:
    p = np.array([(0, 0), (1, 0), (1, 0), (1, 1)], float)
    g = motion_gaze(p)
    np.testing.assert_allclose(g, [0.0, 0.0, 0.0, np.pi / 2])


def test_chaser_weight_is_log_mean_exp_of_product(block_city: City) -> None:
    """Particle weight = log mean_l exp(log w^R_l + alpha T^C_l), checked against the samples."""
    m = model(block_city, horizon=6, alpha=0.7)
    sit = Situation(0, np.array([(0.1, 0.5)]))
    s = m.chaser(sit, level=2, n=12, L=5, rng=np.random.default_rng(3))
    assert s.runners is not None and s.visible_steps is not None
    inner = s.runners.log_weights + 0.7 * s.visible_steps
    expected = np.log(np.mean(np.exp(inner), axis=1))
    np.testing.assert_allclose(s.log_weights, expected, rtol=1e-12)
    # never the mean of logs (Jensen): differs whenever the L terms differ
    spread = inner.max(axis=1) > inner.min(axis=1)
    assert np.all(s.log_weights[spread] > inner.mean(axis=1)[spread])


def test_chaser_plan_meeting_the_runner_weighs_more(block_city: City) -> None:
    """With a known runner start and a level-0 runner model, plans towards the runner's
    routes see it more often and get the higher weight."""
    m = model(block_city, horizon=8)
    sit = Situation(0, np.array([(0.1, 0.5)]), runner_start=np.array([0.1, 0.1]))
    s = m.chaser(sit, level=1, n=64, L=16, rng=np.random.default_rng(0))
    assert s.visible_steps is not None
    mean_vis = s.visible_steps.mean(axis=1)
    order = np.argsort(s.log_weights)
    assert mean_vis[order[-1]] > mean_vis[order[0]]
    assert np.corrcoef(s.log_weights, mean_vis)[0, 1] > 0.5


def test_runner_model_levels_weights(block_city: City) -> None:
    m = model(block_city, horizon=6)
    sit = Situation(2, np.array([(0.1, 0.5), (0.1, 0.5), (0.1, 0.5)]))
    naive = m.runner(sit, 0, 20, np.random.default_rng(1))
    assert np.all(naive.log_weights == 0) and naive.imagined_chasers is None
    smarter = m.runner(sit, 1, 20, np.random.default_rng(1))
    assert smarter.imagined_chasers is not None
    # the imagined chasers share the observed past
    np.testing.assert_array_equal(
        smarter.imagined_chasers[:, 0, :3], np.broadcast_to(sit.chaser_past, (20, 3, 2))
    )
    assert smarter.imagined_chasers.shape == (20, 1, 7, 2)  # M = inner_M = 1 per sample
    assert np.all(smarter.log_weights <= 0)
    expect = -m.visible_counts(smarter.imagined_chasers[:, 0], smarter.paths, 0)
    np.testing.assert_allclose(smarter.log_weights, expect)


def test_condition_undetected_zeroes_runners_seen_in_the_past(block_city: City) -> None:
    m = model(block_city, horizon=6, condition_undetected=True)
    # the chaser stood at SW for 3 steps: runners starting at SW or walking past are seen
    sit = Situation(2, np.array([(0.1, 0.1)] * 3))
    s = m.chaser(sit, level=1, n=30, L=8, rng=np.random.default_rng(2))
    assert s.runners is not None
    seen = m.visible_counts(sit.chaser_past, s.runners.paths[..., :3, :], 0) > 0
    assert seen.any() and (~seen).any()
    assert np.all(np.isneginf(s.runners.log_weights[seen]))
    assert np.all(np.isfinite(s.runners.log_weights[~seen]))


def test_runner_goal_differs_from_known_start(block_city: City) -> None:
    m = model(block_city, horizon=30)
    sit = Situation(0, np.array([(0.5, 0.1)]), runner_start=np.array([0.1, 0.1]))
    r = m.runner(sit, 0, 200, np.random.default_rng(0))
    ends = r.paths[:, -1]
    assert not np.any(np.all(np.isclose(ends, (0.1, 0.1)), axis=1))
    assert len({tuple(e) for e in np.round(ends, 6)}) == 3


def test_config_validation(block_city: City) -> None:
    with pytest.raises(ValueError, match="alpha"):
        ModelConfig(alpha=float("nan"))
    with pytest.raises(ValueError, match="model_gaze"):
        ModelConfig(model_gaze="sideways")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="horizon"):
        PlanningModel(block_city, StraightSampler(), ModelConfig(), 0)
    with pytest.raises(ValueError, match="chaser_past"):
        Situation(3, np.zeros((2, 2)))


def test_landmark_path_bank_is_deterministic_and_used(block_city: City, tmp_path) -> None:  # noqa: ANN001
    from planners.models import LandmarkPathBank

    sampler = StraightSampler()
    bank = LandmarkPathBank.build(block_city, sampler, horizon=5, size=3, seed=1)
    again = LandmarkPathBank.build(block_city, sampler, horizon=5, size=3, seed=1)
    np.testing.assert_array_equal(bank.paths, again.paths)
    assert bank.paths.shape == (4, 4, 3, 6, 2)
    bank.save(str(tmp_path / "bank.npz"))
    np.testing.assert_array_equal(
        LandmarkPathBank.load(str(tmp_path / "bank.npz")).paths, bank.paths
    )
    m = PlanningModel(block_city, sampler, ModelConfig(), 5, bank)
    sit = Situation(0, np.array([(0.5, 0.1)]))
    r = m.naive_runner(sit, 50, np.random.default_rng(0))
    flat = bank.paths.reshape(-1, 6, 2)
    for p in r.paths:  # every runner path is one of the bank's
        assert np.any(np.all(flat == p, axis=(1, 2)))
    with pytest.raises(ValueError, match="horizon"):
        PlanningModel(block_city, sampler, ModelConfig(), 7, bank)


# -- the runner's risk estimator over M imagined chasers (issue 11) ------------------------------
def _enumerated_chasers(m: PlanningModel, sit: Situation) -> np.ndarray:
    """The level-0 chaser's whole support: one straight plan to each of the 4 landmarks, each
    with probability 1/4 (StraightSampler is deterministic)."""
    goals = m.city.landmark_xy
    plans = m.sampler.sample_many(
        np.broadcast_to(sit.chaser_position, goals.shape), goals, m.horizon - sit.t + 1, None
    )
    past = np.broadcast_to(sit.chaser_past[:-1], (len(goals), sit.t, 2))
    return np.concatenate([past, plans], axis=1)


def _risk_case(block_city: City) -> tuple[PlanningModel, Situation, np.ndarray, np.ndarray]:
    m = model(block_city, horizon=8, alpha=0.8)
    sit = Situation(0, np.array([(0.1, 0.5)]))
    runner = np.linspace((0.9, 0.1), (0.9, 0.9), 9)  # along the east side
    chasers = _enumerated_chasers(m, sit)  # (4, 9, 2)
    per_chaser = np.exp(-0.8 * m.visible_counts(chasers, runner[None], 0))  # (4,)
    return m, sit, runner, per_chaser


def test_risk_estimator_on_the_enumerated_chasers_is_log_mean_exp(block_city: City) -> None:
    m, sit, runner, per_chaser = _risk_case(block_city)
    assert len(set(per_chaser.tolist())) > 1  # the chasers see the runner differently
    chasers = _enumerated_chasers(m, sit)
    got = m.risk_log_weights(runner[None], chasers[None], np.zeros((1, 4)))
    exact = np.log(per_chaser.mean())  # the exact risk: mean over the chaser's support
    assert got[0] == pytest.approx(exact, rel=1e-12)
    assert got[0] > np.mean(np.log(per_chaser)) + 1e-6  # not a mean of logs (Jensen)
    # with weighted imagined chasers the weights multiply inside the mean
    lw = np.log([[0.5, 1.0, 2.0, 0.25]])
    got_w = m.risk_log_weights(runner[None], chasers[None], lw)
    assert got_w[0] == pytest.approx(np.log(np.mean(per_chaser * np.exp(lw[0]))), rel=1e-12)


@pytest.mark.parametrize("M", [1, 3])
def test_risk_estimate_is_unbiased_for_the_exact_mean(block_city: City, M: int) -> None:
    """exp(estimate) with M random level-0 chasers averages to the exact mean over the four
    enumerable chasers; tolerance 5 standard errors from the exact variance."""
    m, sit, runner, per_chaser = _risk_case(block_city)
    reps = 4000
    est = m.runner_risk(sit, np.repeat(runner[None], reps, axis=0), 0, M, np.random.default_rng(7))
    assert est.imagined_chasers is not None and est.imagined_log_weights is not None
    assert est.imagined_chasers.shape == (reps, M, 9, 2)
    assert np.all(est.imagined_log_weights == 0)  # naive chasers weigh 1
    z = np.exp(est.log_weights)
    # the estimate's exact distribution: the mean of M i.i.d. uniform draws of per_chaser
    support = np.array([per_chaser[list(c)].mean() for c in product(range(4), repeat=M)])
    exact, var = support.mean(), support.var()
    assert exact == pytest.approx(per_chaser.mean())  # unbiased, by enumeration
    assert var == pytest.approx(per_chaser.var() / M)  # variance falls as 1/M
    assert abs(z.mean() - exact) < 5 * np.sqrt(var / reps)
    mu4 = np.mean((support - exact) ** 4)
    assert abs(z.var() - var) < 5 * np.sqrt((mu4 - var**2) / reps)
    if M == 1:  # one chaser: the estimate is one of the four exact terms
        assert np.all(np.isclose(z[:, None], per_chaser[None]).any(axis=1))


def test_risk_with_one_chaser_is_the_papers_weight_bit_for_bit(block_city: City) -> None:
    m = model(block_city, horizon=6)
    sit = Situation(1, np.array([(0.1, 0.5), (0.1, 0.45)]))
    r = m.runner(sit, 2, 10, np.random.default_rng(4))  # imagined chasers of level 1
    assert r.imagined_chasers is not None and r.imagined_log_weights is not None
    assert r.imagined_chasers.shape == (10, 1, 7, 2)
    old = m.runner_log_weights(r.paths, r.imagined_chasers[:, 0]) + r.imagined_log_weights[:, 0]
    np.testing.assert_array_equal(r.log_weights, old)


def test_chasers_model_of_the_runner_uses_inner_M(block_city: City) -> None:
    m = model(block_city, horizon=6, inner_M=3)
    sit = Situation(0, np.array([(0.1, 0.5)]))
    s = m.chaser(sit, level=2, n=4, L=5, rng=np.random.default_rng(5))
    assert s.runners is not None and s.runners.imagined_chasers is not None
    assert s.runners.imagined_chasers.shape == (4, 5, 3, 7, 2)
    flat = s.runners.imagined_chasers.reshape(20, 3, 7, 2)
    expect = m.risk_log_weights(
        s.runners.paths.reshape(20, 7, 2), flat, s.runners.imagined_log_weights.reshape(20, 3)
    )
    np.testing.assert_array_equal(s.runners.log_weights.reshape(20), expect)
    with pytest.raises(ValueError, match="inner_M"):
        ModelConfig(inner_M=0)


def test_models_are_samplers_of_the_inference_core(block_city: City) -> None:
    from planners.inference import importance_sample

    m = model(block_city, horizon=6)
    sit = Situation(0, np.array([(0.1, 0.5)]))
    a = importance_sample(m.chaser_sampler(sit, 1, 3), 5, np.random.default_rng(1))
    b = m.chaser(sit, 1, 5, 3, np.random.default_rng(1))
    np.testing.assert_array_equal(a.samples.paths, b.paths)
    np.testing.assert_array_equal(a.log_weights, b.log_weights)
    r = importance_sample(m.runner_sampler(sit, 1, M=2), 6, np.random.default_rng(2))
    assert r.samples.imagined_chasers.shape == (6, 2, 7, 2)
    assert r.log_z == pytest.approx(np.log(np.mean(np.exp(r.log_weights))))
