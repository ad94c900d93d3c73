"""Log-space importance sampling and sequential Monte Carlo (SMC).

This module is the model-agnostic inference core of the planners.  It knows nothing about
chasers, runners or maps: a model enters only through two kinds of callables,

* a :data:`Sampler` ``(n, rng) -> (samples, log_weights)`` for importance sampling (the nested
  models of :mod:`planners.models` are samplers, and nest by passing samplers), and
* a :data:`Proposal` ``(particles, rng) -> (new_particles, incremental_log_weights)`` for one
  SMC step (the agents of :mod:`planners.agents` decide through :func:`smc_step`).

Design rules (after BlackJAX ``smc/base.py``, ``smc/resampling.py``, ``smc/ess.py`` and
NumPyro):

* **Weights live in log space.**  Likelihoods of long trajectories under- and overflow
  ``float64`` long before they become uninformative, so every function takes and returns
  log weights and only exponentiates after subtracting the maximum.  ``-inf`` is a legal log
  weight (a particle with zero weight); ``NaN`` and ``+inf`` are rejected with a
  ``ValueError`` because they always signal a bug in the model's likelihood.
* **Every inference returns log Z**, the log of an *unbiased* estimate of the normalising
  constant ``Z``.  This is what makes nesting work (Seaman, van de Meent & Wingate, 2018): an
  inner importance sampler's ``Z``-hat may be used as the weight of an outer sample, and the
  outer estimate is still unbiased for *any* number of inner samples.  The estimate is
  ``log_mean_exp`` of the weights -- never the mean of the log weights, which is biased low
  (Jensen's inequality).
* **Pure functions with explicit randomness.**  Every random function takes a
  :class:`numpy.random.Generator` as its argument named ``rng``, the last positional one (the
  project's rule); nothing touches the global ``np.random`` state, so runs are reproducible
  and independent streams can be spawned.
* **Resamplers** have the signature ``(log_w, n, rng) -> indices`` and return ancestor
  indices, so the caller decides how to index its particle collection (see :func:`take`).
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple, overload

import numpy as np
import numpy.typing as npt

from planners.streams import ChunkedGenerator, Rng

__all__ = [
    "FloatArray",
    "IntArray",
    "Sampler",
    "Proposal",
    "Resampler",
    "log_sum_exp",
    "log_mean_exp",
    "normalized_weights",
    "ess",
    "multinomial_resample",
    "systematic_resample",
    "stratified_resample",
    "RESAMPLERS",
    "get_resampler",
    "take",
    "ImportanceResult",
    "importance_sample",
    "SMCStep",
    "smc_step",
]

FloatArray = npt.NDArray[np.float64]
"""A ``float64`` array (log weights, ESS traces)."""

IntArray = npt.NDArray[np.intp]
"""An index array (ancestor indices returned by resamplers)."""

Sampler = Callable[[int, Rng], tuple[Any, npt.ArrayLike]]
"""``sampler(n, rng) -> (samples, log_weights)``: draw ``n`` weighted samples (``rng`` a
``Generator``, or a :class:`~planners.streams.ChunkedGenerator` for a sampler that supports one).

``samples`` is any particle collection accepted by :func:`take` and ``log_weights`` a 1-D array
of length ``n`` with ``log p(x, data) - log q(x)`` for each sample.
"""

Proposal = Callable[[Any, np.random.Generator], tuple[Any, npt.ArrayLike]]
"""``propose(particles, rng) -> (new_particles, incremental_log_weights)``: one SMC move.

