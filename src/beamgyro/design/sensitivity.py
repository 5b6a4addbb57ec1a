"""Global sensitivity of design metrics to fabrication tolerances: Sobol' indices (SALib).

Method (Saltelli 2002/2010, as implemented by SALib): the factors (the tolerances, with their
distributions, :class:`~beamgyro.design.process.Factor`) are sampled by Saltelli's extension
of the scrambled Sobol' sequence, ``N (k + 2)`` points for ``k`` factors and a base sample
size ``N`` (a power of 2), each point is evaluated, and :func:`SALib.analyze.sobol.analyze`
estimates for each metric y and factor x_i

* the first-order index S_i = Var(E[y | x_i]) / Var(y): the share of the variance of y that
  x_i causes alone;
* the total index S_Ti = E[Var(y | x_~i)] / Var(y): its share including every interaction;

with bootstrap confidence intervals (``*_conf``, half-widths at ``conf_level``).

The pipeline is the same for a device and for a plain function: sampler
(:func:`saltelli_points`) -> evaluation (``evaluate(X) -> {metric: y}``; for a device
:func:`device_evaluator`, i.e. :func:`beamgyro.design.process.changes_from_factors` and
:func:`beamgyro.design.engine.run_designs`) -> :func:`analyze`. The tests run it on the
Ishigami function, whose indices are known in closed form.

A metric with NaN values (a design where it failed) has no indices: they are NaN and the
result's ``messages`` say how many designs failed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.design.process import Factor, Tolerance, changes_from_factors
from beamgyro.device import Device, DeviceError

__all__ = [
    "SensitivityResult",
    "analyze",
    "device_evaluator",
    "device_sensitivity",
    "salib_problem",
    "saltelli_points",
    "sobol_indices",
]

#: largest base sample size N of a Saltelli design
MAX_BASE_SAMPLES = 1 << 16

Evaluator = Callable[[np.ndarray], Mapping[str, np.ndarray]]


def salib_problem(factors: Sequence[Factor]) -> dict[str, Any]:
    """The SALib problem of the factors (``norm`` with [mean, sd], ``unif`` with bounds).

    Parameters
    ----------
    factors : sequence of Factor
        The random inputs.

    Returns
    -------
    dict
        SALib's ``num_vars``, ``names``, ``bounds`` and ``dists``.
    """
    dists, bounds = zip(*(f.salib() for f in factors), strict=True) if factors else ((), ())
    return {"num_vars": len(factors), "names": [f.name for f in factors],
            "bounds": [list(b) for b in bounds], "dists": list(dists)}


def check_base_samples(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 2 <= n <= \
            MAX_BASE_SAMPLES or n & (n - 1):
        raise DeviceError(f"sobol base samples = {n!r}: must be a power of 2 in "
                          f"[2, {MAX_BASE_SAMPLES}]")
    return int(n)


def saltelli_points(factors: Sequence[Factor], n: int, seed: int | None = 0) -> np.ndarray:
    """Saltelli's design for first-order and total indices.

    Parameters
    ----------
    factors : sequence of Factor
        The k random inputs (at least one).
    n : int
        Base sample size N, a power of 2 in [2, :data:`MAX_BASE_SAMPLES`].
    seed : int or None, optional
        Seed of the scrambled Sobol' sequence.

    Returns
    -------
    ndarray
        (n (k + 2), k) points, each column in its factor's units.
    """
    from SALib.sample import sobol as sobol_sample

    if not factors:
        raise DeviceError("sensitivity: at least one factor (tolerance) is required")
    return sobol_sample.sample(salib_problem(factors), check_base_samples(n),
                               calc_second_order=False, scramble=True, seed=seed)


@dataclass(frozen=True, eq=False, repr=False)
class SensitivityResult(Result):
    """Sobol' indices of each metric (rows) to each factor (columns).

    ``first_order`` S_i, ``total`` S_Ti and their confidence half-widths (``*_conf``) are
    (metrics × factors) arrays, dimensionless; ``base_samples`` N, ``evaluations``
    N (k + 2); ``messages``: metric -> why its indices are NaN.

    Attributes
    ----------
    metrics, factors : names of the rows and of the columns.
    first_order, total : S_i and S_Ti, (metrics, factors), NaN for a metric without indices.
    first_order_conf, total_conf : their bootstrap confidence half-widths at ``conf_level``.
    base_samples : base sample size N.
    evaluations : N (k + 2) evaluated points.
    seed : seed of the sampling and of the bootstrap.
    conf_level : confidence level of the half-widths.
    messages : metric -> why its indices are NaN.
    """

    metrics: tuple[str, ...]
    factors: tuple[str, ...]
    first_order: np.ndarray
    total: np.ndarray
    first_order_conf: np.ndarray
    total_conf: np.ndarray
    base_samples: int
    evaluations: int
    seed: int | None = 0
    conf_level: float = 0.95
    messages: dict[str, str] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when every metric has indices."""
        return not self.messages

    @property
    def message(self) -> str:
        """"ok" or the metrics without indices and why."""
        return "; ".join(f"{k}: {v}" for k, v in self.messages.items()) or "ok"

    def most_sensitive(self, metric: str) -> str | None:
        """The factor with the largest total index for ``metric`` (None: no indices)."""
        row = self.total[self.metrics.index(metric)]
        if not np.any(np.isfinite(row)):
            return None
        return self.factors[int(np.nanargmax(row))]

    def to_dict(self) -> dict[str, Any]:
        """JSON form: per metric ``{factor: {S1, S1_conf, ST, ST_conf}}`` and
        ``most_sensitive``."""
        out: dict[str, Any] = {}
        for i, m in enumerate(self.metrics):
            out[m] = {
                "indices": {f: {"S1": self.first_order[i, j], "S1_conf":
                                self.first_order_conf[i, j], "ST": self.total[i, j],
                                "ST_conf": self.total_conf[i, j]}
                            for j, f in enumerate(self.factors)},
                "most_sensitive": self.most_sensitive(m),
            }
        return {"metrics": out, "factors": list(self.factors),
                "base_samples": self.base_samples, "evaluations": self.evaluations,
                "seed": self.seed, "conf_level": self.conf_level,
                "success": self.success, "message": self.message}

    def to_xarray(self):  # -> xarray.Dataset
        """Dataset over (metric, factor) with S1, ST and their confidence half-widths."""
        from beamgyro._core.serialize import dataset, label, var

        dims = ("metric", "factor")
        return dataset(
            {"S1": var(dims, self.first_order, "1", "first-order Sobol index"),
             "ST": var(dims, self.total, "1", "total Sobol index"),
             "S1_conf": var(dims, self.first_order_conf, "1",
                            f"first-order index confidence half-width ({self.conf_level:g})"),
             "ST_conf": var(dims, self.total_conf, "1",
                            f"total index confidence half-width ({self.conf_level:g})")},
            coords={"metric": label("metric", self.metrics, "metric"),
                    "factor": label("factor", self.factors, "factor (tolerance)")},
            attrs={"base_samples": self.base_samples, "evaluations": self.evaluations,
                   "seed": self.seed, "conf_level": self.conf_level,
                   "success": self.success, "message": self.message,
                   "method": "Saltelli sampling, SALib sobol.analyze"})


