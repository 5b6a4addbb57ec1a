"""Harmonic-balance core: the truncated Fourier basis, the alternating frequency/time (AFT)
residual and Jacobian of a forced second-order system, and Hill's stability method.

The system, in the forcing phase τ = Ω̂ t̂ (period 2π), is

    ω² M s'' + ω C s' + K s = f(s, τ; p),                 ω = ω(p),

with s ∈ Rⁿ. Its periodic orbit is truncated to H harmonics of the forcing frequency,
s(τ) = c₀ + Σ_k a_k cos kτ + b_k sin kτ, the coefficients stacked row by row in the
(2H+1, n) array S (row 0: c₀, row 2k−1: a_k, row 2k: b_k) and flattened to u = vec(S).
The Galerkin residual is

    R(u, p) = [ω² (D² ⊗ M) + ω (D ⊗ C) + (I ⊗ K)] u − vec(P f(E S, τ_j; p)),

where E (N × (2H+1)) evaluates the series at N equispaced phases τ_j and P = Eᵀ W is the
discrete projection back (W = diag(1/N, 2/N, ...)); D is the derivative d/dτ in the basis.
The nonlinear force is evaluated at the samples (time domain) and projected (frequency domain):
the AFT method. The Jacobian is the AFT of the linearisation,
∂R/∂u = A(ω) − Σ_ij P diag(∂f_i/∂s_j(τ_j)) E ⊗ e_i e_jᵀ.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Basis", "HarmonicProblem", "SecondOrderSystem", "hill_multipliers"]

ForceFn = Callable[[np.ndarray, np.ndarray, float],
                   tuple[np.ndarray, Any, np.ndarray | None]]


class Basis:
    """The truncated real Fourier basis of H harmonics on N phase samples (N ≥ 2H + 1).

    Parameters
    ----------
    harmonics : int
        Number of harmonics H (at least 1).
    samples : int, optional
        Number of AFT phase samples N, at least 2H + 1 (default :func:`default_samples`).
    """

    def __init__(self, harmonics: int, samples: int | None = None) -> None:
        h = int(harmonics)
        if h < 1:
            raise ValueError(f"harmonics = {harmonics!r}: at least 1")
        m = 2 * h + 1
        n_t = int(samples) if samples else default_samples(h)
        if n_t < m:
            raise ValueError(f"samples = {samples!r}: at least 2H + 1 = {m}")
        self.harmonics, self.m, self.samples = h, m, n_t
        self.tau = 2.0 * math.pi * np.arange(n_t) / n_t
        self.E = self.evaluation(self.tau)
        w = np.full(m, 2.0 / n_t)
        w[0] = 1.0 / n_t
        self.P = self.E.T * w[:, None]
        d = np.zeros((m, m))
        for k in range(1, h + 1):
            d[2 * k - 1, 2 * k] = k   # (a cos + b sin)' = k b cos − k a sin
            d[2 * k, 2 * k - 1] = -k
        self.D = d
        self.k_of_row = np.array([0] + [k for k in range(1, h + 1) for _ in (0, 1)])

    def evaluation(self, tau: np.ndarray) -> np.ndarray:
        """(len(τ), 2H+1) values of the basis functions at the phases τ."""
        tau = np.asarray(tau, dtype=float)
        out = np.empty((tau.size, self.m))
        out[:, 0] = 1.0
        k = np.arange(1, self.harmonics + 1)
        ang = np.outer(tau, k)
        out[:, 1::2] = np.cos(ang)
        out[:, 2::2] = np.sin(ang)
        return out

    def harmonic_amplitudes(self, coeffs: np.ndarray) -> np.ndarray:
        """(H+1, n) amplitude of each harmonic, abs(c₀) and sqrt(a_k² + b_k²)."""
        c = np.asarray(coeffs)
        out = np.empty((self.harmonics + 1, c.shape[1]))
        out[0] = np.abs(c[0])
        out[1:] = np.hypot(c[1::2], c[2::2])
        return out


def default_samples(harmonics: int) -> int:
    """Phase samples of the AFT: the power of two ≥ 4H + 4, at least 32 (aliasing control)."""
    return max(32, 1 << int(math.ceil(math.log2(4 * harmonics + 4))))


@dataclass(frozen=True, eq=False)
class SecondOrderSystem:
    """A forced system ω(p)² M s'' + ω(p) C s' + K s = f(s, τ; p) in the phase τ ∈ [0, 2π].

    Attributes
    ----------
    mass, damping, stiffness : (n, n) matrices M, C (damping + gyroscopic), K.
    force : ``force(s (N, n), τ (N,), p) -> (f (N, n), ∂f/∂s (N, n, n), ∂f/∂p (N, n) or None)``
        the nonlinear and forcing terms at the phase samples (time domain); ∂f/∂s may be
        given factored as a list of (g (n,), w (N,)) rank-one terms Σ w g gᵀ.
    omega : ``omega(p) -> ω``, the forcing frequency (in the time unit of M, C, K).
    domega : ``domega(p) -> dω/dp`` (0 when p is not a frequency).
    contact : optional ``contact(s (N, n)) -> bool``: True where the samples are outside the
        domain of ``force`` (e.g. beyond the electrode); the residual is then NaN.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    force: ForceFn
    omega: Callable[[float], float]
    domega: Callable[[float], float]
    contact: Callable[[np.ndarray], bool] | None = None

    @property
    def n(self) -> int:
        """Number of coordinates."""
        return int(np.asarray(self.mass).shape[0])