Extends or moves every particle and returns its incremental log weight.  It should return a
new collection rather than mutate ``particles`` in place: after resampling several particles
may be the same Python object (see :func:`take`).
"""

Resampler = Callable[[npt.ArrayLike, int, np.random.Generator], IntArray]
"""``resampler(log_w, n, rng) -> indices``: draw ``n`` ancestor indices in ``[0, len(log_w))``."""


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _as_float_array(x: npt.ArrayLike, name: str) -> FloatArray:
    """Convert ``x`` to a ``float64`` array, rejecting non-real dtypes (callers check NaN)."""
    arr = np.asarray(x)
    if arr.dtype == np.float64:
        return arr
    if arr.dtype.kind not in "iufO":
        raise ValueError(f"{name} must contain real numbers, got dtype {arr.dtype}")
    try:
        return arr.astype(np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must contain real numbers: {exc}") from exc


def _nan_error(arr: FloatArray, name: str) -> ValueError:
    """Describe where the NaNs are: a NaN weight never has a sensible meaning, it is a bug."""
    nan = np.isnan(arr)
    first = int(np.flatnonzero(nan)[0])
    return ValueError(
        f"{name} contains NaN ({int(nan.sum())} of {arr.size} entries, first at flat index "
        f"{first}); a NaN log weight means the likelihood computation failed "
        "(e.g. inf - inf or 0 * log 0)"
    )


def _check_log_weights(log_w: npt.ArrayLike, name: str = "log_w") -> tuple[FloatArray, float]:
    """Validate 1-D, non-empty, finite-or-``-inf`` log weights; return them and their maximum.

    One ``max`` pass does all the value checks, which keeps the per-call overhead of nested
    samplers small: NaN propagates through ``max``, ``+inf`` is the maximum when present, and
    a maximum of ``-inf`` means every weight is zero (legal; callers decide what it means).
    """
    out = _as_float_array(log_w, name)
    if out.ndim != 1:
        raise ValueError(f"{name} must be 1-D (one log weight per particle), got shape {out.shape}")
    if out.size == 0:
        raise ValueError(f"{name} is empty: at least one particle is needed")
    m = float(out.max())
    if math.isnan(m):
        raise _nan_error(out, name)
    if m == math.inf:
        first = int(np.flatnonzero(np.isposinf(out))[0])
        raise ValueError(
            f"{name} contains +inf (first at index {first}); log weights must be finite or -inf "
            "(zero weight)"
        )
    return out, m


def _shifted_weights(log_w: FloatArray, m: float) -> FloatArray:
    """``exp(log_w - m)`` for a finite maximum ``m``.

    The largest weight becomes exactly 1, so sums cannot overflow; weights below ~1e-308 of
    the largest underflow to 0, which is their correct ``float64`` value (hence no warning).
    """
    with np.errstate(under="ignore"):
        return np.exp(log_w - m)


def _log_z_and_ess(log_w: FloatArray, m: float) -> tuple[float, float]:
    """``(log_mean_exp(log_w), ess(log_w))`` from a single exponentiation."""
    if m == -math.inf:
        return -math.inf, 0.0
    with np.errstate(under="ignore"):  # see _shifted_weights
        w = np.exp(log_w - m)
        s1 = float(w.sum())
        s2 = float(w @ w)
    n = log_w.size
    log_z = m + math.log(s1) - math.log(n)
    return log_z, min(max(s1 * s1 / s2, 1.0), float(n))


def _check_n(n: object, name: str = "n") -> int:
    """Return ``n`` as a Python ``int`` after checking it is an integer >= 1."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(n).__name__} {n!r}")
    if n < 1:
        raise ValueError(f"{name} must be >= 1, got {n}")
    return int(n)


