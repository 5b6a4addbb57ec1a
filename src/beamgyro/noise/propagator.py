"""Exact Ornstein-Uhlenbeck propagator and the split-step set-up of the noisy ROM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from beamgyro.device import check_number
from beamgyro.numerics.orbit import PeriodicOrbit
from beamgyro.rom.linear import (
    ac_force,
    forced_response,
    harmonic_response,
    rom_matrices,
    state_space,
    steady_state,
)


# =============================================================================================
# stochastic simulation
# =============================================================================================
def ou_propagator(a: np.ndarray, noise_cov: np.ndarray, h: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step discretisation of dx = A x dt + B dW (Van Loan 1978).

    Parameters
    ----------
    a : ndarray
        (d, d) drift matrix A.
    noise_cov : ndarray
        (d, d) B Bᵀ (diffusion covariance per unit time).
    h : float
        Time step.

    Returns
    -------
    phi : ndarray, shape (d, d)
        The transition matrix e^{Ah}.
    factor : ndarray, shape (d, d)
        Lower-triangular L with L Lᵀ = Σ_h = ∫₀ʰ e^{As} B Bᵀ e^{Aᵀs} ds (Cholesky, or an
        eigen-decomposition square root made triangular by QR when Σ_h is only positive
        semi-definite).
    """
    d = a.shape[0]
    big = np.zeros((2 * d, 2 * d))
    big[:d, :d] = -a
    big[:d, d:] = noise_cov
    big[d:, d:] = a.T
    e = sla.expm(big * h)
    phi = e[d:, d:].T
    sigma = phi @ e[:d, d:]
    sigma = 0.5 * (sigma + sigma.T)
    return phi, _psd_sqrt(sigma)


def _psd_sqrt(sigma: np.ndarray) -> np.ndarray:
    """Lower-triangular-if-possible square root of a symmetric PSD matrix."""
    if not np.any(sigma):
        return np.zeros_like(sigma)
    scale = float(np.max(np.abs(np.diag(sigma))))
    try:
        return np.linalg.cholesky(sigma + 1e-300 * np.eye(sigma.shape[0]))
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(sigma / scale)
        w = np.clip(w, 0.0, None)
        # QR of (V √w)ᵀ gives a lower-triangular factor with the same product
        r = np.linalg.qr((v * np.sqrt(w)).T, mode="r")
        return (r.T * math.sqrt(scale)).copy()


@dataclass(frozen=True, eq=False)
class _Stepper:
    """Exact linear step and the data of the nonlinear remainder for one ROM and rate."""

    phi: np.ndarray
    zre: np.ndarray
    zim: np.ndarray
    chol: np.ndarray
    x_steady: np.ndarray       # periodic steady state of the linearisation at phase 0
    stationary_factor: np.ndarray  # square root of the stationary noise covariance
    minv: np.ndarray
    s0: np.ndarray
    ke: np.ndarray
    f0: np.ndarray
    fac: np.ndarray
    signal: complex            # linear sense read-out amplitude per unit Ω̂ (calibration check)
    packed: np.ndarray         # the model for the compiled kernel (beamgyro.numerics.packed)


def linear_steady_orbit(rom: Any, sigma_hz: float = 0.0, vac_v: float | None = None,
                        samples: int = 257) -> PeriodicOrbit:
    """The periodic steady state of the linearised ROM (the orbit the noise simulation starts on).

    The ROM linearised about its static equilibrium s_s, driven by the first harmonic of the AC
    force at f_q + σ (thesis eqs. 6.10-6.13): s(t̂) = s_s + Re(X e^{iΩ̂_e t̂}). Its Floquet
    multipliers are e^{λT} of the linearisation's eigenvalues λ. Agrees with the orbits of
    shooting and attractor classification to O(V_AC²) (the tests compare the three).

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point.
    sigma_hz : float, optional
        Detuning σ [Hz] from the effective drive frequency.
    vac_v : float, optional
        V_AC [V] (default: the model's).
    samples : int, optional
        Points over one period.

    Returns
    -------
    PeriodicOrbit
        ``source="linear"``.
    """
    from beamgyro.noise.linear import _excitation

    vac = float(rom.drive_ac if vac_v is None else check_number("vac_v", vac_v))
    fe, omega = _excitation(rom, sigma_hz)
    nd = rom.n_drive
    xa = forced_response(rom, omega, vac)
    s0 = np.asarray(rom.static_equilibrium_cached, float)
    period = 2.0 * math.pi / omega
    t = np.linspace(0.0, period, samples)
    ph = np.exp(1j * omega * t)
    s = s0[None, :] + (xa[None, :] * ph[:, None]).real
    sd = (1j * omega * xa[None, :] * ph[:, None]).real
    wc, vc = rom.center_deflections(s)
    wd, vd = rom.center_deflections(sd)
    body = np.column_stack([wc, wd, vc, vd])
    a, _ = state_space(*rom_matrices(rom))
    mono = sla.expm(a * period)
    mu = np.linalg.eigvals(mono)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    amp_w = abs(complex(rom.gamma @ xa[:nd]))
    amp_v = abs(complex(rom.chi @ xa[nd:]))
    ws, vs = rom.center_deflections(s0)
    return PeriodicOrbit(
        state=np.concatenate([s[0], sd[0]]), center_state=body[0].copy(),
        sigma_hz=float(sigma_hz), vac_v=vac, frequency_hz=float(fe), period=period,
        multipliers=mu, monodromy=mono, stable=bool(np.all(np.abs(mu) < 1.0)), t=t,
        samples=body, drive_max=float(ws + amp_w), drive_min=float(ws - amp_w),
        sense_max=float(vs + amp_v), sense_min=float(vs - amp_v),
        message="periodic steady state of the linearisation", source="linear")


def _stepper(rom: Any, omega: float, h: float, vac: float, theta: np.ndarray,
             noise_rows: np.ndarray | None) -> _Stepper:
    n = rom.n_dof
    m, ceff, k = rom_matrices(rom)
    s0 = np.asarray(rom.static_equilibrium_cached, float)
    minv = np.linalg.inv(m)
    fac = vac * ac_force(rom)
    a, b = state_space(m, ceff, k, fac)
    qc = np.zeros((2 * n, 2 * n))
    if noise_rows is not None:
        dn = np.diag(2.0 * theta * np.diag(rom.damping) * noise_rows)
        qc[n:, n:] = minv @ dn @ minv.T
    phi, chol = ou_propagator(a, qc, h)
    rot = complex(math.cos(omega * h), math.sin(omega * h))
    z = np.linalg.solve(1j * omega * np.eye(2 * n) - a, (rot * np.eye(2 * n) - phi) @ b)
    xa = harmonic_response(m, ceff, k, omega, fac)
    x_steady = steady_state(xa, omega)
    if noise_rows is not None:
        p = sla.solve_continuous_lyapunov(a, -qc)
        stat = _psd_sqrt(0.5 * (p + p.T))
    else:
        stat = np.zeros_like(a)
    ke = rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    f0 = np.asarray(rom.electrostatic_force(s0, rom.drive_dc, rom.sense_dc), float)
    c = np.ascontiguousarray
    from beamgyro.numerics.packed import pack

    return _Stepper(c(phi), c(z.real), c(z.imag), c(chol), x_steady, stat, c(minv), c(s0),
                    c(ke, dtype=float), c(f0), c(fac), complex(rom.chi @ xa[rom.n_drive:]),
                    pack(rom, omega, drive_ac=vac))

