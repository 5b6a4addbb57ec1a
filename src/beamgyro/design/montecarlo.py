"""Fabrication-tolerance Monte Carlo: distributions of the design metrics, yield, sensitivity.

One run (:func:`monte_carlo`):

1. ``samples`` random designs of the nominal device under the tolerances
   (:func:`beamgyro.design.process.sample_tolerances`: the process model, one over-etch per
   design acting on every width and gap);
2. their metrics through the one design engine (:func:`beamgyro.design.engine.run_designs`:
   dask.distributed, a local cluster by default or ``scheduler=ADDRESS``; a design whose
   metric fails is NaN with the reason);
3. per metric: mean, standard deviation, 5 / 50 / 95 % percentiles over the designs where it
   was computed, and how many failed;
4. the yield against a spec (:func:`beamgyro.design.spec.yield_of`; without a spec, the
   fraction of designs whose every metric was computed);
5. optionally (``sobol=True``) the Sobol' indices of each metric to each tolerance
   (:mod:`beamgyro.design.sensitivity`, a separate Saltelli design of
   ``sobol_samples (k + 2)`` designs through the same engine).

Default tolerances (:data:`DEFAULT_TOLERANCES`, used when none are given), a typical
silicon-on-insulator DRIE process for the thesis device (1σ values, normal):

=========================  =======  ===================================================
tolerance                  σ        effect
=========================  =======  ===================================================
process.over_etch          0.05 µm  per sidewall: widths −0.1 µm, gaps +0.1 µm, ...
process.thickness          2 %      device-layer thickness: beam and body thickness
material.youngs_modulus    1 %      Young's modulus (doping, crystal orientation)
=========================  =======  ===================================================

:data:`DEFAULT_SPEC` (the report's): tuning voltage <= 15 V, pull-in margin >= 2.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.design.process import (
    SAMPLING_METHODS,
    Tolerance,
    ToleranceSample,
    parse_tolerances,
    sample_tolerances,
)
from beamgyro.design.sensitivity import SensitivityResult, device_evaluator, sobol_indices
from beamgyro.design.spec import Spec, YieldResult, yield_of
from beamgyro.device import Device, DeviceError

__all__ = [
    "DEFAULT_METRICS",
    "DEFAULT_SPEC",
    "DEFAULT_TOLERANCES",
    "MetricStatistics",
    "MonteCarloOptions",
    "MonteCarloResult",
    "default_spec",
    "monte_carlo",
    "statistics",
]

#: tolerances of a run that names none (module doc)
DEFAULT_TOLERANCES: tuple[str, ...] = (
    "process.over_etch=0.05um",
    "process.thickness=2%",
    "material.youngs_modulus=1%",
)
#: metrics of a run that names none
DEFAULT_METRICS: tuple[str, ...] = ("mismatch", "tuning_voltage", "pull_in",
                                    "pull_in_margin", "scale_factor", "arw")
#: the report's spec (spec-file keys and values)
DEFAULT_SPEC: dict[str, Any] = {"max_tuning_voltage": "15 V", "min_pull_in_margin": 2}
#: most Monte-Carlo samples of one run
MAX_SAMPLES = 1_000_000

Evaluator = Callable[[np.ndarray], Mapping[str, np.ndarray]]


def default_spec() -> Spec:
    """:data:`DEFAULT_SPEC` as a :class:`~beamgyro.design.spec.Spec`.

    Returns
    -------
    Spec
        Tuning voltage <= 15 V and pull-in margin >= 2, ``source`` "default".
    """
    from beamgyro.design.spec import parse_spec

    return parse_spec({"spec": DEFAULT_SPEC}, source="default")


@dataclass(frozen=True)
class MonteCarloOptions:
    """Settings of a Monte-Carlo run.

    ``samples`` designs drawn by ``method`` ('random', 'sobol', 'lhs') from ``seed``;
    ``metrics`` (None: :data:`DEFAULT_METRICS`; spec metrics are added); ``sobol``: also
    the Sobol' indices from a Saltelli design of base size ``sobol_samples`` (a power of 2),
    of ``sobol_metrics`` (None: every metric of the run).

    Attributes
    ----------
    samples : number of designs, 1 to ``MAX_SAMPLES``.
    seed : seed of the sampling (integer >= 0; also of the Sobol' design and bootstrap).
    method : "random", "sobol" or "lhs".
    metrics : metric names (None: :data:`DEFAULT_METRICS`); the spec's metrics are added.
    sobol : also compute the Sobol' indices.
    sobol_samples : base size N of the Saltelli design (a power of 2).
    conf_level : confidence level of the Sobol' half-widths.
    sobol_metrics : metrics of the Sobol' indices (None: every metric of the run).
    """

    samples: int = 1000
    seed: int = 0
    method: str = "random"
    metrics: tuple[str, ...] | None = None
    sobol: bool = False
    sobol_samples: int = 64
    conf_level: float = 0.95
    sobol_metrics: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        n = self.samples
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
            raise DeviceError(f"samples = {n!r}: must be an integer in [1, {MAX_SAMPLES}]")
        if self.method not in SAMPLING_METHODS:
            raise DeviceError(f"method = {self.method!r}: must be one of "
                              f"{', '.join(SAMPLING_METHODS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise DeviceError(f"seed = {self.seed!r}: must be an integer >= 0")


@dataclass(frozen=True)
class MetricStatistics:
    """Distribution of one metric over the designs where it was computed (its unit).

    Attributes
    ----------
    name, units : the metric and its unit (UDUNITS spelling).
    mean, std : mean and sample standard deviation (NaN with fewer than two values).
    p05, p50, p95 : 5, 50 and 95 % percentiles.
    min, max : extreme values.
    valid, failed : designs where it was computed and where it is NaN.
    """

    name: str
    units: str
    mean: float
    std: float
    p05: float
    p50: float
    p95: float
    min: float
    max: float
    valid: int
    failed: int

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``mean``, ``std``, ``p05``, ``p50``, ``p95``, ...)."""
        return {"units": self.units, "mean": self.mean, "std": self.std, "p05": self.p05,
                "p50": self.p50, "p95": self.p95, "min": self.min, "max": self.max,
                "valid": self.valid, "failed": self.failed}


def statistics(name: str, values: Any, units: str = "1") -> MetricStatistics:
    """:class:`MetricStatistics` of ``values`` (NaN values are the failed designs).

    Parameters
    ----------
    name : str
        The metric's name.
    values : array_like
        Its value per design (NaN: failed).
    units : str, optional
        Its unit (UDUNITS spelling).

    Returns
    -------
    MetricStatistics
        Mean, standard deviation, percentiles and extremes of the finite values (NaN when
        there are none) and the counts.
    """
    v = np.asarray(values, dtype=float).ravel()
    ok = v[np.isfinite(v)]
    if ok.size == 0:
        nan = math.nan
        return MetricStatistics(name, units, nan, nan, nan, nan, nan, nan, nan, 0, v.size)
    p05, p50, p95 = np.percentile(ok, [5.0, 50.0, 95.0])
    std = float(np.std(ok, ddof=1)) if ok.size > 1 else math.nan
    return MetricStatistics(name, units, float(np.mean(ok)), std, float(p05), float(p50),
                            float(p95), float(ok.min()), float(ok.max()), int(ok.size),
                            int(v.size - ok.size))


@dataclass(frozen=True, eq=False, repr=False)
class MonteCarloResult(Result):
    """Result of :func:`monte_carlo`.

    ``dataset``: one element per design along ``design`` (the engine's layout: every
    metric, its ``_reason``, the tolerance deviations ``deviation`` (design, tolerance),
    ``passed``); ``stats``: metric -> :class:`MetricStatistics`; ``yield_result``:
    :class:`~beamgyro.design.spec.YieldResult`;
    ``sensitivity``: Sobol' indices or None.

    Attributes
    ----------
    tolerances : the parsed tolerances.
    sample : the sampled deviations and device changes.
    dataset : the per-design dataset (``xarray.Dataset``).
    stats : metric -> :class:`MetricStatistics`.
    yield_result : the yield against the spec.
    sensitivity : the Sobol' indices (None without ``sobol``).
    options : the run's options.
    success, message : False when the engine run failed or was interrupted (the message
        says why; with a ``store`` the same call resumes it).
    """

    tolerances: tuple[Tolerance, ...]
    sample: ToleranceSample
    dataset: Any = field(repr=False)
    stats: dict[str, MetricStatistics]
    yield_result: YieldResult
    sensitivity: SensitivityResult | None
    options: MonteCarloOptions
    success: bool
    message: str

    @property
    def yield_fraction(self) -> float:
        """Fraction of the designs meeting the spec."""
        return self.yield_result.yield_fraction

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``yield``, ``samples``, ``metrics`` {name: {mean, std, p05, p95, ...}},
        ``constraints`` (pass rates), ``failure_reasons``, ``tolerances``, ``sensitivity``."""
        y = self.yield_result.to_dict()
        return {
            "yield": self.yield_fraction,
            "samples": self.options.samples,
            "passed_count": y["passed_count"],
            "metrics": {k: s.to_dict() for k, s in self.stats.items()},
            "spec": y["spec"],
            "constraints": y["constraints"],
            "failure_reasons": y["failure_reasons"],
            "tolerances": [t.to_dict() for t in self.tolerances],
            "seed": self.options.seed,
            "method": self.options.method,
            "sensitivity": None if self.sensitivity is None else self.sensitivity.to_dict(),
            "retune": bool(self.dataset.attrs.get("retune", 0)),
            "success": self.success,
            "message": self.message,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """The per-design dataset with the statistics in each metric's attrs (``mean``,
        ``std``, ``p05``, ``p95``), the yield in the dataset attrs and, with Sobol', ``S1`` /
        ``ST`` over (sobol_metric, tolerance)."""
        ds = self.dataset.copy()
        for name, s in self.stats.items():
            if name in ds:
                ds[name].attrs.update({k: v for k, v in s.to_dict().items()
                                       if isinstance(v, int | float) and math.isfinite(v)})
        ds.attrs.update({"yield": self.yield_fraction, "samples": self.options.samples,
                         "seed": self.options.seed, "method": self.options.method,
                         "tolerances": "; ".join(t.text or t.name for t in self.tolerances),
                         "spec": "; ".join(c.label for c in (
                             self.yield_result.spec.constraints if self.yield_result.spec
                             else ())),
                         "success": int(self.success), "message": self.message})
        if self.sensitivity is not None:
            sx = self.sensitivity.to_xarray().rename({"metric": "sobol_metric",
                                                      "factor": "tolerance"})
            for k in ("S1", "ST", "S1_conf", "ST_conf"):
                ds[k] = sx[k]
        return ds


def _metric_names(options: MonteCarloOptions, spec: Spec | None) -> tuple[str, ...]:
    from beamgyro.design.metrics import resolve_metrics

    names = list(resolve_metrics(options.metrics if options.metrics is not None
                                 else DEFAULT_METRICS))
    for c in (spec.constraints if spec is not None else ()):
        if c.metric not in names:
            names.append(c.metric)
    return tuple(names)


def _units(name: str) -> str:
    try:
        from beamgyro.design.metrics import METRICS

        return METRICS[name].unit
    except (ImportError, KeyError):
        return "1"


def _callable_dataset(outputs: Mapping[str, np.ndarray], n: int):  # -> xarray.Dataset
    from beamgyro._core.serialize import dataset, var

    data = {}
    for name, y in outputs.items():
        y = np.asarray(y, dtype=float).ravel()
        if y.size != n:
            raise ValueError(f"{name}: {y.size} values for {n} samples")
        data[name] = var("design", y, _units(name), name)
    return dataset(data, coords={"design": var("design", np.arange(n), "1", "design index")})


def _with_deviations(ds: Any, sample: ToleranceSample):  # -> xarray.Dataset
    """``ds`` (one design per element along ``design``) with each design's deviations."""
    from beamgyro._core.serialize import label, var

    units = [t.factor.units for t in sample.tolerances]
    ds = ds.assign_coords(tolerance=label("tolerance", sample.names, "tolerance"),
                          tolerance_units=label("tolerance", units, "units of the deviation"))
    ds["deviation"] = var(("design", "tolerance"), sample.x, "mixed",
                          "deviation from nominal of each tolerance (units: tolerance_units; "
                          "1 = a fraction of the nominal value)")
    return ds


