"""The linearised ROM and its steady harmonic response: one formula for every analysis.

About its static equilibrium s₀ the ROM is, to first order in s − s₀ and in V_AC,

    M s̈ + (C + Ω̂ G) ṡ + K_t (s − s₀) = F cos(ω t̂),

with the tangent stiffness K_t = K + K_Ω(Ω̂) − ∂f_el/∂s at s₀ (thesis eqs. 3.48-3.49) and the
first harmonic of the AC drive F = 2 V_DC V_AC ∂f_el/∂(V_w²)(s₀) (the V_AC² terms dropped,
eq. 6.6). Its steady periodic response is s(t̂) = s₀ + Re(X e^{iωt̂}) with

    X = (K_t − ω² M + iω C_eff)⁻¹ F                                       (eqs. 6.10-6.13)

:func:`harmonic_response` is that formula, the only place it is written. Every analysis that
needs a linear response calls it: the shooting guess (:func:`beamgyro.shooting.linear_orbit`),
the attractor seeds of :mod:`beamgyro.dynamics`, the noise propagator's steady orbit
(:mod:`beamgyro.noise.propagator`), the linear noise analysis
(:class:`beamgyro.noise.LinearGyroscope`) and the closed-loop plant
(:class:`beamgyro.gyro.GyroPlant`). The last two are one linear 2-DOF model,
:class:`LinearPlant`, with their own additions.

Around it: :func:`forced_response` (the ROM at its operating point: X),
:func:`steady_state` (the state (s, ṡ) at forcing phase 0), :func:`state_space` (the
first-order form ẋ = A x + b cos ωt), :func:`ac_force` (the first-harmonic force per volt)
and :func:`rom_matrices` (M, C_eff, K_t).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["LinearPlant", "ac_force", "dynamic_stiffness", "forced_response",
           "harmonic_response", "rom_matrices", "state_space", "steady_state"]

Side = Literal["right", "left"]


def dynamic_stiffness(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                      omega: float | np.ndarray) -> np.ndarray:
    """Z(ω) = K − ω² M + iω C.

    Parameters
    ----------
    mass, damping, stiffness : ndarray
        (n, n) M, C, K.
    omega : float or ndarray
        Angular frequency ω, or a 1-D array of them.

    Returns
    -------
    ndarray
        (n, n) complex Z, or (k, n, n) for k frequencies.
    """
    w = np.asarray(omega, dtype=float)
    if w.ndim:
        w = w.reshape(-1, 1, 1)
    return stiffness - w**2 * mass + 1j * w * damping


def harmonic_response(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                      omega: float | np.ndarray, force: np.ndarray | None = None, *,
                      side: Side = "right") -> np.ndarray:
    """Steady harmonic response X = (K − ω² M + iω C)⁻¹ F of M ẍ + C ẋ + K x = Re(F e^{iωt}).

    The one linear forced response of the package (module doc): x(t) = Re(X e^{iωt}). For
    one degree of freedom abs(X) = F/√((k − mω²)² + (cω)²).

    Parameters
    ----------
    mass, damping, stiffness : ndarray
        (n, n) M, C, K (a block of the ROM's matrices for one axis alone; any units).
    omega : float or ndarray
        Forcing angular frequency ω, or a 1-D array of k of them (the answers are stacked).
    force : ndarray, optional
        (n,) complex force amplitude F; None returns the receptance matrix H = Z⁻¹.
    side : {"right", "left"}, optional
        ``"right"``: X = Z⁻¹ F (the response to the force F); ``"left"``: yᵀ = Fᵀ Z⁻¹, the
        read-out row F of the receptance (the response of the read-out F·x to a force on
        each row, i.e. Zᵀ y = F).

    Returns
    -------
    ndarray
        (n,) complex X (or (n, n) H when ``force`` is None); a leading axis of length k for
        an array of frequencies.
    """
    if side not in ("right", "left"):
        raise ValueError(f"side = {side!r}: must be 'right' or 'left'")
    z = dynamic_stiffness(mass, damping, stiffness, omega)
    if side == "left":
        z = np.swapaxes(z, -1, -2)
    if force is None:
        return np.linalg.inv(z)
    f = np.asarray(force).astype(complex)
    if z.ndim == 3:
        return np.linalg.solve(z, np.broadcast_to(f, (z.shape[0], f.size))[..., None])[..., 0]
    return np.linalg.solve(z, f)


def state_space(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                force: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """First-order form ẋ = A x + b cos(ωt) of M s̈ + C ṡ + K s = F cos(ωt), x = (s, ṡ).

    Parameters
    ----------
    mass, damping, stiffness : ndarray
        (n, n) M, C, K.
    force : ndarray, optional
        (n,) F.

    Returns
    -------
    a : ndarray
        (2n, 2n) A = [[0, I], [−M⁻¹K, −M⁻¹C]].
    b : ndarray or None
        (2n,) b = (0, M⁻¹F) (None without ``force``).
    """
    n = mass.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(mass, stiffness)
    a[n:, n:] = -np.linalg.solve(mass, damping)
    if force is None:
        return a, None
    return a, np.concatenate([np.zeros(n), np.linalg.solve(mass, np.asarray(force, float))])


def steady_state(amplitude: np.ndarray, omega: float, static: np.ndarray | None = None,
                 scale: float = 1.0) -> np.ndarray:
    """The state x = (s, ṡ) at forcing phase 0 of s(t) = s₀ + scale·Re(X e^{iωt}).

    Parameters
    ----------
    amplitude : ndarray
        (n,) complex X.
    omega : float
        Angular frequency ω.
    static : ndarray, optional
        (n,) s₀ (default 0).
    scale : float, optional
        Factor on X (scaled copies of the response ellipse).

    Returns
    -------
    ndarray
        (2n,) (s₀ + scale·Re X, scale·Re(iωX)).
    """
    x = np.asarray(amplitude)
    s0 = np.zeros(x.size) if static is None else np.asarray(static, float)
    return np.concatenate([s0 + scale * x.real, scale * (1j * omega * x).real])


# ---------------------------------------------------------------------------------------------
# the ROM at its operating point
# ---------------------------------------------------------------------------------------------
def ac_force(rom: Any, axis: str = "drive") -> np.ndarray:
    """First-harmonic generalized force per volt of AC voltage on one electrode at s₀.

    b = 2 V_DC ∂f_el/∂(V²)(s₀) of the drive (V_w, eq. 6.6) or the sense electrode (V_v): an
    AC voltage V_AC cos ωt on top of V_DC forces the ROM with V_AC b cos ωt (+ O(V_AC²)).
    The drive electrode's includes the drive-force leak onto the sense rows.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point.
    axis : {"drive", "sense"}, optional
        The electrode.

    Returns
    -------
    ndarray
        (n,) b.
    """
    s0 = np.asarray(rom.static_equilibrium_cached, float)
    if axis == "drive":
        return 2.0 * rom.drive_dc * np.asarray(rom.electrostatic_force(s0, 1.0, 0.0), float)
    if axis == "sense":
        return 2.0 * rom.sense_dc * np.asarray(rom.electrostatic_force(s0, 0.0, 1.0), float)
    raise ValueError(f"axis = {axis!r}: must be 'drive' or 'sense'")


def rom_matrices(rom: Any, rate_hat: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C_eff, K_t) of the ROM linearised about its static equilibrium at a rate.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model (its static equilibrium at the operating rate).
    rate_hat : float, optional
        Ω̂ about the beam axis (default: the operating one).

    Returns
    -------
    tuple of ndarray
        M, C_eff = C + Ω̂ G and K_t = K + K_Ω(Ω̂) − ∂f_el/∂s (each (n, n)).
    """
    rate = rom.rate_hat if rate_hat is None else float(rate_hat)
    m, g, k = rom.linear_matrices(rate)
    return m, rom.damping + rate * g, k


def forced_response(rom: Any, omega: float, vac: float | None = None) -> np.ndarray:
    """Complex modal amplitudes X of the ROM's linear steady response to its AC drive.

    s(t̂) = s₀ + Re(X e^{iωt̂}) with X = (K_t − ω²M + iωC_eff)⁻¹ V_AC b (module doc), all rows
    coupled, at the operating rate.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point.
    omega : float
        Forcing frequency Ω̂_e (nondimensional).
    vac : float, optional
        V_AC [V] (default: the model's).

    Returns
    -------
    ndarray
        (n,) complex X; abs(γ·X_q) is the linear drive dynamic amplitude [gap].
    """
    vac = rom.drive_ac if vac is None else vac
    m, c, k = rom_matrices(rom)
    return harmonic_response(m, c, k, omega, vac * ac_force(rom))


# ---------------------------------------------------------------------------------------------
# the linear 2-DOF gyroscope
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LinearPlant:
    r"""Linear modal gyroscope  M s̈ + (C + Ω G) ṡ + (K + Ω² K₂) s = f cos ω t.

    s = (drive coordinates, sense coordinates), any consistent units; the read-outs are
    w_c = γ·q and v_c = χ·p. The linear part shared by the noise analysis
    (:class:`beamgyro.noise.LinearGyroscope`) and the closed-loop plant
    (:class:`beamgyro.gyro.GyroPlant`); every response goes through :func:`harmonic_response`.

    Attributes
    ----------
    mass, damping, stiffness, gyroscopic : ndarray
        (n, n) M, C, K (the tangent stiffness at the static equilibrium, zero rate) and G
        (multiplies the rate Ω).
    drive_force : ndarray
        (n,) first-harmonic force amplitude f of the drive.
    n_drive : int
        Number of drive coordinates (the first rows).
    readout : ndarray
        (n_sense,) χ, sense read-out v_c = χ·p.
    drive_readout : ndarray
        (n_drive,) γ, drive read-out w_c = γ·q.
    rate_stiffness2 : ndarray, optional
        (n, n) K₂, the Ω² coefficient of the stiffness (keyword; None: zero).
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gyroscopic: np.ndarray
    drive_force: np.ndarray
    n_drive: int
    readout: np.ndarray
    drive_readout: np.ndarray
    rate_stiffness2: np.ndarray | None = field(default=None, kw_only=True)

    def _blocks(self) -> tuple[slice, slice]:
        return slice(0, self.n_drive), slice(self.n_drive, self.mass.shape[0])

    def dynamic_stiffness(self, omega: float, rate: float = 0.0) -> np.ndarray:
        """Z(ω) = K + Ω² K₂ − ω² M + iω (C + Ω G) of all rows at the rate Ω."""
        k2 = 0.0 if self.rate_stiffness2 is None else self.rate_stiffness2
        return (self.stiffness + rate**2 * k2 - omega**2 * self.mass
                + 1j * omega * (self.damping + rate * self.gyroscopic))

    def drive_response(self, omega: float) -> np.ndarray:
        """Complex drive amplitudes X_q of the drive rows alone, q(t) = Re(X_q e^{iωt}).

        The Coriolis back-action on the drive is neglected (as in eq. 6.2).
        """
        d, _ = self._blocks()
        return harmonic_response(self.mass[d, d], self.damping[d, d], self.stiffness[d, d],
                                 omega, self.drive_force[d])

    def sense_transfer(self, omega: float) -> np.ndarray:
        """Sense receptance H_p(ω) = (K_p − ω² M_p + iω C_p)⁻¹."""
        _, s = self._blocks()
        return harmonic_response(self.mass[s, s], self.damping[s, s], self.stiffness[s, s],
                                 omega)

    def coriolis_force(self, omega: float) -> np.ndarray:
        """Complex Coriolis force amplitude on the sense rows per unit rate: −iω G_pq X_q (6.14)."""
        d, s = self._blocks()
        return -1j * omega * (self.gyroscopic[s, d] @ self.drive_response(omega))

    def signal_per_rate(self, omega: float) -> complex:
        """Complex sense read-out amplitude χ·p per unit rate (rad per time unit)."""
        return complex(self.readout @ (self.sense_transfer(omega) @ self.coriolis_force(omega)))
