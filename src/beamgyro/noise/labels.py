"""Labelled (xarray) views of the noise results: units per variable, netCDF-safe attributes.

Rules of :func:`to_dataset`: a finite or NaN number is a 0-d data variable with
``attrs["units"]``; a 1-d array is a variable along the dimension given in ``dims`` (its
coordinate, when that is also a field, carries its units too); strings go to the dataset's
attributes, booleans too (as int 0/1); None is omitted. Units follow the field-name suffix
(``_deg_s`` → deg/s, ``_hz`` → Hz, …) or the explicit table below; "1" is dimensionless
(gap fractions are dimensionless: displacement / electrode gap).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

#: explicit units by field name (checked before the suffix rules)
UNITS: dict[str, str] = {
    "vac_v": "V",
    "vac_single_valued_max_v": "V",
    "drive_amplitude": "1",
    "drive_amplitude_linear": "1",
    "drive_amplitude_nonlinear": "1",
    "drive_amplitude_analytic": "1",
    "noise_sense_amplitude": "1",
    "sense_power": "1",
    "ratio": "1",
    "thesis_factor": "1",
    "edf": "1",
    "ci_level": "1",
    "n_drive_states": "1",
    "steps_per_period": "1",
    "speed": "1",
    "rate_noise_density_analytic": "deg/s/sqrt(Hz)",
    "rate_noise_density_linear": "deg/s/sqrt(Hz)",
    "sample_rate_hz": "Hz",
}
#: suffix rules, longest first
_SUFFIX: tuple[tuple[str, str], ...] = (
    ("_deg_s_per_sqrt_hz", "deg/s/sqrt(Hz)"),
    ("_deg_per_sqrt_h", "deg/sqrt(h)"),
    ("_gap_per_deg_s", "1/(deg/s)"),
    ("_n_per_deg_s", "N/(deg/s)"),
    ("_n2_per_hz", "N^2/Hz"),
    ("_deg_s", "deg/s"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_k", "K"),
    ("_n", "N"),
    ("_s", "s"),
    ("_v", "V"),
)


def units_of(name: str) -> str:
    """Units of a noise-result field from its name ("1" when dimensionless or unknown).

    Parameters
    ----------
    name : str
        Field name (the explicit :data:`UNITS` table first, then the suffix rules).

    Returns
    -------
    str
        The units string (e.g. ``"deg/s"``, ``"Hz"``; ``"1"`` when dimensionless or unknown).
    """
    if name in UNITS:
        return UNITS[name]
    for suf, unit in _SUFFIX:
        if name.endswith(suf):
            return unit
    return "1"


def _attr(value: Any) -> Any:
    if isinstance(value, bool | np.bool_):
        return int(bool(value))
    if isinstance(value, np.generic):
        return value.item()
    return value


def to_dataset(fields: Mapping[str, Any], *, dims: Mapping[str, str] | None = None,
               coords: Mapping[str, str] | None = None, title: str = "",
               skip: tuple[str, ...] = ()):  # -> xarray.Dataset
    """Build the xarray.Dataset of a result's fields (see the module doc for the rules).

    Nested mappings and lists are skipped (give them flat).

    Parameters
    ----------
    fields : mapping
        Field name to value (numbers, 1-d arrays, strings, booleans, None).
    dims : mapping, optional
        Maps an array field to its dimension name (1-d arrays not named here are skipped).
    coords : mapping, optional
        Maps a dimension to the field used as its coordinate.
    title : str, optional
        The dataset's ``title`` attribute (none when empty).
    skip : tuple of str, optional
        Field names left out.

    Returns
    -------
    xarray.Dataset
        Numbers as 0-d variables and arrays along their dimensions, each with ``attrs["units"]``;
        strings and booleans (as 0/1) as dataset attributes.
    """
    import xarray as xr

    dims = dict(dims or {})
    coords = dict(coords or {})
    data: dict[str, Any] = {}
    attrs: dict[str, Any] = {"title": title} if title else {}
    coord_fields = set(coords.values())
    for name, value in fields.items():
        if name in skip or value is None or name in coord_fields:
            continue
        if isinstance(value, str):
            attrs[name] = value
        elif isinstance(value, bool | np.bool_):
            attrs[name] = int(bool(value))
        elif isinstance(value, int | float | np.integer | np.floating):
            v = value.item() if isinstance(value, np.generic) else value
            if isinstance(v, int):
                data[name] = ((), np.int64(v), {"units": units_of(name)})
            else:
                data[name] = ((), float(v), {"units": units_of(name)})
        elif isinstance(value, np.ndarray) and value.ndim == 1 and name in dims:
            arr = value.astype(int) if value.dtype == bool else value
            data[name] = ((dims[name],), arr, {"units": units_of(name)})
    cvars = {}
    for dim, field in coords.items():
        value = np.asarray(fields[field])
        cvars[dim] = ((dim,), value, {"units": units_of(field), "long_name": field})
    ds = xr.Dataset(data, coords=cvars)
    ds.attrs.update({k: _attr(v) for k, v in attrs.items()})
    for k, v in list(ds.attrs.items()):
        if isinstance(v, float) and not math.isfinite(v):
            ds.attrs[k] = str(v)
    return ds
