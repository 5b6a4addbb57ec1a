"""Static deflection, stable/unstable branches, pull-in and the physical contact limit.

Three methods, both axes (parameterised by ``axis``), and the N-mode Galerkin model:

``"exact"``
    the linear beam - rigid body under the force at its centre of mass, with rotation rate
    (eqs. 3.40-3.43, re-derived; for Ω = 0 the closed form of eqs. 3.12-3.24). The exact
    equilibrium obeys w_c (1 − w_c)² = C β V² (see :mod:`beamgyro.structure.equilibrium`).
``"single-mode"``
    the single-mode static equation (eqs. 3.45-3.46): with the unloaded mode ψ,
    (K − Ω̂² N) q = β V² γ / (1 − γ q)², γ = ψ(1) + ê ψ'(1), i.e. the same lumped relation with the
    single-mode compliance γ² / (K − Ω̂² N).

``"galerkin"``
    the same relation with the compliance of the N-mode ROM (``n_modes`` = 1 to 5 assumed modes
    per axis, :mod:`beamgyro.statics.galerkin`); N = 1 is the single-mode model, V_PI decreases
    monotonically to the exact value as N grows (docs/multimode.md).

All deflections are fractions of the gap at the body's centre of mass (w_c, v_c) unless named
otherwise. Voltages in volts, rates in deg/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device, DeviceError
from beamgyro.rom.numeric import modal_quantities
from beamgyro.structure.contact import centre_at_contact
from beamgyro.structure.equilibrium import (
    StaticStructure,
    equilibrium_deflections,
    pull_in_voltage,
    static_structure,
)
from beamgyro.structure.groups import (
    Axis,
    NondimensionalModel,
    check_axis,
    deg_s_from_rad_s,
    groups_of,
)
from beamgyro.structure.modes import natural_frequencies
from beamgyro.structure.validity import check_operating_point, check_rate

__all__ = [
    "ContactLimit",
    "PullInResult",
    "StaticCurve",
    "StaticResult",
    "check_operating_point",
    "contact_limit",
    "pull_in",
    "single_mode_compliance",
    "static_curve",
    "static_deflection",
    "structure_compliance",
]

Method = Literal["exact", "single-mode", "galerkin"]


def _check_method(method: str, n_modes: int = 1) -> Method:
    if method not in ("exact", "single-mode", "galerkin"):
        raise ValueError(f"method = {method!r}: must be 'exact', 'single-mode' or 'galerkin'")
    if method == "galerkin":
        from beamgyro.statics.galerkin import check_modes

        check_modes(n_modes)
    elif n_modes != 1:
        raise DeviceError(f"n_modes = {n_modes!r}: a number of modes needs method 'galerkin' "
                          f"(method {method!r} has no assumed modes to choose)")
    return method  # type: ignore[return-value]


def _check_rate(rate: float, name: str = "rate_deg_s") -> float:
    if not math.isfinite(rate):
        raise DeviceError(f"{name} = {rate!r}: must be finite")
    return float(rate)


def _rate_hat(groups: NondimensionalModel, rate_deg_s: float,
              rate_rad_s: float | None) -> float:
    """Ω̂ of a rate given in deg/s (the user's unit) or, when ``rate_rad_s`` is given, in rad/s
    (the device's SI unit: a rate taken from ``operation.rotation_rate`` is not rounded
    through deg/s)."""
    if rate_rad_s is not None:
        return groups.rate_hat_from_rad_s(rate_rad_s)
    return groups.rate_hat_from_deg_s(rate_deg_s)


def single_mode_compliance(device: Device, axis: Axis, rate_deg_s: float = 0.0, *,
                           groups: NondimensionalModel | None = None,
                           rate_rad_s: float | None = None) -> float:
    """Single-mode centre compliance γ² / (K − Ω̂² N) with the unloaded mode (eqs. 3.45-3.46).

    K = s Γ'' and N = Γ − j_B Γ' + M̂ γ² − (Ĵ_ξξ − Ĵ_other) ψ'(1)² (coefficient of Ω̂² q).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}
        The axis.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when the caller has them.
    rate_rad_s : float, optional
        Rotation rate Ω [rad/s]; when given it replaces ``rate_deg_s``.

    Returns
    -------
    float
        The nondimensional compliance of the body centre (gap fractions per unit force).
    """
    groups = groups_of(device, groups)
    ax = groups.axis(axis)
    shape = natural_frequencies(device, axis, count=1, dc_voltage=0.0,
                                groups=groups).mode_shapes[0]
    mq = modal_quantities(shape, shape, groups.eccentricity)  # ψ used as both families
    gamma = mq["gamma_1"]
    stiff = ax.stiffness * mq["Gammapp_1_1"]
    n_rate = (
        mq["Gamma_1_1"]
        - ax.beam_spin_inertia * mq["Gammap_1_1"]
        + groups.mass_ratio * gamma**2
        - ax.spin_inertia_difference * mq["dpsi1_1"] ** 2
    )
    rate_hat = _rate_hat(groups, rate_deg_s, rate_rad_s)
    return gamma**2 / (stiff - rate_hat**2 * n_rate)


def structure_compliance(
    device: Device, axis: str = "drive", rate_deg_s: float = 0.0, method: str = "exact", *,
    groups: NondimensionalModel | None = None, n_modes: int = 1,
    rate_rad_s: float | None = None,
) -> float:
    """Centre-of-mass compliance C (nondimensional) of ``axis`` by ``method``.

    ``groups``: the device's nondimensional groups when the caller has them (the same
    keyword on the other statics functions).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    method : {"exact", "single-mode", "galerkin"}, optional
        Static model: the exact beam - rigid body structure, its single-mode Galerkin
        approximation, or the N-mode Galerkin model (``n_modes``).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.
    n_modes : int, optional
        Assumed modes per axis of the ``"galerkin"`` method (1 to 5).
    rate_rad_s : float, optional
        Rotation rate Ω [rad/s], instead of ``rate_deg_s``: for a rate taken from the
        device (``operation.rotation_rate``, SI) by an analysis.

    Returns
    -------
    float
        The compliance C (w_c per unit nondimensional force).
    """
    axis = check_axis(axis)
    method = _check_method(method, n_modes)
    if rate_rad_s is None:
        rate_deg_s = _check_rate(rate_deg_s)
    else:
        rate_rad_s = _check_rate(rate_rad_s, "rate_rad_s")
    if method == "galerkin":
        from beamgyro.statics.galerkin import galerkin_compliance

        return galerkin_compliance(device, axis, rate_deg_s, n_modes, rate_rad_s=rate_rad_s)
    if method == "single-mode":
        return single_mode_compliance(device, axis, rate_deg_s, groups=groups,
                                      rate_rad_s=rate_rad_s)
    groups = groups_of(device, groups)
    st = static_structure(groups, groups.axis(axis), _rate_hat(groups, rate_deg_s, rate_rad_s))
    return st.compliance


def _structure(device: Device, axis: Axis, rate_deg_s: float,
               groups: NondimensionalModel | None = None) -> StaticStructure:
    groups = groups_of(device, groups)
    return static_structure(groups, groups.axis(axis), groups.rate_hat_from_deg_s(rate_deg_s))


@dataclass(frozen=True, eq=False, repr=False)
class StaticResult(Result):
    """Static equilibrium of one axis at a DC voltage.

    Attributes
    ----------
    axis, dc_voltage_v, rate_deg_s, method : inputs.
    center_deflection : w_c on the stable branch (gap fraction), NaN beyond pull-in.
    unstable_center_deflection : w_c on the unstable branch.
    tip_deflection : structure tip w(1) + 2ê w'(1) on the stable branch (gap fraction).
    beam_end_deflection : beam end w(1) on the stable branch (gap fraction).
    stable : True when a stable equilibrium exists.
    success : the same (False beyond static pull-in).
    message : "ok" or why there is no stable equilibrium.
    """

    axis: Axis
    dc_voltage_v: float
    rate_deg_s: float
    method: Method
    center_deflection: float
    unstable_center_deflection: float
    tip_deflection: float
    beam_end_deflection: float
    stable: bool
    success: bool
    message: str

    def to_dict(self) -> dict:
        """The ``beamgyro static --json`` shape."""
        return {
            "axis": self.axis,
            "dc_voltage_v": self.dc_voltage_v,
            "center_deflection": self.center_deflection,
            "tip_deflection": self.tip_deflection,
            "stable": self.stable,
            "unstable_center_deflection": self.unstable_center_deflection,
            "beam_end_deflection": self.beam_end_deflection,
            "rate_deg_s": self.rate_deg_s,
            "method": self.method,
            "success": self.success,
            "message": self.message,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the equilibrium (0-d variables; axis, method, ... in attrs)."""
        from beamgyro._core.serialize import dataset, var

        gap = "(gap fraction)"
        return dataset(
            {"center_deflection": var((), self.center_deflection, "1",
                                      f"body-centre deflection, stable branch {gap}"),
             "unstable_center_deflection": var((), self.unstable_center_deflection, "1",
                                               f"body-centre deflection, unstable branch {gap}"),
             "tip_deflection": var((), self.tip_deflection, "1",
                                   f"structure tip deflection w(1) + 2e w'(1) {gap}"),
             "beam_end_deflection": var((), self.beam_end_deflection, "1",
                                        f"beam end deflection w(1) {gap}"),
             "dc_voltage_v": var((), self.dc_voltage_v, "V", "DC voltage"),
             "rate_deg_s": var((), self.rate_deg_s, "deg/s", "rotation rate")},
            attrs={"axis": self.axis, "method": self.method, "stable": self.stable,
                   "success": self.success, "message": self.message})


