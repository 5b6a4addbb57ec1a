"""Exact Ornstein-Uhlenbeck propagator and the split-step set-up of the noisy ROM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla


# =============================================================================================
# stochastic simulation
# =============================================================================================
def ou_propagator(a: np.ndarray, noise_cov: np.ndarray, h: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step discretisation of dx = A x dt + B dW (Van Loan 1978).

    Parameters
    ----------
    a : (d, d) drift matrix A.
    noise_cov : (d, d) B Bᵀ (diffusion covariance per unit time).
    h : step.

    Returns
    -------
    phi : e^{Ah}.
    factor : L with L Lᵀ = Σ_h = ∫₀ʰ e^{As} B Bᵀ e^{Aᵀs} ds (eigen-decomposition square root,
        valid for a positive semi-definite Σ_h).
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


def _stepper(rom: Any, omega: float, h: float, vac: float, theta: np.ndarray,
             noise_rows: np.ndarray | None) -> _Stepper:
    n = rom.n_dof
    m, _, k = rom.linear_matrices(rom.rate_hat)
    s0 = np.asarray(rom.static_equilibrium_cached, float)
    ceff = rom.damping + rom.rate_hat * rom.gyroscopic
    minv = np.linalg.inv(m)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ k
    a[n:, n:] = -minv @ ceff
    fac = 2.0 * rom.drive_dc * vac * np.asarray(rom.electrostatic_force(s0, 1.0, 0.0), float)
    b = np.concatenate([np.zeros(n), minv @ fac])
    qc = np.zeros((2 * n, 2 * n))
    if noise_rows is not None:
        dn = np.diag(2.0 * theta * np.diag(rom.damping) * noise_rows)
        qc[n:, n:] = minv @ dn @ minv.T
    phi, chol = ou_propagator(a, qc, h)
    rot = complex(math.cos(omega * h), math.sin(omega * h))
    z = np.linalg.solve(1j * omega * np.eye(2 * n) - a, (rot * np.eye(2 * n) - phi) @ b)
    xa = np.linalg.solve(k - omega**2 * m + 1j * omega * ceff, fac.astype(complex))
    x_steady = np.concatenate([xa.real, (1j * omega * xa).real])
    if noise_rows is not None:
        p = sla.solve_continuous_lyapunov(a, -qc)
        stat = _psd_sqrt(0.5 * (p + p.T))
    else:
        stat = np.zeros_like(a)
    ke = rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    f0 = np.asarray(rom.electrostatic_force(s0, rom.drive_dc, rom.sense_dc), float)
    c = np.ascontiguousarray
    return _Stepper(c(phi), c(z.real), c(z.imag), c(chol), x_steady, stat, c(minv), c(s0),
                    c(ke, dtype=float), c(f0), c(fac), complex(rom.chi @ xa[rom.n_drive:]))

