"""N-mode Galerkin (Rayleigh-Ritz) statics and frequencies of the reduced-order model.

The ROM with N assumed modes per axis (the unloaded exact modes, :mod:`beamgyro.rom.model`,
from the one owner :func:`beamgyro.operating.rom_at`) approximates the exact linear structure
of :mod:`beamgyro.equilibrium` / :mod:`beamgyro.modes` from the subspace of its first N modes:

* **static compliance** at the body centre under a point force, C_N = eᵀ (K − Ω̂²N)⁻¹ e with
  e = [γ; 0] (drive) or [0; χ] (sense); the electrostatic equilibrium w_c (1 − w_c)² = C_N β V²
  and the pull-in V_PI = √(4 / (27 C_N β)) at w_c = 1/3 follow as for the exact model
  (eqs. 3.45-3.46 for N = 1). Ritz theory: the static solution minimises the total potential,
  so in nested subspaces C_N increases monotonically to the exact C: **V_PI(N) decreases
  monotonically to the exact pull-in, from above**.
* **DC-loaded frequencies** of one axis: the generalized eigenproblem (K − K_e) x = ω̂² M x of
  that axis' block, linearised about the N-mode static equilibrium (zero rate). Rayleigh-Ritz:
  each ω_k(N) is an upper bound of the exact ω_k and decreases monotonically with N (Cauchy
  interlacing). With DC the equilibrium itself is approximate (C_N < C), so the loaded
  frequencies are upper bounds too (a smaller deflection gives a stiffer electrostatic
  softening k_e = 2βV²/(1 − w_c)³ that is smaller).

Imperfections are not part of these structural figures (as for the exact method): the
device's ``[imperfections]`` are ignored here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from .device import Device, DeviceError
from .model import Axis, check_axis
from .modes import ModesResult, gauss_legendre

__all__ = [
    "MODES_MAX",
    "GalerkinShape",
    "check_modes",
    "galerkin_compliance",
    "galerkin_frequencies",
    "galerkin_rom",
]

#: most assumed modes per axis offered by the Galerkin analyses (``--modes``)
MODES_MAX = 5


def check_modes(n_modes: int, field: str = "n_modes") -> int:
    """``n_modes`` if an integer in [1, :data:`MODES_MAX`], else DeviceError (one line)."""
    if isinstance(n_modes, bool) or not isinstance(n_modes, int | np.integer) or not (
            1 <= n_modes <= MODES_MAX):
        raise DeviceError(f"{field} = {n_modes!r}: must be an integer in [1, {MODES_MAX}]")
    return int(n_modes)


def galerkin_rom(device: Device, n_modes: int, *, drive_dc: float = 0.0,
                 sense_dc: float = 0.0):
    """The perfect N-mode ROM of ``device`` at the given DC voltages, no AC (from ``rom_at``)."""
    from .operating import OperatingPoint, rom_at

    n_modes = check_modes(n_modes)
    if device.imperfections.any:
        device = device.model_copy(update={"imperfections": {}})
    return rom_at(device, OperatingPoint(drive_dc=drive_dc, sense_dc=sense_dc, drive_ac=0.0),
                  n_modes=n_modes)


def _axis_vector(rom, axis: Axis) -> np.ndarray:
    e = np.zeros(rom.n_dof)
    if axis == "drive":
        e[: rom.n_drive] = rom.gamma
    else:
        e[rom.n_drive:] = rom.chi
    return e


def galerkin_compliance(device: Device, axis: str, rate_deg_s: float, n_modes: int) -> float:
    """Centre compliance C_N = eᵀ (K − Ω̂²N)⁻¹ e of the N-mode model (nondimensional, module
    doc); ``rate_deg_s`` about the beam axis."""
    axis = check_axis(axis)
    rom = galerkin_rom(device, n_modes)
    rate_hat = rom.groups.rate_hat_from_deg_s(rate_deg_s)
    k = rom.rate_stiffness((rate_hat, 0.0, 0.0))
    e = _axis_vector(rom, axis)
    return float(e @ np.linalg.solve(k, e))


@dataclass(frozen=True)
class GalerkinShape:
    """A Galerkin mode shape Σ_k a_k ψ_k(x̂), normalised to ∫₀¹ ψ² = 1 with ψ_c > 0; called
    like :class:`beamgyro.modes.ModeShape` (``shape(x, derivative=0)``)."""

    shapes: tuple
    weights: np.ndarray

    def __call__(self, x: np.ndarray | float, derivative: int = 0) -> np.ndarray:
        return sum(w * s(x, derivative) for w, s in zip(self.weights, self.shapes, strict=True))


def galerkin_frequencies(device: Device, axis: str = "drive", n_modes: int = 1,
                         dc_voltage: float | None = 0.0, count: int | None = None
                         ) -> ModesResult:
    """DC-loaded natural frequencies [Hz] of ``axis`` from the N-mode Galerkin model.

    Parameters
    ----------
    device : the device.
    axis : "drive" or "sense".
    n_modes : assumed modes per axis, 1 to :data:`MODES_MAX`.
    dc_voltage : DC voltage [V] of that axis (``None``: the device's); the other axis at 0 V.
    count : frequencies reported (default and at most ``n_modes``).

    Returns
    -------
    ModesResult
        The ``beamgyro modes --json`` shape; ``success`` False beyond the N-mode static
        pull-in (no equilibrium), ``mode_shapes`` the Ritz shapes (:class:`GalerkinShape`).
    """
    from .equilibrium import equilibrium_deflections

    axis = check_axis(axis)
    n_modes = check_modes(n_modes)
    count = n_modes if count is None else min(int(count), n_modes)
    ax_dc = getattr(device.operation, f"{axis}_dc")
    volts = ax_dc if dc_voltage is None else float(dc_voltage)
    if not math.isfinite(volts) or volts < 0:
        raise DeviceError(f"dc_voltage = {dc_voltage!r}: must be a finite number >= 0")
    rom = galerkin_rom(device, n_modes)
    nd = rom.n_drive
    block = slice(0, nd) if axis == "drive" else slice(nd, rom.n_dof)
    k = rom.rate_stiffness((0.0, 0.0, 0.0))
    e = _axis_vector(rom, axis)
    comp = float(e @ np.linalg.solve(k, e))
    beta = rom.coefficients["beta_drive" if axis == "drive" else "beta_sense"]
    wc, _ = equilibrium_deflections(comp * beta, volts)
    empty = np.zeros(0)
    if not math.isfinite(wc):
        msg = (f"dc_voltage = {volts:g} V is beyond the {n_modes}-mode static pull-in "
               f"({math.sqrt(4.0 / (27.0 * comp * beta)):.6g} V): no equilibrium")
        return ModesResult(axis, volts, empty, empty, [], float("nan"), float("nan"),
                           False, msg)
    # the N-mode static solution: s = K⁻¹ e f, f = β V² / (1 − w_c)², w_c = eᵀ s
    k_e = 2.0 * beta * volts**2 / (1.0 - wc) ** 3
    kb = k[block, block] - k_e * np.outer(e[block], e[block])
    mb = rom.mass[block, block]
    lam, vec = eigh(kb, mb)
    order = np.argsort(lam)[:count]
    omega = np.sqrt(lam[order])
    shapes = rom.drive_shapes if axis == "drive" else rom.sense_shapes
    x, w = gauss_legendre(200)
    values = np.array([np.asarray(s(x), float) for s in shapes])
    gram = (values * w) @ values.T  # ∫ ψ_i ψ_j (the unloaded shapes are not orthogonal in it)
    mode_shapes = []
    for j in order:
        v = vec[:, j] / math.sqrt(float(vec[:, j] @ gram @ vec[:, j]))
        if float(e[block] @ v) < 0:
            v = -v
        mode_shapes.append(GalerkinShape(tuple(shapes), v))
    hz = np.array([rom.groups.hz_from_nondim(float(w)) for w in omega])
    return ModesResult(axis, volts, hz, omega, mode_shapes, float(wc), float(k_e), True,
                       f"ok ({n_modes}-mode Galerkin)")
