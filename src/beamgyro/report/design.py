"""Report section of the fabrication-tolerance capability (issue 12): a Monte Carlo of the
device under the default tolerances, its yield, distributions and most sensitive tolerance.

Sized for the report budget: cheap metrics only (:data:`REPORT_METRICS`), a small scrambled
Sobol' sample in this process (no cluster start-up) and a small Saltelli design; the same
run at full size is ``beamgyro montecarlo --sobol``. The thesis has no fabrication-tolerance
numbers, so there are no reproduction rows.
"""

from __future__ import annotations

import math

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.design.montecarlo import (
    DEFAULT_SPEC,
    DEFAULT_TOLERANCES,
    MonteCarloOptions,
    default_spec,
    monte_carlo,
)
from beamgyro.device import Device
from beamgyro.report.base import Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values

__all__ = ["ORDER", "REPORT_METRICS", "ROWS", "SECTIONS", "design_rows", "montecarlo_section"]

ORDER = 80
#: metrics of the report's Monte Carlo (cheap ones: closed forms and 1D root finds)
REPORT_METRICS = ("mismatch", "tuning_voltage", "pull_in_margin")
#: metrics of the report's Sobol' indices (defined for every design; the tuning voltage is NaN
#: where a design is not tunable)
REPORT_SOBOL_METRICS = ("mismatch", "pull_in_margin")
#: designs of the report's Monte Carlo (scrambled Sobol' points) and Saltelli base size
REPORT_SAMPLES = 64
REPORT_SOBOL_BASE = 8


def _run(device: Device, spec=None):  # -> MonteCarloResult (memoised per device and spec)
    spec = default_spec() if spec is None else spec
    options = MonteCarloOptions(samples=REPORT_SAMPLES, seed=0, method="sobol",
                                metrics=REPORT_METRICS, sobol=True,
                                sobol_samples=REPORT_SOBOL_BASE,
                                sobol_metrics=REPORT_SOBOL_METRICS)
    return monte_carlo(device, DEFAULT_TOLERANCES, options, spec, scheduler="synchronous")


def montecarlo_section(device: Device, values: ReportValues | None = None) -> Section:
    """Monte Carlo under :data:`~beamgyro.design.montecarlo.DEFAULT_TOLERANCES`.

    Parameters
    ----------
    device : Device
        The device of the report.
    values : ReportValues, optional
        The report's values (its spec, :attr:`ReportValues.spec`; None: the default spec).

    Returns
    -------
    Section
        The report section: tolerance, metric-statistics, constraint and (with indices) Sobol'
        tables, the yield and the histogram figure.
    """
    values = values or report_values(device)
    res = memo(_run, device, values.spec)
    tol_rows = [[t.name, (f"{100 * t.sigma:g} %" if t.relative else
                          f"{t.sigma * 1e6:g} µm" if t.units == "m" else f"{t.sigma:g}"),
                 t.distribution] for t in res.tolerances]
    stat_rows = [[m, s.units, fmt(s.mean, 5), fmt(s.std, 4), fmt(s.p05, 5), fmt(s.p95, 5),
                  str(s.failed)] for m, s in res.stats.items()]
    con_rows = [[c.constraint.label, fmt(c.pass_rate, 3), str(c.undefined)]
                for c in res.yield_result.constraints]
    spec_text = ("the default spec (" + ", ".join(f"{k} = {v}" for k, v in DEFAULT_SPEC.items())
                 + ")" if values.spec is None else
                 f"the spec {values.spec.source} ("
                 + ", ".join(c.label for c in values.spec.constraints) + ")")
    blocks: list = [
        f"Fabrication-tolerance Monte Carlo of this device: {res.options.samples} designs "
        "(scrambled Sobol' points) of the process model (one over-etch per design narrows "
        "every width and widens every gap by 2δ; one device-layer thickness for beam and "
        "body), metrics through the design engine. The full-size run is `beamgyro montecarlo "
        "--samples 1000 --sobol`.",
        Table(["tolerance", "σ", "distribution"], tol_rows),
        Table(["metric", "unit", "mean", "std", "p05", "p95", "failed"], stat_rows),
        Table(["constraint", "pass rate", "undefined"], con_rows),
        f"Yield against {spec_text}: "
        f"{fmt(res.yield_fraction, 3)}. A design fails the tuning-voltage limit when DC "
        "tuning cannot match it at all (its drive axis is already softer than the sense "
        "axis: the drive DC only softens) or needs more than the limit.",
    ]
    sens = res.sensitivity
    if sens is not None:
        most = {m: sens.most_sensitive(m) for m in sens.metrics}
        text = "; ".join(f"{m}: {f}" for m, f in most.items() if f is not None)
        blocks.append(f"Most sensitive tolerance (largest total Sobol' index, Saltelli base "
                      f"N = {sens.base_samples}, {sens.evaluations} designs — indicative "
                      f"only at this size): {text or 'none'}.")
        rows = [[m, *(f"{sens.total[i, j]:.2f}" if math.isfinite(sens.total[i, j]) else "—"
                      for j in range(len(sens.factors)))]
                for i, m in enumerate(sens.metrics)]
        blocks.append(Table(["metric (S_T)", *sens.factors], rows))
    blocks.append(("design_montecarlo", plots.montecarlo_histograms(res)))
    return Section("Fabrication tolerances: Monte Carlo, yield, sensitivity (issue 12)",
                   blocks)


def design_rows() -> list:
    """No reproduction rows: the thesis has no fabrication-tolerance numbers.

    Returns
    -------
    list of ReproductionRow
        Always empty.
    """
    return []


SECTIONS = [montecarlo_section]
ROWS = [design_rows]
