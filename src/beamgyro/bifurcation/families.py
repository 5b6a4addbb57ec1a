"""Steady-response problems of the gyroscope as functions of any named parameters.

A *family* is the residual ``R(u; p)`` of one response method with some parameters free:

* ``"perturbation"``: the Cartesian slow flow (thesis eqs. 4.46–4.50, Jacobian 4.51) of
  :class:`~beamgyro.perturbation.modulation.SlowFlow`, ``u`` its state scaled by a fixed
  amplitude, ``R`` scaled by the drive half-bandwidth; stability: eigenvalues (continuous);
* ``"shooting"``: the period map ``P(x) = Φ_T(x) − x`` of the full ROM on the one compiled
  core (:class:`~beamgyro.shooting.flow.RomFlow`, ``numerics.integrate_fixed`` with the
  variational equations), ``J = Φ(T) − I``; stability: Floquet multipliers (discrete).

Parameters (:data:`PARAMETERS`): the forcing, σ [Hz] and V_AC [V], and the operating-point
fields drive DC, sense DC [V], rotation rate [deg/s] and the quality factor of both axes.
An operating-point value is applied to the base ROM with
:meth:`~beamgyro.rom.reduced.ReducedOrderModel.with_operation` (the modal coefficients and
the groups are reused: the same as :func:`beamgyro.rom.build.rom_at` at that point, checked
as it checks; a value outside the model's validity, e.g. a DC voltage beyond the exact static
pull-in, makes the point not evaluable, as a contact does); the models are cached per value. The
detuning σ is always measured from the effective drive frequency of the ROM at the current
operating point (as in every response).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro.device import DeviceError
from beamgyro.device.operating_point import OperatingPoint

__all__ = ["PARAMETERS", "Family", "canonical_parameter", "family"]


@dataclass(frozen=True)
class Parameter:
    """A named continuation parameter: JSON key, unit, long name, operating-point field."""

    name: str
    key: str
    unit: str
    long_name: str
    field: str | None  # OperatingPoint field (None: a forcing parameter)


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("sigma", "sigma_hz", "Hz", "detuning sigma from the effective drive frequency",
              None),
    Parameter("vac", "vac_v", "V", "AC drive amplitude V_AC", None),
    Parameter("drive_dc", "drive_dc_v", "V", "drive DC voltage V_w", "drive_dc"),
    Parameter("sense_dc", "sense_dc_v", "V", "sense DC voltage V_v", "sense_dc"),
    Parameter("rate", "rate_deg_s", "deg/s", "base rotation rate", "rate_deg_s"),
    Parameter("q", "quality_factor", "1", "quality factor of both axes", "quality_factor"),
)}
_ALIASES = {"vdc": "drive_dc", "v_dc": "drive_dc", "sigma_hz": "sigma", "vac_v": "vac",
            "quality_factor": "q", "rate_deg_s": "rate", "drive_dc_v": "drive_dc",
            "sense_dc_v": "sense_dc", "omega": "rate"}


def canonical_parameter(name: str, field: str = "parameter") -> str:
    """The canonical name of a parameter spelling (``vdc`` -> ``drive_dc``), or DeviceError.

    Parameters
    ----------
    name : str
        A parameter name, a JSON key or an alias (case and ``-`` / ``_`` insensitive).
    field : str, optional
        Name of the user input in the error message.

    Returns
    -------
    str
        A key of :data:`PARAMETERS`.
    """
    key = str(name).strip().lower().replace("-", "_")
    key = _ALIASES.get(key, key)
    if key not in PARAMETERS:
        raise DeviceError(f"{field} = {name!r}: must be one of "
                          f"{', '.join(PARAMETERS)} (or vdc)")
    return key


def _base_values(rom: Any, vac: float | None, sigma_hz: float | None) -> dict[str, float]:
    op = rom.device.operation
    return {"sigma": 0.0 if sigma_hz is None else float(sigma_hz),
            "vac": float(rom.drive_ac if vac is None else vac),
            "drive_dc": float(op.drive_dc), "sense_dc": float(op.sense_dc),
            "rate": float(op.rotation_rate_deg_s), "q": float(op.quality_factor_drive)}


class Family:
    """Base: parameter bookkeeping, model cache, finite-difference parameter derivatives.

    Attributes
    ----------
    method : "perturbation" or "shooting".
    free : names of the free parameters, in the order of the vector ``p``.
    base : values of every parameter where it is not free.
    n : dimension of the state.
    stability_kind : "continuous" or "discrete".

    Parameters
    ----------
    rom : ReducedOrderModel
        The base ROM (its operating point is the base of the operating-point parameters).
    free : tuple of str
        Names (or aliases) of the free parameters.
    base : mapping of str to float
        Value of every parameter of :data:`PARAMETERS` (used where it is not free).
    """

    method = ""
    stability_kind = "continuous"

    def __init__(self, rom: Any, free: tuple[str, ...], base: Mapping[str, float]) -> None:
        self.rom = rom
        self.free = tuple(canonical_parameter(f) for f in free)
        self.base = dict(base)
        self._models: OrderedDict = OrderedDict()
        self.contacts = 0
        self.last_contact = ""
        self.n_evaluations = 0

    # -- parameters ----------------------------------------------------------------------------
    def values(self, p: np.ndarray | float) -> dict[str, float]:
        """All parameter values at the free values ``p``."""
        pv = np.atleast_1d(np.asarray(p, dtype=float))
        out = dict(self.base)
        for name, val in zip(self.free, pv, strict=True):
            out[name] = float(val)
        return out

    def operating_point(self, vals: Mapping[str, float]) -> OperatingPoint:
        """The operating-point overrides of ``vals`` that differ from the base ROM's."""
        op = self.rom.device.operation
        ch: dict[str, float] = {}
        if vals["drive_dc"] != op.drive_dc:
            ch["drive_dc"] = vals["drive_dc"]
        if vals["sense_dc"] != op.sense_dc:
            ch["sense_dc"] = vals["sense_dc"]
        if vals["rate"] != op.rotation_rate_deg_s:
            ch["rate_deg_s"] = vals["rate"]
        if vals["q"] != op.quality_factor_drive or vals["q"] != op.quality_factor_sense:
            ch["quality_factor"] = vals["q"]
        return OperatingPoint(**ch)

    def rom_for(self, vals: Mapping[str, float]) -> Any:
        """The ROM at the operating-point values of ``vals`` (base ROM when unchanged)."""
        point = self.operating_point(vals)
        changes = point.changes()
        if not changes:
            return self.rom
        if vals["drive_dc"] < 0 or vals["sense_dc"] < 0 or not vals["q"] > 0:
            raise _Invalid("operating point outside the model's range")
        try:  # checked (with the base ROM's groups: cheap); outside validity: not evaluable
            return self.rom.with_operation(**changes)
        except DeviceError as exc:
            raise _Invalid(str(exc)) from None

    def model(self, vals: Mapping[str, float]) -> Any:
        """The method's model at the operating point of ``vals`` (cached, LRU of 32)."""
        key = (vals["drive_dc"], vals["sense_dc"], vals["rate"], vals["q"])
        hit = self._models.get(key)
        if hit is not None:
            self._models.move_to_end(key)
            return hit
        m = self._build(self.rom_for(vals))
        self._models[key] = m
        while len(self._models) > 32:
            self._models.popitem(last=False)
        return m

    def _build(self, rom: Any) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- the problem ---------------------------------------------------------------------------
    def evaluate(self, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(R, J_u)`` at state ``u`` and free parameters ``p`` (NaN where not evaluable)."""
        self.n_evaluations += 1
        try:
            return self._evaluate(np.asarray(u, dtype=float), self.values(p))
        except _Invalid as exc:
            self.contacts += 1
            self.last_contact = str(exc)
        except (DeviceError, ValueError, np.linalg.LinAlgError, ZeroDivisionError) as exc:
            self.last_contact = f"{type(exc).__name__}: {exc}"
        return np.full(self.n, np.nan), np.full((self.n, self.n), np.nan)

    def _evaluate(self, u: np.ndarray, vals: dict[str, float]
                  ) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def step(self, k: int) -> float:
        """Finite-difference step of free parameter k (absolute)."""
        name = self.free[k]
        v = abs(self.base.get(name, 0.0))
        typical = {"sigma": 1.0, "vac": 0.1, "drive_dc": 0.1, "sense_dc": 0.1, "rate": 1.0,
                   "q": 1.0}[name]
        return 1e-6 * max(typical, v)

    def one_parameter(self, fixed_rest: np.ndarray | None = None) -> tuple[Any, Any]:
        """(residual, jacobian) callbacks of the engine in the first free parameter.

        Further free parameters are held at ``fixed_rest``; ``J_p`` by central differences.
        """
        rest = np.zeros(0) if fixed_rest is None else np.asarray(fixed_rest, dtype=float)
        h = self.step(0)
        cache: dict[str, Any] = {}

        def pv(p: float) -> np.ndarray:
            return np.concatenate([[p], rest])

        def residual(u: np.ndarray, p: float) -> np.ndarray:
            r, j = self.evaluate(u, pv(p))
            cache["key"], cache["j"] = (u.tobytes(), p), j
            return r

        def jacobian(u: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
            if cache.get("key") != (u.tobytes(), p):
                residual(u, p)
            rp = self.evaluate(u, pv(p + h))[0]
            rm = self.evaluate(u, pv(p - h))[0]
            return cache["j"], (rp - rm) / (2 * h)

        return residual, jacobian

    def stability(self, u: np.ndarray, p: float, ju: np.ndarray) -> np.ndarray:
        """Eigenvalues (perturbation) or Floquet multipliers (shooting) from ``J_u``."""
        if self.stability_kind == "discrete":
            mu = np.linalg.eigvals(ju + np.eye(ju.shape[0]))
            return mu[np.argsort(-np.abs(mu), kind="stable")]
        return np.linalg.eigvals(ju)

    def amplitudes(self, u: np.ndarray, p: np.ndarray) -> dict[str, float]:
        """``drive_max`` (max of w_c), ``drive_min``, ``sense_max``, ``sense_min`` [gap]."""
        raise NotImplementedError  # pragma: no cover

    def amplitude_arrays(self, us: np.ndarray, ps: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`amplitudes` of the rows of ``us`` at the rows of ``ps`` (arrays)."""
        rows = [self.amplitudes(u, p) for u, p in zip(us, ps, strict=True)]
        keys = ("drive_max", "drive_min", "sense_max", "sense_min")
        return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}

    def bounded(self, u: np.ndarray, p: np.ndarray, cap: float) -> bool:
        """The response at (u, p) stays below ``cap`` gaps (cheap estimate)."""
        raise NotImplementedError  # pragma: no cover


