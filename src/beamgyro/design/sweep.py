"""Design sweeps: grid, Latin-hypercube and Sobol' designs over varied fields, one dataset.

:func:`sweep` turns a list of :class:`~beamgyro.design.fields.Vary` into designs
(:func:`design_changes`), evaluates them with :func:`~beamgyro.design.engine.run_designs` and,
for a grid, reshapes the dataset onto the varied fields as dimensions (:func:`to_grid`):

``grid``
    the Cartesian product of every field's ``LO:HI:N`` values (the last field varies
    fastest); the result has one dimension per field, coordinates in SI.
``lhs``
    ``samples`` designs of a Latin hypercube over the ranges (``scipy.stats.qmc.
    LatinHypercube``, seeded);
``sobol``
    ``samples`` points of a scrambled Sobol' sequence (``scipy.stats.qmc.Sobol``, seeded;
    a power of 2 keeps its balance properties).

Quasi-random designs stay along ``design``, each varied field a coordinate. The same
``seed`` gives the same designs, hence the same dataset.
"""

from __future__ import annotations

import itertools
import json
import math
import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from beamgyro.design.engine import run_designs
from beamgyro.design.fields import Vary
from beamgyro.device import Device, DeviceError

__all__ = ["MAX_DESIGNS", "SAMPLINGS", "design_changes", "sweep", "to_grid"]

Sampling = Literal["grid", "lhs", "sobol"]
SAMPLINGS = ("grid", "lhs", "sobol")
#: most designs of one sweep (grid product or samples)
MAX_DESIGNS = 1_000_000


def _check_varies(varies: Sequence[Vary]) -> list[Vary]:
    out = list(varies)
    if not out:
        raise DeviceError("--vary: give at least one field to vary (FIELD=LO:HI[:N])")
    seen: set[str] = set()
    for v in out:
        if not isinstance(v, Vary):
            raise TypeError(f"varies must hold Vary objects, not {type(v).__name__}")
        if v.field in seen:
            raise DeviceError(f"--vary {v.field}: the field is varied twice")
        seen.add(v.field)
    return out


def design_changes(varies: Sequence[Vary], sampling: Sampling = "grid",
                   samples: int | None = None, seed: int = 0) -> list[dict[str, float]]:
    """One ``{field: SI value}`` dict per design.

    ``grid`` needs a count on every field and no ``samples``; ``lhs`` / ``sobol`` need
    ``samples`` (they use the fields' ranges; a count there is ignored).

    Parameters
    ----------
    varies : sequence of Vary
        The varied fields (each at most once).
    sampling : {"grid", "lhs", "sobol"}, optional
        Cartesian grid of the fields' ``LO:HI:N`` values (the last field varies fastest),
        Latin hypercube or scrambled Sobol' sequence over their ranges.
    samples : int, optional
        Number of designs of ``lhs`` / ``sobol``, 1 to :data:`MAX_DESIGNS` (None for a
        grid).
    seed : int, optional
        Seed of the quasi-random sampling (the same seed gives the same designs).

    Returns
    -------
    list of dict of str to float
        One ``{field: SI value}`` dict per design.
    """
    varies = _check_varies(varies)
    if sampling not in SAMPLINGS:
        raise DeviceError(f"--sampling = {sampling!r}: must be one of {', '.join(SAMPLINGS)}")
    names = [v.field for v in varies]
    if sampling == "grid":
        if samples is not None:
            raise DeviceError(f"--samples = {samples}: only for --sampling lhs or sobol (a "
                              "grid's size is the product of the N of each --vary)")
        for v in varies:
            if v.count is None:
                raise DeviceError(f"--vary {v.field}={v.low:g}:{v.high:g}: a grid needs a "
                                  "count (FIELD=LO:HI:N), or use --sampling lhs / sobol")
        total = math.prod(v.count for v in varies)  # type: ignore[misc]
        if total > MAX_DESIGNS:
            raise DeviceError(f"--vary: the grid has {total} designs; at most {MAX_DESIGNS}")
        axes = [v.grid() for v in varies]
        return [dict(zip(names, point, strict=True)) for point in itertools.product(*axes)]
    if samples is None or isinstance(samples, bool) or not isinstance(samples, int) \
            or not 1 <= samples <= MAX_DESIGNS:
        raise DeviceError(f"--samples = {samples!r}: must be an integer in [1, {MAX_DESIGNS}] "
                          f"for --sampling {sampling}")
    from scipy.stats import qmc

    d = len(varies)
    if sampling == "lhs":
        unit = qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(samples)
    else:
        with warnings.catch_warnings():  # balance warning when samples is not 2**m
            warnings.simplefilter("ignore", UserWarning)
            unit = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random(samples)
    return [{v.field: v.scale(float(u)) for v, u in zip(varies, row, strict=True)}
            for row in unit]