def static_deflection(
    device: Device,
    axis: str = "drive",
    dc_voltage: float | None = None,
    rate_deg_s: float = 0.0,
    method: str = "exact",
    *,
    groups: NondimensionalModel | None = None,
    n_modes: int = 1,
) -> StaticResult:
    """Static equilibrium (stable and unstable branch) of ``axis`` at ``dc_voltage`` [V].

    ``n_modes`` (1 to 5) is the number of assumed modes of ``method="galerkin"``; the tip
    and beam-end ratios are the exact structure's for every method.

    ``dc_voltage=None`` takes the device's operating DC of that axis. Beyond pull-in the result
    has ``stable=False``, ``success=False``, NaN deflections and a message naming V_PI (no
    exception). A rotation rate beyond the structure's stability limit raises DeviceError
    (:func:`beamgyro.structure.validity.check_rate`).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    dc_voltage : float, optional
        DC voltage [V] (default: the device's operating DC of that axis).
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    method : {"exact", "single-mode", "galerkin"}, optional
        Static model: the exact beam - rigid body structure, its single-mode Galerkin
        approximation, or the N-mode Galerkin model (``n_modes``).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.
    n_modes : int, optional
        Assumed modes per axis of the ``"galerkin"`` method (1 to 5).

    Returns
    -------
    StaticResult
        Both branches' centre deflection, the tip and beam-end deflection, and whether a stable
        equilibrium exists.
    """
    axis = check_axis(axis)
    method = _check_method(method, n_modes)
    groups = groups_of(device, groups)
    rate_deg_s = check_rate(device, rate_deg_s, groups=groups)
    ax = groups.axis(axis)
    volts = ax.dc_voltage if dc_voltage is None else float(dc_voltage)
    if not math.isfinite(volts) or volts < 0:
        raise DeviceError(f"dc_voltage = {dc_voltage!r}: must be a finite number >= 0")
    comp = structure_compliance(device, axis, rate_deg_s, method, groups=groups,
                                n_modes=n_modes)
    st = _structure(device, axis, rate_deg_s, groups)
    stable, unstable = equilibrium_deflections(comp * ax.beta, volts)
    ok = math.isfinite(stable)
    msg = "ok" if ok else (
        f"dc_voltage = {volts:g} V is beyond static pull-in "
        f"(V_PI = {pull_in_voltage(comp, ax.beta):.6g} V): no equilibrium"
    )
    return StaticResult(
        axis=axis,
        dc_voltage_v=volts,
        rate_deg_s=rate_deg_s,
        method=method,
        center_deflection=stable,
        unstable_center_deflection=unstable,
        tip_deflection=stable * st.tip_ratio,
        beam_end_deflection=stable * st.beam_end_ratio,
        stable=ok,
        success=ok,
        message=msg,
    )


