"""Design space: metrics of a device, sweeps and many-design evaluation on dask.distributed.

* :mod:`.fields` — the device / operating-point fields a study varies (``beam.width``,
  ``operation.drive_dc``), ``--vary`` parsing, :func:`apply_changes`;
* :mod:`.metrics` — :data:`METRICS` (name -> function, unit, long name, cost) and
  :func:`evaluate` (device -> :class:`DesignRecord`, NaN + reason on failure);
* :mod:`.engine` — :func:`run_designs`: many designs in chunks on a dask cluster (local,
  external or in-process), streamed to a resumable journal, as an xarray Dataset;
* :mod:`.sweep` — grid / Latin-hypercube / Sobol' designs and :func:`sweep`;
* :mod:`.process` — fabrication tolerances (over-etch acting on every width and gap together)
  and their samples as design changes;
* :mod:`.spec` — spec files, constraints and the yield of a dataset;
* :mod:`.sensitivity` — Sobol' indices (SALib) through sampler -> engine -> analysis;
* :mod:`.montecarlo` — the tolerance Monte Carlo (distributions, yield, sensitivity);
* :mod:`.optimize` — nominal and robust optimisation (pymoo GA / NSGA-II).
"""

from __future__ import annotations

from beamgyro.design.engine import run_designs
from beamgyro.design.fields import FIELDS, Vary, apply_changes, parse_vary
from beamgyro.design.metrics import CHEAP, METRICS, DesignRecord, Metric, evaluate, resolve_metrics

__all__ = [
    "CHEAP",
    "FIELDS",
    "METRICS",
    "DesignRecord",
    "Metric",
    "Vary",
    "apply_changes",
    "evaluate",
    "parse_vary",
    "resolve_metrics",
    "run_designs",
]