def to_grid(ds: Any, varies: Sequence[Vary]):  # -> xarray.Dataset
    """A grid sweep's dataset (dimension ``design``, C order) with one dimension per field.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset of :func:`~beamgyro.design.engine.run_designs` over the designs of
        ``design_changes(varies, "grid")``, in that order.
    varies : sequence of Vary
        The varied fields, each with a count.

    Returns
    -------
    xarray.Dataset
        Every variable reshaped onto one dimension per field (named by the field, its grid
        values in SI as coordinate, attrs kept), the dataset attrs copied.
    """
    import xarray as xr

    names = [v.field for v in varies]
    shape = tuple(int(v.count) for v in varies)  # type: ignore[arg-type]
    coords = {}
    for v in varies:
        c = ds[v.field]
        coords[v.field] = (v.field, np.asarray(v.grid(), dtype=float), dict(c.attrs))
    data = {}
    for name, da in ds.data_vars.items():
        data[name] = (names, np.asarray(da.values).reshape(shape), dict(da.attrs))
    out = xr.Dataset(data, coords=coords)
    out.attrs.update(ds.attrs)
    return out


def sweep(base: Device, varies: Sequence[Vary], metrics: Sequence[str] | str | None = None, *,
          sampling: Sampling = "grid", samples: int | None = None, seed: int = 0,
          **engine: Any):  # -> xarray.Dataset
    """Metrics over the designs of ``varies`` (see module doc) as a labelled dataset.

    ``engine`` keywords go to :func:`~beamgyro.design.engine.run_designs` (``scheduler``,
    ``workers``, ``store``, ``progress``, ``chunk``, ``op``). A grid comes back with one
    dimension per varied field (an interrupted grid too: designs not evaluated are NaN and
    ``computed`` 0); lhs / sobol along ``design``. attrs add ``sampling``, ``samples``,
    ``seed`` and ``vary`` (JSON of the fields and ranges, SI).

    Parameters
    ----------
    base : Device
        The device the designs start from.
    varies : sequence of Vary
        The varied fields (each at most once).
    metrics : sequence of str or str, optional
        Metric names (:data:`~beamgyro.design.metrics.METRICS`; None: the cheap ones).
    sampling : {"grid", "lhs", "sobol"}, optional
        How the designs are drawn (:func:`design_changes`).
    samples : int, optional
        Number of designs of ``lhs`` / ``sobol`` (None for a grid).
    seed : int, optional
        Seed of the quasi-random sampling.
    **engine
        Keywords of :func:`~beamgyro.design.engine.run_designs`.

    Returns
    -------
    xarray.Dataset
        The metrics of every design: on one dimension per varied field for a grid, along
        ``design`` for lhs / sobol.
    """
    varies = _check_varies(varies)
    changes = design_changes(varies, sampling, samples, seed)
    ds = run_designs(base, changes, metrics, **engine)
    if sampling == "grid":
        ds = to_grid(ds, varies)
    ds.attrs.update({"sampling": sampling, "seed": int(seed),
                     "samples": len(changes),
                     "vary": json.dumps([v.to_dict() for v in varies])})
    return ds
