"""Tests for planners.inference: log-space reductions, resamplers, IS, nested IS and SMC.

Every stochastic test is seeded and its tolerance is derived from the sample size.  Unless
stated otherwise a check is "estimate within 5 standard errors of the exact value", where the
standard error comes from a variance computed exactly by enumerating the model; for a normal
approximation (CLT) the chance of a false failure is then about 6e-7 per check.
"""

from __future__ import annotations

import doctest
import inspect
import itertools
from typing import Any, NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import inference
from planners.inference import (
    RESAMPLERS,
    ImportanceResult,
    SMCStep,
    ess,
    get_resampler,
    importance_sample,
    log_mean_exp,
    log_sum_exp,
    multinomial_resample,
    normalized_weights,
    smc_step,
    stratified_resample,
    systematic_resample,
    take,
)

Z_SCORE = 5.0
RESAMPLER_NAMES = sorted(RESAMPLERS)


# --------------------------------------------------------------------------------------------
# log_sum_exp / log_mean_exp
# --------------------------------------------------------------------------------------------


def test_log_mean_exp_matches_direct_computation_on_moderate_values() -> None:
    a = np.random.default_rng(0).normal(0.0, 3.0, size=50)
    assert log_mean_exp(a) == pytest.approx(np.log(np.mean(np.exp(a))), rel=1e-12)
    assert log_sum_exp(a) == pytest.approx(np.log(np.sum(np.exp(a))), rel=1e-12)
    assert isinstance(log_mean_exp(a), float)


def test_log_mean_exp_with_huge_offsets_where_naive_exp_overflows() -> None:
    a = np.random.default_rng(1).normal(0.0, 3.0, size=50)
    with np.errstate(over="ignore"):
        assert np.isinf(np.log(np.mean(np.exp(a + 1e3))))  # the naive formula fails ...
    assert log_mean_exp(a + 1e3) == pytest.approx(log_mean_exp(a) + 1e3, rel=1e-14)  # ... we don't
    assert log_mean_exp(a - 1e3) == pytest.approx(log_mean_exp(a) - 1e3, rel=1e-14)
    assert log_sum_exp([1e3, 1e3]) == pytest.approx(1e3 + np.log(2.0), rel=1e-15)


def test_log_mean_exp_all_and_mixed_neg_inf() -> None:
    with np.errstate(all="raise"):  # no floating-point warnings may be emitted
        assert log_mean_exp([-np.inf, -np.inf, -np.inf]) == -np.inf
        assert log_sum_exp([-np.inf]) == -np.inf
        assert log_sum_exp(np.array([], dtype=float)) == -np.inf
        assert log_mean_exp([0.0, -np.inf, -np.inf, -np.inf]) == pytest.approx(np.log(0.25))
        assert log_sum_exp([np.inf, 0.0, -np.inf]) == np.inf


