"""Global, variance-based sensitivity: Sobol indices, Morris screening and DGSM bounds.

Every function here is generic: ``evaluate`` maps an ``(N, D)`` array of parameter rows (SI units)
to ``(N, K)`` outputs (or ``(N,)`` for one output), so the same code path runs an analytic test
function and a batch of bus crossings (:class:`busopt.sensitivity.samples.CrossingSampler`).

Sampling and analysis are SALib's (a well-kept library; no hand-written Saltelli estimators):

``sobol_indices``
    Saltelli/Sobol sampling ``SALib.sample.sobol.sample(problem, N, calc_second_order=False)``,
    ``N`` a power of two, cost ``N (D + 2)`` evaluations; first-order ``S1`` and total ``ST``
    indices with bootstrap confidence intervals (``SALib.analyze.sobol.analyze``).
``morris_screening``
    Elementary effects on ``N`` trajectories (cost ``N (D + 1)``): ``mu_star`` ranks the
    parameters, ``sigma`` tells non-linearity or interaction. Cheap screening for many parameters.
``dgsm_indices``
    Derivative-based measures ``nu_i = E[(df/dx_i)^2]`` from exact gradients, with the upper bound
    of the total index ``ST_i <= C_i nu_i / V``: ``C_i = (b - a)^2 / pi^2`` for ``x_i`` uniform on
    ``[a, b]`` (Poincare constant of an interval), ``C_i = sigma^2`` for a (truncated) normal.

Input distributions: ``uniform`` on ``[lo, hi]`` (default) or ``normal`` with mean ``(lo + hi)/2``
and standard deviation ``(hi - lo)/4`` (so ``[lo, hi]`` is the +-2 sigma interval), truncated at
+-4 sigma so that no sample leaves the physical range by accident (a negative spring). Morris
screening always uses the ``[lo, hi]`` box.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

from ..bus import ParameterError

__all__ = [
    "DISTRIBUTIONS",
    "WIDE_CONFIDENCE",
    "SobolResult",
    "MorrisResult",
    "DGSMResult",
    "split_ranges",
    "check_ranges",
    "sobol_indices",
    "morris_screening",
    "dgsm_indices",
    "poincare_constants",
]

DISTRIBUTIONS = ("uniform", "normal")
#: A confidence half-width above this (on an index in [0, 1]) is reported as wide.
WIDE_CONFIDENCE = 0.1
#: Truncation of the normal distribution [standard deviations].
NORMAL_TRUNCATION = 4.0


def split_ranges(ranges) -> tuple[tuple, tuple, tuple]:
    """``{name: (lo, hi)}`` or ``{name: (lo, hi, distribution)}`` as ``(names, bounds, distributions)``."""
    names, bounds, dists = [], [], []
    for name, spec in dict(ranges).items():
        spec = tuple(spec)
        if len(spec) not in (2, 3):
            raise ParameterError(f"sensitivity.ranges.{name} = {list(spec)!r} must be [lo, hi] or [lo, hi, distribution]")
        names.append(name)
        bounds.append((spec[0], spec[1]))
        dists.append(spec[2] if len(spec) == 3 else "uniform")
    return tuple(names), tuple(bounds), tuple(dists)


def check_ranges(names, bounds, distributions=None) -> tuple[np.ndarray, tuple]:
    """The bounds as a ``(D, 2)`` array and the distributions, or :class:`ParameterError` (one line)."""
    names = tuple(names)
    if not names:
        raise ParameterError("sensitivity.ranges must name at least one parameter")
    if len(set(names)) != len(names):
        raise ParameterError(f"sensitivity.ranges lists a parameter twice: {', '.join(names)}")
    if len(bounds) != len(names):
        raise ParameterError(f"sensitivity.ranges: {len(bounds)} ranges for {len(names)} parameters")
    distributions = tuple(distributions) if distributions is not None else ("uniform",) * len(names)
    out = np.zeros((len(names), 2))
    for i, (name, pair, dist) in enumerate(zip(names, bounds, distributions)):
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"sensitivity.ranges.{name} = {pair!r} must be two numbers [lo, hi] (SI units)") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError(f"sensitivity.ranges.{name} = [{lo:g}, {hi:g}] needs finite lo < hi")
        if dist not in DISTRIBUTIONS:
            raise ParameterError(f"sensitivity.ranges.{name} distribution {dist!r}; allowed: {', '.join(DISTRIBUTIONS)}")
        out[i] = lo, hi
    return out, distributions


def _check_power_of_two(n, what: str = "sensitivity.samples") -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2 or (int(n) & (int(n) - 1)):
        raise ParameterError(f"{what} = {n!r} must be a power of two >= 2 (Sobol sampling)")
    return int(n)


def _salib_problem(names, bounds: np.ndarray, distributions) -> dict:
    """SALib's problem dict; a normal is SALib's ``truncnorm`` ``[lower, upper, mean, sd]``."""
    spec, dists = [], []
    for (lo, hi), dist in zip(bounds, distributions):
        if dist == "uniform":
            spec.append([lo, hi])
            dists.append("unif")
        else:
            mean, sd = (lo + hi) / 2, (hi - lo) / 4
            spec.append([mean - NORMAL_TRUNCATION * sd, mean + NORMAL_TRUNCATION * sd, mean, sd])
            dists.append("truncnorm")
    return {"num_vars": len(names), "names": list(names), "bounds": spec, "dists": dists}


def _evaluate_in_blocks(evaluate, X: np.ndarray, block: int, progress, label: str) -> np.ndarray:
    """``evaluate`` over the rows of ``X`` in blocks of ``block`` (progress after each), as ``(N, K)``."""
    parts, done = [], 0
    for start in range(0, X.shape[0], block):
        part = np.asarray(evaluate(X[start:start + block]), dtype=float)
        parts.append(part.reshape(part.shape[0], -1))
        done += part.shape[0]
        if progress is not None:
            progress(f"{label}: {done}/{X.shape[0]} evaluations")
    Y = np.concatenate(parts, axis=0)
    if Y.shape[0] != X.shape[0]:
        raise ValueError(f"evaluate returned {Y.shape[0]} rows for {X.shape[0]} parameter rows")
    if not np.all(np.isfinite(Y)):
        raise RuntimeError(f"{label}: {int(np.sum(~np.isfinite(Y)))} outputs are not finite")
    return Y


def _output_names(outputs, k: int) -> tuple:
    names = tuple(outputs) if outputs is not None else tuple(f"y{i}" for i in range(k))
    if len(names) != k:
        raise ValueError(f"{len(names)} output names for {k} outputs")
    return names


def _arrays_dict(names, outputs, **arrays) -> dict:
    """``{key: {output: {parameter: value}}}`` of ``(K, D)`` arrays."""
    return {key: {o: {n: float(a[k, i]) for i, n in enumerate(names)} for k, o in enumerate(outputs)}
            for key, a in arrays.items()}


@dataclass(frozen=True, eq=False)
class SobolResult:
    """First-order and total Sobol indices with bootstrap confidence intervals.

    Attributes
    ----------
    names : tuple of str
        Parameters (``D``), in the column order of the samples.
    outputs : tuple of str
        Outputs (``K``).
    S1, S1_conf, ST, ST_conf : ndarray, (K, D)
        Indices and the half-widths of their ``conf_level`` bootstrap intervals [1].
    mean, variance : ndarray, (K,)
        Of each output over the samples [output unit, its square].
    n : int
        Base sample size ``N`` (a power of two).
    evaluations : int
        ``N (D + 2)``.
    seconds : float
        Wall time of the evaluations and the analysis [s].
    conf_level : float
    warnings : tuple of str
        One line per output with a confidence half-width above ``wide``, and per output of zero
        variance (its indices are undefined, reported as NaN).
    """

    names: tuple
    outputs: tuple
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    n: int
    evaluations: int
    seconds: float
    conf_level: float
    warnings: tuple = field(default=())

    def to_dict(self) -> dict:
        """JSON-ready: per output and parameter ``S1``, ``S1_conf``, ``ST``, ``ST_conf``, the cost."""
        return {
            "method": "sobol (SALib, Saltelli sampling, no second order)",
            "parameters": list(self.names), "outputs": list(self.outputs),
            **_arrays_dict(self.names, self.outputs, S1=self.S1, S1_conf=self.S1_conf, ST=self.ST, ST_conf=self.ST_conf),
            "mean": dict(zip(self.outputs, map(float, self.mean))),
            "variance": dict(zip(self.outputs, map(float, self.variance))),
            "n": self.n, "evaluations": self.evaluations, "seconds": self.seconds,
            "conf_level": self.conf_level, "warnings": list(self.warnings),
        }


def _wide_warnings(names, outputs, S1_conf, ST_conf, wide: float, conf_level: float) -> list[str]:
    out = []
    for k, output in enumerate(outputs):
        worst = np.nanmax(np.r_[S1_conf[k], ST_conf[k]])
        if worst > wide:
            i = int(np.nanargmax(np.maximum(S1_conf[k], ST_conf[k])))
            out.append(f"{output}: {conf_level:.0%} confidence half-width up to {worst:.3f} (at {names[i]}) > {wide:g}; "
                       "more samples (a larger N) narrow it")
    return out


# _BOOTSTRAP_SEED: SALib 1.6 seeds its bootstrap only when ``if seed:`` holds, which an int 0 does not;
# a Generator is always true, so the confidence intervals are the same on every run.
def sobol_indices(evaluate, names, bounds, n: int, *, seed: int = 0, distributions=None, outputs=None,
                  num_resamples: int = 100, conf_level: float = 0.95, wide: float = WIDE_CONFIDENCE,
                  block: int = 4096, progress=None) -> SobolResult:
    """Sobol first-order and total indices of every output of ``evaluate``.

    Parameters
    ----------
    evaluate : callable((M, D) ndarray) -> (M, K) or (M,) ndarray
        The model, on rows of parameter values [SI units].
    names : sequence of str
        Parameter names (``D``).
    bounds : sequence of (lo, hi)
        Range of each parameter [SI units], ``lo < hi``.
    n : int
        Base sample size ``N``, a power of two (cost ``N (D + 2)`` evaluations).
    seed : int
        Seed of the scrambled Sobol sequence and of the bootstrap.
    distributions : sequence of {"uniform", "normal"}, optional
        Per parameter (default uniform; see the module docstring for the normal).
    outputs : sequence of str, optional
        Names of the ``K`` outputs (default ``y0``, ``y1``, ...).
    num_resamples, conf_level : int, float
        Bootstrap of the confidence intervals.
    wide : float
        Confidence half-width above which a warning is added.
    block : int
        Rows per call of ``evaluate`` (progress after each block).
    progress : callable(str), optional

    Raises
    ------
    ParameterError
        A range with ``lo >= hi``, an unknown distribution, ``n`` not a power of two.
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    box, distributions = check_ranges(names, bounds, distributions)
    n = _check_power_of_two(n)
    started = time.perf_counter()
    problem = _salib_problem(names, box, distributions)
    X = sobol_sample.sample(problem, n, calc_second_order=False, seed=seed)
    Y = _evaluate_in_blocks(evaluate, X, block, progress, "sobol")
    outputs = _output_names(outputs, Y.shape[1])
    D, K = len(names), Y.shape[1]
    arrays = {key: np.full((K, D), np.nan) for key in ("S1", "S1_conf", "ST", "ST_conf")}
    warnings = []
    for k in range(K):
        if np.ptp(Y[:, k]) <= 1e-12 * max(1.0, float(np.max(np.abs(Y[:, k])))):
            warnings.append(f"{outputs[k]}: constant over the ranges; its indices are undefined (NaN)")
            continue
        res = sobol_analyze.analyze(problem, Y[:, k], calc_second_order=False, num_resamples=num_resamples,
                                    conf_level=conf_level, seed=np.random.default_rng(seed))  # _BOOTSTRAP_SEED
        for key in arrays:
            arrays[key][k] = res[key]
    warnings += _wide_warnings(names, outputs, arrays["S1_conf"], arrays["ST_conf"], wide, conf_level)
    return SobolResult(tuple(names), outputs, **arrays, mean=Y.mean(axis=0), variance=Y.var(axis=0), n=n,
                       evaluations=int(X.shape[0]), seconds=time.perf_counter() - started, conf_level=conf_level,
                       warnings=tuple(warnings))