def _check_rng(rng: object, chunked: bool = False) -> None:
    """Insist on an explicit ``Generator`` (or, where ``chunked``, a
    :class:`~planners.streams.ChunkedGenerator`) so no code path falls back to global random
    state."""
    if not isinstance(rng, np.random.Generator) and not (
        chunked and isinstance(rng, ChunkedGenerator)
    ):
        raise TypeError(
            f"rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )


def _is_record(particles: Any) -> bool:
    """A NamedTuple of per-particle fields (structure of arrays), e.g. the models' samples."""
    return isinstance(particles, tuple) and hasattr(particles, "_fields")


def _num_particles(particles: Any) -> int | None:
    """Number of particles in a collection, or ``None`` when it cannot be determined."""
    if _is_record(particles):
        particles = {k: v for k, v in particles._asdict().items() if v is not None}
    if isinstance(particles, np.ndarray):
        if particles.ndim == 0:
            raise ValueError("a 0-d array is not a particle collection (need a leading axis)")
        return int(particles.shape[0])
    if isinstance(particles, Mapping):
        lengths = {key: _num_particles(value) for key, value in particles.items()}
        known = {length for length in lengths.values() if length is not None}
        if len(known) > 1:
            raise ValueError(f"particle dict has fields of different lengths: {lengths}")
        return known.pop() if known else None
    try:
        return len(particles)
    except TypeError:
        return None


def _check_count(particles: Any, n: int, what: str) -> None:
    count = _num_particles(particles)
    if count is not None and count != n:
        raise ValueError(f"{what}: {count} particles but {n} log weights")


# --------------------------------------------------------------------------------------------
# log-space reductions
# --------------------------------------------------------------------------------------------


@overload
def log_sum_exp(log_w: npt.ArrayLike, axis: None = None) -> float: ...
@overload
def log_sum_exp(log_w: npt.ArrayLike, axis: int | tuple[int, ...]) -> FloatArray: ...
def log_sum_exp(
    log_w: npt.ArrayLike, axis: int | tuple[int, ...] | None = None
) -> float | FloatArray:
    """Compute ``log(sum(exp(log_w)))`` without overflow or underflow.

    The maximum is subtracted before exponentiating, so values like ``1e3`` (where ``exp``
    overflows) or ``-1e3`` (where it underflows to 0) are handled exactly.

    Parameters
    ----------
    log_w : array_like
        Log values; ``-inf`` (zero) and ``+inf`` are allowed, NaN is not.
    axis : int or tuple of int, optional
        Axis or axes to reduce over; ``None`` (default) reduces over all entries.

    Returns
    -------
    float or ndarray
        A Python ``float`` when ``axis`` is ``None``, else an array with ``axis`` removed.
        A slice that is all ``-inf`` (or empty) gives ``-inf``, a slice containing ``+inf``
        gives ``+inf``; neither emits a warning.

    Raises
    ------
    ValueError
        If ``log_w`` contains NaN or non-real values.
    """
    a = _as_float_array(log_w, "log_w")
    if axis is None:
        if a.size == 0:
            return -math.inf
        m = float(a.max())
        if math.isnan(m):
            raise _nan_error(a, "log_w")
        if math.isinf(m):
            return m
        return m + math.log(float(np.sum(_shifted_weights(a, m))))
    if np.isnan(a).any():
        raise _nan_error(a, "log_w")
    mx = np.max(a, axis=axis, keepdims=True, initial=-np.inf)
    finite = np.isfinite(mx)
    shift = np.where(finite, mx, 0.0)
    # Only slices whose maximum is +-inf can warn (exp overflow, log(0)) and underflow to 0 is
    # exact in float64; those slices' results are replaced by the maximum itself just below,
    # so silencing numpy here hides nothing.
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        total = np.log(np.sum(np.exp(a - shift), axis=axis, keepdims=True)) + shift
    total = np.where(finite, total, mx)
    return np.asarray(np.squeeze(total, axis=axis), dtype=np.float64)


@overload
def log_mean_exp(log_w: npt.ArrayLike, axis: None = None) -> float: ...
@overload
def log_mean_exp(log_w: npt.ArrayLike, axis: int | tuple[int, ...]) -> FloatArray: ...
def log_mean_exp(
    log_w: npt.ArrayLike, axis: int | tuple[int, ...] | None = None
) -> float | FloatArray:
    """Compute ``log(mean(exp(log_w)))`` stably: the log of an importance-sampling Z estimate.

    This (not ``mean(log_w)``) is the quantity whose exponential is an unbiased estimate of
    ``Z``; averaging log weights instead would underestimate ``Z`` by Jensen's inequality.

    Parameters
    ----------
    log_w : array_like
        Log weights; ``-inf`` and ``+inf`` are allowed, NaN is not.
    axis : int or tuple of int, optional
        Axis or axes to average over; ``None`` (default) averages over all entries.

    Returns
    -------
    float or ndarray
        ``log_sum_exp(log_w, axis) - log(count)``; all ``-inf`` gives ``-inf``.

    Raises
    ------
    ValueError
        If ``log_w`` contains NaN, or the reduction is over zero entries (the mean of no
        weights is undefined).
    """
    a = _as_float_array(log_w, "log_w")
    if axis is None:
        count = a.size
    else:
        axes = axis if isinstance(axis, tuple) else (int(axis),)
        count = int(np.prod([a.shape[ax] for ax in axes]))
    if count == 0:
        raise ValueError("log_mean_exp over zero entries is undefined (mean of no weights)")
    if axis is None:
        return log_sum_exp(a) - math.log(count)
    return log_sum_exp(a, axis=axis) - np.log(count)


def normalized_weights(log_w: npt.ArrayLike) -> FloatArray:
    """Turn log weights into probabilities that sum to 1.

    Parameters
    ----------
    log_w : array_like
        1-D log weights, finite or ``-inf``.

    Returns
    -------
    ndarray
        ``exp(log_w - log_sum_exp(log_w))``, 1-D ``float64``; ``-inf`` entries get exactly 0.

    Raises
    ------
    ValueError
        If ``log_w`` is empty, not 1-D, contains NaN or ``+inf``, or is all ``-inf`` (every
        particle has zero weight, so there is no distribution to normalise).
    """
    lw, m = _check_log_weights(log_w)
    if m == -math.inf:
        raise ValueError(
            f"all {lw.size} log weights are -inf: every particle has zero weight, so the weights "
            "cannot be normalised (the Z estimate is 0)"
        )
    w = _shifted_weights(lw, m)
    return np.asarray(w / np.sum(w), dtype=np.float64)


def ess(log_w: npt.ArrayLike) -> float:
    """Effective sample size ``(sum w)^2 / sum w^2`` of a set of weights.

    Computed in log space: weights are exponentiated only after subtracting the largest log
    weight, which equals ``exp(2 * log_sum_exp(log_w) - log_sum_exp(2 * log_w))``, so it is
    invariant to adding a constant to ``log_w`` and never overflows.  It is ``n`` for equal
    weights and 1 when a single particle carries all the weight; the result is clipped to
    ``[1, n]`` to remove rounding noise.

    Parameters
    ----------
    log_w : array_like
        1-D log weights, finite or ``-inf``.

    Returns
    -------
    float
        The ESS, or ``0.0`` when all weights are zero (all ``-inf``): nothing is effective,
        and reporting it (rather than raising) lets a collapsed SMC step be diagnosed.
    """
    lw, m = _check_log_weights(log_w)
    return _log_z_and_ess(lw, m)[1]


# --------------------------------------------------------------------------------------------
# resampling
# --------------------------------------------------------------------------------------------


def _invert_cdf(log_w: npt.ArrayLike, u: FloatArray) -> IntArray:
    """Map sorted-or-not uniforms ``u`` in ``[0, 1)`` to indices via the weights' CDF.

    ``side="right"`` makes a zero-weight particle (a flat step of the CDF) unreachable, and
    clipping to the last positive-weight index guards against the CDF's final entry rounding
    to slightly below 1.
    """
    w = normalized_weights(log_w)
    cdf = np.cumsum(w)
    last = int(np.flatnonzero(w)[-1])
    idx = np.searchsorted(cdf, u, side="right")
    return np.minimum(idx, last).astype(np.intp, copy=False)


_RESAMPLER_DOC = """\
Every resampler has the signature ``(log_w, n, rng) -> indices`` (:data:`Resampler`) and is
unbiased: each particle's expected number of copies is ``n`` times its normalised weight.  The
resamplers differ only in how they draw the uniforms that are mapped through the weights' CDF.

Parameters
----------
log_w : array_like
    1-D log weights of the current particles (finite or ``-inf``, not all ``-inf``).
n : int
    Number of indices to draw (>= 1); may differ from ``len(log_w)``.
rng : numpy.random.Generator
    Source of randomness.

Returns
-------
ndarray of intp
    ``n`` ancestor indices in ``[0, len(log_w))``; particles with zero weight are never chosen.

Raises
------
ValueError
    For malformed log weights (see :func:`normalized_weights`) or ``n < 1``.
TypeError
    If ``rng`` is not a ``numpy.random.Generator`` or ``n`` not an integer.
"""


def _resampler(
    uniforms: Callable[[int, np.random.Generator], FloatArray],
) -> Callable[[npt.ArrayLike, int, np.random.Generator], IntArray]:
    """Make a resampler from its way of drawing ``n`` uniforms in ``[0, 1)``; the shared
    contract (:data:`_RESAMPLER_DOC`) is written once, here, and appended to each docstring."""

    def resample(log_w: npt.ArrayLike, n: int, rng: np.random.Generator) -> IntArray:
        _check_rng(rng)
        n = _check_n(n)
        return _invert_cdf(log_w, uniforms(n, rng))

    resample.__name__ = resample.__qualname__ = uniforms.__name__
    resample.__doc__ = inspect.cleandoc(uniforms.__doc__ or "") + "\n\n" + _RESAMPLER_DOC
    return resample


@_resampler
def multinomial_resample(n: int, rng: np.random.Generator) -> FloatArray:
    """Multinomial resampling: ``n`` indices drawn i.i.d. from the normalised weights.

    The simplest scheme (``n`` uniforms) and the noisiest.  It is the default because it is the
    textbook scheme whose i.i.d. draws the standard SMC analyses assume; prefer
    ``"systematic"`` when resampling noise matters.
    """
    return rng.random(n)


@_resampler
def systematic_resample(n: int, rng: np.random.Generator) -> FloatArray:
    """Systematic resampling: one uniform ``u``, points ``(u + k) / n`` for ``k = 0..n-1``.

    Far less variance than multinomial: particle ``i`` is copied either ``floor(n * w_i)`` or
    ``ceil(n * w_i)`` times, so ``|count_i - n * w_i| < 1``.  The indices are sorted.
    """
    return (rng.random() + np.arange(n)) / n


@_resampler
def stratified_resample(n: int, rng: np.random.Generator) -> FloatArray:
    """Stratified resampling: one independent uniform in each stratum ``[k/n, (k+1)/n)``.

    Variance never larger than multinomial resampling (Douc, Cappé & Moulines, 2005); each
    count satisfies ``|count_i - n * w_i| < 2``.  The indices are sorted.
    """
    return (rng.random(n) + np.arange(n)) / n


RESAMPLERS: dict[str, Resampler] = {
    "multinomial": multinomial_resample,
    "systematic": systematic_resample,
    "stratified": stratified_resample,
}
"""Built-in resamplers by name, for configuration files and command lines."""


def get_resampler(name_or_callable: str | Resampler) -> Resampler:
    """Resolve a resampler given by name (a key of :data:`RESAMPLERS`) or as a callable.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    TypeError
        If the argument is neither a string nor callable.
    """
    if isinstance(name_or_callable, str):
        try:
            return RESAMPLERS[name_or_callable]
        except KeyError:
            known = ", ".join(sorted(RESAMPLERS))
            raise ValueError(
                f"unknown resampler {name_or_callable!r}; known resamplers: {known}"
            ) from None
    if callable(name_or_callable):
        return name_or_callable
    raise TypeError(
        f"resampler must be a name or a callable (log_w, n, rng) -> indices, "
        f"got {type(name_or_callable).__name__}"
    )


# --------------------------------------------------------------------------------------------
# particle collections
# --------------------------------------------------------------------------------------------


def take(particles: Any, idx: npt.ArrayLike) -> Any:
    """Select particles by index (e.g. resampled ancestors) from any particle collection.

    Supported collections:

    * ``numpy.ndarray`` -- indexed along the first axis (``particles[idx]``, a copy);
    * a ``NamedTuple`` of such collections (a structure of arrays with one row per particle,
      like the models' samples) -- applied to every field, ``None`` fields stay ``None``;
      returns the same NamedTuple type;
    * ``list`` / ``tuple`` -- returns a ``list`` of the selected elements;
    * a mapping (e.g. ``dict``) of such collections -- applied to every value, returns a
      ``dict`` (``{"pos": (n, 2), "t": (n,)}`` particles);
    * any other object whose ``__getitem__`` accepts an integer array (``particles[idx]``).

    Elements of lists are *not* copied: a particle chosen twice appears twice as the same
    object, so proposals should build new particles instead of mutating them in place.

    Parameters
    ----------
    particles : collection
        The particles to select from.
    idx : array_like of int
        1-D indices; repeats are allowed (that is what resampling produces).

    Returns
    -------
    collection
        The selected particles, in the order of ``idx``.
    """
    index = np.asarray(idx)
    if index.ndim != 1 or (index.size and index.dtype.kind not in "iu"):
        raise ValueError(f"idx must be a 1-D integer array, got shape {index.shape} {index.dtype}")
    index = index.astype(np.intp, copy=False)
    if isinstance(particles, np.ndarray):
        return particles[index]
    if _is_record(particles):
        return type(particles)(*(None if f is None else take(f, index) for f in particles))
    if isinstance(particles, list | tuple):
        return [particles[i] for i in index.tolist()]
    if isinstance(particles, Mapping):
        return {key: take(value, index) for key, value in particles.items()}
    return particles[index]


# --------------------------------------------------------------------------------------------
# importance sampling
# --------------------------------------------------------------------------------------------


class ImportanceResult(NamedTuple):
    """Weighted samples from :func:`importance_sample`.

    Attributes
    ----------
    samples : collection
        The samples, as returned by the sampler.
    log_weights : ndarray
        Their (unnormalised) log weights.
    log_z : float
        ``log_mean_exp(log_weights)``: log of an unbiased estimate of ``Z``.
    ess : float
        Effective sample size of the weights.
    """

    samples: Any
    log_weights: FloatArray
    log_z: float
    ess: float


def importance_sample(sampler: Sampler, n: int, rng: Rng) -> ImportanceResult:
    """Draw ``n`` weighted samples and estimate the log normalising constant.

    With samples ``x_i ~ q`` and log weights ``log p(x_i, data) - log q(x_i)``,
    ``exp(log_z) = mean_i w_i`` is an unbiased estimate of ``Z = p(data)`` and the normalised
    weights give self-normalised posterior expectations.

    Nesting: a sampler may itself call :func:`importance_sample` and use the inner ``log_z``
    as the log weight of each outer sample.  Because the inner ``Z``-hat is unbiased, the
    outer ``Z``-hat is unbiased too, for any number of inner samples (Seaman et al., 2018).

    Parameters
    ----------
    sampler : Sampler
        ``sampler(n, rng) -> (samples, log_weights)``.
    n : int
        Number of samples (>= 1).
    rng : numpy.random.Generator or planners.streams.ChunkedGenerator
        Passed to ``sampler`` (a chunked generator draws ``n`` samples as its chunks would, one
        sampler call per chunk, when the sampler keeps :mod:`planners.streams`' contract).

    Returns
    -------
    ImportanceResult
        ``(samples, log_weights, log_z, ess)``.  All-zero weights are not an error here:
        they give ``log_z = -inf`` and ``ess = 0``, which is the correct (unbiased) outcome
        and propagates as a zero weight through a nested sampler.

    Raises
    ------
    ValueError
        If the sampler returns malformed log weights or the wrong number of samples.

    Examples
    --------
    Two-level model: ``y ~ N(0, 1)``, ``z | y ~ N(y, 1)``, likelihood ``exp(-z**2 / 2)``, so
    ``Z = E[exp(-z**2 / 2)]`` with ``z ~ N(0, 2)``, i.e. ``Z = 1 / sqrt(3)``.  The outer
    weight of each ``y`` is the inner estimate of ``p(data | y)``:

    >>> import numpy as np
    >>> def inner_sampler(y):
    ...     def sampler(m, rng):
    ...         z = rng.normal(y, 1.0, size=m)
    ...         return z, -0.5 * z**2
    ...     return sampler
    >>> def outer_sampler(n, rng):
    ...     ys = rng.normal(0.0, 1.0, size=n)
    ...     log_w = [importance_sample(inner_sampler(y), 5, rng).log_z for y in ys]
    ...     return ys, np.array(log_w)
    >>> result = importance_sample(outer_sampler, 2000, np.random.default_rng(0))
    >>> bool(abs(result.log_z - np.log(1 / np.sqrt(3))) < 0.05)
    True
    """
    _check_rng(rng, chunked=True)
    n = _check_n(n)
    samples, raw = sampler(n, rng)
    log_w, m = _check_log_weights(raw, "log weights returned by the sampler")
    if log_w.size != n:
        raise ValueError(f"sampler was asked for {n} samples but returned {log_w.size} log weights")
    _check_count(samples, n, "sampler output")
    log_z, sample_ess = _log_z_and_ess(log_w, m)
    return ImportanceResult(samples, log_w, log_z, sample_ess)


# --------------------------------------------------------------------------------------------
# sequential Monte Carlo
# --------------------------------------------------------------------------------------------


class SMCStep(NamedTuple):
    """Result of one :func:`smc_step` (after BlackJAX's ``SMCState`` / ``SMCInfo``).

    Attributes
    ----------
    particles : collection
        The particles after proposal *and* resampling (``n`` of them), equally weighted:
        ``take(proposed, ancestors)``.
    proposed : collection
        The weighted particles returned by the proposal, before resampling.
    log_weights : ndarray
        The incremental log weights returned by the proposal, before resampling.
    log_z : float
        ``log_mean_exp(log_weights)``: this step's factor of the normalising constant.
    ess : float
        ESS of ``log_weights`` (before resampling).
    ancestors : ndarray of intp
        Index into the proposed particles of each returned particle.
    resampled : bool
        True when ancestors were drawn by weight.  False only if every incremental weight
        was zero (``log_z = -inf``): there is nothing to select by, so the proposed particles
        are carried forward unchanged (``ancestors = arange(n) % len``, no draw) and the
        run's ``Z`` estimate is 0 from here on.
    """

    particles: Any
    proposed: Any
    log_weights: FloatArray
    log_z: float
    ess: float
    ancestors: IntArray
    resampled: bool


def smc_step(
    particles: Any,
    propose: Proposal,
    rng: np.random.Generator,
    *,
    resampler: str | Resampler = "multinomial",
    n: int | None = None,
) -> SMCStep:
    """One propose-weight-resample step of sequential Monte Carlo.

    ``rng`` is used first by ``propose`` and then by the resampler, in that order.  If the
    incoming particles are equally weighted, ``exp(log_z)`` is an unbiased estimate of this
    step's ratio of normalising constants, and the sum of ``log_z`` over a run of steps is the
    log of an unbiased estimate of the full ``Z``.

    Parameters
    ----------
    particles : collection
        Current, equally weighted particles (any collection accepted by :func:`take`).
    propose : Proposal
        ``propose(particles, rng) -> (new_particles, incremental_log_weights)``.
    rng : numpy.random.Generator
        Source of all randomness of the step.
    resampler : str or Resampler, optional
        Name in :data:`RESAMPLERS` or a callable ``(log_w, n, rng) -> indices``.
    n : int, optional
        Number of particles after resampling; defaults to the number proposed.

    Returns
    -------
    SMCStep
        ``(particles, proposed, log_weights, log_z, ess, ancestors, resampled)``.

    Raises
    ------
    ValueError
        If the proposal returns malformed weights, the particle and weight counts disagree,
        ``n < 1``, or a custom resampler returns bad indices.

    Examples
    --------
    A random walk ``x_t = x_{t-1} + N(0, 1)`` observed only through ``x_t > 0``:

    >>> import numpy as np
    >>> def propose(x, rng):
    ...     x_new = x + rng.normal(size=x.shape)
    ...     return x_new, np.where(x_new > 0, 0.0, -np.inf)
    >>> step = smc_step(np.zeros(500), propose, np.random.default_rng(1))
    >>> step.particles.shape, bool(np.all(step.particles > 0))
    ((500,), True)
    """
    _check_rng(rng)
    resample = get_resampler(resampler)
    new_particles, raw = propose(particles, rng)
    log_w, m = _check_log_weights(raw, "incremental log weights returned by propose")
    _check_count(new_particles, log_w.size, "propose output")
    n_out = log_w.size if n is None else _check_n(n)
    log_z, step_ess = _log_z_and_ess(log_w, m)
    if log_z == -math.inf:
        ancestors = np.arange(n_out, dtype=np.intp) % log_w.size
        resampled = False
    else:
        ancestors = np.asarray(resample(log_w, n_out, rng))
        if (
            ancestors.shape != (n_out,)
            or ancestors.dtype.kind not in "iu"
            or ancestors.min() < 0
            or ancestors.max() >= log_w.size
        ):
            raise ValueError(
                f"resampler must return {n_out} integer indices in [0, {log_w.size}), got "
                f"shape {ancestors.shape} dtype {ancestors.dtype}"
            )
        ancestors = ancestors.astype(np.intp, copy=False)
        resampled = True
    return SMCStep(
        take(new_particles, ancestors),
        new_particles,
        log_w,
        log_z,
        step_ess,
        ancestors,
        resampled,
    )
