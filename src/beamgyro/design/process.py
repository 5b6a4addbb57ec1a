"""Fabrication process model: tolerances, their distributions and sampled device changes.

A tolerance is a random deviation of one *factor* of the fabrication process from its nominal
value. Two kinds:

``process.over_etch = 0.05um`` (absolute σ of the lateral over-etch δ, a length)
    One δ per sample, shared by every lateral (in-wafer-plane, x-y) feature: every etched
    sidewall recedes by δ. A feature bounded by two etched sidewalls therefore narrows by
    2δ and a gap between two etched sidewalls widens by 2δ (δ per side). The fields and
    their coefficients are :data:`OVER_ETCH` (field -> multiple of δ):

    ====================  =====  ==================================================
    field                 coeff  why
    ====================  =====  ==================================================
    beam.width            -2     both sidewalls of the beam (a, along y)
    beam.length           +2     the anchor and body sidewalls both recede
    body.width            -2     both sidewalls of the end body (a_M)
    body.length           -2     both sidewalls of the end body (L_M, along x)
    electrodes.length     -2     the plate overlap ends at the body's sidewalls
    electrodes.drive_gap  +2     body sidewall and electrode sidewall both recede
    electrodes.sense_gap  +2     body sidewall and electrode sidewall both recede
    ====================  =====  ==================================================

    The per-axis electrode lengths ``electrodes.drive_electrode_length`` and
    ``electrodes.sense_electrode_length`` (where the device gives them) move as
    ``electrodes.length`` (−2); the per-axis widths as ``electrodes.width`` (unchanged), so
    a device written with per-axis keys equal to the shared ones samples the same designs.
    Not changed: every thickness (beam, body: the device-layer thickness, not etched
    laterally; see ``process.thickness``) and the electrode widths (the plate's extent h
    across the gap is the structural thickness, set by the device layer; a process whose
    out-of-plane drive plate overlap is bounded by the body's etched sidewalls passes
    ``over_etch=OVER_ETCH | {"electrodes.drive_electrode_width": -2.0}``). The table is a
    parameter (``over_etch=`` of :func:`sample_tolerances`) for a process that differs.
    A negative δ is an under-etch.

``process.thickness = 2%`` (device-layer thickness, relative or absolute)
    One deviation per sample shared by ``beam.thickness`` and ``body.thickness`` (the beam
    and the body are etched from the same layer).

``<section>.<field> = 2%`` or ``= 0.2um`` (one device or operating-point field)
    A relative σ (``%``: a fraction of the nominal value) or an absolute σ in the field's
    units (``beam.thickness = 0.2um``, ``material.youngs_modulus = 1%``,
    ``operation.drive_dc = 10mV``).

Distributions: normal (the value is σ) by default; ``...:uniform`` makes it uniform on
±value (the value is the half-width, σ = value/√3). Deviations acting on the same field add:
``value = nominal·(1 + Σ relative) + Σ absolute`` (``process.over_etch`` is absolute).

Limits (a :class:`~beamgyro.device.DeviceError` naming the field, the value and the rule):
σ > 0; a relative σ at most :data:`MAX_RELATIVE` (10 %); an absolute σ such that the nominal
value minus :data:`SIGMA_MARGIN` (5) σ of the deviation stays positive for every field it
changes (over-etch: ``2·5σ < beam.width`` ...). A sampled design that is still outside the
device's validity is a failed design of the run (NaN + reason), not an error.

Sampling (:func:`sample_tolerances`): ``method='random'`` (numpy ``default_rng(seed)``),
``'sobol'`` (scrambled Sobol' points, ``scipy.stats.qmc``) or ``'lhs'`` (Latin hypercube),
mapped through the inverse CDF of each factor's distribution.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from beamgyro._core.units import parse_quantity, short_repr
from beamgyro.device import Device, DeviceError, check_number

__all__ = [
    "DISTRIBUTIONS",
    "Factor",
    "MAX_RELATIVE",
    "OVER_ETCH",
    "SAMPLING_METHODS",
    "SIGMA_MARGIN",
    "THICKNESS_FIELDS",
    "Tolerance",
    "ToleranceSample",
    "changes_from_factors",
    "factor_matrix",
    "parse_tolerance",
    "parse_tolerances",
    "sample_tolerances",
]

#: over-etch coefficients: field -> multiple of the per-sidewall over-etch δ (module doc)
OVER_ETCH: dict[str, float] = {
    "beam.width": -2.0,
    "beam.length": 2.0,
    "body.width": -2.0,
    "body.length": -2.0,
    "electrodes.length": -2.0,
    "electrodes.drive_electrode_length": -2.0,
    "electrodes.sense_electrode_length": -2.0,
    "electrodes.drive_gap": 2.0,
    "electrodes.sense_gap": 2.0,
}
#: fields sharing the device-layer thickness (``process.thickness``)
THICKNESS_FIELDS = ("beam.thickness", "body.thickness")
#: largest relative σ (or uniform half-width) of a tolerance
MAX_RELATIVE = 0.10
#: an absolute σ must keep ``nominal - SIGMA_MARGIN * |coeff| * σ > 0`` for each changed field
SIGMA_MARGIN = 5.0
DISTRIBUTIONS = ("normal", "uniform")
SAMPLING_METHODS = ("random", "sobol", "lhs")
#: most tolerances of one run
MAX_TOLERANCES = 32

Distribution = Literal["normal", "uniform"]
Method = Literal["random", "sobol", "lhs"]


@dataclass(frozen=True)
class Factor:
    """One random input of a Monte-Carlo or sensitivity run.

    ``distribution`` ``"normal"``: mean ``loc``, standard deviation ``scale``; ``"uniform"``:
    on ``[loc - scale, loc + scale]``. Units are the factor's (a fraction for a relative
    tolerance, SI for an absolute one); ``units`` is the UDUNITS spelling.

    Attributes
    ----------
    name : the factor's name (a tolerance name).
    distribution : "normal" or "uniform".
    scale : standard deviation (normal) or half-width (uniform).
    loc : mean (normal) or centre (uniform).
    units : UDUNITS spelling of the factor's units ("1": a fraction).
    """

    name: str
    distribution: Distribution = "normal"
    scale: float = 1.0
    loc: float = 0.0
    units: str = "1"

    @property
    def std(self) -> float:
        """Standard deviation of the factor."""
        return self.scale if self.distribution == "normal" else self.scale / math.sqrt(3.0)

    def from_uniform(self, u: np.ndarray) -> np.ndarray:
        """Map points of the unit interval through the inverse CDF."""
        u = np.asarray(u, dtype=float)
        if self.distribution == "uniform":
            return self.loc + self.scale * (2.0 * u - 1.0)
        from scipy.special import ndtri

        return self.loc + self.scale * ndtri(np.clip(u, 1e-16, 1.0 - 1e-16))

    def salib(self) -> tuple[str, list[float]]:
        """SALib ``(dist, bounds)``: ``norm`` with [mean, sd] or ``unif`` with [low, high]."""
        if self.distribution == "normal":
            return "norm", [self.loc, self.scale]
        return "unif", [self.loc - self.scale, self.loc + self.scale]


@dataclass(frozen=True)
class Tolerance:
    """One fabrication tolerance (module doc).

    Attributes
    ----------
    name : ``process.over_etch``, ``process.thickness`` or a device field.
    sigma : σ, or the half-width of a uniform distribution; a fraction when ``relative``,
        else SI.
    relative : True for a fraction of the nominal value (``%``).
    distribution : "normal" or "uniform".
    units : UDUNITS spelling of the field's units (of ``sigma`` when absolute).
    text : the text it was parsed from ("" when built directly).
    """

    name: str
    sigma: float
    relative: bool = False
    distribution: Distribution = "normal"
    units: str = "1"
    text: str = ""

    @property
    def factor(self) -> Factor:
        """The tolerance as a random :class:`Factor` (deviation from nominal, mean 0)."""
        return Factor(self.name, self.distribution, self.sigma, 0.0,
                      "1" if self.relative else self.units)

    def effect(self, over_etch: Mapping[str, float] | None = None) -> dict[str, float]:
        """Fields changed by this tolerance -> coefficient of its deviation."""
        if self.name == "process.over_etch":
            return dict(OVER_ETCH if over_etch is None else over_etch)
        if self.name == "process.thickness":
            return dict.fromkeys(THICKNESS_FIELDS, 1.0)
        return {self.name: 1.0}

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"name": self.name, "sigma": self.sigma, "relative": self.relative,
                "distribution": self.distribution, "units": "1" if self.relative else
                self.units, "std": self.factor.std, "text": self.text}


_PROCESS = ("process.over_etch", "process.thickness")


def _field_unit(name: str) -> str | None:
    """Unit of the design field ``name`` (:data:`beamgyro.design.fields.FIELDS`), or None."""
    from beamgyro.design.fields import FIELDS

    return FIELDS.get(name)


def _nominal(device: Device, name: str) -> float | None:
    section, _, key = name.partition(".")
    sec = getattr(device, section, None)
    return None if sec is None else getattr(sec, key, None)


_SPEC_RE = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*=\s*(.*?)\s*$")


def parse_tolerance(text: str, device: Device | None = None, *,
                    over_etch: Mapping[str, float] | None = None) -> Tolerance:
    """``'field=value[%][:normal|:uniform]'`` as a :class:`Tolerance` (module doc).

    Checked against ``device`` (default: the thesis device); :class:`DeviceError` naming the
    tolerance, the value and the rule otherwise.

    Parameters
    ----------
    text : str
        The tolerance, e.g. ``'process.over_etch=0.05um'`` or ``'beam.thickness=2%:uniform'``.
    device : Device, optional
        The nominal design the limits are checked against (default: the thesis device).
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default :data:`OVER_ETCH`).

    Returns
    -------
    Tolerance
        The parsed tolerance (σ in SI units, or a fraction when relative).
    """
    if not isinstance(text, str) or len(text) > 200:
        raise DeviceError(f"tolerance = {short_repr(text)}: must be a string "
                          "'field=value' of at most 200 characters")
    m = _SPEC_RE.match(text)
    if m is None:
        raise DeviceError(f"tolerance = {short_repr(text)}: must read 'field=value', e.g. "
                          "'process.over_etch=0.05um' or 'beam.thickness=2%'")
    name, value = m.group(1), m.group(2)
    where = f"tolerance {name}"
    dist = "normal"
    head, sep, tail = value.rpartition(":")
    if sep:
        if tail.strip() not in DISTRIBUTIONS:
            raise DeviceError(f"{where} = {short_repr(value)}: distribution must be one of "
                              f"{', '.join(DISTRIBUTIONS)}")
        dist, value = tail.strip(), head.strip()
    if name in _PROCESS:
        unit = "m"
    else:
        unit = _field_unit(name)
        if unit is None:
            raise DeviceError(
                f"{where} = {short_repr(value)}: unknown field; use process.over_etch, "
                "process.thickness or a device field such as beam.thickness, "
                "material.youngs_modulus, electrodes.drive_gap")
    relative = value.endswith("%")
    if relative:
        if name == "process.over_etch":
            raise DeviceError(f"{where} = {short_repr(value)}: must be a length (an absolute "
                              "over-etch per sidewall, e.g. 0.05um), not a percentage")
        sigma = check_number(where, value[:-1].strip() or "x", positive=True) / 100.0
        if sigma > MAX_RELATIVE:
            raise DeviceError(f"{where} = {short_repr(value)}: must be <= "
                              f"{100 * MAX_RELATIVE:g}% (a fabrication tolerance)")
    else:
        try:
            sigma = parse_quantity(value, unit, where)
        except ValueError as exc:
            raise DeviceError(str(exc)) from None
        sigma = check_number(where, sigma, positive=True)
    tol = Tolerance(name, sigma, relative, dist, unit if unit != "dimensionless" else "1",
                    text)
    _check_against(tol, Device.thesis() if device is None else device, over_etch)
    return tol


def _check_against(tol: Tolerance, device: Device,
                   over_etch: Mapping[str, float] | None = None) -> None:
    """The tolerance's deviation, at :data:`SIGMA_MARGIN` σ, keeps every changed field > 0."""
    if tol.name not in _PROCESS and _nominal(device, tol.name) is None:
        raise DeviceError(f"tolerance {tol.name} = {short_repr(tol.text or tol.sigma)}: the "
                          f"device has no {tol.name}")
    if tol.relative:
        return
    reach = SIGMA_MARGIN * tol.factor.std * math.sqrt(3.0) ** (tol.distribution == "uniform")
    for fname, coeff in tol.effect(over_etch).items():
        nominal = _nominal(device, fname)
        if nominal is None:
            if tol.name in _PROCESS:
                continue  # e.g. no body: the over-etch changes what exists
            raise DeviceError(f"tolerance {tol.name} = {tol.sigma:g}: the device has no "
                              f"{fname}")
        if fname == "operation.rotation_rate":
            continue  # signed: any deviation is a valid rate
        if nominal - reach * abs(coeff) <= 0:
            limit = nominal / (SIGMA_MARGIN * abs(coeff))
            raise DeviceError(
                f"tolerance {tol.name} = {tol.sigma:.6g} {tol.units}: must be < "
                f"{limit:.6g} {tol.units} ({SIGMA_MARGIN:g} σ must keep {fname} = "
                f"{nominal:.6g} {tol.units} positive)")