@dataclass(frozen=True, eq=False)
class MorrisResult:
    """Morris elementary-effect screening.

    Attributes
    ----------
    names, outputs : tuple of str
    mu, mu_star, sigma, mu_star_conf : ndarray, (K, D)
        Mean elementary effect, mean of its absolute value (the ranking), its standard deviation
        (non-linearity or interaction) [output unit per parameter unit times the range], and the
        bootstrap half-width of ``mu_star``.
    trajectories, levels : int
    evaluations : int
        ``trajectories (D + 1)``.
    seconds : float
    """

    names: tuple
    outputs: tuple
    mu: np.ndarray
    mu_star: np.ndarray
    sigma: np.ndarray
    mu_star_conf: np.ndarray
    trajectories: int
    levels: int
    evaluations: int
    seconds: float

    def ranking(self, output: int = 0) -> tuple:
        """Parameter names by decreasing ``mu_star`` of one output."""
        return tuple(self.names[i] for i in np.argsort(-self.mu_star[output], kind="stable"))

    def to_dict(self) -> dict:
        return {
            "method": "morris (SALib elementary effects)",
            "parameters": list(self.names), "outputs": list(self.outputs),
            **_arrays_dict(self.names, self.outputs, mu=self.mu, mu_star=self.mu_star, sigma=self.sigma,
                           mu_star_conf=self.mu_star_conf),
            "trajectories": self.trajectories, "levels": self.levels,
            "evaluations": self.evaluations, "seconds": self.seconds,
        }