def analyze(factors: Sequence[Factor], n: int, outputs: Mapping[str, np.ndarray],
            seed: int | None = 0, conf_level: float = 0.95) -> SensitivityResult:
    """Sobol' indices from the outputs of the Saltelli design :func:`saltelli_points`.

    Parameters
    ----------
    factors : sequence of Factor
        The k factors of the design.
    n : int
        Its base sample size N.
    outputs : mapping of str to ndarray
        Metric -> (N (k + 2),) values at the design's points, in its order.
    seed : int or None, optional
        Seed of the bootstrap.
    conf_level : float, optional
        Confidence level of the half-widths.

    Returns
    -------
    SensitivityResult
        The indices; a metric with a NaN value or no variation has NaN indices and a
        message.
    """
    from SALib.analyze import sobol as sobol_analyze

    problem = salib_problem(factors)
    k = len(factors)
    names = tuple(outputs)
    shape = (len(names), k)
    s1, st, s1c, stc = (np.full(shape, math.nan) for _ in range(4))
    messages: dict[str, str] = {}
    for i, name in enumerate(names):
        y = np.asarray(outputs[name], dtype=float).ravel()
        if y.size != n * (k + 2):
            raise ValueError(f"{name}: {y.size} outputs for a design of {n * (k + 2)}")
        bad = int(np.count_nonzero(~np.isfinite(y)))
        if bad:
            messages[name] = f"no indices: the metric failed for {bad} of {y.size} designs"
            continue
        if not np.ptp(y) > 0:
            messages[name] = "no indices: the metric does not vary"
            continue
        res = sobol_analyze.analyze(problem, y, calc_second_order=False,
                                    conf_level=conf_level, print_to_console=False,
                                    seed=seed)
        s1[i], st[i] = res["S1"], res["ST"]
        s1c[i], stc[i] = res["S1_conf"], res["ST_conf"]
    return SensitivityResult(names, tuple(f.name for f in factors), s1, st, s1c, stc, n,
                             n * (k + 2), seed, conf_level, messages)