class _Invalid(Exception):
    """The point cannot be evaluated: contact, or an operating point without equilibrium."""


class PerturbationFamily(Family):
    """The slow flow as a family (state scaled by ``U``, residual by ``U r``)."""

    method = "perturbation"
    stability_kind = "continuous"

    def __init__(self, rom: Any, free: tuple[str, ...], base: Mapping[str, float],
                 form: str = "taylor") -> None:
        super().__init__(rom, free, base)
        from beamgyro.perturbation.modulation import SlowFlow

        self.form = form
        self.n = 4
        sf = SlowFlow(rom, self.base["vac"], form)
        nf = sf.normal_form(1.0)
        self.r = max(abs(nf["lambda"][0].real), 1e-300)
        v = max(self.base["vac"], 1e-3)
        self.U = max(2 * abs(nf["force"][0]) * v / self.r, 1e-12)  # linear peak amplitude
        self._models[(self.base["drive_dc"], self.base["sense_dc"], self.base["rate"],
                      self.base["q"])] = sf

    def _build(self, rom: Any) -> Any:
        from beamgyro.perturbation.modulation import SlowFlow

        try:
            return SlowFlow(rom, self.base["vac"], self.form)
        except DeviceError as exc:
            raise _Invalid(str(exc)) from None

    def _evaluate(self, u: np.ndarray, vals: dict[str, float]
                  ) -> tuple[np.ndarray, np.ndarray]:
        sf = self.model(vals)
        x = self.U * u
        f = sf.cartesian(x, vals["sigma"], vals["vac"]) / (self.U * self.r)
        j = sf.jacobian(x, vals["sigma"], vals["vac"]) / self.r
        return f, j

    def states(self, p: np.ndarray) -> list[np.ndarray]:
        """Every steady state at ``p`` (scaled), from the normal-form polynomial."""
        vals = self.values(p)
        sf = self.model(vals)
        return [st.u / self.U for st in sf.steady_states(vals["sigma"], vals["vac"])]

    def amplitudes(self, u: np.ndarray, p: np.ndarray) -> dict[str, float]:
        vals = self.values(p)
        a = self.model(vals).amplitudes(self.U * np.asarray(u)[None, :])
        d, dd = float(a["drive_amplitude"][0]), float(a["drive_dynamic_amplitude"][0])
        s, sd = float(a["sense_amplitude"][0]), float(a["sense_dynamic_amplitude"][0])
        return {"drive_max": d, "drive_min": d - 2 * dd, "sense_max": s, "sense_min": s - 2 * sd}

    def amplitude_arrays(self, us: np.ndarray, ps: np.ndarray) -> dict[str, np.ndarray]:
        us, ps = np.atleast_2d(us), np.atleast_2d(ps)
        keys = ("drive_max", "drive_min", "sense_max", "sense_min")
        out = {k: np.full(us.shape[0], np.nan) for k in keys}
        groups: dict[tuple, list[int]] = {}
        for i, p in enumerate(ps):
            v = self.values(p)
            groups.setdefault((v["drive_dc"], v["sense_dc"], v["rate"], v["q"]), []).append(i)
        for idx in groups.values():
            sf = self.model(self.values(ps[idx[0]]))
            a = sf.amplitudes(self.U * us[idx])
            d, dd = a["drive_amplitude"], a["drive_dynamic_amplitude"]
            s, sd = a["sense_amplitude"], a["sense_dynamic_amplitude"]
            out["drive_max"][idx], out["drive_min"][idx] = d, d - 2 * dd
            out["sense_max"][idx], out["sense_min"][idx] = s, s - 2 * sd
        return out

    def bounded(self, u: np.ndarray, p: np.ndarray, cap: float) -> bool:
        vals = self.values(p)
        sf = self.model(vals)
        x = self.U * np.asarray(u)
        wc = sf.gamma[0] * (sf.static[0] + math.hypot(x[0], x[1]))
        return bool(wc < cap)