def morris_screening(evaluate, names, bounds, trajectories: int = 20, *, levels: int = 4, seed: int = 0,
                     outputs=None, num_resamples: int = 100, conf_level: float = 0.95, block: int = 4096,
                     progress=None) -> MorrisResult:
    """Morris screening of every output of ``evaluate`` over the box ``bounds``.

    Parameters
    ----------
    evaluate, names, bounds, outputs, block, progress
        As :func:`sobol_indices` (every parameter uniform on its box).
    trajectories : int
        Number of one-at-a-time trajectories ``N`` (>= 2); cost ``N (D + 1)`` evaluations.
    levels : int
        Grid levels per parameter (even, >= 2).
    """
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    box, _ = check_ranges(names, bounds)
    if isinstance(trajectories, bool) or not isinstance(trajectories, (int, np.integer)) or trajectories < 2:
        raise ParameterError(f"sensitivity.trajectories = {trajectories!r} must be a whole number >= 2 (Morris)")
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 2 or levels % 2:
        raise ParameterError(f"sensitivity.levels = {levels!r} must be an even whole number >= 2 (Morris)")
    started = time.perf_counter()
    problem = {"num_vars": len(names), "names": list(names), "bounds": box.tolist()}
    X = morris_sample.sample(problem, int(trajectories), num_levels=levels, seed=seed)
    Y = _evaluate_in_blocks(evaluate, X, block, progress, "morris")
    outputs = _output_names(outputs, Y.shape[1])
    arrays = {key: np.zeros((Y.shape[1], len(names))) for key in ("mu", "mu_star", "sigma", "mu_star_conf")}
    for k in range(Y.shape[1]):
        res = morris_analyze.analyze(problem, X, Y[:, k], num_resamples=num_resamples, conf_level=conf_level,
                                     num_levels=levels, seed=seed)
        for key in arrays:
            arrays[key][k] = np.asarray(res[key], dtype=float)
    return MorrisResult(tuple(names), outputs, **arrays, trajectories=int(trajectories), levels=levels,
                        evaluations=int(X.shape[0]), seconds=time.perf_counter() - started)