class HarmonicProblem:
    """Residual, Jacobian and Hill stability of the HB equations of a :class:`SecondOrderSystem`.

    The callbacks follow the continuation engine's contract (``jacobian`` right after
    ``residual`` with the same arguments: the time-domain samples are cached).

    Parameters
    ----------
    system : SecondOrderSystem
        The forced second-order system.
    basis : Basis
        The Fourier basis (H harmonics, N samples).
    hill_harmonics : int, optional
        Harmonics H_s ≤ H of the Hill matrix in :meth:`stability` (default: H).
    """

    def __init__(self, system: SecondOrderSystem, basis: Basis,
                 hill_harmonics: int | None = None) -> None:
        self.sys, self.b = system, basis
        self.hill_harmonics = min(basis.harmonics, hill_harmonics or basis.harmonics)
        n, m = system.n, basis.m
        self.n, self.m, self.size = n, m, n * m
        eye_m = np.eye(m)
        mm = np.asarray(system.mass, dtype=float)
        cc = np.asarray(system.damping, dtype=float)
        kk = np.asarray(system.stiffness, dtype=float)
        d = basis.D
        self.A2 = np.kron(d @ d, mm)
        self.A1 = np.kron(d, cc)
        self.A0 = np.kron(eye_m, kk)
        # Hill: λ² (I ⊗ M) + λ (2ω D ⊗ M + I ⊗ C) + ∂R/∂u
        self._minv_big = np.kron(eye_m, np.linalg.inv(mm))
        self._h1 = np.kron(d, mm)
        self._h0 = np.kron(eye_m, cc)
        self._lin_omega = math.nan
        self._lin = self.A0
        self._key: tuple | None = None
        self._val: tuple | None = None
        self.contacts = 0
        self.evaluations = 0

    # -- series helpers ------------------------------------------------------------------
    def coefficients(self, u: np.ndarray) -> np.ndarray:
        """(2H+1, n) coefficient array of the flat vector u."""
        return np.asarray(u, dtype=float).reshape(self.m, self.n)

    def samples(self, u: np.ndarray, tau: np.ndarray | None = None) -> np.ndarray:
        """s(τ) (N, n) at the AFT phases (default) or at ``tau``."""
        e = self.b.E if tau is None else self.b.evaluation(tau)
        return e @ self.coefficients(u)

    def velocities(self, u: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ds/dτ (len(τ), n) at the phases τ."""
        return self.b.evaluation(tau) @ (self.b.D @ self.coefficients(u))

    # -- AFT -----------------------------------------------------------------------------
    def _eval(self, u: np.ndarray, p: float) -> tuple | None:
        key = (u.tobytes(), float(p))
        if key == self._key:
            return self._val
        self.evaluations += 1
        s = self.b.E @ u.reshape(self.m, self.n)
        if self.sys.contact is not None and self.sys.contact(s):
            self.contacts += 1
            val = None
        else:
            f, dfds, dfdp = self.sys.force(s, self.b.tau, float(p))
            val = (f, dfds, dfdp) if math.isfinite(float(f.sum())) else None
        self._key, self._val = key, val
        return val

    def linear_operator(self, omega: float) -> np.ndarray:
        """ω² (D² ⊗ M) + ω (D ⊗ C) + I ⊗ K (the last one is cached)."""
        if omega != self._lin_omega:
            self._lin = omega * omega * self.A2 + omega * self.A1 + self.A0
            self._lin_omega = omega
        return self._lin

    def residual(self, u: np.ndarray, p: float) -> np.ndarray:
        """R(u, p) (n(2H+1),); NaN where the samples leave the force's domain."""
        val = self._eval(u, p)
        if val is None:
            return np.full(self.size, np.nan)
        om = self.sys.omega(p)
        return self.linear_operator(om) @ u - (self.b.P @ val[0]).ravel()

    def force_jacobian(self, dfds: Any) -> np.ndarray:
        """∂ vec(P f) / ∂u = Σ_ij P diag(∂f_i/∂s_j) E ⊗ e_i e_jᵀ, as (n(2H+1), n(2H+1)).

        ``dfds`` is (N, n, n), or factored: a list of (g (n,), w (N,)) with
        ∂f/∂s(τ_j) = Σ w(τ_j) g gᵀ (rank-one terms, e.g. one per electrode): then each term
        costs one (2H+1)² projection.
        """
        n, m = self.n, self.m
        pe, e = self.b.P, self.b.E
        out = np.zeros((m, n, m, n))
        if isinstance(dfds, list):
            for g, w in dfds:
                nz = np.flatnonzero(g)
                b = pe @ (w[:, None] * e)
                for i in nz:
                    for j in nz:
                        out[:, i, :, j] += (g[i] * g[j]) * b
            return out.reshape(self.size, self.size)
        for i in range(n):
            for j in range(n):
                g = dfds[:, i, j]
                if np.any(g):
                    out[:, i, :, j] = pe @ (g[:, None] * e)
        return out.reshape(self.size, self.size)

    def jacobian(self, u: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        """(∂R/∂u, ∂R/∂p)."""
        val = self._eval(u, p)
        if val is None:
            nan = np.full(self.size, np.nan)
            return np.full((self.size, self.size), np.nan), nan
        f, dfds, dfdp = val
        om = self.sys.omega(p)
        ju = self.linear_operator(om) - self.force_jacobian(dfds)
        dom = self.sys.domega(p)
        jp = dom * (2.0 * om * (self.A2 @ u) + self.A1 @ u) if dom else np.zeros(self.size)
        if dfdp is not None:
            jp = jp - (self.b.P @ dfdp).ravel()
        return ju, jp

    # -- stability -------------------------------------------------------------------------
    def stability(self, u: np.ndarray, p: float, ju: np.ndarray) -> np.ndarray:
        """Floquet multipliers by Hill's method (see :func:`hill_multipliers`)."""
        return hill_multipliers(self, ju, self.sys.omega(p), self.hill_harmonics)


def hill_multipliers(prob: HarmonicProblem, ju: np.ndarray, omega: float,
                     harmonics: int | None = None) -> np.ndarray:
    """Floquet multipliers μ = exp(λ T) of the HB orbit from the Hill matrix, sorted by modulus.

    A perturbation y = e^{λ t̂} p(τ) with p 2π-periodic (coefficients p in the HB basis) of
    the orbit satisfies the quadratic eigenproblem
    [λ² (I ⊗ M) + λ (2ω D ⊗ M + I ⊗ C) + ∂R/∂u] p = 0 (Hill's method), solved in first-order
    form (2n(2H+1) eigenvalues). Each Floquet exponent appears once per harmonic shift λ + ikω;
    the 2n physical ones are chosen by the eigenvector criterion: the eigenvectors whose
    spectrum in the complex exponentials e^{ikτ} is centred on k = 0 (smallest absolute centroid;
    Lazarus & Thomas 2010). The multipliers are exp(λ 2π/ω).

    ``harmonics`` H_s ≤ H truncates the Hill matrix to the harmonics 0..H_s (its leading
    block: the unknowns are ordered by harmonic); the central exponents converge much faster
    in H_s than the orbit does in H.

    Parameters
    ----------
    prob : HarmonicProblem
        The HB problem of the orbit (its system's M and C, the basis).
    ju : ndarray
        (n(2H+1), n(2H+1)) Jacobian ∂R/∂u of the HB residual at the orbit.
    omega : float
        Forcing frequency ω of the orbit (time unit of the system's M, C, K; period 2π/ω).
    harmonics : int, optional
        Harmonics H_s ≤ H kept in the Hill matrix (default: H).

    Returns
    -------
    ndarray
        (2n,) complex Floquet multipliers, by decreasing modulus.
    """
    n = prob.n
    hs = prob.b.harmonics if harmonics is None else min(int(harmonics), prob.b.harmonics)
    m = 2 * hs + 1
    size = n * m
    ju = ju[:size, :size]
    big = np.zeros((2 * size, 2 * size))
    big[:size, size:] = np.eye(size)
    minv = prob._minv_big[:size, :size]
    big[size:, :size] = -minv @ ju
    big[size:, size:] = -minv @ (2.0 * omega * prob._h1[:size, :size] + prob._h0[:size, :size])
    lam, vec = np.linalg.eig(big)
    pc = vec[:size].reshape(m, n, -1)               # real-basis coefficients (complex vector)
    a, b = pc[1::2], pc[2::2]                        # cos / sin rows, k = 1..H
    w0 = np.sum(np.abs(pc[0]) ** 2, axis=0)
    wp = np.sum(np.abs(a - 1j * b) ** 2, axis=1) / 4  # e^{+ikτ}
    wm = np.sum(np.abs(a + 1j * b) ** 2, axis=1) / 4  # e^{−ikτ}
    k = np.arange(1, hs + 1)[:, None]
    total = w0 + wp.sum(0) + wm.sum(0)
    centroid = (k * (wp - wm)).sum(0) / np.where(total > 0, total, 1.0)
    pick = np.argsort(np.abs(centroid), kind="stable")[: 2 * n]
    mu = np.exp(lam[pick] * (2.0 * math.pi / omega))
    return mu[np.argsort(-np.abs(mu), kind="stable")]
