"""Report section of the design specification: whether this device meets each constraint.

The spec is the report's (``beamgyro report --spec SPEC.toml``, the format of
:mod:`beamgyro.design.spec`; default: :func:`beamgyro.design.montecarlo.default_spec`, the
spec of the Monte Carlo section). Each constrained metric is evaluated for the device itself
by :func:`beamgyro.design.metrics.evaluate` (a failed metric is NaN with its reason and fails
its constraint). The thesis has no specification, so there are no reproduction rows.
"""

from __future__ import annotations

import math

from beamgyro.device import Device
from beamgyro.report.base import Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values

__all__ = ["ORDER", "ROWS", "SECTIONS", "spec_rows", "spec_section"]

ORDER = 12


def spec_section(device: Device, values: ReportValues | None = None) -> Section:
    """Pass/fail of each constraint of the report's spec for this device.

    Parameters
    ----------
    device : Device
        The device of the report.
    values : ReportValues, optional
        The report's values (:attr:`ReportValues.spec`; None there: the default spec).

    Returns
    -------
    Section
        The report section: one row per constraint (metric value, limit, pass / fail).
    """
    from beamgyro.design.metrics import evaluate
    from beamgyro.design.montecarlo import default_spec

    values = values or report_values(device)
    spec = values.spec if values.spec is not None else default_spec()
    record = evaluate(device, spec.metrics)
    rows = []
    n_pass = 0
    for c in spec.constraints:
        v = record.values.get(c.metric, math.nan)
        ok = bool(c.passes(v))
        n_pass += ok
        unit = "" if c.units in ("1", "") else c.units
        value = (f"{fmt(v, 6)} {unit}".strip() if math.isfinite(v) else
                 f"undefined: {record.reasons.get(c.metric, 'no value')}")
        rows.append([c.label, value, "pass" if ok else "FAIL"])
    source = ("the default spec (`--spec SPEC.toml` gives another)" if values.spec is None
              else f"`{spec.source}` (--spec)")
    verdict = ("meets every constraint" if n_pass == len(rows) else
               f"fails {len(rows) - n_pass} of {len(rows)} constraints")
    return Section("Specification: this device against its constraints", [
        f"Constraints of {source}, evaluated for this device at its operating point "
        "(metrics of `beamgyro sweep`, docs/design_sweep.md): the device "
        f"**{verdict}**.",
        Table(["constraint", "this device", "verdict"], rows),
    ])


def spec_rows() -> list:
    """No reproduction rows: the thesis has no specification.

    Returns
    -------
    list of ReproductionRow
        Always empty.
    """
    return []


SECTIONS = [spec_section]
ROWS = [spec_rows]