@dataclass(frozen=True, eq=False, repr=False)
class PullInResult(Result):
    """Static pull-in of one axis: voltage [V] and centre deflection (gap fraction).

    Attributes
    ----------
    axis : {"drive", "sense"}
        The axis.
    voltage_v : float
        Pull-in voltage V_P [V].
    center_deflection : float
        Body-centre deflection at pull-in (gap fraction; 1/3 for this linear structure).
    rate_deg_s : float
        Rotation rate [deg/s].
    method : str
        The static model.
    """

    axis: Axis
    voltage_v: float
    center_deflection: float
    rate_deg_s: float
    method: Method

    def to_dict(self) -> dict:
        """The ``beamgyro pull-in --json`` shape."""
        return {
            "axis": self.axis,
            "voltage_v": self.voltage_v,
            "center_deflection": self.center_deflection,
            "rate_deg_s": self.rate_deg_s,
            "method": self.method,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: pull-in voltage and centre deflection (0-d variables)."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"voltage_v": var((), self.voltage_v, "V", "static pull-in voltage"),
             "center_deflection": var((), self.center_deflection, "1",
                                      "body-centre deflection at pull-in (gap fraction)"),
             "rate_deg_s": var((), self.rate_deg_s, "deg/s", "rotation rate")},
            attrs={"axis": self.axis, "method": self.method})


