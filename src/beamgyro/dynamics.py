"""Global dynamics of the reduced-order model: time histories, attractors, separatrices,
basins of attraction, jumps between orbits and dynamic pull-in (thesis section 5.6).

Conventions
-----------
* Model: :class:`beamgyro.rom.model.ReducedOrderModel` (eqs. 2.75-2.76 / 5.3-5.6, re-derived),
  state x = (s, ṡ), s = (q, p) modal coordinates, nondimensional time t̂ = t/κ.
* Forcing: V_w(t̂) = V_DC + V_AC cos(Ω̂_e t̂), Ω̂_e = ``groups.nondim_from_hz(f_q + σ)`` with
  f_q = ``rom.effective_frequencies_hz()[0]`` and σ in Hz (the thesis prints "kHz" where the
  magnitudes only make sense in Hz, docs/errata.md). Forcing period T = 2π/Ω̂_e (nondimensional);
  the Poincaré section is t̂ = kT (forcing phase 0).
* Initial conditions and phase portraits use body-centre coordinates
  (w_c, ẇ_c, v_c, v̇_c) = (γ q, γ q̇, χ p, χ ṗ): displacements are gap fractions, velocities
  are nondimensional (gap fractions per unit t̂, the thesis' units). With more than one mode
  per axis the body-centre values are put on the first mode of each axis.
* Pull-in (contact) is w_c or v_c reaching 1: an outcome, never an exception.
* ``damped=False`` zeroes the damping in a private copy of the model; ``vac=0`` removes the
  forcing.
* Distances between Poincaré points are measured in body-centre coordinates with velocities
  divided by Ω̂_e (so that all four components are gap fractions).

Two integrators: the compiled DOP853 of :mod:`beamgyro._dynamics_kernels` (numba, batched,
per-trajectory step control; the fast path) and :func:`scipy.integrate.solve_ivp` with the
model's own ``rhs`` (``method="DOP853"``; the reference path).

Attractors (periodic orbits) are taken from :mod:`beamgyro.shooting` when that module offers
them; otherwise they are found here: Poincaré points of long runs from seed states (and
Newton-refined fixed points of the Poincaré map started from the linear-response ellipse),
deduplicated and classified by their Floquet multipliers. See :func:`find_attractors`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from .device import DeviceError, check_number
from .model import check_axis
from .rom.model import ReducedOrderModel

__all__ = [
    "AxisOscillator",
    "BasinResult",
    "DynamicPullInResult",
    "PeriodicAttractor",
    "SeparatrixResult",
    "SimulationResult",
    "ThresholdResult",
    "axis_oscillator",
    "basin",
    "body_center",
    "compiled_model",
    "drive_plane_energy",
    "dynamic_pull_in",
    "find_attractors",
    "forcing_frequency",
    "forcing_model",
    "reference_rhs",
    "separatrix",
    "simulate",
    "state_from_body_center",
    "threshold_velocity",
    "total_energy",
]

PULL_IN = -1
"""Basin label: the trajectory reached contact (w_c or v_c = 1)."""
NOT_COMPUTED = -3
"""Basin label: the row was not computed (interrupted run)."""
FAILED = -4
"""Basin label: the integrator failed (step-size underflow away from contact)."""

_BODY = ("w_c", "w_c_dot", "v_c", "v_c_dot")


def _kernels():
    from . import _dynamics_kernels

    return _dynamics_kernels


# ---------------------------------------------------------------------------------------------
# model set-up and coordinates
# ---------------------------------------------------------------------------------------------

def forcing_model(rom: ReducedOrderModel, vac: float | None = None,
                  damped: bool = True) -> ReducedOrderModel:
    """The model at AC amplitude ``vac`` [V] (None: the model's own), undamped if asked.

    ``damped=False`` returns a copy with the damping matrix zeroed (thesis Fig. 5.8 case).
    """
    if vac is not None:
        vac = check_number("vac", vac)
        if vac < 0:
            raise DeviceError(f"vac = {vac:g}: must be >= 0 V")
        if vac != rom.drive_ac:
            rom = rom.with_operation(check=False, drive_ac=vac)
    if not damped:
        rom = dataclasses.replace(rom, damping=np.zeros_like(rom.damping))
    return rom


def forcing_frequency(rom: ReducedOrderModel, sigma_hz: float) -> float:
    """Nondimensional forcing frequency Ω̂_e for the detuning σ [Hz] from the drive frequency."""
    sigma_hz = check_number("sigma_hz", sigma_hz)
    f_q = rom.effective_frequencies_hz()[0]
    if f_q + sigma_hz <= 0:
        raise DeviceError(f"sigma_hz = {sigma_hz:g}: f_q + σ must be > 0 (f_q = {f_q:.6g} Hz)")
    return rom.groups.nondim_from_hz(f_q + sigma_hz)


def compiled_model(rom: ReducedOrderModel, omega_e: float, ac_squared: bool = True
                   ) -> np.ndarray:
    """The model packed for the compiled integrator (flat vector, see
    :mod:`beamgyro._dynamics_kernels`).

    ``ac_squared=False`` drops the V_AC² cos²(Ω̂_e t̂) part of V_w² (see :func:`reference_rhs`).
    """
    cf = rom.coefficients
    head = [rom.n_dof, rom.n_drive, cf["beta_drive"], cf["beta_sense"], rom.drive_dc,
            rom.drive_ac, rom.sense_dc, omega_e, 1.0 if ac_squared else 0.0]
    parts = [np.asarray(head, dtype=float), np.linalg.inv(rom.mass).ravel(),
             (rom.damping + rom.rate_hat * rom.gyroscopic).ravel(), rom.rate_stiffness().ravel(),
             rom.rate_force(), rom.gamma, rom.chi]
    return np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float) for a in parts]))


def reference_rhs(rom: ReducedOrderModel, ac_squared: bool = True) -> Callable:
    """``f(t, x, omega_e)`` for solve_ivp: ``rom.rhs`` itself, or without the V_AC² term.

    ``ac_squared=False`` is the reading V_w² → V_DC² + 2 V_DC V_AC cos(Ω̂_e t̂) under which the
    thesis' chapter-5 numbers come out (docs/errata_shooting.md); the force still comes from
    ``rom.electrostatic_force`` (it is proportional to V²).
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
    """Body-centre coordinates (..., 4) = (w_c, ẇ_c, v_c, v̇_c) of modal states x (..., 2n)."""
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
    the exact electrostatic co-energy (eq. 2.52). The gyroscopic term does no work. ``x`` may be
    (..., 2n); ``drive_voltage`` defaults to the DC drive voltage.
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
    """E(w_c, ẇ_c) of the single-mode axis equation with the exact electrostatic potential."""
    return axis_oscillator(rom, axis).energy(wc, wcdot)


# ---------------------------------------------------------------------------------------------
# separatrices
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SeparatrixResult:
    """Centre/focus, saddle and separatrix of one axis' unforced equation (Figs. 5.8-5.9).

    Attributes
    ----------
    axis, damped : inputs.
    center : (w_C, 0), stable static equilibrium (centre C undamped, focus F damped).
    saddle : (w_S, 0), unstable static equilibrium.
    left_turning_point : w_L < w_C where the homoclinic orbit crosses ẇ = 0 (undamped).
    max_velocity : largest ẇ_c on the homoclinic orbit (at w_C; undamped), or on the
        well-side stable-manifold branch before it returns past the saddle (damped).
    energy_saddle : E(w_S, 0) (the homoclinic orbit's energy).
    curve : (k, 2) closed homoclinic orbit [[w_c, ẇ_c], ...] (undamped), or the well-side
        branch of the saddle's stable manifold (damped, backward-integrated, ending where it
        leaves the window or reaches contact).
    branches : other separatrix branches, (k, 2) each: the saddle's outer stable and
        unstable manifolds (w_c > w_S towards contact; undamped), or the outer stable branch
        (damped).
    area : area enclosed by the homoclinic orbit in the (w_c, ẇ_c) plane (undamped).
    eigenvalues : of the linearisation at the saddle (real, opposite signs) and the centre.
    """

    axis: str
    damped: bool
    center: tuple[float, float]
    saddle: tuple[float, float]
    left_turning_point: float
    max_velocity: float
    energy_saddle: float
    curve: np.ndarray
    branches: list[np.ndarray]
    area: float
    saddle_eigenvalues: np.ndarray
    center_eigenvalues: np.ndarray
    oscillator: AxisOscillator
    success: bool = True
    message: str = "ok"

    def to_dict(self) -> dict:
        """The ``beamgyro separatrix --json`` shape."""
        return {
            "axis": self.axis, "damped": self.damped,
            "center": list(self.center), "saddle": list(self.saddle),
            "left_turning_point": self.left_turning_point,
            "max_velocity": self.max_velocity, "energy_saddle": self.energy_saddle,
            "area": self.area, "curve": self.curve.tolist(),
            "branches": [b.tolist() for b in self.branches],
            "success": self.success, "message": self.message,
        }


def _lin_eigs(osc: AxisOscillator, w: float) -> np.ndarray:
    a = np.array([[0.0, 1.0], [-osc.curvature(w) / osc.mass, -osc.damping / osc.mass]])
    return np.linalg.eigvals(a)


def separatrix(rom: ReducedOrderModel, axis: str = "drive", damped: bool = False,
               points: int = 400, velocity_limit: float | None = None) -> SeparatrixResult:
    """Saddle, centre and separatrix of the unforced ``axis`` equation (sense at rest).

    Undamped (``damped=False``, Fig. 5.8): the homoclinic orbit through the saddle S is the
    level set E(w_c, ẇ_c) = E(w_S, 0) of the exact energy, ẇ_c = ±sqrt(2 (E_S − U(w_c))/m) for
    w_L ≤ w_c ≤ w_S, sampled with cosine clustering at both ends (``points`` per half).

    Damped (Fig. 5.9): the basin boundary of the focus is the saddle's stable manifold, traced
    by integrating backward in time from S ± ε·(stable eigenvector) until contact or
    ``velocity_limit`` (default 3× the undamped separatrix velocity).

    Raises DeviceError when the axis has no static equilibrium (beyond static pull-in).
    """
    axis = check_axis(axis)
    if points < 8:
        raise DeviceError(f"points = {points}: must be >= 8")
    osc = axis_oscillator(rom, axis, damped=damped)
    eq = osc.equilibria()
    if len(eq) < 2:
        raise DeviceError(f"{axis} DC voltage = {osc.voltage:g} V: no static equilibrium "
                          "(at or beyond the single-mode static pull-in)")
    wc_, ws = float(eq[0]), float(eq[1])
    es = float(osc.potential(ws))
    # left turning point of the homoclinic orbit
    span = ws - wc_
    lo = wc_ - span
    while osc.potential(lo) < es:
        lo -= span
    wl = brentq(lambda w: osc.potential(w) - es, lo, wc_, xtol=1e-15)
    vmax = math.sqrt(2 * (es - osc.potential(wc_)) / osc.mass)
    area = 2 * quad(lambda w: math.sqrt(max(2 * (es - osc.potential(w)) / osc.mass, 0.0)),
                    wl, ws, limit=200)[0]
    vlim = 3 * vmax if velocity_limit is None else float(velocity_limit)
    s_eigs, c_eigs = _lin_eigs(osc, ws), _lin_eigs(osc, wc_)

    def level_velocity(w: np.ndarray) -> np.ndarray:
        return np.sqrt(np.maximum(2 * (es - osc.potential(w)) / osc.mass, 0.0))

    branches: list[np.ndarray] = []
    if not damped:
        s = 0.5 * (1 - np.cos(np.linspace(0, np.pi, points)))
        w = wl + (ws - wl) * s
        v = level_velocity(w)
        v[0] = v[-1] = 0.0
        curve = np.concatenate([np.column_stack([w, v]), np.column_stack([w[::-1], -v[::-1]])[1:]])
        # outer manifolds: E = E_S for w_S < w < 1, cut at the velocity limit
        wmax = 1 - (2 * osc.beta * osc.voltage**2 / (osc.mass * vlim**2))  # |ẇ| ≈ vlim there
        wmax = min(max(wmax, ws + 1e-6), 1 - 1e-9)
        w_out = ws + (wmax - ws) * (1 - np.cos(np.linspace(0, np.pi / 2, points)))
        v_out = level_velocity(w_out)
        branches = [np.column_stack([w_out, v_out]), np.column_stack([w_out, -v_out])]
        message = "homoclinic orbit from the energy integral"
    else:
        lam_s = float(np.min(s_eigs.real))
        vec = np.array([1.0, lam_s]) / math.hypot(1.0, lam_s)
        eps = 1e-7

        def stop(t: float, y: np.ndarray) -> float:
            return min(1 - 1e-4 - y[0], vlim - abs(y[1]))

        stop.terminal = True  # type: ignore[attr-defined]
        period = 2 * math.pi / math.sqrt(max(osc.curvature(wc_), 1e-300) / osc.mass)
        curves = []
        for sign in (-1.0, 1.0):
            y0 = np.array([ws, 0.0]) + sign * eps * vec
            sol = solve_ivp(osc.rhs, (0.0, -50 * period * max(1.0, osc.mass / max(
                osc.damping, 1e-300) / period / 50)), y0, method="DOP853", rtol=1e-10,
                atol=1e-13, events=stop, max_step=period / 40)
            curves.append(np.concatenate([[[ws, 0.0]], sol.y.T]))
        curve, outer = curves  # sign −1: the well-side branch (w < w_S)
        branches = [outer]
        inside = curve[curve[:, 0] < ws]
        vmax = float(np.max(np.abs(inside[:, 1]))) if len(inside) else float("nan")
        message = "stable manifold of the saddle by backward integration"
    return SeparatrixResult(
        axis=axis, damped=damped, center=(wc_, 0.0), saddle=(ws, 0.0),
        left_turning_point=float(wl), max_velocity=float(vmax), energy_saddle=es,
        curve=curve, branches=branches, area=float(area), saddle_eigenvalues=s_eigs,
        center_eigenvalues=c_eigs, oscillator=osc, success=True, message=message)


# ---------------------------------------------------------------------------------------------
# attractors
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PeriodicAttractor:
    """A periodic orbit (or, unforced, an equilibrium) of the forced model.

    Attributes
    ----------
    state : modal state x at the Poincaré section t̂ = 0 (mod period·T).
    poincare : the same in body-centre coordinates (w_c, ẇ_c, v_c, v̇_c).
    period : number of forcing periods (1 for the primary response).
    drive_amplitude, sense_amplitude : max of w_c, v_c over the orbit [gap fraction].
    drive_dynamic_amplitude, sense_dynamic_amplitude : (max − min)/2 [gap fraction].
    multipliers : Floquet multipliers (eigenvalues of the Poincaré map's Jacobian).
    stable : all |multipliers| < 1.
    orbit : (k, 4) body-centre samples over one orbit period.
    source : "shooting" or "poincare" (found here).
    """

    state: np.ndarray
    poincare: np.ndarray
    period: int
    drive_amplitude: float
    sense_amplitude: float
    drive_dynamic_amplitude: float
    sense_dynamic_amplitude: float
    multipliers: np.ndarray
    stable: bool
    orbit: np.ndarray
    source: str = "poincare"

    def to_dict(self) -> dict:
        """JSON shape (no orbit samples)."""
        return {
            "poincare": self.poincare.tolist(), "period": self.period,
            "drive_amplitude": self.drive_amplitude, "sense_amplitude": self.sense_amplitude,
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
            "max_multiplier": float(np.max(np.abs(self.multipliers))),
            "stable": self.stable, "source": self.source,
        }


@dataclass
class _Setup:
    rom: ReducedOrderModel
    vac: float
    sigma_hz: float
    damped: bool
    omega_e: float
    period: float
    model: np.ndarray
    scale: np.ndarray
    ac_squared: bool = True


def _setup(rom: ReducedOrderModel, vac: float | None, sigma_hz: float, damped: bool,
           ac_squared: bool = True) -> _Setup:
    r = forcing_model(rom, vac, damped)
    om = forcing_frequency(r, sigma_hz)
    return _Setup(r, float(r.drive_ac), float(sigma_hz), bool(damped), om, 2 * math.pi / om,
                  compiled_model(r, om, ac_squared), _scale(r, om), bool(ac_squared))


def _map(st: _Setup, X: np.ndarray, periods: int, rtol: float, atol: float
         ) -> tuple[np.ndarray, np.ndarray]:
    k = _kernels()
    X1, status, _ = k.advance_batch(np.ascontiguousarray(X, dtype=float), 0.0,
                                    periods * st.period, st.model, rtol, atol, 10**7)
    return X1, status


def _refine(st: _Setup, x: np.ndarray, periods: int, max_iter: int = 20
            ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Newton iteration on P^m(x) − x (P: one-period Poincaré map); finite-difference Jacobian.

    Returns (x, multipliers, converged). Used only to sharpen Poincaré points found by long
    integration and from linear-response guesses (no continuation).
    """
    m = x.size
    eps = 1e-6 / st.scale
    x = x.copy()
    jac = np.eye(m)
    for _ in range(max_iter):
        X = np.vstack([x, x + np.diag(eps)])
        X1, status = _map(st, X, periods, 1e-12, 1e-15)
        if np.any(status != 0):
            return x, np.full(m, np.nan), False
        r = X1[0] - x
        jac = (X1[1:] - X1[0]).T / eps
        try:
            dx = np.linalg.solve(jac - np.eye(m), -r)
        except np.linalg.LinAlgError:
            return x, np.linalg.eigvals(jac), False
        rn = float(np.max(np.abs(st.scale * r)))
        step = float(np.max(np.abs(st.scale * dx)))
        if step > 0.1:  # keep Newton local
            dx *= 0.1 / step
        # backtracking on the residual (the map is strongly nonlinear near cyclic folds)
        lam = 1.0
        for _ in range(10):
            xt = x + lam * dx
            X1t, stt = _map(st, xt[None, :], periods, 1e-12, 1e-15)
            if stt[0] == 0 and float(np.max(np.abs(st.scale * (X1t[0] - xt)))) < rn:
                break
            lam *= 0.5
        else:
            if rn < 1e-10:
                return x, np.linalg.eigvals(jac), True
            return x, np.linalg.eigvals(jac), False
        x = xt
        if rn < 1e-11 or (lam == 1.0 and step < 1e-10):
            return x, np.linalg.eigvals(jac), True
    X1, status = _map(st, x[None, :], periods, 1e-12, 1e-15)
    ok = bool(status[0] == 0 and np.max(np.abs(st.scale * (X1[0] - x))) < 1e-8)
    return x, np.linalg.eigvals(jac), ok


def _orbit_samples(st: _Setup, x: np.ndarray, periods: int, samples: int = 64) -> np.ndarray:
    k = _kernels()
    _, states, nf, status, _ = k.simulate_one(np.ascontiguousarray(x), 0.0, st.period,
                                              periods, samples, st.model, 1e-11, 1e-14, 10**7)
    return body_center(st.rom, states[:nf])


def _make_attractor(st: _Setup, x: np.ndarray, periods: int, mult: np.ndarray,
                    source: str = "poincare") -> PeriodicAttractor:
    orb = _orbit_samples(st, x, periods)
    w, v = orb[:, 0], orb[:, 2]
    stable = bool(np.all(np.isfinite(mult)) and np.max(np.abs(mult)) < 1.0)
    return PeriodicAttractor(
        state=x.copy(), poincare=body_center(st.rom, x), period=periods,
        drive_amplitude=float(w.max()), sense_amplitude=float(v.max()),
        drive_dynamic_amplitude=float(0.5 * (w.max() - w.min())),
        sense_dynamic_amplitude=float(0.5 * (v.max() - v.min())),
        multipliers=np.asarray(mult), stable=stable, orbit=orb, source=source)


def _linear_response_seeds(st: _Setup, factors: Sequence[float]) -> list[np.ndarray]:
    """States at t̂ = 0 on scaled copies of the linearised drive response ellipse."""
    rom = st.rom
    x0 = _rest_state(rom)
    if st.vac == 0:
        return [x0]
    m, _, k = rom.linear_matrices(rom.rate_hat)
    n = rom.n_dof
    s0 = x0[:n]
    wc, _ = rom.center_deflections(s0)
    cf = rom.coefficients
    f1 = np.zeros(n)
    f1[: rom.n_drive] = 2 * cf["beta_drive"] * rom.drive_dc * st.vac * rom.gamma / (1 - wc) ** 2
    om = st.omega_e
    h = np.linalg.solve(k - om**2 * m + 1j * om * (rom.damping + rom.rate_hat * rom.gyroscopic),
                        f1.astype(complex))
    seeds = []
    for a in factors:
        seeds.append(np.concatenate([s0 + a * h.real, a * (1j * om * h).real]))
    return seeds


def _shooting_attractors(st: _Setup) -> list[PeriodicAttractor] | None:
    """Orbits from :func:`beamgyro.shooting.periodic_orbits` at (σ, V_AC).

    None when shooting does not apply to this model (it raises DeviceError, e.g. options it
    does not support); the caller then finds the attractors by long integration.
    """
    from . import shooting

    try:
        res = shooting.periodic_orbits(st.rom, st.sigma_hz, vac=st.vac, ac_squared=st.ac_squared)
    except DeviceError:
        return None
    out = []
    for orb in getattr(res, "orbits", []):
        x = np.asarray(getattr(orb, "state", None), dtype=float)
        if x.shape != (2 * st.rom.n_dof,) or not np.all(np.isfinite(x)):
            continue
        mult = np.asarray(getattr(orb, "multipliers", np.full(x.size, np.nan)))
        out.append(_make_attractor(st, x, 1, mult, "shooting"))
    return out


def _dedupe(st: _Setup, found: list[tuple[np.ndarray, int, np.ndarray]], tol: float
            ) -> list[tuple[np.ndarray, int, np.ndarray]]:
    """Merge Poincaré points closer than ``tol`` (scaled), including iterates of period-m orbits."""
    out: list[tuple[np.ndarray, int, np.ndarray, np.ndarray]] = []
    for x, per, mult in found:
        dup = False
        for _y, pq, _, iterates in out:
            if pq == per and np.min(np.max(np.abs(st.scale * (iterates - x)), axis=1)) < tol:
                dup = True
                break
        if not dup:
            its = [x]
            for _ in range(per - 1):
                its.append(_map(st, its[-1][None, :], 1, 1e-12, 1e-15)[0][0])
            out.append((x, per, mult, np.array(its)))
    return [(x, p, m) for x, p, m, _ in out]


def find_attractors(rom: ReducedOrderModel, vac: float | None = None, sigma_hz: float = 0.0,
                    *, damped: bool = True, seeds: Sequence[Sequence[float]] | None = None,
                    max_cycles: int = 3000, max_period: int = 4, include_unstable: bool = False,
                    use_shooting: bool = True, ac_squared: bool = True
                    ) -> list[PeriodicAttractor]:
    """Periodic attractors of the forced model at (σ [Hz], V_AC [V]), smallest drive first.

    (1) The primary orbits: from :func:`beamgyro.shooting.periodic_orbits` when that module
    is available (``use_shooting``), otherwise Newton on the Poincaré map started from scaled
    copies of the linear-response ellipse (finds the small, unstable and large primary
    orbits when Newton converges from there); (2) in both cases also long compiled
    runs (≤ ``max_cycles`` periods) from ``seeds`` (body-centre initial conditions; default:
    rest plus a 5×5 grid — 3×3 when shooting gave the primary orbits — inside the unforced
    separatrix) until their Poincaré points repeat with a period m ≤ ``max_period``; an end
    point that is not next to a known orbit is Newton-refined. Points are
    deduplicated (shooting orbits first) and classified by their Floquet multipliers; unstable
    orbits are kept only with ``include_unstable``. Undamped models have no attractors
    (returns []). Results are cached per model and (σ, V_AC) within the process.
    """
    st = _setup(rom, vac, sigma_hz, damped, ac_squared)
    if not damped:
        return []
    key = _cache_key(st, seeds, max_cycles, max_period, use_shooting)
    if key in _ATTRACTOR_CACHE:
        atts = _ATTRACTOR_CACHE[key]
    else:
        atts = _find_attractors(st, seeds, max_cycles, max_period, use_shooting)
        _ATTRACTOR_CACHE[key] = atts
    atts = [a for a in atts if a.stable or include_unstable]
    return sorted(atts, key=lambda a: (not a.stable, a.drive_amplitude))


_ATTRACTOR_CACHE: dict[str, list[PeriodicAttractor]] = {}


def _cache_key(st: _Setup, seeds: Any, max_cycles: int, max_period: int, use_shooting: bool
               ) -> str:
    r = st.rom
    payload = json.dumps({
        "device": r.device.model_dump_json(), "modes": [r.n_drive, r.n_sense],
        "damping": r.damping.tolist(), "sigma": st.sigma_hz, "seeds": None if seeds is None
        else np.asarray(seeds, dtype=float).tolist(), "cycles": max_cycles,
        "period": max_period, "shooting": use_shooting, "ac2": st.ac_squared,
        "vac": st.vac}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def _find_attractors(st: _Setup, seeds: Any, max_cycles: int, max_period: int,
                     use_shooting: bool) -> list[PeriodicAttractor]:
    k = _kernels()
    from_shooting = _shooting_attractors(st) if use_shooting and st.vac > 0 else None
    found: list[tuple[np.ndarray, int, np.ndarray]] = []
    if from_shooting is None:
        for x in _linear_response_seeds(st, (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)):
            if body_center(st.rom, x)[0] >= 0.95:
                continue
            xr, mult, ok = _refine(st, x, 1)
            if ok:
                found.append((xr, 1, mult))
    if seeds is None:
        sep = separatrix(st.rom, "drive")
        rest = body_center(st.rom, _rest_state(st.rom))
        k_grid = 5 if from_shooting is None else 3  # fewer when shooting gave the primaries
        ws = np.linspace(sep.left_turning_point, sep.saddle[0], k_grid + 2)[1:-1]
        vs = np.linspace(-sep.max_velocity, sep.max_velocity, k_grid + 2)[1:-1]
        X = [_rest_state(st.rom)] + [state_from_body_center(st.rom, (w, v, rest[2], 0.0))
                                     for w in ws for v in vs]
    else:
        X = [state_from_body_center(st.rom, s) for s in seeds]
    X = np.ascontiguousarray(np.array(X))
    lab, cyc, _, final, per, _, _, status = k.basin_batch(
        X, 0.0, st.period, int(max_cycles), st.model, 1e-10, 1e-13, 10**7,
        np.zeros((0, X.shape[1])), st.scale, 0.0, 1, 1e-6, int(max_period))
    known = [(a.state, a.period, a.multipliers) for a in (from_shooting or [])]
    for i in range(len(X)):
        if lab[i] in (-2, -3):
            # ends next to an orbit already known: nothing new to refine
            near = [y for y, _, _ in known + found
                    if np.max(np.abs(st.scale * (y - final[i]))) < 2e-3]
            if near:
                continue
            p = int(per[i]) if lab[i] == -3 else 1
            xr, mult, ok = _refine(st, final[i], p)
            if ok:
                found.append((xr, p, mult))
    uniq = _dedupe(st, known + found, 1e-6)
    atts = list(from_shooting or [])
    atts += [_make_attractor(st, x, p, m) for x, p, m in uniq
             if not any(x is kx for kx, _, _ in known)]
    return atts


def _capture_radius(st: _Setup, atts: Sequence[PeriodicAttractor],
                    others: Sequence[PeriodicAttractor] = ()) -> float:
    """Default capture radius: ¼ of the smallest distance between orbits, at most 0.02."""
    pts = [a.poincare for a in atts] + [a.poincare for a in others]
    r = 0.02
    for i in range(len(atts)):
        for j in range(len(pts)):
            if i != j:
                d = np.hypot.reduce(np.array(pts[i] - pts[j]) * np.array(
                    [1, 1 / st.omega_e, 1, 1 / st.omega_e]))
                r = min(r, 0.25 * float(d))
    return r


def _attractor_sets(st: _Setup, attractors: Sequence[PeriodicAttractor] | None
                    ) -> tuple[list[PeriodicAttractor], float]:
    """Stable attractors (given, or found) and the default capture radius.

    The radius also keeps clear of the unstable orbits found beside the attractors.
    """
    if attractors is not None:
        atts = list(attractors)
        return atts, _capture_radius(st, atts)
    if not st.damped:
        return [], 0.0
    allo = find_attractors(st.rom, None, st.sigma_hz, damped=True, include_unstable=True,
                           ac_squared=st.ac_squared)
    atts = [a for a in allo if a.stable]
    return atts, _capture_radius(st, atts, [a for a in allo if not a.stable])


# ---------------------------------------------------------------------------------------------
# time histories
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Long-time integration from one initial condition (thesis Figs. 5.11-5.16).

    Attributes
    ----------
    vac_v, sigma_hz, damped, initial : inputs (initial in body-centre coordinates).
    t : nondimensional time t̂ of the samples; ``cycles`` = t̂/T.
    drive, drive_velocity, sense, sense_velocity : w_c, ẇ_c, v_c, v̇_c (gap fractions and
        nondimensional velocities).
    poincare : (k, 4) body-centre state at t̂ = kT.
    outcome : "bounded" or "pull-in".
    pull_in_cycle : forcing cycle (1-based) in which contact happened, else None;
        ``pull_in_time`` t̂ at contact, ``pull_in_time_s`` seconds, ``contact_axis``.
    final_drive_amplitude, final_sense_amplitude : max of w_c, v_c over the last full period.
    attractor : index into ``attractors`` of the orbit it settled on (None: not settled or
        none known); ``attractor_distance``: scaled distance of the last Poincaré point to it.
    """

    vac_v: float
    sigma_hz: float
    damped: bool
    initial: np.ndarray
    period: float
    t: np.ndarray
    drive: np.ndarray
    drive_velocity: np.ndarray
    sense: np.ndarray
    sense_velocity: np.ndarray
    poincare: np.ndarray
    outcome: Literal["bounded", "pull-in"]
    pull_in_cycle: int | None
    pull_in_time: float | None
    pull_in_time_s: float | None
    contact_axis: str | None
    final_drive_amplitude: float | None
    final_sense_amplitude: float | None
    final_drive_dynamic_amplitude: float | None
    final_sense_dynamic_amplitude: float | None
    attractor: int | None
    attractor_distance: float | None
    attractors: list[PeriodicAttractor]
    classification: str
    method: str
    success: bool
    message: str
    seconds: float = 0.0
    ac_squared: bool = True

    @property
    def cycles(self) -> np.ndarray:
        """Time in forcing periods."""
        return self.t / self.period

    def to_dict(self, series: bool = True) -> dict:
        """The ``beamgyro simulate --json`` shape."""
        out: dict[str, Any] = {
            "outcome": self.outcome, "pull_in_cycle": self.pull_in_cycle,
            "pull_in_time": self.pull_in_time, "pull_in_time_s": self.pull_in_time_s,
            "contact_axis": self.contact_axis,
            "final_drive_amplitude": self.final_drive_amplitude,
            "final_sense_amplitude": self.final_sense_amplitude,
            "final_drive_dynamic_amplitude": self.final_drive_dynamic_amplitude,
            "final_sense_dynamic_amplitude": self.final_sense_dynamic_amplitude,
            "attractor": self.attractor, "attractor_distance": self.attractor_distance,
            "attractors": [a.to_dict() for a in self.attractors],
            "classification": self.classification,
            "vac_v": self.vac_v, "sigma_hz": self.sigma_hz, "damped": self.damped,
            "initial": self.initial.tolist(), "period": self.period, "method": self.method,
            "success": self.success, "message": self.message, "seconds": self.seconds,
            "ac_squared": self.ac_squared,
        }
        if series:
            out |= {"t": self.t.tolist(), "drive": self.drive.tolist(),
                    "sense": self.sense.tolist(), "drive_velocity": self.drive_velocity.tolist(),
                    "sense_velocity": self.sense_velocity.tolist()}
        return out


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or int(value) != value or int(value) < lo:
        raise DeviceError(f"{name} = {value!r}: must be an integer >= {lo}")
    return int(value)


def _classify(st: _Setup, x_end: np.ndarray, atts: Sequence[PeriodicAttractor],
              radius: float) -> tuple[int | None, float | None]:
    if not atts:
        return None, None
    best, best_d = None, math.inf
    for j, a in enumerate(atts):
        its = [a.state]
        for _ in range(a.period - 1):
            its.append(_map(st, its[-1][None, :], 1, 1e-12, 1e-15)[0][0])
        d = float(np.min(np.sqrt(np.sum((st.scale * (np.array(its) - x_end)) ** 2, axis=1))))
        if d < best_d:
            best, best_d = j, d
    return (best if best_d < radius else None), best_d


def simulate(rom: ReducedOrderModel, vac: float | None = None, sigma_hz: float = 0.0,
             initial: Sequence[float] | None = None, cycles: int = 200, *,
             damped: bool = True, samples_per_cycle: int = 32,
             method: Literal["compiled", "DOP853"] = "compiled", rtol: float = 1e-10,
             atol: float = 1e-13, attractors: Sequence[PeriodicAttractor] | None = None,
             classify: bool = True, ac_squared: bool = True) -> SimulationResult:
    """Integrate the ROM for ``cycles`` forcing periods from a body-centre initial condition.

    Parameters
    ----------
    rom : the model (operating point, damping).
    vac : AC drive amplitude [V] (None: the model's); ``vac=0`` unforced.
    sigma_hz : detuning σ [Hz] from the effective drive frequency.
    initial : (w_c, ẇ_c, v_c, v̇_c) at t̂ = 0 (gap fractions, nondimensional velocities);
        default: the static equilibrium at rest.
    cycles : forcing periods to integrate; stops early at contact (pull-in).
    method : "compiled" (numba DOP853) or "DOP853" (scipy ``solve_ivp`` with ``rom.rhs`` and
        ``rom.contact_events()``; reference path).
    attractors : orbits to classify the final state against (default: :func:`find_attractors`
        when ``classify`` and the motion is damped and bounded).
    ac_squared : keep the V_AC² term of V_w² (exact model); False: the thesis' chapter-5
        reading (:func:`reference_rhs`).

    Returns
    -------
    SimulationResult (contact is the outcome "pull-in", with the cycle it happened in).
    """
    t_start = time.perf_counter()
    st = _setup(rom, vac, sigma_hz, damped, ac_squared)
    cycles = _check_int("cycles", cycles, 1)
    spc = _check_int("samples_per_cycle", samples_per_cycle, 4)
    x0 = _rest_state(st.rom) if initial is None else state_from_body_center(st.rom, initial)
    init_bc = body_center(st.rom, x0)
    contact_axis = None
    if method == "compiled":
        times, states, nf, status, t_stop = _kernels().simulate_one(
            x0, 0.0, st.period, cycles, spc, st.model, rtol, atol, 10**9)
        times, states = times[:nf], states[:nf]
        if status in (1, 2):
            contact_axis = "drive" if status == 1 else "sense"
        ok = status in (0, 1, 2)
        msg = "ok" if ok else f"integrator stopped (status {status}) at t̂ = {t_stop:.6g}"
    elif method == "DOP853":
        t_eval = np.arange(cycles * spc + 1) * (st.period / spc)
        sol = solve_ivp(reference_rhs(st.rom, ac_squared), (0.0, t_eval[-1]), x0,
                        method="DOP853", t_eval=t_eval, args=(st.omega_e,), rtol=rtol, atol=atol,
                        events=st.rom.contact_events())
        times, states = sol.t, sol.y.T
        for axis, te, ye in zip(("drive", "sense"), sol.t_events, sol.y_events, strict=True):
            if len(te):
                contact_axis = axis
                times = np.append(times, te[0])
                states = np.vstack([states, ye[0]])
        t_stop = float(times[-1])
        ok = sol.status >= 0
        msg = "ok" if ok else sol.message
    else:
        raise DeviceError(f"method = {method!r}: must be 'compiled' or 'DOP853'")
    bc = body_center(st.rom, states)
    pulled = contact_axis is not None
    n_full = (len(times) - 1) // spc if not pulled else (len(times) - 2) // spc
    poincare = bc[: n_full * spc + 1: spc]
    fa = fs = fda = fsa = None
    att_idx = att_d = None
    atts: list[PeriodicAttractor] = list(attractors) if attractors is not None else []
    classification = "pull-in" if pulled else "bounded"
    if not pulled and n_full >= 1:
        last = bc[(n_full - 1) * spc: n_full * spc + 1]
        fa, fs = float(last[:, 0].max()), float(last[:, 2].max())
        fda = float(0.5 * (last[:, 0].max() - last[:, 0].min()))
        fsa = float(0.5 * (last[:, 2].max() - last[:, 2].min()))
        if classify and damped:
            atts, radius = _attractor_sets(st, attractors)
            att_idx, att_d = _classify(st, states[n_full * spc], atts, radius)
            if att_idx is not None:
                a = atts[att_idx]
                classification = (f"settled on attractor {att_idx} (period {a.period}, drive "
                                  f"amplitude {a.drive_amplitude:.4g}, {a.source})")
            elif att_d is not None:
                classification = (f"bounded, not yet within {radius:.3g} of an attractor "
                                  f"(nearest at {att_d:.3g})")
        elif not damped:
            classification = "bounded (undamped: no attractor)"
    cyc = None
    tpi = tpis = None
    if pulled:
        tpi = t_stop
        cyc = int(math.floor(t_stop / st.period)) + 1
        tpis = float(st.rom.groups.seconds_from_nondim(t_stop))
    return SimulationResult(
        vac_v=st.vac, sigma_hz=st.sigma_hz, damped=damped, initial=init_bc, period=st.period,
        t=np.asarray(times), drive=bc[:, 0], drive_velocity=bc[:, 1], sense=bc[:, 2],
        sense_velocity=bc[:, 3], poincare=poincare,
        outcome="pull-in" if pulled else "bounded", pull_in_cycle=cyc, pull_in_time=tpi,
        pull_in_time_s=tpis, contact_axis=contact_axis, final_drive_amplitude=fa,
        final_sense_amplitude=fs, final_drive_dynamic_amplitude=fda,
        final_sense_dynamic_amplitude=fsa, attractor=att_idx, attractor_distance=att_d,
        attractors=atts, classification=classification, method=method, success=bool(ok),
        message=msg, seconds=time.perf_counter() - t_start, ac_squared=st.ac_squared)


# ---------------------------------------------------------------------------------------------
# basins of attraction
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BasinResult:
    """Basin of attraction on a grid of drive initial conditions (Figs. 5.8-5.10).

    Attributes
    ----------
    wc, wcdot : grid axes: w_c(0) [gap fraction] and ẇ_c(0) [nondimensional].
    sense_initial : (v_c(0), v̇_c(0)) of every grid point.
    labels : (len(wcdot), len(wc)) int: −1 pull-in, k ≥ 0 attractor k (undamped: 0 =
        bounded for all cycles), −3 not computed (interrupted), −4 integrator failure.
        A bounded point that did not enter an attractor's capture radius within ``cycles``
        gets the nearest attractor at the end and ``converged`` False.
    converged : captured by its attractor within the run.
    pull_in_cycle : cycle of contact (NaN otherwise); ``cycles_done`` periods integrated.
    attractors : the orbits (index = label).
    safe_fraction : fraction of computed grid points that stay bounded.
    safe_area : that area in the (w_c, ẇ_c) plane; ``safe_area_ratio`` relative to the area
        inside the undamped-unforced homoclinic orbit.
    integrity : local integrity measure per attractor: radius of the largest disk around its
        Poincaré point (projected on the plane; velocity divided by Ω̂_e) free of pull-in
        points, divided by the centre-saddle distance w_S − w_C. For undamped cases one entry,
        around the centre C.
    basin_integrity : the same with the attractor's own basin (points of other labels count
        as outside).
    rows_done : number of finished rows; complete when it equals len(wcdot).
    """

    vac_v: float
    sigma_hz: float
    damped: bool
    cycles: int
    wc: np.ndarray
    wcdot: np.ndarray
    sense_initial: tuple[float, float]
    labels: np.ndarray
    converged: np.ndarray
    pull_in_cycle: np.ndarray
    cycles_done: np.ndarray
    attractors: list[PeriodicAttractor]
    capture_radius: float
    safe_fraction: float
    safe_area: float
    safe_area_ratio: float
    integrity: list[float]
    basin_integrity: list[float]
    center: tuple[float, float]
    saddle: tuple[float, float]
    rows_done: int
    success: bool
    message: str
    seconds: float = 0.0
    ac_squared: bool = True

    @property
    def complete(self) -> bool:
        """All rows computed."""
        return self.rows_done == len(self.wcdot)

    def to_dict(self) -> dict:
        """The ``beamgyro basin --json`` shape."""
        return {
            "safe_fraction": self.safe_fraction, "safe_area": self.safe_area,
            "safe_area_ratio": self.safe_area_ratio, "integrity": self.integrity,
            "basin_integrity": self.basin_integrity,
            "attractors": [a.to_dict() for a in self.attractors],
            "labels": self.labels.tolist(), "converged": self.converged.tolist(),
            "wc": self.wc.tolist(), "wcdot": self.wcdot.tolist(),
            "sense_initial": list(self.sense_initial), "vac_v": self.vac_v,
            "sigma_hz": self.sigma_hz, "damped": self.damped, "cycles": self.cycles,
            "capture_radius": self.capture_radius, "center": list(self.center),
            "saddle": list(self.saddle), "rows_done": self.rows_done,
            "complete": self.complete, "success": self.success, "message": self.message,
            "seconds": self.seconds, "ac_squared": self.ac_squared,
        }


def default_window(rom: ReducedOrderModel) -> tuple[tuple[float, float], tuple[float, float]]:
    """Default (w_c, ẇ_c) window: around the unforced homoclinic orbit with margins."""
    sep = separatrix(rom, "drive")
    wl, ws = sep.left_turning_point, sep.saddle[0]
    span = ws - wl
    vm = sep.max_velocity
    return (wl - 0.15 * span, min(ws + 0.5 * (1 - ws), 0.999)), (-1.3 * vm, 1.3 * vm)


def _integrity(wc: np.ndarray, wv: np.ndarray, inside: np.ndarray, centre: tuple[float, float],
               omega_e: float, norm: float) -> float:
    """Radius of the largest disk around ``centre`` whose grid points are all ``inside``."""
    if not (wc[0] <= centre[0] <= wc[-1] and wv[0] <= centre[1] <= wv[-1]):
        return float("nan")
    ww, vv = np.meshgrid(wc, wv)
    d = np.hypot(ww - centre[0], (vv - centre[1]) / omega_e)
    out = ~inside
    # the window's edge also limits the disk
    edge = min(centre[0] - wc[0], wc[-1] - centre[0], (centre[1] - wv[0]) / omega_e,
               (wv[-1] - centre[1]) / omega_e)
    r = min(float(d[out].min()) if out.any() else math.inf, edge)
    return r / norm


def _meta_key(st: _Setup, wc: np.ndarray, wv: np.ndarray, sense: tuple[float, float],
              cycles: int, rtol: float, atol: float) -> str:
    dev = st.rom.device.model_dump_json()
    payload = json.dumps({
        "device": hashlib.sha256(dev.encode()).hexdigest(), "modes": [st.rom.n_drive,
                                                                      st.rom.n_sense],
        "vac": st.vac, "sigma": st.sigma_hz, "damped": st.damped, "wc": wc.tolist(),
        "wcdot": wv.tolist(), "sense": list(sense), "cycles": cycles, "rtol": rtol,
        "atol": atol, "ac2": st.ac_squared}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def _save_checkpoint(path: Path, key: str, arrays: dict[str, np.ndarray],
                     atts: list[PeriodicAttractor], radius: float) -> None:
    tmp = path.with_name(path.name + ".tmp.npz")
    att = {
        "att_state": np.array([a.state for a in atts]).reshape(len(atts), -1),
        "att_period": np.array([a.period for a in atts], dtype=int),
        "att_mult": np.array([a.multipliers for a in atts]).reshape(len(atts), -1),
    }
    np.savez(tmp, key=np.array(key), radius=np.array(radius), **arrays, **att)
    os.replace(tmp, path)


def basin(rom: ReducedOrderModel, vac: float | None = None, sigma_hz: float = 0.0, *,
          damped: bool = True, grid: int | tuple[int, int] = 200,
          wc_range: tuple[float, float] | None = None,
          wcdot_range: tuple[float, float] | None = None, cycles: int = 100,
          sense_initial: tuple[float, float] | None = None,
          attractors: Sequence[PeriodicAttractor] | None = None,
          capture_radius: float | None = None, capture_cycles: int = 3,
          rtol: float = 1e-7, atol: float = 1e-10, checkpoint: str | Path | None = None,
          progress: Callable[[int, int], object] | None = None,
          ac_squared: bool = True) -> BasinResult:
    """Basin of attraction over a grid of (w_c(0), ẇ_c(0)) at (σ [Hz], V_AC [V]).

    The compiled batched integrator advances one grid row (all ẇ_c(0) equal) at a time, all
    points together (numba ``prange``), stopping each trajectory at contact (label −1) or when
    its Poincaré point has stayed within ``capture_radius`` of attractor k for
    ``capture_cycles`` periods (label k). ``cycles`` caps the periods per trajectory.

    Parameters
    ----------
    grid : N (N × N) or (n_wc, n_wcdot).
    wc_range, wcdot_range : window (default :func:`default_window`: around the unforced
        homoclinic orbit).
    sense_initial : (v_c(0), v̇_c(0)); default: static v_c at rest.
    attractors : default :func:`find_attractors` (undamped: none; labels 0/−1).
    capture_radius : scaled (velocity/Ω̂_e) distance; default ¼ of the smallest distance
        between the attractors and the unstable orbits found beside them, at most 0.02.
    checkpoint : npz file: finished rows are written after each row; an existing file with
        the same settings is resumed (its rows are not recomputed).
    progress : ``progress(rows_done, rows_total)`` after each row.

    KeyboardInterrupt returns the partial result (``success=False``); the checkpoint keeps
    every finished row.
    """
    t_start = time.perf_counter()
    st = _setup(rom, vac, sigma_hz, damped, ac_squared)
    nx, ny = (grid, grid) if isinstance(grid, int) else grid
    nx, ny = _check_int("grid", nx, 2), _check_int("grid", ny, 2)
    cycles = _check_int("cycles", cycles, 1)
    capture_cycles = _check_int("capture_cycles", capture_cycles, 1)
    dw, dv = default_window(st.rom) if (wc_range is None or wcdot_range is None) else (None,
                                                                                      None)
    wr = tuple(wc_range) if wc_range is not None else dw
    vr = tuple(wcdot_range) if wcdot_range is not None else dv
    wr = (check_number("wc_range[0]", wr[0]), check_number("wc_range[1]", wr[1]))
    vr = (check_number("wcdot_range[0]", vr[0]), check_number("wcdot_range[1]", vr[1]))
    if not wr[0] < wr[1] < 1.0:
        raise DeviceError(f"wc_range = {wr}: must be increasing and below 1 (the gap)")
    if not vr[0] < vr[1]:
        raise DeviceError(f"wcdot_range = {vr}: must be increasing")
    wc = np.linspace(wr[0], wr[1], nx)
    wv = np.linspace(vr[0], vr[1], ny)
    rest = body_center(st.rom, _rest_state(st.rom))
    sense = (float(rest[2]), 0.0) if sense_initial is None else (
        check_number("sense_initial[0]", sense_initial[0]), check_number("sense_initial[1]",
                                                               sense_initial[1]))
    key = _meta_key(st, wc, wv, sense, cycles, rtol, atol)
    labels = np.full((ny, nx), NOT_COMPUTED, dtype=int)
    conv = np.zeros((ny, nx), dtype=bool)
    pic = np.full((ny, nx), np.nan)
    done_c = np.zeros((ny, nx), dtype=int)
    rows = np.zeros(ny, dtype=bool)
    path = Path(checkpoint) if checkpoint is not None else None
    atts: list[PeriodicAttractor] | None = list(attractors) if attractors is not None else None
    radius = capture_radius
    resumed = 0
    if path is not None and path.exists():
        try:
            with np.load(path, allow_pickle=False) as ck:
                same = str(ck["key"]) == key
                if same:
                    labels, conv, pic = ck["labels"], ck["converged"], ck["pull_in_cycle"]
                    done_c, rows = ck["cycles_done"], ck["rows"]
                    if atts is None:
                        atts = [_make_attractor(st, s, int(p), m) for s, p, m in zip(
                            ck["att_state"], ck["att_period"], ck["att_mult"], strict=True)]
                    radius = float(ck["radius"]) if radius is None else radius
                    resumed = int(rows.sum())
        except (OSError, KeyError, ValueError) as exc:
            raise DeviceError(f"checkpoint = {str(path)!r}: unreadable ({exc})") from None
        if not same:
            raise DeviceError(f"checkpoint = {str(path)!r}: was written for other settings "
                              "(model, σ, V_AC, grid, cycles or tolerances); use another file")
    if atts is None or radius is None:
        found, r0 = _attractor_sets(st, atts)
        atts = found if atts is None else atts
        radius = r0 if radius is None else radius
    att_states = (np.ascontiguousarray(np.array([a.state for a in atts]))
                  if atts else np.zeros((0, 2 * st.rom.n_dof)))
    k = _kernels()
    interrupted = False
    try:
        for j in range(ny):
            if rows[j]:
                continue
            X = np.ascontiguousarray(np.array([state_from_body_center(
                st.rom, (w, wv[j], sense[0], sense[1])) for w in wc]))
            lab, cyc, tst, final, per, near, near_d, status = k.basin_batch(
                X, 0.0, st.period, cycles, st.model, rtol, atol, 10**7, att_states, st.scale,
                float(radius), capture_cycles, 0.0, 1)
            row = np.where(lab == -2, near if len(atts) else 0, lab)
            row = np.where((lab == -2) & (near < 0), 0, row)
            labels[j] = row
            conv[j] = lab >= 0
            pic[j] = np.where(lab == -1, np.floor(tst / st.period) + 1, np.nan)
            done_c[j] = cyc
            rows[j] = True
            if path is not None:
                _save_checkpoint(path, key, {"labels": labels, "converged": conv,
                                             "pull_in_cycle": pic, "cycles_done": done_c,
                                             "rows": rows}, atts, float(radius))
            if progress is not None:
                progress(int(rows.sum()), ny)
    except KeyboardInterrupt:
        interrupted = True
    computed = labels != NOT_COMPUTED
    safe = labels >= 0
    n_comp = int(computed.sum())
    safe_fraction = float(safe.sum() / n_comp) if n_comp else float("nan")
    cell = (wc[1] - wc[0]) * (wv[1] - wv[0])
    sep = separatrix(st.rom, "drive")
    safe_area = float(safe.sum() * cell)
    norm = sep.saddle[0] - sep.center[0]
    centres = ([(float(a.poincare[0]), float(a.poincare[1])) for a in atts] if atts
               else [sep.center])
    integ = [_integrity(wc, wv, safe | ~computed, c, st.omega_e, norm) for c in centres]
    b_integ = [_integrity(wc, wv, (labels == i) | ~computed, c, st.omega_e, norm)
               for i, c in enumerate(centres)]
    n_rows = int(rows.sum())
    if interrupted:
        msg = f"interrupted after {n_rows} of {ny} rows"
        if path is not None:
            msg += f" (finished rows kept in {path})"
    else:
        msg = "ok" if not resumed else f"ok (resumed {resumed} rows from {path})"
    return BasinResult(
        vac_v=st.vac, sigma_hz=st.sigma_hz, damped=damped, cycles=cycles, wc=wc, wcdot=wv,
        sense_initial=sense, labels=labels, converged=conv, pull_in_cycle=pic,
        cycles_done=done_c, attractors=atts, capture_radius=float(radius),
        safe_fraction=safe_fraction, safe_area=safe_area,
        safe_area_ratio=safe_area / sep.area if n_rows == ny else float("nan"),
        integrity=integ, basin_integrity=b_integ, center=sep.center, saddle=sep.saddle,
        rows_done=n_rows, success=not interrupted, message=msg,
        seconds=time.perf_counter() - t_start, ac_squared=st.ac_squared)


# ---------------------------------------------------------------------------------------------
# thresholds (jumps between orbits, dynamic pull-in from an initial condition)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ThresholdResult:
    """Initial-velocity threshold between two outcomes, found by bisection.

    ``value`` separates ``outcome_below`` (at ``bracket[0]``) from ``outcome_above``
    (at ``bracket[1]``) to ``tolerance``; outcomes are "pull-in" or "attractor k".
    """

    component: str
    value: float
    bracket: tuple[float, float]
    outcome_below: str
    outcome_above: str
    tolerance: float
    evaluations: int
    success: bool
    message: str

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return dataclasses.asdict(self)


def _outcome(st: _Setup, x0: np.ndarray, cycles: int, atts: Sequence[PeriodicAttractor],
             radius: float) -> str:
    k = _kernels()
    att_states = (np.ascontiguousarray(np.array([a.state for a in atts])) if atts
                  else np.zeros((0, x0.size)))
    lab, _, _, final, _, near, _, _ = k.basin_batch(
        x0[None, :].copy(), 0.0, st.period, cycles, st.model, 1e-10, 1e-13, 10**8, att_states,
        st.scale, radius, 3, 0.0, 1)
    if lab[0] == -1:
        return "pull-in"
    if lab[0] >= 0:
        return f"attractor {lab[0]}"
    return "undecided"


def threshold_velocity(rom: ReducedOrderModel, vac: float | None, sigma_hz: float,
                       initial: Sequence[float], bracket: tuple[float, float], *,
                       component: int = 1, cycles: int = 3000, tol: float = 1e-5,
                       step: float | None = None, damped: bool = True,
                       attractors: Sequence[PeriodicAttractor] | None = None,
                       ac_squared: bool = True) -> ThresholdResult:
    """First change of outcome of one initial body-centre component (default ẇ_c(0)).

    The other components are ``initial``. The outcome of a run is pull-in or capture by an
    attractor (compiled runs of up to ``cycles`` periods; "undecided" counts as an outcome).
    With ``step`` the bracket is first scanned upward from ``bracket[0]`` in steps of
    ``step`` to the first change (basin boundaries near pull-in are finely interleaved);
    the change is then bisected to ``tol``.
    """
    st = _setup(rom, vac, sigma_hz, damped, ac_squared)
    component = _check_int("component", component, 0)
    if component > 3:
        raise DeviceError(f"component = {component}: must be 0..3 (w_c, ẇ_c, v_c, v̇_c)")
    atts, radius = _attractor_sets(st, attractors)
    init = [float(v) for v in initial]

    def run(val: float) -> str:
        ic = list(init)
        ic[component] = val
        return _outcome(st, state_from_body_center(st.rom, ic), cycles, atts, radius)

    a, b = float(bracket[0]), float(bracket[1])
    if not a < b:
        raise DeviceError(f"bracket = {bracket}: must be increasing")
    oa = run(a)
    n = 1
    name = _BODY[component]
    if step is not None:
        if not step > 0:
            raise DeviceError(f"step = {step!r}: must be > 0")
        x = a
        while True:
            x_next = min(x + step, b)
            o = run(x_next)
            n += 1
            if o != oa:
                a, b, ob = x, x_next, o
                break
            x = x_next
            if x >= b:
                return ThresholdResult(name, float("nan"), (float(bracket[0]), b), oa, oa,
                                       tol, n, False, f"outcome {oa!r} throughout the bracket")
    else:
        ob = run(b)
        n += 1
        if oa == ob:
            return ThresholdResult(name, float("nan"), (a, b), oa, ob, tol, n, False,
                                   f"no change of outcome in the bracket ({oa})")
    while b - a > tol:
        mid = 0.5 * (a + b)
        om = run(mid)
        n += 1
        if om == oa:
            a = mid
        elif om == ob:
            b = mid
        else:
            return ThresholdResult(name, mid, (a, b), oa, ob, tol, n, False,
                                   f"third outcome {om!r} at {mid:.8g}")
    return ThresholdResult(name, 0.5 * (a + b), (a, b), oa, ob, tol, n, True, "ok")


# ---------------------------------------------------------------------------------------------
# dynamic pull-in under a DC step
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DynamicPullInResult:
    """Smallest DC step voltage [V] on ``axis`` that reaches contact (from rest, undeflected).

    ``static_pull_in_v`` is the single-mode static pull-in (:func:`beamgyro.statics.pull_in`
    with ``method="single-mode"`` at the model's rotation rate) and ``ratio`` their quotient:
    sqrt(27/32) ≈ 0.918559 for the undamped parallel-plate oscillator.
    """

    axis: str
    damped: bool
    voltage_v: float
    static_pull_in_v: float
    ratio: float
    tolerance_v: float
    contact_time: float
    success: bool
    message: str

    def to_dict(self) -> dict:
        """The ``beamgyro dynamic-pull-in --json`` shape."""
        return dataclasses.asdict(self)


def dynamic_pull_in(rom: ReducedOrderModel, axis: str = "drive", *, damped: bool = True,
                    rel_tol: float = 1e-8, max_periods: float = 40.0) -> DynamicPullInResult:
    """Dynamic pull-in under a DC step on ``axis`` (other axis at its static equilibrium).

    The axis starts undeflected at rest (s = 0, ṡ = 0) and its DC voltage steps to V at
    t̂ = 0 (no AC). Bisection on V for contact within ``max_periods`` natural periods, with the
    full ROM integrated by the compiled DOP853 (damped unless ``damped=False``).
    """
    from .statics import pull_in

    axis = check_axis(axis)
    rom = forcing_model(rom, 0.0, damped)
    static = pull_in(rom.device, axis, rom.device.operation.rotation_rate_deg_s,
                     method="single-mode").voltage_v
    n, nd = rom.n_dof, rom.n_drive
    other = "sense" if axis == "drive" else "drive"
    x0 = np.zeros(2 * n)
    osc_o = axis_oscillator(rom, other)
    eq = osc_o.equilibria()
    if len(eq) < 1:
        raise DeviceError(f"{other} DC voltage = {osc_o.voltage:g} V: beyond static pull-in")
    if other == "sense":
        x0[nd] = eq[0] / rom.chi[0]
    else:
        x0[0] = eq[0] / rom.gamma[0]
    osc = axis_oscillator(rom, axis)
    t_end = max_periods * 2 * math.pi * math.sqrt(osc.mass / osc.stiffness)
    k = _kernels()

    def contact(volts: float) -> tuple[bool, float]:
        r = forcing_model(rom.with_operation(check=False, **{f"{axis}_dc": volts}), None,
                          damped)
        model = compiled_model(r, 0.0)
        _, status, t_stop = k.advance_batch(x0[None, :].copy(), 0.0, t_end, model, 1e-11,
                                            1e-14, 10**8)
        return bool(status[0] in (1, 2)), float(t_stop[0])

    lo, hi = 0.5 * static, 1.001 * static
    c_lo, _ = contact(lo)
    c_hi, t_hi = contact(hi)
    if c_lo or not c_hi:
        return DynamicPullInResult(axis, damped, float("nan"), static, float("nan"), 0.0,
                                   float("nan"), False, "could not bracket the dynamic pull-in")
    while hi - lo > rel_tol * static:
        mid = 0.5 * (lo + hi)
        c, t_c = contact(mid)
        if c:
            hi, t_hi = mid, t_c
        else:
            lo = mid
    v = 0.5 * (lo + hi)
    return DynamicPullInResult(axis, damped, v, static, v / static, hi - lo, t_hi, True, "ok")