def _sobol_stage(base: Device, tols: Sequence[Tolerance], options: MonteCarloOptions,
                 names: Sequence[str], spec: Spec | None, over_etch: Any, store: Any,
                 engine: dict[str, Any]) -> SensitivityResult:
    """Sobol' indices of the metrics and, with a spec, of ``passed`` (the indicator of a
    design meeting the spec: which tolerance drives the yield)."""
    metrics = list(options.sobol_metrics or names)
    if spec is not None:
        metrics += [m for m in spec.metrics if m not in metrics]
    evaluate = device_evaluator(base, tols, metrics, over_etch=over_etch, store=store,
                                **engine)

    def with_pass(x: np.ndarray) -> dict[str, np.ndarray]:
        out = dict(evaluate(x))
        if spec is not None:
            ok = np.ones(x.shape[0], dtype=bool)
            for c in spec.constraints:
                ok &= c.passes(out[c.metric])
            out["passed"] = ok.astype(float)
        return {k: v for k, v in out.items() if k in (options.sobol_metrics or names)
                or k == "passed"}

    return sobol_indices([t.factor for t in tols], with_pass, options.sobol_samples,
                         options.seed, options.conf_level)


@contextmanager
def _shared_cluster(engine: dict[str, Any], shared: bool) -> Iterator[dict[str, Any]]:
    """``engine`` with one LocalCluster client for both stages of a run (samples, Sobol')
    when it would otherwise start one per stage."""
    if not shared or engine.get("scheduler") is not None:
        yield engine
        return
    from beamgyro.design.engine import _client, default_workers

    client, closers = _client(None, engine.get("workers") or default_workers())
    try:
        yield engine | {"scheduler": client}
    finally:
        for c in closers:
            try:
                c.close()
            except Exception:  # noqa: BLE001 - closing after an interrupt may race
                pass