class ShootingFamily(Family):
    """The ROM's period map as a family (compiled core, variational equations)."""

    method = "shooting"
    stability_kind = "discrete"

    def __init__(self, rom: Any, free: tuple[str, ...], base: Mapping[str, float],
                 **options: Any) -> None:
        super().__init__(rom, free, base)
        from beamgyro.shooting.flow import shooting_options

        self.opts = shooting_options(**options)
        self.n = 2 * rom.n_dof
        self.eye = np.eye(self.n)

    def _build(self, rom: Any) -> Any:
        from beamgyro.shooting.flow import RomData, RomFlow

        try:
            return RomFlow(RomData(rom, self.opts.contact), "sigma_hz", self.base["vac"],
                            self.opts)
        except DeviceError as exc:
            raise _Invalid(str(exc)) from None

    def flow(self, p: np.ndarray) -> tuple[Any, dict[str, float]]:
        """(the ``RomFlow`` in σ at this V_AC, the values) at free parameters ``p``."""
        vals = self.values(p)
        fl = self.model(vals)
        fl.fixed = vals["vac"]
        return fl, vals

    def _evaluate(self, u: np.ndarray, vals: dict[str, float]
                  ) -> tuple[np.ndarray, np.ndarray]:
        from beamgyro.shooting.generic import Contact

        fl = self.model(vals)
        fl.fixed = vals["vac"]
        if fl.d.f_q + vals["sigma"] <= 0:
            raise _Invalid("forcing frequency f_q + sigma <= 0")
        try:
            xt, phi, _ = fl(u, vals["sigma"])
        except Contact as exc:
            raise _Invalid(str(exc)) from None
        return xt - u, phi - self.eye

    def amplitudes(self, u: np.ndarray, p: np.ndarray) -> dict[str, float]:
        from beamgyro.shooting.extremes import hermite_extremes
        from beamgyro.shooting.generic import Contact

        fl, vals = self.flow(p)
        try:
            t, traj, dtraj = fl.trajectory(np.asarray(u, dtype=float), vals["sigma"],
                                           fl.n_steps + 1)
        except Contact:
            return {k: math.nan for k in ("drive_max", "drive_min", "sense_max", "sense_min")}
        w, v = fl.d.center(traj)
        dw, dv = fl.d.center(dtraj)
        dmax, dmin = hermite_extremes(t, w, dw)
        smax, smin = hermite_extremes(t, v, dv)
        return {"drive_max": dmax, "drive_min": dmin, "sense_max": smax, "sense_min": smin}

    def bounded(self, u: np.ndarray, p: np.ndarray, cap: float) -> bool:
        return True  # contact stops the integration itself (contact_threshold)