def pull_in(
    device: Device, axis: str = "drive", rate_deg_s: float = 0.0, method: str = "exact", *,
    groups: NondimensionalModel | None = None, n_modes: int = 1,
    rate_rad_s: float | None = None,
) -> PullInResult:
    """Static pull-in voltage V_P = sqrt(4 / (27 C β)) at w_c = 1/3 (Table 3.2).

    The structure is linear and loaded at one point, so the exact, the single-mode and the
    N-mode Galerkin (``method="galerkin"``, ``n_modes`` 1 to 5) models all pull in at one
    third of the gap at the body's centre; they differ through C.

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    method : {"exact", "single-mode", "galerkin"}, optional
        Static model: the exact beam - rigid body structure, its single-mode Galerkin
        approximation, or the N-mode Galerkin model (``n_modes``).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.
    n_modes : int, optional
        Assumed modes per axis of the ``"galerkin"`` method (1 to 5).
    rate_rad_s : float, optional
        Rotation rate Ω [rad/s], instead of ``rate_deg_s``: for a rate taken from the
        device (``operation.rotation_rate``, SI) by an analysis, so that the pull-in is at
        the ROM's Ω̂ = κ Ω (no round trip through deg/s). The result reports it in deg/s.

    Returns
    -------
    PullInResult
        The pull-in voltage [V] and centre deflection [gap].
    """
    axis = check_axis(axis)
    method = _check_method(method, n_modes)
    groups = groups_of(device, groups)
    if rate_rad_s is None:
        rate_deg_s = check_rate(device, rate_deg_s, groups=groups)
    else:
        rate_rad_s = check_rate(device, name="rate_rad_s", groups=groups, rate_rad_s=rate_rad_s)
        rate_deg_s = deg_s_from_rad_s(rate_rad_s)
    comp = structure_compliance(device, axis, rate_deg_s, method, groups=groups,
                                n_modes=n_modes, rate_rad_s=rate_rad_s)
    if not comp > 0:
        raise DeviceError(
            f"rate_deg_s = {rate_deg_s:g}: the structure is statically unstable under rotation "
            "alone (negative stiffness); no pull-in voltage exists"
        )
    beta = groups.axis(axis).beta
    return PullInResult(axis, pull_in_voltage(comp, beta), 1.0 / 3.0, rate_deg_s, method)