def parse_tolerances(texts: Sequence[str | Tolerance], device: Device | None = None, *,
                     over_etch: Mapping[str, float] | None = None) -> list[Tolerance]:
    """Several tolerances (text or already parsed); each name at most once.

    At least one and at most :data:`MAX_TOLERANCES` (DeviceError otherwise).

    Parameters
    ----------
    texts : sequence of str or Tolerance
        The tolerances, as text (:func:`parse_tolerance`) or parsed.
    device : Device, optional
        The nominal design the texts are checked against (default: the thesis device).
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default :data:`OVER_ETCH`).

    Returns
    -------
    list of Tolerance
        The tolerances in the given order.
    """
    if len(texts) > MAX_TOLERANCES:
        raise DeviceError(f"--tolerance = {len(texts)} tolerances: at most {MAX_TOLERANCES}")
    if not texts:
        raise DeviceError("--tolerance: at least one tolerance is required")
    out = [t if isinstance(t, Tolerance) else parse_tolerance(t, device, over_etch=over_etch)
           for t in texts]
    seen: set[str] = set()
    for t in out:
        if t.name in seen:
            raise DeviceError(f"tolerance {t.name} = {short_repr(t.text)}: given twice")
        seen.add(t.name)
    return out


def factor_matrix(factors: Sequence[Factor], n: int, seed: int | None = 0,
                  method: Method = "random") -> np.ndarray:
    """``n`` samples of the factors, shape (n, len(factors)) (module doc: methods).

    Parameters
    ----------
    factors : sequence of Factor
        The random inputs.
    n : int
        Number of samples.
    seed : int or None, optional
        Seed of numpy ``default_rng`` or of the scrambled QMC engine.
    method : {"random", "sobol", "lhs"}, optional
        Plain random, scrambled Sobol' or Latin-hypercube points.

    Returns
    -------
    ndarray
        (n, len(factors)) samples, each column in its factor's units.
    """
    if method not in SAMPLING_METHODS:
        raise DeviceError(f"method = {short_repr(method)}: must be one of "
                          f"{', '.join(SAMPLING_METHODS)}")
    k = len(factors)
    if method == "random":  # exact normals (not through the inverse CDF of uniforms)
        rng = np.random.default_rng(seed)
        z = rng.standard_normal((n, k))
        u = rng.random((n, k))
        cols = [f.loc + f.scale * z[:, j] if f.distribution == "normal"
                else f.from_uniform(u[:, j]) for j, f in enumerate(factors)]
    else:
        import warnings

        from scipy.stats import qmc

        engine = (qmc.Sobol(k, scramble=True, seed=seed) if method == "sobol"
                  else qmc.LatinHypercube(k, seed=seed))
        with warnings.catch_warnings():  # Sobol' balance needs 2^m points; any n is allowed
            warnings.simplefilter("ignore", UserWarning)
            u = engine.random(n)
        cols = [f.from_uniform(u[:, j]) for j, f in enumerate(factors)]
    return np.column_stack(cols) if k else np.empty((n, 0))


