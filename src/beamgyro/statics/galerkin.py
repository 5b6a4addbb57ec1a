"""N-mode Galerkin (Rayleigh-Ritz) statics and frequencies of the reduced-order model.

The ROM with N assumed modes per axis (the unloaded exact modes, :mod:`beamgyro.rom.reduced`,
from the one owner :func:`beamgyro.rom.build.rom_at`) approximates the exact linear structure
of :mod:`beamgyro.structure.equilibrium` / :mod:`beamgyro.structure.modes` from the subspace of its
first N modes:

* **static compliance** at the body centre under a point force, C_N = eᵀ (K − Ω̂²N)⁻¹ e with
  e = [γ; 0] (drive) or [0; χ] (sense); the electrostatic equilibrium w_c (1 − w_c)² = C_N β V²
  and the pull-in V_PI = √(4 / (27 C_N β)) at w_c = 1/3 follow as for the exact model
  (eqs. 3.45-3.46 for N = 1). Ritz theory: the static solution minimises the total potential,
  so in nested subspaces C_N increases monotonically to the exact C: **V_PI(N) decreases
  monotonically to the exact pull-in, from above**.
* **DC-loaded frequencies** of one axis: the generalized eigenproblem (K − K_e) x = ω̂² M x of
  that axis' block, linearised about the N-mode static equilibrium (zero rate). Rayleigh-Ritz:
  each ω_k(N) is an upper bound of the exact ω_k and decreases monotonically with N (Cauchy
  interlacing). With DC the equilibrium itself is approximate (C_N < C): the N-mode model
  deflects less, so its electrostatic softening k_e = 2βV²/(1 − w_c)³ is smaller, which keeps
  the loaded frequencies upper bounds, decreasing with N.

Imperfections are not part of these structural figures (as for the exact method): the
device's ``[imperfections]`` are ignored here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from beamgyro.device import Device, DeviceError
from beamgyro.structure.groups import Axis, check_axis
from beamgyro.structure.modes import ModesResult, gauss_legendre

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
    """Check a number of assumed modes per axis.

    Parameters
    ----------
    n_modes : int
        Assumed modes per axis; must be an integer in [1, :data:`MODES_MAX`].
    field : str, optional
        Name of the quantity in the error message.

    Returns
    -------
    int
        ``n_modes`` as an ``int``.

    Raises
    ------
    DeviceError
        One line ``field = value: rule`` when ``n_modes`` is not an integer in range.
    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, int | np.integer) or not (
            1 <= n_modes <= MODES_MAX):
        raise DeviceError(f"{field} = {n_modes!r}: must be an integer in [1, {MODES_MAX}]")
    return int(n_modes)


def galerkin_rom(device: Device, n_modes: int):
    """The perfect N-mode ROM of ``device`` with no DC or AC voltage.

    From :func:`beamgyro.rom.build.rom_at`; its linear structure is all the Galerkin statics
    and frequencies need (the device's imperfections are dropped).

    Parameters
    ----------
    device : Device
        The device.
    n_modes : int
        Assumed modes per axis, 1 to :data:`MODES_MAX`.

    Returns
    -------
    ReducedOrderModel
        The ROM with ``n_modes`` modes per axis at 0 V DC and AC.
    """
    from beamgyro.rom.build import rom_at

    n_modes = check_modes(n_modes)
    update: dict = {"operation": device.operation.model_dump() | {
        "drive_dc": 0.0, "sense_dc": 0.0, "drive_ac": 0.0}}
    if device.imperfections.any:
        update["imperfections"] = {}
    return rom_at(device.model_copy(update=update), n_modes=n_modes)


def _leading(rom, axis: Axis, n: int, rate_hat: float) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray, slice]:
    """(K − Ω̂²N, M, e) of the first ``n`` modes per axis of ``rom`` and the block of ``axis``
    in them. Galerkin bases are nested: the n-mode matrices are the leading blocks."""
    nd = rom.n_drive
    idx = np.r_[0:n, nd:nd + n]
    k = rom.rate_stiffness((rate_hat, 0.0, 0.0))[np.ix_(idx, idx)]
    m = rom.mass[np.ix_(idx, idx)]
    e = np.zeros(2 * n)
    if axis == "drive":
        e[:n] = rom.gamma[:n]
        block = slice(0, n)
    else:
        e[n:] = rom.chi[:n]
        block = slice(n, 2 * n)
    return k, m, e, block


