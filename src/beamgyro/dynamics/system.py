"""Global dynamics set-up: forcing, the packed model, body-centre coordinates, energies.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from beamgyro.device import DeviceError, check_number
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.structure.groups import check_axis

PULL_IN = -1
"""Basin label: the trajectory reached contact (the body edge, or with ``contact="centre"`` its
centre, at the gap: :mod:`beamgyro.structure.contact`)."""
NOT_COMPUTED = -3
"""Basin label: the row was not computed (interrupted run)."""
FAILED = -4
"""Basin label: the integrator failed (step-size underflow away from contact)."""

_BODY = ("w_c", "w_c_dot", "v_c", "v_c_dot")


def _kernels():
    """The compiled kernels (:mod:`.kernels`), every call SIGINT-safe
    (:class:`beamgyro._core.interrupts.Guarded`)."""
    from beamgyro._core.interrupts import Guarded
    from beamgyro.dynamics import compiled as _dynamics_kernels

    return Guarded(_dynamics_kernels)


# ---------------------------------------------------------------------------------------------
# model set-up and coordinates
# ---------------------------------------------------------------------------------------------

def forcing_model(rom: ReducedOrderModel, vac: float | None = None,
                  damped: bool = True) -> ReducedOrderModel:
    """The model at AC amplitude ``vac`` [V] (None: the model's own), undamped if asked.

    ``damped=False`` returns a copy with the damping matrix zeroed (thesis Fig. 5.8 case).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    vac : float, optional
        AC drive amplitude V_AC [V] (≥ 0; None: the model's own).
    damped : bool, optional
        False: zero the damping matrix.

    Returns
    -------
    ReducedOrderModel
        ``rom`` itself when nothing changes, otherwise a modified copy.
    """
    if vac is not None:
        vac = check_number("vac", vac)
        if vac < 0:
            raise DeviceError(f"vac = {vac:g}: must be >= 0 V")
        if vac != rom.drive_ac:
            rom = rom.with_operation(drive_ac=vac)
    if not damped:
        rom = dataclasses.replace(rom, damping=np.zeros_like(rom.damping))
    return rom


def forcing_frequency(rom: ReducedOrderModel, sigma_hz: float) -> float:
    """Nondimensional forcing frequency Ω̂_e for the detuning σ [Hz] from the drive frequency.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (its effective drive frequency f_q).
    sigma_hz : float
        Detuning σ [Hz] from f_q (f_q + σ must be > 0).

    Returns
    -------
    float
        Ω̂_e, the forcing frequency f_q + σ in the model's nondimensional time.
    """
    sigma_hz = check_number("sigma_hz", sigma_hz)
    f_q = rom.effective_frequencies_hz()[0]
    if f_q + sigma_hz <= 0:
        raise DeviceError(f"sigma_hz = {sigma_hz:g}: f_q + σ must be > 0 (f_q = {f_q:.6g} Hz)")
    return rom.groups.nondim_from_hz(f_q + sigma_hz)


def compiled_model(rom: ReducedOrderModel, omega_e: float, ac_squared: bool = True,
                   contact: str = "edge") -> np.ndarray:
    """The model packed for the compiled integrator (:func:`beamgyro.numerics.packed.pack`).

    ``ac_squared=False`` drops the V_AC² cos²(Ω̂_e t̂) part of V_w² (see :func:`reference_rhs`).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (voltages, damping and rate as it holds them).
    omega_e : float
        Nondimensional forcing frequency Ω̂_e (:func:`forcing_frequency`).
    ac_squared : bool, optional
        Keep the V_AC² cos² term of V_w² (the exact model).
    contact : {"edge", "centre"}, optional
        Contact point (:mod:`beamgyro.structure.contact`): the body's far edge reaching the gap
        (default) or its centre.

    Returns
    -------
    ndarray
        The packed model vector ``p`` (layout in :mod:`beamgyro.numerics.packed`).
    """
    from beamgyro.numerics.packed import pack

    return pack(rom, omega_e, ac_squared=ac_squared, contact=contact)


def reference_rhs(rom: ReducedOrderModel, ac_squared: bool = True) -> Callable:
    """``f(t, x, omega_e)`` for solve_ivp: ``rom.rhs`` itself, or without the V_AC² term.

    ``ac_squared=False`` is the reading V_w² → V_DC² + 2 V_DC V_AC cos(Ω̂_e t̂) under which the
    thesis' chapter-5 numbers come out (docs/errata_shooting.md); the force still comes from
    ``rom.electrostatic_force`` (it is proportional to V²).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model.
    ac_squared : bool, optional
        Keep the V_AC² cos² term (returns ``rom.rhs``).

    Returns
    -------
    callable
        ``f(t, x, omega_e) -> ndarray`` of shape (2n,), the first-order right-hand side in
        nondimensional time.
    """
    if ac_squared:
        return rom.rhs
    n = rom.n_dof
    minv = np.linalg.inv(rom.mass)

    def rhs(t: float, x: np.ndarray, omega_e: float = 0.0) -> np.ndarray:
        c = math.cos(omega_e * t)
        base = rom.rhs(t, x, omega_e)
        f1 = rom.electrostatic_force(x[:n], 1.0, 0.0)
        base[n:] -= minv @ (f1 * (rom.drive_ac * c) ** 2)
        return base

    return rhs


def state_from_body_center(rom: ReducedOrderModel, initial: Sequence[float]) -> np.ndarray:
    """Modal state x = (s, ṡ) from body-centre values (w_c, ẇ_c, v_c, v̇_c).

    The values go on the first mode of each axis (q₁ = w_c/γ₁, p₁ = v_c/χ₁); velocities are
    nondimensional (thesis units).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (γ, χ).
    initial : sequence of float
        The four values (w_c, ẇ_c, v_c, v̇_c) [gap fractions; nondimensional velocities];
        w_c and v_c must be < 1.

    Returns
    -------
    ndarray, shape (2n,)
        The modal state; the higher modes are zero.
    """
    vals = [check_number(f"initial[{i}] ({_BODY[i]})", v) for i, v in enumerate(initial)]
    if len(vals) != 4:
        raise DeviceError(f"initial = {list(initial)!r}: needs 4 values w_c, ẇ_c, v_c, v̇_c")
    wc, wcd, vc, vcd = vals
    if wc >= 1.0 or vc >= 1.0:
        raise DeviceError(f"initial = {vals!r}: w_c(0) and v_c(0) must be < 1 (the gap)")
    n, nd = rom.n_dof, rom.n_drive
    x = np.zeros(2 * n)
    x[0], x[n] = wc / rom.gamma[0], wcd / rom.gamma[0]
    x[nd], x[n + nd] = vc / rom.chi[0], vcd / rom.chi[0]
    return x


def body_center(rom: ReducedOrderModel, x: np.ndarray) -> np.ndarray:
    """Body-centre coordinates (..., 4) = (w_c, ẇ_c, v_c, v̇_c) of modal states x (..., 2n).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (γ, χ).
    x : ndarray, shape (..., 2n)
        Modal states (s, ṡ).

    Returns
    -------
    ndarray, shape (..., 4)
        (w_c, ẇ_c, v_c, v̇_c) [gap fractions; nondimensional velocities].
    """
    x = np.asarray(x, dtype=float)
    n = rom.n_dof
    w, v = rom.center_deflections(x[..., :n])
    wd, vd = rom.center_deflections(x[..., n:])
    return np.stack([w, wd, v, vd], axis=-1)


def _scale(rom: ReducedOrderModel, omega_e: float) -> np.ndarray:
    """Weights turning modal state differences into body-centre gap fractions."""
    s = np.concatenate([np.abs(rom.gamma), np.abs(rom.chi)])
    return np.concatenate([s, s / omega_e])


def _rest_state(rom: ReducedOrderModel) -> np.ndarray:
    """Static equilibrium (stable, single-mode statics) at rest."""
    s = rom.static_equilibrium_cached
    return np.concatenate([s, np.zeros_like(s)])


# ---------------------------------------------------------------------------------------------
# energy
# ---------------------------------------------------------------------------------------------
def total_energy(rom: ReducedOrderModel, x: np.ndarray, drive_voltage: float | None = None
                 ) -> np.ndarray:
    """Total energy H(x) of the undamped, unforced model (conserved; nondimensional).

    H = ½ ṡᵀMṡ + ½ sᵀ(K + K_Ω)s − f_rateᵀs − β_w V_w²/(1 − w_c) − β_v V_v²/(1 − v_c),
    the exact electrostatic co-energy (eq. 2.52). The gyroscopic term does no work.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model.
    x : ndarray, shape (..., 2n)
        Modal states (s, ṡ).
    drive_voltage : float, optional
        Drive voltage V_w [V] (default: the DC drive voltage).

    Returns
    -------
    ndarray, shape (...)
        H at each state (nondimensional energy).
    """
    x = np.asarray(x, dtype=float)
    n = rom.n_dof
    s, u = x[..., :n], x[..., n:]
    vw = rom.drive_dc if drive_voltage is None else drive_voltage
    wc, vc = rom.center_deflections(s)
    cf = rom.coefficients
    k = rom.rate_stiffness()
    kin = 0.5 * np.einsum("...i,ij,...j->...", u, rom.mass, u)
    pot = 0.5 * np.einsum("...i,ij,...j->...", s, k, s) - s @ rom.rate_force()
    el = -cf["beta_drive"] * vw**2 / (1 - wc) - cf["beta_sense"] * rom.sense_dc**2 / (1 - vc)
    return kin + pot + el


@dataclass(frozen=True)
class AxisOscillator:
    """One axis' single-mode equation in body-centre coordinates (the other axis at rest).

    m ẅ + c ẇ + k w = f₀ + β V² / (1 − w)², w = w_c (or v_c), obtained from the modal equation
    of the axis' first mode by w = γ q (m = M₁₁/γ², c = C₁₁/γ², k = (K + K_Ω)₁₁/γ²,
    f₀ = f_rate/γ). Potential U(w) = ½ k w² − f₀ w − β V²/(1 − w) (exact electrostatics).

    Attributes
    ----------
    axis : "drive" or "sense".
    mass, damping, stiffness : m, c, k of the equation (nondimensional; c = 0 undamped).
    force0 : f₀, the rate force on the axis' first mode per γ (or χ).
    beta : the electrostatic coefficient β_w (or β_v).
    voltage : the voltage V [V] of the axis (its DC voltage unless another was given).

    Examples
    --------
    The parallel-plate oscillator k w = β V²/(1 − w)² has a stable and an unstable
    equilibrium below static pull-in (β V²/k = 4/27) and none beyond it:

    >>> osc = AxisOscillator("drive", mass=1.0, damping=0.0, stiffness=1.0, force0=0.0,
    ...                      beta=1.0, voltage=0.3)
    >>> osc.equilibria().round(4)
    array([0.1149, 0.6186])
    >>> bool(osc.curvature(0.1149) > 0), bool(osc.curvature(0.6186) < 0)
    (True, True)
    >>> len(AxisOscillator("drive", 1.0, 0.0, 1.0, 0.0, 1.0, 0.4).equilibria())
    0
    """

    axis: str
    mass: float
    damping: float
    stiffness: float
    force0: float
    beta: float
    voltage: float

    def potential(self, w: np.ndarray | float) -> np.ndarray | float:
        """U(w) [nondimensional energy]."""
        w = np.asarray(w, dtype=float)
        return 0.5 * self.stiffness * w**2 - self.force0 * w - self.beta * self.voltage**2 / (
            1 - w)

    def energy(self, w: np.ndarray | float, wdot: np.ndarray | float) -> np.ndarray | float:
        """E(w, ẇ) = ½ m ẇ² + U(w)."""
        return 0.5 * self.mass * np.asarray(wdot, dtype=float) ** 2 + self.potential(w)

    def curvature(self, w: float) -> float:
        """U''(w)."""
        return self.stiffness - 2 * self.beta * self.voltage**2 / (1 - w) ** 3

    def equilibria(self) -> np.ndarray:
        """Static equilibria w < 1, ascending: [stable (centre), unstable (saddle)] or []."""
        k, f0, bv2 = self.stiffness, self.force0, self.beta * self.voltage**2
        roots = np.roots([k, -2 * k - f0, k + 2 * f0, -f0 - bv2])
        real = np.sort(roots[np.abs(roots.imag) < 1e-9 * (1 + np.abs(roots))].real)
        return real[real < 1.0]

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """(ẇ, ẅ) of the unforced axis equation."""
        w, wd = y
        return np.array([wd, (self.force0 + self.beta * self.voltage**2 / (1 - w) ** 2
                              - self.stiffness * w - self.damping * wd) / self.mass])


def axis_oscillator(rom: ReducedOrderModel, axis: str = "drive", damped: bool = True,
                    voltage: float | None = None) -> AxisOscillator:
    """The single-mode equation of ``axis`` at its DC voltage (default) as :class:`AxisOscillator`.

    This is the drive (or sense) equation alone with the other axis at rest: the coupling is
    the gyroscopic term Ω̂ G ṡ, which vanishes when the other axis does not move.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    axis : {"drive", "sense"}, optional
        The axis.
    damped : bool, optional
        False: zero damping.
    voltage : float, optional
        DC voltage of the axis [V] (default: the model's).

    Returns
    -------
    AxisOscillator
        The axis' first-mode equation in body-centre coordinates.
    """
    axis = check_axis(axis)
    i = 0 if axis == "drive" else rom.n_drive
    g = float(rom.gamma[0] if axis == "drive" else rom.chi[0])
    cf = rom.coefficients
    beta = cf["beta_drive"] if axis == "drive" else cf["beta_sense"]
    volts = (rom.drive_dc if axis == "drive" else rom.sense_dc) if voltage is None else voltage
    k = rom.rate_stiffness()[i, i]
    return AxisOscillator(
        axis=axis, mass=float(rom.mass[i, i] / g**2),
        damping=float(rom.damping[i, i] / g**2) if damped else 0.0,
        stiffness=float(k / g**2), force0=float(rom.rate_force()[i] / g), beta=float(beta),
        voltage=float(volts))


def drive_plane_energy(rom: ReducedOrderModel, wc: np.ndarray | float,
                       wcdot: np.ndarray | float, axis: str = "drive") -> np.ndarray | float:
    """E(w_c, ẇ_c) of the single-mode axis equation with the exact electrostatic potential.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    wc : ndarray or float
        Body-centre deflection w_c (or v_c) [gap fraction].
    wcdot : ndarray or float
        Its nondimensional velocity.
    axis : {"drive", "sense"}, optional
        The axis (:func:`axis_oscillator`, damped, at its DC voltage).

    Returns
    -------
    ndarray or float
        E = ½ m ẇ² + U(w) (nondimensional energy).
    """
    return axis_oscillator(rom, axis).energy(wc, wcdot)