def changes_from_factors(base: Device, tolerances: Sequence[Tolerance], x: np.ndarray, *,
                         over_etch: Mapping[str, float] | None = None
                         ) -> list[dict[str, float]]:
    """Device changes ``{field: SI value}`` of each row of the deviation matrix ``x``.

    ``value = nominal·(1 + Σ relative deviations) + Σ coeff·absolute deviations`` over the
    tolerances acting on the field (module doc). Fields the device lacks (no body) are skipped.

    Parameters
    ----------
    base : Device
        The nominal design.
    tolerances : sequence of Tolerance
        The tolerances, one per column of ``x``.
    x : ndarray
        (n, k) deviations (each column in its tolerance's units: a fraction or SI).
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default :data:`OVER_ETCH`).

    Returns
    -------
    list of dict
        ``{field: SI value}`` per row of ``x``.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[1] != len(tolerances):
        raise ValueError(f"{x.shape[1]} columns for {len(tolerances)} tolerances")
    rel: dict[str, np.ndarray] = {}
    add: dict[str, np.ndarray] = {}
    for j, tol in enumerate(tolerances):
        for fname, coeff in tol.effect(over_etch).items():
            if _nominal(base, fname) is None:
                continue
            bucket = rel if tol.relative else add
            bucket[fname] = bucket.get(fname, 0.0) + coeff * x[:, j]
    fields = sorted(set(rel) | set(add))
    values = {}
    for fname in fields:
        nominal = float(_nominal(base, fname))
        values[fname] = nominal * (1.0 + rel.get(fname, 0.0)) + add.get(fname, 0.0)
    return [{f: float(values[f][i]) for f in fields} for i in range(x.shape[0])]


@dataclass(frozen=True)
class ToleranceSample:
    """Samples of the tolerances: deviations and the device changes of each sample.

    Attributes
    ----------
    tolerances : the k tolerances (columns of ``x``).
    x : (n, k) deviations, each tolerance's units.
    changes : ``{field: SI value}`` per sample.
    seed : seed of the sampling.
    method : "random", "sobol" or "lhs".
    """

    tolerances: tuple[Tolerance, ...]
    x: np.ndarray
    changes: list[dict[str, float]] = field(repr=False)
    seed: int | None = 0
    method: str = "random"

    @property
    def names(self) -> list[str]:
        """Tolerance names (columns of ``x``)."""
        return [t.name for t in self.tolerances]


def sample_tolerances(base: Device, tolerances: Sequence[Tolerance | str], n: int,
                      seed: int | None = 0, method: Method = "random", *,
                      over_etch: Mapping[str, float] | None = None,
                      full: bool = False) -> list[dict[str, float]] | ToleranceSample:
    """``n`` random designs of ``base`` under ``tolerances`` as device changes.

    Parameters
    ----------
    base : Device
        The nominal design.
    tolerances : sequence of Tolerance or str
        Parsed tolerances or their text (``'process.over_etch=0.05um'``, ``'beam.thickness=2%'``).
    n : int
        Number of samples (>= 1).
    seed : int
        Seed of the generator (numpy ``default_rng`` or the scrambled QMC engine).
    method : {'random', 'sobol', 'lhs'}
        Plain random, scrambled Sobol' or Latin-hypercube points.
    over_etch : mapping of str to float, optional
        Over-etch coefficients field -> multiple of δ (default :data:`OVER_ETCH`).
    full : bool
        Return the :class:`ToleranceSample` (deviations and changes) instead of the changes.

    Returns
    -------
    list of dict or ToleranceSample
        ``{field: SI value}`` per sample (for ``design.fields.apply_changes``), or with
        ``full`` the :class:`ToleranceSample`.
    """
    tols = parse_tolerances(tolerances, base, over_etch=over_etch)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise DeviceError(f"samples = {short_repr(n)}: must be an integer >= 1")
    x = factor_matrix([t.factor for t in tols], int(n), seed, method)
    changes = changes_from_factors(base, tols, x, over_etch=over_etch)
    if full:
        return ToleranceSample(tuple(tols), x, changes, seed, method)
    return changes