@dataclass(frozen=True, eq=False, repr=False)
class ContactLimit(Result):
    """Physical contact: the structure's tip w(1) + 2ê w'(1) reaches the gap (thesis 3.2.1).

    Attributes
    ----------
    axis : {"drive", "sense"}
        The axis.
    center_deflection : float
        Body-centre deflection at contact (gap fraction).
    voltage_v : float
        Static voltage [V] at which the equilibrium (the unstable branch, when the contact
        point lies beyond 1/3) reaches it.
    """

    axis: Axis
    center_deflection: float
    voltage_v: float

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: centre deflection and voltage at contact (0-d variables)."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"center_deflection": var((), self.center_deflection, "1",
                                      "body-centre deflection at contact (gap fraction)"),
             "voltage_v": var((), self.voltage_v, "V", "static voltage at contact")},
            attrs={"axis": self.axis})


def contact_limit(device: Device, axis: str = "drive", rate_deg_s: float = 0.0, *,
                  groups: NondimensionalModel | None = None) -> ContactLimit:
    """Centre deflection and static voltage at which the structure's tip touches the electrode.

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.

    Returns
    -------
    ContactLimit
        The centre deflection [gap] and the static voltage [V] at contact.
    """
    axis = check_axis(axis)
    groups = groups_of(device, groups)
    st = _structure(device, axis, rate_deg_s, groups)
    u = centre_at_contact(1.0, st.tip_ratio)  # the body edge touches (beamgyro.structure.contact)
    beta = groups.axis(axis).beta
    volts = math.sqrt(max(u * (1 - u) ** 2, 0.0) / (st.compliance * beta))
    return ContactLimit(axis, u, volts)


@dataclass(frozen=True, eq=False, repr=False)
class StaticCurve(Result):
    """Static deflection vs DC voltage: both branches up to pull-in (Fig. 3.1 kind).

    Attributes
    ----------
    axis : {"drive", "sense"}
        The axis.
    voltage_v : ndarray
        DC voltages [V] from 0 to V_P.
    stable, unstable : ndarray
        Centre deflection of each branch (gap fraction).
    pull_in_v : float
        V_P [V].
    contact : ContactLimit
        Where the structure's tip touches the electrode.
    """

    axis: Axis
    voltage_v: np.ndarray
    stable: np.ndarray
    unstable: np.ndarray
    pull_in_v: float
    contact: ContactLimit

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: centre deflection (``branch`` stable/unstable, ``voltage_v``)."""
        from beamgyro._core.serialize import dataset, label, var

        return dataset(
            {"center_deflection": var(("branch", "voltage_v"),
                                      np.vstack([self.stable, self.unstable]), "1",
                                      "static body-centre deflection (gap fraction)"),
             "pull_in_v": var((), self.pull_in_v, "V", "static pull-in voltage"),
             "contact_center_deflection": var((), self.contact.center_deflection, "1",
                                              "body-centre deflection at contact"),
             "contact_voltage_v": var((), self.contact.voltage_v, "V",
                                      "static voltage at contact")},
            coords={"voltage_v": var("voltage_v", self.voltage_v, "V", "DC voltage"),
                    "branch": label("branch", ["stable", "unstable"], "equilibrium branch")},
            attrs={"axis": self.axis})


def static_curve(
    device: Device,
    axis: str = "drive",
    points: int = 200,
    rate_deg_s: float = 0.0,
    method: str = "exact",
) -> StaticCurve:
    """Stable and unstable centre deflection for V in [0, V_P] (``points`` samples).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    points : int, optional
        Number of voltage samples.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s].
    method : {"exact", "single-mode", "galerkin"}, optional
        Static model: the exact beam - rigid body structure, its single-mode Galerkin
        approximation, or the N-mode Galerkin model (``n_modes``).

    Returns
    -------
    StaticCurve
        Both branches against the voltage, the pull-in voltage and the contact limit.
    """
    axis = check_axis(axis)
    pi = pull_in(device, axis, rate_deg_s, method)
    comp_beta = 4.0 / (27.0 * pi.voltage_v**2)
    # cluster samples near pull-in where the branches turn
    s = np.linspace(0.0, 1.0, points)
    volts = pi.voltage_v * (1.0 - (1.0 - s) ** 2)
    pairs = np.array([equilibrium_deflections(comp_beta, v) for v in volts])
    pairs[-1] = (1.0 / 3.0, 1.0 / 3.0)
    return StaticCurve(axis, volts, pairs[:, 0], pairs[:, 1], pi.voltage_v,
                       contact_limit(device, axis, rate_deg_s))