def test_log_sum_exp_along_axis() -> None:
    a = np.array([[0.0, -np.inf, 1e3], [-np.inf, -np.inf, -np.inf]])
    with np.errstate(all="raise"):
        out = log_sum_exp(a, axis=1)
        lme = log_mean_exp(a, axis=1)
    assert out.shape == (2,)
    assert out[0] == pytest.approx(1e3)
    assert out[1] == -np.inf
    assert lme[0] == pytest.approx(1e3 - np.log(3.0))
    np.testing.assert_allclose(log_sum_exp(a[:1], axis=(0, 1)), 1e3)
    np.testing.assert_allclose(log_sum_exp(a, axis=0), [0.0, -np.inf, 1e3])


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-30.0, 30.0), min_size=1, max_size=20),
    st.floats(-1e4, 1e4),
)
def test_log_mean_exp_shift_equivariant(values: list[float], c: float) -> None:
    a = np.array(values)
    assert log_mean_exp(a + c) == pytest.approx(log_mean_exp(a) + c, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------------------------
# normalized weights and ESS
# --------------------------------------------------------------------------------------------


def test_normalized_weights_sum_to_one_and_keep_zeros() -> None:
    w = normalized_weights([1e3, 1e3 + np.log(3.0), -np.inf])
    np.testing.assert_allclose(w, [0.25, 0.75, 0.0])
    assert w.sum() == pytest.approx(1.0)
    assert w[2] == 0.0


def test_ess_equal_weights_is_n() -> None:
    assert ess(np.full(37, -4.2)) == pytest.approx(37.0)


def test_ess_single_nonzero_weight_is_one() -> None:
    log_w = np.full(10, -np.inf)
    log_w[3] = 5.0
    assert ess(log_w) == pytest.approx(1.0)
    assert ess(np.full(4, -np.inf)) == 0.0  # all-zero weights: nothing is effective


def test_ess_invariant_to_adding_a_constant() -> None:
    log_w = np.random.default_rng(2).normal(0.0, 2.0, size=100)
    expected = np.sum(np.exp(log_w)) ** 2 / np.sum(np.exp(2 * log_w))
    for c in (0.0, -1e3, 1e3):
        assert ess(log_w + c) == pytest.approx(expected, rel=1e-10)


# --------------------------------------------------------------------------------------------
# resamplers
# --------------------------------------------------------------------------------------------

RESAMPLE_W = np.array([0.05, 0.0, 0.3, 0.15, 0.5])
RESAMPLE_LOG_W = np.log(RESAMPLE_W, where=RESAMPLE_W > 0, out=np.full(5, -np.inf)) + 7.0


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
def test_resampler_counts_match_expected(name: str) -> None:
    # All three schemes are unbiased: E[count_i] = n w_i.  Over R independent calls the total
    # count has variance R * v_i, where v_i is the per-call variance.  For multinomial
    # v_i = n w_i (1 - w_i) exactly; stratified never exceeds it (Douc et al. 2005); systematic
    # counts are floor/ceil of n w_i, so v_i = f(1 - f) <= 1/4 with f = frac(n w_i).  Hence
    # v_i <= max(n w_i (1 - w_i), 1/4) for all of them and the CLT gives the tolerance below.
    resample = RESAMPLERS[name]
    rng = np.random.default_rng(3)
    n, reps = 13, 2000
    counts = np.zeros(RESAMPLE_W.size)
    for _ in range(reps):
        idx = resample(RESAMPLE_LOG_W, n, rng)
        assert idx.shape == (n,)
        assert idx.dtype.kind == "i"
        counts += np.bincount(idx, minlength=RESAMPLE_W.size)
    expected = reps * n * RESAMPLE_W
    var_bound = reps * np.maximum(n * RESAMPLE_W * (1 - RESAMPLE_W), 0.25)
    assert counts[1] == 0  # zero weight is never selected
    assert np.all(np.abs(counts - expected) < Z_SCORE * np.sqrt(var_bound))


@pytest.mark.parametrize("n", [1, 4, 13, 100])
def test_systematic_counts_within_floor_ceil(n: int) -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        counts = np.bincount(systematic_resample(RESAMPLE_LOG_W, n, rng), minlength=5)
        assert np.all(np.abs(counts - n * RESAMPLE_W) < 1 + 1e-9)


@pytest.mark.parametrize("n", [1, 4, 13, 100])
def test_stratified_counts_bounded(n: int) -> None:
    # Particle i's CDF interval, scaled by n, has length n w_i and meets at most
    # ceil(n w_i) + 1 strata, fully containing at least ceil(n w_i) - 1 of them (when n w_i is
    # not an integer), so each count is within 2 of n w_i; one stratum gets exactly one point.
    rng = np.random.default_rng(5)
    for _ in range(200):
        counts = np.bincount(stratified_resample(RESAMPLE_LOG_W, n, rng), minlength=5)
        assert counts.sum() == n
        assert np.all(np.abs(counts - n * RESAMPLE_W) < 2)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-20.0, 20.0), min_size=1, max_size=12),
    st.integers(1, 50),
    st.integers(0, 2**32 - 1),
)
def test_systematic_floor_ceil_property(log_w: list[float], n: int, seed: int) -> None:
    w = normalized_weights(log_w)
    counts = np.bincount(
        systematic_resample(log_w, n, np.random.default_rng(seed)), minlength=w.size
    )
    assert counts.sum() == n
    assert np.all(np.abs(counts - n * w) < 1 + 1e-9)


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
def test_resampler_determinism_and_seed_dependence(name: str) -> None:
    # Systematic output is a step function of its single uniform with <= 2n steps, so two
    # seeds collide with probability about 1/n; n = 1000 makes that negligible.
    resample = get_resampler(name)
    log_w = np.random.default_rng(6).normal(size=1000)
    a = resample(log_w, 1000, np.random.default_rng(7))
    b = resample(log_w, 1000, np.random.default_rng(7))
    c = resample(log_w, 1000, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_resampler_output_size_may_differ_from_input() -> None:
    rng = np.random.default_rng(9)
    for resample in RESAMPLERS.values():
        idx = resample(np.zeros(3), 10, rng)
        assert idx.shape == (10,)
        assert idx.min() >= 0 and idx.max() < 3


def test_get_resampler() -> None:
    assert get_resampler("systematic") is systematic_resample
    assert get_resampler(multinomial_resample) is multinomial_resample
    with pytest.raises(ValueError, match="unknown resampler 'bogus'.*multinomial"):
        get_resampler("bogus")
    with pytest.raises(TypeError):
        get_resampler(3)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# take
# --------------------------------------------------------------------------------------------


class _Indexable:
    def __init__(self, data: np.ndarray) -> None:
        self.data = data

    def __getitem__(self, idx: np.ndarray) -> _Indexable:
        return _Indexable(self.data[idx])


def test_take_collections() -> None:
    idx = np.array([2, 0, 2])
    arr = np.arange(12).reshape(3, 4)
    np.testing.assert_array_equal(take(arr, idx), arr[[2, 0, 2]])
    assert take(["a", "b", "c"], idx) == ["c", "a", "c"]
    assert take(("a", "b", "c"), idx) == ["c", "a", "c"]
    d = take({"pos": arr, "name": ["a", "b", "c"]}, idx)
    assert isinstance(d, dict)
    np.testing.assert_array_equal(d["pos"], arr[[2, 0, 2]])
    assert d["name"] == ["c", "a", "c"]
    np.testing.assert_array_equal(take(_Indexable(np.arange(3)), idx).data, [2, 0, 2])
    with pytest.raises(ValueError, match="1-D integer"):
        take(arr, np.array([0.5]))


class _Record(NamedTuple):
    x: np.ndarray
    y: np.ndarray
    extra: np.ndarray | None


def test_take_and_count_namedtuple_records() -> None:
    """A NamedTuple of per-particle arrays (the models' samples) is one particle collection."""
    rec = _Record(np.arange(3.0), np.arange(6).reshape(3, 2), None)
    got = take(rec, np.array([2, 2, 0]))
    assert isinstance(got, _Record) and got.extra is None
    np.testing.assert_array_equal(got.y, [[4, 5], [4, 5], [0, 1]])
    step = smc_step(
        rec, lambda p, rng: (p, np.array([0.0, -np.inf, 0.0])), np.random.default_rng(0)
    )
    assert set(step.ancestors.tolist()) <= {0, 2}
    with pytest.raises(ValueError, match="3 particles but 2 log weights"):
        smc_step(rec, lambda p, rng: (p, np.zeros(2)), np.random.default_rng(0))


def test_resamplers_share_one_contract_docstring() -> None:
    for resample in RESAMPLERS.values():
        assert resample.__doc__ is not None
        assert resample.__doc__.endswith(inference._RESAMPLER_DOC)
        assert list(inspect.signature(resample).parameters) == ["log_w", "n", "rng"]


# --------------------------------------------------------------------------------------------
# importance sampling against exact enumeration
# --------------------------------------------------------------------------------------------

PRIOR = np.array([0.3, 0.25, 0.2, 0.1, 0.1, 0.05])
LOG_LIK = np.array([-1.0, 0.5, 1.0, -0.5, 2.0, 0.0])
Z_EXACT = float(np.sum(PRIOR * np.exp(LOG_LIK)))
POSTERIOR = PRIOR * np.exp(LOG_LIK) / Z_EXACT


def _discrete_sampler(q: np.ndarray) -> inference.Sampler:
    """Sample x ~ q, weight p(x) exp(r(x)) / q(x)."""

    def sampler(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        x = rng.choice(q.size, size=n, p=q)
        return x, np.log(PRIOR[x]) - np.log(q[x]) + LOG_LIK[x]

    return sampler


@pytest.mark.parametrize(
    "q", [PRIOR, np.full(6, 1 / 6), np.array([0.05, 0.1, 0.2, 0.15, 0.4, 0.1])]
)
def test_importance_sampling_matches_enumeration(q: np.ndarray) -> None:
    n = 20000
    res = importance_sample(_discrete_sampler(q), n, np.random.default_rng(10))
    assert isinstance(res, ImportanceResult)
    assert res.log_weights.shape == (n,)
    assert 1.0 <= res.ess <= n

    # Z-hat = mean of n i.i.d. weights w = p l / q, so Var(Z-hat) = Var_q(w) / n, enumerable.
    w = PRIOR * np.exp(LOG_LIK) / q
    var_w = float(np.sum(q * w**2) - Z_EXACT**2)
    se_z = np.sqrt(var_w / n)
    assert abs(np.exp(res.log_z) - Z_EXACT) < Z_SCORE * se_z
    # Delta method: sd(log Z-hat) ~= sd(Z-hat) / Z.
    assert abs(res.log_z - np.log(Z_EXACT)) < Z_SCORE * se_z / Z_EXACT + 1e-12

    # Self-normalised posterior P(x=k): delta method gives asymptotic variance
    # E_q[w^2 (1[x=k] - pi_k)^2] / (n Z^2); its O(1/n) bias is negligible at this n.
    post_hat = np.bincount(res.samples, weights=normalized_weights(res.log_weights), minlength=6)
    for k in range(6):
        indicator = (np.arange(6) == k).astype(float)
        avar = np.sum(q * w**2 * (indicator - POSTERIOR[k]) ** 2) / Z_EXACT**2
        assert abs(post_hat[k] - POSTERIOR[k]) < Z_SCORE * np.sqrt(avar / n)


def test_importance_sample_zero_weights_give_neg_inf_log_z() -> None:
    def sampler(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        return rng.random(n), np.full(n, -np.inf)

    res = importance_sample(sampler, 5, np.random.default_rng(11))
    assert res.log_z == -np.inf
    assert res.ess == 0.0


# --------------------------------------------------------------------------------------------
# nested importance sampling (the paper's unbiasedness claim)
# --------------------------------------------------------------------------------------------

# Outer y in {0, 1} with prior P_Y; inner z | y in {0..3} with P_Z[y]; likelihood exp(R[y, z]).
P_Y = np.array([0.4, 0.6])
P_Z = np.array([[0.1, 0.2, 0.3, 0.4], [0.25, 0.25, 0.25, 0.25]])
R = np.array([[-3.0, -1.0, 0.0, 1.0], [-2.0, 0.5, 1.5, -4.0]])
CDF_Z = np.cumsum(P_Z, axis=1)
CDF_Z[:, -1] = 1.0
Z_Y = np.sum(P_Z * np.exp(R), axis=1)  # p(data | y)
Z_NESTED = float(np.sum(P_Y * Z_Y))


def _nested_moments(m: int, geometric: bool) -> tuple[float, float]:
    """Exact mean and variance of one outer sample's weight, by enumerating (y, z_1..z_m).

    ``geometric=False`` is the correct inner weight mean_j l(y, z_j) (= exp of the inner log Z);
    ``geometric=True`` is the wrong exp(mean_j log l(y, z_j)) (a mean of log weights).
    """
    mean = second = 0.0
    for y in range(2):
        for zs in itertools.product(range(4), repeat=m):
            prob = P_Y[y] * np.prod(P_Z[y, list(zs)])
            r = R[y, list(zs)]
            val = np.exp(np.mean(r)) if geometric else np.mean(np.exp(r))
            mean += prob * val
            second += prob * val**2
    return mean, second - mean**2


@pytest.mark.parametrize("m", [1, 4])
def test_nested_importance_sampling_is_unbiased(m: int) -> None:
    n_outer, reps = 20, 500
    rng = np.random.default_rng(12 + m)
    wrong_log_w: list[float] = []

    def inner_sampler(y: int) -> inference.Sampler:
        def sampler(k: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
            z = np.searchsorted(CDF_Z[y], rng.random(k), side="right")  # z ~ P_Z[y]
            return z, R[y, z]

        return sampler

    def outer_sampler(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        ys = rng.choice(2, size=n, p=P_Y)
        log_w = np.empty(n)
        for i, y in enumerate(ys):
            inner = importance_sample(inner_sampler(int(y)), m, rng)
            log_w[i] = inner.log_z  # correct: log of the inner unbiased Z-hat
            wrong_log_w.append(float(np.mean(inner.log_weights)))  # wrong: mean of logs
        return ys, log_w

    z_hats = np.array(
        [np.exp(importance_sample(outer_sampler, n_outer, rng).log_z) for _ in range(reps)]
    )

    # Each Z-hat is a mean of n_outer i.i.d. outer weights, so the grand mean is a mean of
    # N = n_outer * reps i.i.d. weights with the exactly enumerated variance:
    # Var = E_y[Var_z(l | y) / m] + Var_y(p(data | y)).
    total = n_outer * reps
    mean_ok, var_ok = _nested_moments(m, geometric=False)
    assert mean_ok == pytest.approx(Z_NESTED)  # enumeration confirms unbiasedness exactly
    tol = Z_SCORE * np.sqrt(var_ok / total)
    assert abs(z_hats.mean() - Z_NESTED) < tol

    mean_bad, var_bad = _nested_moments(m, geometric=True)
    wrong_mean = float(np.mean(np.exp(wrong_log_w)))
    if m == 1:
        # With one inner sample the two weights coincide; nothing to distinguish.
        assert mean_bad == pytest.approx(Z_NESTED)
    else:
        # Jensen: exp(mean log l) <= mean l, strictly here.  The gap exceeds both estimators'
        # 5-SE bands, so this test would catch an implementation that averaged log weights.
        tol_bad = Z_SCORE * np.sqrt(var_bad / total)
        assert Z_NESTED - mean_bad > tol + tol_bad
        assert abs(wrong_mean - mean_bad) < tol_bad
        assert abs(wrong_mean - Z_NESTED) > tol


# --------------------------------------------------------------------------------------------
# SMC on a discrete HMM with an exact forward-algorithm likelihood
# --------------------------------------------------------------------------------------------

HMM_INIT = np.array([0.5, 0.3, 0.2])
HMM_TRANS = np.array([[0.8, 0.15, 0.05], [0.1, 0.7, 0.2], [0.2, 0.2, 0.6]])
HMM_EMIT = np.array([[0.7, 0.2, 0.1], [0.1, 0.6, 0.3], [0.2, 0.2, 0.6]])
HMM_OBS = np.array([0, 2, 1, 1, 2])


def _forward_log_z() -> float:
    alpha = HMM_INIT * HMM_EMIT[:, HMM_OBS[0]]
    for y in HMM_OBS[1:]:
        alpha = (alpha @ HMM_TRANS) * HMM_EMIT[:, y]
    return float(np.log(alpha.sum()))


def _hmm_propose(paths: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Bootstrap proposal: extend each path by x_t ~ p(x_t | x_{t-1}), weight p(y_t | x_t)."""
    n, t = paths.shape
    probs = HMM_INIT[None, :].repeat(n, axis=0) if t == 0 else HMM_TRANS[paths[:, -1]]
    u = rng.random((n, 1))
    x = np.minimum((u > np.cumsum(probs, axis=1)).sum(axis=1), 2)
    return np.column_stack([paths, x]), np.log(HMM_EMIT[x, HMM_OBS[t]])


def _run_smc(
    particles: np.ndarray, n_steps: int, rng: np.random.Generator, resampler: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n_steps`` SMC steps of the HMM: final particles, per-step log Z and ESS."""
    log_zs, esss = np.empty(n_steps), np.empty(n_steps)
    for t in range(n_steps):
        step = smc_step(particles, _hmm_propose, rng, resampler=resampler)
        particles, log_zs[t], esss[t] = step.particles, step.log_z, step.ess
    return particles, log_zs, esss


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
def test_smc_marginal_likelihood_is_unbiased(name: str) -> None:
    # SMC's Z-hat is unbiased (Del Moral 2004) for any resampler that is unbiased.  Its variance
    # has no closed form, so the tolerance uses the CLT with the sample variance of the R
    # replicate Z-hats: mean within 5 estimated SEs; with R = 300 the SE estimate itself is
    # accurate to ~4%, which does not change the false-failure rate materially.
    n, reps = 30, 300
    z_exact = np.exp(_forward_log_z())
    rng = np.random.default_rng(20)
    z_hats = np.empty(reps)
    for i in range(reps):
        _, log_zs, _ = _run_smc(np.zeros((n, 0), dtype=int), len(HMM_OBS), rng, name)
        z_hats[i] = np.exp(np.sum(log_zs))
    se = z_hats.std(ddof=1) / np.sqrt(reps)
    assert se > 0
    assert abs(z_hats.mean() - z_exact) < Z_SCORE * se
    # And the estimator is informative: the relative SE is small at this budget.
    assert se / z_exact < 0.02


def test_repeated_smc_steps_shapes_and_determinism() -> None:
    n = 40
    init = np.zeros((n, 0), dtype=int)
    a = _run_smc(init, len(HMM_OBS), np.random.default_rng(21), "systematic")
    b = _run_smc(init, len(HMM_OBS), np.random.default_rng(21), "systematic")
    c = _run_smc(init, len(HMM_OBS), np.random.default_rng(22), "systematic")
    assert a[0].shape == (n, len(HMM_OBS))
    assert np.all((a[2] >= 1) & (a[2] <= n))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_smc_step_fields() -> None:
    rng = np.random.default_rng(23)
    paths = np.zeros((25, 0), dtype=int)
    proposed: dict[str, Any] = {}

    def propose(p: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        new, log_w = _hmm_propose(p, rng)
        proposed["paths"], proposed["log_w"] = new, log_w
        return new, log_w

    step = smc_step(paths, propose, rng, resampler="stratified")
    assert isinstance(step, SMCStep)
    assert step.resampled
    assert step.particles.shape == (25, 1)
    assert step.ancestors.shape == (25,)
    np.testing.assert_array_equal(step.log_weights, proposed["log_w"])
    np.testing.assert_array_equal(step.particles, proposed["paths"][step.ancestors])
    assert step.log_z == pytest.approx(log_mean_exp(proposed["log_w"]))
    assert step.ess == pytest.approx(ess(proposed["log_w"]))

    bigger = smc_step(paths, _hmm_propose, rng, n=60)
    assert bigger.particles.shape == (60, 1)
    assert bigger.log_weights.shape == (25,)
    assert bigger.ancestors.max() < 25


def test_smc_step_with_dict_particles() -> None:
    def propose(p: dict[str, Any], rng: np.random.Generator) -> tuple[dict[str, Any], np.ndarray]:
        x = p["x"] + rng.normal(size=p["x"].shape)
        return {"x": x, "tag": list(p["tag"])}, -0.5 * x**2

    particles: dict[str, Any] = {"x": np.zeros(8), "tag": list("abcdefgh")}
    step = smc_step(particles, propose, np.random.default_rng(24), resampler="systematic")
    assert step.particles["x"].shape == (8,)
    assert step.particles["tag"] == [particles["tag"][i] for i in step.ancestors]


def test_smc_step_collapse_keeps_particles() -> None:
    def propose(p: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        return p + 1.0, np.full(p.shape[0], -np.inf)

    step = smc_step(np.arange(4.0), propose, np.random.default_rng(25))
    assert step.log_z == -np.inf
    assert step.ess == 0.0
    assert not step.resampled
    np.testing.assert_array_equal(step.ancestors, np.arange(4))
    np.testing.assert_array_equal(step.particles, np.arange(4.0) + 1.0)
    np.testing.assert_array_equal(step.proposed, np.arange(4.0) + 1.0)


# --------------------------------------------------------------------------------------------
# bad inputs
# --------------------------------------------------------------------------------------------


def test_nan_input_raises() -> None:
    with pytest.raises(ValueError, match="NaN"):
        log_sum_exp([0.0, np.nan])
    with pytest.raises(ValueError, match="NaN"):
        log_mean_exp([np.nan])
    with pytest.raises(ValueError, match="NaN"):
        normalized_weights([0.0, np.nan])
    with pytest.raises(ValueError, match="NaN"):
        ess([np.nan, 1.0])


def test_bad_log_weights_raise() -> None:
    with pytest.raises(ValueError, match="1-D"):
        normalized_weights(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="1-D"):
        ess(0.0)
    with pytest.raises(ValueError, match="empty"):
        normalized_weights([])
    with pytest.raises(ValueError, match="all 3 log weights are -inf"):
        normalized_weights([-np.inf] * 3)
    with pytest.raises(ValueError, match=r"\+inf"):
        normalized_weights([0.0, np.inf])
    with pytest.raises(ValueError, match="real numbers"):
        normalized_weights(["a", "b"])
    with pytest.raises(ValueError, match="zero entries"):
        log_mean_exp([])
    with pytest.raises(ValueError, match="-inf"):
        multinomial_resample([-np.inf, -np.inf], 2, np.random.default_rng(0))


@pytest.mark.parametrize("name", RESAMPLER_NAMES)
def test_bad_n_raises(name: str) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n must be >= 1, got 0"):
        RESAMPLERS[name](np.zeros(3), 0, rng)
    with pytest.raises(TypeError, match="integer"):
        RESAMPLERS[name](np.zeros(3), 2.5, rng)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Generator"):
        RESAMPLERS[name](np.zeros(3), 2, np.random)  # type: ignore[arg-type]


def test_sampler_and_proposal_output_validated() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n must be >= 1"):
        importance_sample(_discrete_sampler(PRIOR), 0, rng)
    with pytest.raises(ValueError, match="asked for 5 samples but returned 4"):
        importance_sample(lambda n, rng: (np.zeros(n), np.zeros(n - 1)), 5, rng)
    with pytest.raises(ValueError, match="4 particles but 5 log weights"):
        importance_sample(lambda n, rng: (np.zeros(n - 1), np.zeros(n)), 5, rng)
    with pytest.raises(ValueError, match="NaN"):
        importance_sample(lambda n, rng: (np.zeros(n), np.full(n, np.nan)), 5, rng)
    with pytest.raises(ValueError, match="3 particles but 2 log weights"):
        smc_step(np.zeros(3), lambda p, rng: (p, np.zeros(2)), rng)
    with pytest.raises(ValueError, match="1-D"):
        smc_step(np.zeros(3), lambda p, rng: (p, np.zeros((3, 1))), rng)
    with pytest.raises(ValueError, match="n must be >= 1"):
        smc_step(np.zeros(3), lambda p, rng: (p, np.zeros(3)), rng, n=0)
    with pytest.raises(ValueError, match="resampler must return"):
        smc_step(
            np.zeros(3),
            lambda p, rng: (p, np.zeros(3)),
            rng,
            resampler=lambda lw, n, rng: np.arange(5),
        )


def test_docstring_examples() -> None:
    result = doctest.testmod(inference, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0