def family(rom: Any, method: str, free: tuple[str, ...], *, vac: float | None = None,
           sigma_hz: float | None = None, form: str = "taylor", **options: Any) -> Family:
    """The response family of ``method`` with ``free`` parameters about ``rom``'s point.

    ``vac`` / ``sigma_hz`` are the forcing where not free (V_AC default: the ROM's).
    ``options``: :class:`~beamgyro.shooting.ShootingOptions` fields (shooting only).

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM at its operating point (one mode per axis for the perturbation method).
    method : {"perturbation", "shooting"}
        The response method.
    free : tuple of str
        Names of the free parameters (keys or aliases of :data:`PARAMETERS`).
    vac : float, optional
        AC drive amplitude V_AC [V] where not free (default: the ROM's ``drive_ac``).
    sigma_hz : float, optional
        Detuning σ [Hz] where not free (default: 0).
    form : {"taylor", "multiplied"}, optional
        Derivation form of the slow flow (perturbation only).
    **options
        :class:`~beamgyro.shooting.ShootingOptions` fields (shooting only; DeviceError
        with the perturbation method).

    Returns
    -------
    Family
        A ``PerturbationFamily`` or a ``ShootingFamily``.
    """
    base = _base_values(rom, vac, sigma_hz)
    if method == "perturbation":
        if options:
            name = sorted(options)[0]
            raise DeviceError(f"{name} = {options[name]!r}: a shooting option; the "
                              "perturbation method has none")
        return PerturbationFamily(rom, free, base, form)
    if method == "shooting":
        return ShootingFamily(rom, free, base, **options)
    raise DeviceError(f"method = {method!r}: must be 'perturbation' or 'shooting'")