@dataclass(frozen=True, eq=False)
class DGSMResult:
    """Derivative-based global sensitivity measures and the bound they put on the total index.

    Attributes
    ----------
    names, outputs : tuple of str
    nu : ndarray, (K, D)
        ``E[(df/dx_i)^2]`` [(output unit / parameter unit)^2].
    nu_conf : ndarray, (K, D)
        Half-width of its ``conf_level`` normal interval (standard error of the mean).
    variance : ndarray, (K,)
        Sample variance ``V`` of each output.
    st_bound : ndarray, (K, D)
        ``C_i nu_i / V``, an upper bound on the total Sobol index ``ST_i`` (:func:`poincare_constants`).
    n, evaluations : int
        Sample points (each one value and one gradient).
    seconds : float
    """

    names: tuple
    outputs: tuple
    nu: np.ndarray
    nu_conf: np.ndarray
    variance: np.ndarray
    st_bound: np.ndarray
    n: int
    evaluations: int
    seconds: float

    def to_dict(self) -> dict:
        return {
            "method": "dgsm (exact gradients; ST_i <= C_i nu_i / V)",
            "parameters": list(self.names), "outputs": list(self.outputs),
            **_arrays_dict(self.names, self.outputs, nu=self.nu, nu_conf=self.nu_conf, ST_bound=self.st_bound),
            "variance": dict(zip(self.outputs, map(float, self.variance))),
            "n": self.n, "evaluations": self.evaluations, "seconds": self.seconds,
        }