def sobol_indices(factors: Sequence[Factor], evaluate: Evaluator, n: int = 256,
                  seed: int | None = 0, conf_level: float = 0.95) -> SensitivityResult:
    """The whole pipeline: Saltelli points -> ``evaluate(X)`` -> :func:`analyze`.

    Parameters
    ----------
    factors : sequence of Factor
        The random inputs and their distributions.
    evaluate : callable
        ``evaluate(X)`` with X of shape (n (k + 2), k) returns ``{metric: y}`` with one value
        per row (NaN where a metric failed).
    n : int
        Base sample size N (a power of 2); cost N (k + 2) evaluations.
    seed : int
        Seed of the scrambled Sobol' sequence and of the bootstrap.
    conf_level : float, optional
        Confidence level of the bootstrap half-widths.

    Returns
    -------
    SensitivityResult
        First-order and total indices of each metric to each factor.
    """
    x = saltelli_points(factors, n, seed)
    return analyze(factors, n, evaluate(x), seed, conf_level)


def device_evaluator(base: Device, tolerances: Sequence[Tolerance],
                     metrics: Sequence[str] | None = None, *,
                     over_etch: Mapping[str, float] | None = None,
                     **engine: Any) -> Evaluator:
    """``evaluate(X)`` for :func:`sobol_indices` on the device engine.

    The rows of X as tolerance deviations of ``base``
    (:func:`~beamgyro.design.process.changes_from_factors`), evaluated by
    :func:`beamgyro.design.engine.run_designs` (``engine``: its keyword arguments such as
    ``scheduler``, ``workers``, ``progress``).

    Parameters
    ----------
    base : Device
        The nominal design.
    tolerances : sequence of Tolerance
        The tolerances, one per column of X.
    metrics : sequence of str, optional
        Metric names (:data:`~beamgyro.design.metrics.METRICS`; None: the engine's default,
        the cheap ones).
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default
        :data:`~beamgyro.design.process.OVER_ETCH`).
    **engine
        Keyword arguments of :func:`beamgyro.design.engine.run_designs` (``scheduler``,
        ``workers``, ``progress``).

    Returns
    -------
    callable
        ``evaluate(X) -> {metric: (n,) values}`` (NaN where a design failed); raises
        KeyboardInterrupt when the engine run was interrupted.
    """
    from beamgyro.design.engine import run_designs

    def evaluate(x: np.ndarray) -> dict[str, np.ndarray]:
        changes = changes_from_factors(base, tolerances, x, over_etch=over_etch)
        ds = run_designs(base, changes, metrics, **engine)
        if ds.attrs.get("interrupted", 0):
            raise KeyboardInterrupt
        names = [str(k) for k, v in ds.data_vars.items()
                 if np.issubdtype(v.dtype, np.floating) and not str(k).endswith("_reason")]
        if metrics is not None:
            from beamgyro.design.metrics import resolve_metrics

            names = list(resolve_metrics(metrics))
        return {m: np.asarray(ds[m].values, dtype=float).ravel() for m in names}

    return evaluate


def device_sensitivity(base: Device, tolerances: Sequence[Tolerance],
                       metrics: Sequence[str] | None = None, n: int = 64,
                       seed: int | None = 0, *, conf_level: float = 0.95,
                       over_etch: Mapping[str, float] | None = None,
                       **engine: Any) -> SensitivityResult:
    """Sobol' indices of the design ``metrics`` of ``base`` to its ``tolerances``.

    The pipeline of :func:`sobol_indices` with :func:`device_evaluator`.

    Parameters
    ----------
    base : Device
        The nominal design.
    tolerances : sequence of Tolerance
        The tolerances (the factors).
    metrics : sequence of str, optional
        Metric names (:data:`~beamgyro.design.metrics.METRICS`; None: the engine's default,
        the cheap ones).
    n : int, optional
        Base sample size N (a power of 2); cost N (k + 2) designs.
    seed : int or None, optional
        Seed of the scrambled Sobol' sequence and of the bootstrap.
    conf_level : float, optional
        Confidence level of the bootstrap half-widths.
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default
        :data:`~beamgyro.design.process.OVER_ETCH`).
    **engine
        Keyword arguments of :func:`beamgyro.design.engine.run_designs` (``scheduler``,
        ``workers``, ``progress``).

    Returns
    -------
    SensitivityResult
        First-order and total indices of each metric to each tolerance.
    """
    evaluate = device_evaluator(base, tolerances, metrics, over_etch=over_etch, **engine)
    return sobol_indices([t.factor for t in tolerances], evaluate, n, seed, conf_level)