def _compliance(rom, axis: Axis, n: int, rate_hat: float) -> float:
    k, _, e, _ = _leading(rom, axis, n, rate_hat)
    return float(e @ np.linalg.solve(k, e))


def galerkin_compliance(device: Device, axis: str, rate_deg_s: float, n_modes: int, *,
                        rate_rad_s: float | None = None) -> float:
    """Centre compliance C_N = eᵀ (K − Ω̂²N)⁻¹ e of the N-mode model (module doc).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}
        The axis of the point force at the body centre.
    rate_deg_s : float
        Rotation rate Ω [deg/s] about the beam axis.
    n_modes : int
        Assumed modes per axis, 1 to :data:`MODES_MAX`.
    rate_rad_s : float, optional
        Rotation rate Ω [rad/s], instead of ``rate_deg_s`` (a rate taken from the device).

    Returns
    -------
    float
        The nondimensional compliance C_N.
    """
    axis = check_axis(axis)
    rom = galerkin_rom(device, n_modes)
    g = rom.groups
    rate_hat = (g.rate_hat_from_deg_s(rate_deg_s) if rate_rad_s is None
                else g.rate_hat_from_rad_s(rate_rad_s))
    return _compliance(rom, axis, rom.n_drive, rate_hat)


@dataclass(frozen=True)
class GalerkinShape:
    """A Galerkin mode shape Σ_k a_k ψ_k(x̂), normalised to ∫₀¹ ψ² = 1 with ψ_c > 0.

    Called like :class:`beamgyro.structure.modes.ModeShape` (``shape(x, derivative=0)``).

    Attributes
    ----------
    shapes : tuple of callable
        The assumed (unloaded exact) mode shapes ψ_k of the axis.
    weights : ndarray
        (N,) Ritz weights a_k.
    """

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
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    n_modes : int, optional
        Assumed modes per axis, 1 to :data:`MODES_MAX`.
    dc_voltage : float or None, optional
        DC voltage [V] of that axis (``None``: the device's); the other axis at 0 V.
    count : int, optional
        Frequencies reported (default and at most ``n_modes``).

    Returns
    -------
    ModesResult
        The ``beamgyro modes --json`` shape; ``success`` False beyond the N-mode static
        pull-in (no equilibrium), ``mode_shapes`` the Ritz shapes (:class:`GalerkinShape`).
    """
    axis = check_axis(axis)
    n_modes = check_modes(n_modes)
    ax_dc = getattr(device.operation, f"{axis}_dc")
    volts = ax_dc if dc_voltage is None else float(dc_voltage)
    if not math.isfinite(volts) or volts < 0:
        raise DeviceError(f"dc_voltage = {dc_voltage!r}: must be a finite number >= 0")
    return _frequencies(galerkin_rom(device, n_modes), axis, n_modes, volts, count)


def _frequencies(rom, axis: Axis, n: int, volts: float, count: int | None) -> ModesResult:
    """:func:`galerkin_frequencies` from the first ``n`` modes per axis of ``rom``."""
    from beamgyro.structure.equilibrium import equilibrium_deflections

    count = n if count is None else min(int(count), n)
    k, m, e, block = _leading(rom, axis, n, 0.0)
    comp = float(e @ np.linalg.solve(k, e))
    beta = rom.coefficients["beta_drive" if axis == "drive" else "beta_sense"]
    wc, _ = equilibrium_deflections(comp * beta, volts)
    empty = np.zeros(0)
    if not math.isfinite(wc):
        msg = (f"dc_voltage = {volts:g} V is beyond the {n}-mode static pull-in "
               f"({math.sqrt(4.0 / (27.0 * comp * beta)):.6g} V): no equilibrium")
        return ModesResult(axis, volts, empty, empty, [], float("nan"), float("nan"),
                           False, msg)
    # the N-mode static solution s = K⁻¹ e f (f = β V²/(1 − w_c)², w_c = eᵀ s) softens the
    # axis block by k_e e eᵀ, k_e = ∂f/∂w_c
    k_e = 2.0 * beta * volts**2 / (1.0 - wc) ** 3
    kb = k[block, block] - k_e * np.outer(e[block], e[block])
    lam, vec = eigh(kb, m[block, block])
    order = np.argsort(lam)[:count]
    omega = np.sqrt(lam[order])
    shapes = (rom.drive_shapes if axis == "drive" else rom.sense_shapes)[:n]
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
                       f"ok ({n}-mode Galerkin)")