def monte_carlo(base: Device, tolerances: Sequence[Tolerance | str] | None = None,
                options: MonteCarloOptions | None = None, spec: Spec | None = None, *,
                evaluate: Evaluator | None = None,
                over_etch: Mapping[str, float] | None = None,
                **engine: Any) -> MonteCarloResult:
    """Fabrication-tolerance Monte Carlo of ``base`` (module doc).

    Parameters
    ----------
    base : Device
        The nominal design (at its operating point).
    tolerances : sequence of Tolerance or str, optional
        Default :data:`DEFAULT_TOLERANCES`.
    options : MonteCarloOptions, optional
        Samples, seed, method, metrics, Sobol' settings (defaults when None).
    spec : Spec, optional
        Constraints for the yield; its metrics are evaluated too.
    evaluate : callable, optional
        A plain model ``evaluate(X) -> {metric: y}`` of the deviation matrix X (n × k)
        instead of the device engine (tests, analytic functions).
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default
        :data:`~beamgyro.design.process.OVER_ETCH`).
    **engine
        Keyword arguments of :func:`beamgyro.design.engine.run_designs` (``scheduler``,
        ``workers``, ``progress``, ``retune``: each sample's drive DC set to its own tuning
        voltage before its metrics, the Sobol' designs too); ``store`` is a folder holding
        the journals of the samples (``store/samples``) and of the Sobol' design
        (``store/sobol``): the same call again resumes both.

    Returns
    -------
    MonteCarloResult
        Per-design dataset, metric statistics, yield and (with ``sobol``) the indices.
    """
    options = MonteCarloOptions() if options is None else options
    store = engine.pop("store", None)
    if store is not None:
        try:
            Path(store).mkdir(exist_ok=True)
        except OSError as exc:
            raise DeviceError(f"store = {store}: {exc.strerror or exc}") from None
    texts = DEFAULT_TOLERANCES if tolerances is None else tolerances
    tols = parse_tolerances(list(texts), base, over_etch=over_etch)
    sample = sample_tolerances(base, tols, options.samples, options.seed, options.method,
                               over_etch=over_etch, full=True)
    assert isinstance(sample, ToleranceSample)
    with _shared_cluster(engine, evaluate is None and options.sobol) as engine:
        message = "ok"
        success = True
        if evaluate is not None:
            outputs = evaluate(sample.x)
            names = tuple(outputs)
            ds = _callable_dataset(outputs, options.samples)
        else:
            from beamgyro.design.engine import run_designs

            names = _metric_names(options, spec)
            ds = run_designs(base, sample.changes, list(names),
                             store=None if store is None else Path(store) / "samples",
                             **engine)
            success = bool(ds.attrs.get("success", 1))
            message = str(ds.attrs.get("message", "ok")) if not success else "ok"
        ds = _with_deviations(ds, sample)
        stats = {m: statistics(m, ds[m].values, ds[m].attrs.get("units", _units(m)))
                 for m in names}
        yres = yield_of(ds, spec, metrics=names)
        ds["passed"] = ("design", yres.passed.astype(np.int8),
                        {"units": "1", "long_name": "design meets the spec (1) or not (0)"})
        sens = None
        if options.sobol and success:
            factors = [t.factor for t in tols]
            try:
                if evaluate is not None:
                    sens = sobol_indices(factors, evaluate, options.sobol_samples,
                                         options.seed, options.conf_level)
                else:
                    sens = _sobol_stage(base, tols, options, names, spec, over_etch,
                                        None if store is None else Path(store) / "sobol",
                                        engine)
            except KeyboardInterrupt:
                success = False
                message = ("interrupted: the Monte Carlo finished, the Sobol' design did not"
                           + (f" (journal {store}: run again to resume)" if store else ""))
    return MonteCarloResult(tuple(tols), sample, ds, stats, yres, sens, options, success,
                            message)