def poincare_constants(bounds, distributions=None) -> np.ndarray:
    """``C_i`` of the bound ``ST_i <= C_i nu_i / V``: ``(b - a)^2 / pi^2`` (uniform on ``[a, b]``),
    ``sigma^2`` (normal, also truncated: truncation keeps it log-concave)."""
    box, distributions = check_ranges([f"x{i}" for i in range(len(bounds))], bounds, distributions)
    width = box[:, 1] - box[:, 0]
    return np.array([(w / math.pi) ** 2 if d == "uniform" else (w / 4) ** 2 for w, d in zip(width, distributions)])


def _sample_points(box: np.ndarray, distributions, n: int, seed: int) -> np.ndarray:
    """``n`` scrambled-Sobol points of the input distributions (inverse CDF of each marginal)."""
    from scipy.stats import qmc  # here: scipy.stats is slow to import

    U = qmc.Sobol(box.shape[0], scramble=True, seed=seed).random(n)
    X = np.empty_like(U)
    normal = NormalDist()
    edge = normal.cdf(-NORMAL_TRUNCATION)
    for i, ((lo, hi), dist) in enumerate(zip(box, distributions)):
        if dist == "uniform":
            X[:, i] = lo + U[:, i] * (hi - lo)
        else:
            z = np.array([normal.inv_cdf(edge + u * (1 - 2 * edge)) for u in U[:, i]])
            X[:, i] = (lo + hi) / 2 + z * (hi - lo) / 4
    return X


def dgsm_indices(gradient, names, bounds, n: int, *, seed: int = 0, distributions=None, outputs=None,
                 conf_level: float = 0.95, block: int = 1024, progress=None) -> DGSMResult:
    """DGSM indices ``nu_i = E[(df/dx_i)^2]`` and the total-index bounds they give.

    Parameters
    ----------
    gradient : callable((M, D) ndarray) -> (values (M, K), gradients (M, K, D))
        Values and exact gradients of the outputs at rows of parameter values [SI units].
    names, bounds, distributions, outputs, block, progress
        As :func:`sobol_indices`.
    n : int
        Sample points, a power of two (scrambled Sobol points).
    """
    box, distributions = check_ranges(names, bounds, distributions)
    n = _check_power_of_two(n)
    started = time.perf_counter()
    X = _sample_points(box, distributions, n, seed)
    values, grads = [], []
    for start in range(0, n, block):
        f, g = gradient(X[start:start + block])
        f = np.asarray(f, dtype=float)
        values.append(f.reshape(f.shape[0], -1))
        grads.append(np.asarray(g, dtype=float).reshape(f.shape[0], values[-1].shape[1], len(names)))
        if progress is not None:
            progress(f"dgsm: {min(start + block, n)}/{n} evaluations")
    F, G = np.concatenate(values), np.concatenate(grads)
    if not (np.all(np.isfinite(F)) and np.all(np.isfinite(G))):
        raise RuntimeError("dgsm: some values or gradients are not finite")
    outputs = _output_names(outputs, F.shape[1])
    squares = G**2  # (n, K, D)
    nu = squares.mean(axis=0)
    z = NormalDist().inv_cdf(0.5 + conf_level / 2)
    nu_conf = z * squares.std(axis=0, ddof=1) / math.sqrt(n)
    variance = F.var(axis=0, ddof=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = poincare_constants(box, distributions)[None, :] * nu / variance[:, None]
    return DGSMResult(tuple(names), outputs, nu, nu_conf, variance, bound, n, n, time.perf_counter() - started)
