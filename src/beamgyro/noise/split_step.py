"""Compiled (numba) stochastic integrator of the reduced-order model with thermal noise.

Used by :func:`beamgyro.noise.simulate_noise`; the plain NumPy reference paths (an exact
propagator loop and the Euler-Maruyama baseline of the benchmark) live in :mod:`beamgyro.noise`.

Scheme: exponential Strang splitting. With y = s − s_s (s_s the static equilibrium) and
x = (y, ṡ), the ROM (thesis eqs. 5.3-5.6, :meth:`ReducedOrderModel.rhs`) is split into its
linearisation about s_s, driven by the first harmonic of the AC force and by the thermal force,

    dx = (A x + b cos Ω̂_e t̂) dt̂ + B dW,

which is advanced *exactly* over one step h (x ← Φ x + Re(z e^{iΩ̂_e t̂_k}) + L η_k, η_k standard
normal, L Lᵀ = ∫₀ʰ e^{As} B Bᵀ e^{Aᵀs} ds: exact in distribution for any h), and the nonlinear
electrostatic remainder

    r(s, t̂) = f_el(s, V_w(t̂), V_v) − f_el(s_s, V_DC, V_v) − K_e y − f_AC cos Ω̂_e t̂,

applied as two half kicks ṡ ← ṡ + (h/2) M⁻¹ r (before and after the exact step; first-same-as-
last, one force evaluation per step). ``nonlinear=False`` drops the kicks: the exact linear
propagator. The exact electrostatic force (the one place for it is
``ReducedOrderModel.electrostatic_force``; the kernel receives its coefficients and is checked
against it by the tests): f_el,q = β_w V_w² γ/(1 − γ·q)², f_el,p = β_v V_v² χ/(1 − χ·p)²
(+ the drive-force leak λ̂ β_w V_w² χ/(1 − γ·q)² of :mod:`beamgyro.numerics.packed`).

Read-out, per block of ``steps_per_block`` steps (an integer number of forcing periods, so that
the boxcar average removes the 2Ω̂_e products exactly): with v = χ·(p − p_s), w = γ·(q − q_s)
sampled after every step at forcing phase θ_k,
out[b] = (⟨2 v cos θ⟩, ⟨2 v sin θ⟩, ⟨v²⟩, ⟨2 w cos θ⟩, ⟨2 w sin θ⟩).
"""

from __future__ import annotations

import numpy as np

from beamgyro._core.compiling import njit
from beamgyro.numerics.equations import drive_voltage_squared, plate_force
from beamgyro.numerics.packed import (
    P_BV,
    P_BW,
    P_HEAD,
    P_K2,
    P_LEAK,
    P_N,
    P_ND,
    P_VAC,
    P_VDC,
    P_VV,
    centre,
    centre_about,
    contact_point_about,
    o_gamma,
)
from beamgyro.numerics.status import DRIVE_CONTACT, NONFINITE, OK, SENSE_CONTACT

__all__ = ["electrostatic_remainder", "run_blocks"]


@njit(cache=True, error_model="numpy", inline="always")
def electrostatic_remainder(y, out, s0, ke, f0, fac, p, cs):
    """Electrostatic remainder r(s, t̂) (see the module doc) into ``out``.

    ``p`` is the packed model (:mod:`beamgyro.numerics.packed`: β, voltages, γ, χ).

    Parameters
    ----------
    y : ndarray, shape (m,), m >= n
        State measured from the static equilibrium; ``y[:n] = s − s_s`` (n = ``out.size``).
    out : ndarray, shape (n,)
        Receives r(s, t̂), the modal force remainder (overwritten).
    s0 : ndarray, shape (n,)
        Static equilibrium s_s.
    ke : ndarray, shape (n, n)
        Electrostatic stiffness K_e = ∂f_el/∂s at s_s (V_DC, V_v).
    f0 : ndarray, shape (n,)
        Static electrostatic force f_el(s_s, V_DC, V_v).
    fac : ndarray, shape (n,)
        First-harmonic AC force amplitude f_AC = 2 V_DC V_AC ∂f_el/∂(V_w²) at s_s.
    p : ndarray
        Packed model (:func:`beamgyro.numerics.packed.pack`).
    cs : float
        The cosine cos Ω̂_e t̂ of the forcing phase.

    Returns
    -------
    int
        :data:`beamgyro.numerics.status.OK`, or the contact code (``DRIVE_CONTACT``,
        ``SENSE_CONTACT``) when w_c or v_c ≥ 1 (``out`` then not written).
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_g = o_gamma(n)
    wc, vc = centre_about(y, s0, p)
    if 1.0 - wc <= 0.0:
        return DRIVE_CONTACT
    if 1.0 - vc <= 0.0:
        return SENSE_CONTACT
    aw = plate_force(p[P_BW], drive_voltage_squared(p[P_VDC], p[P_VAC], cs, p[P_K2]), wc)
    av = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc)
    leak = p[p.shape[0] + P_LEAK]
    if leak != 0.0:  # the drive-force leak onto the sense axis (numerics.packed)
        av += leak * aw
    for i in range(n):
        out[i] = (aw if i < nd else av) * p[o_g + i]
    for i in range(n):
        acc = out[i] - f0[i] - fac[i] * cs
        for k in range(n):
            acc -= ke[i, k] * y[k]
        out[i] = acc
    return OK


@njit(cache=True, error_model="numpy")
def run_blocks(x, k0, n_blocks, steps_per_block, n_per_period, phi, zre, zim, chol, noise,
               use_noise, cos_tab, sin_tab, nonlinear, p, s0, ke, f0, fac, half_h, out):
    """Advance ``x`` (in place) by ``n_blocks`` blocks; fill ``out[:n_blocks]``.

    Parameters
    ----------
    x : ndarray, shape (2n,)
        State (y, ṡ), y = s − s_s; advanced in place.
    k0 : int
        Global step index of the first step (forcing phase θ_k = 2π (k mod N)/N).
    n_blocks : int
        Number of read-out blocks to run.
    steps_per_block : int
        Steps per block (an integer number of forcing periods).
    n_per_period : int
        Steps per forcing period N (the length of ``cos_tab`` and ``sin_tab``).
    phi, zre, zim, chol : ndarray
        Exact linear step: Φ (2n, 2n), Re z and Im z (2n,), the lower-triangular noise factor
        L (2n, 2n).
    noise : ndarray, shape (n_blocks·steps_per_block, 2n)
        Standard normals (ignored unless ``use_noise``).
    use_noise : bool
        Add the thermal noise increments L η_k.
    cos_tab, sin_tab : ndarray, shape (n_per_period,)
        The values cos θ and sin θ at the N forcing phases θ = 2π k/N.
    nonlinear : bool
        Apply the electrostatic remainder kicks (Strang splitting).
    p : ndarray
        Packed model (M⁻¹ for the kicks, the force coefficients, γ, χ).
    s0, ke, f0, fac : ndarray
        Static equilibrium, electrostatic stiffness, static force and first-harmonic AC force
        (as in :func:`electrostatic_remainder`).
    half_h : float
        Half the step, h/2 (nondimensional time).
    out : ndarray, shape (≥ n_blocks, 5)
        Receives per block (⟨2 v cos θ⟩, ⟨2 v sin θ⟩, ⟨v²⟩, ⟨2 w cos θ⟩, ⟨2 w sin θ⟩).

    Returns
    -------
    status : int
        A :mod:`beamgyro.numerics.status` code (``OK``, a contact code or ``NONFINITE``).
    blocks_done : int
        Number of blocks completed (rows of ``out`` written).
    """
    d = x.shape[0]
    n = d // 2
    xn = np.empty(d)
    r = np.zeros(n)
    acc_kick = np.zeros(n)  # (h/2) M⁻¹ r, shared by the two half kicks around a step
    k = k0
    if nonlinear:
        flag = electrostatic_remainder(x, r, s0, ke, f0, fac, p, cos_tab[k % n_per_period])
        if flag != OK:
            return flag, 0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += p[P_HEAD + i * n + j] * r[j]
            acc_kick[i] = half_h * acc
    idx = 0
    for b in range(n_blocks):
        a_i = 0.0
        a_q = 0.0
        a_p = 0.0
        w_i = 0.0
        w_q = 0.0
        for _ in range(steps_per_block):
            ph = k % n_per_period
            if nonlinear:
                for i in range(n):
                    x[n + i] += acc_kick[i]
            c = cos_tab[ph]
            s = sin_tab[ph]
            for i in range(d):
                acc = zre[i] * c - zim[i] * s
                for j in range(d):
                    acc += phi[i, j] * x[j]
                if use_noise:
                    for j in range(i + 1):
                        acc += chol[i, j] * noise[idx, j]
                xn[i] = acc
            for i in range(d):
                x[i] = xn[i]
            idx += 1
            k += 1
            ph = k % n_per_period
            c = cos_tab[ph]
            s = sin_tab[ph]
            if nonlinear:
                flag = electrostatic_remainder(x, r, s0, ke, f0, fac, p, c)
                if flag != OK:
                    return flag, b
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += p[P_HEAD + i * n + j] * r[j]
                    acc_kick[i] = half_h * acc
                    x[n + i] += acc_kick[i]
            w, v = centre(x, p)
            a_i += v * c
            a_q += v * s
            a_p += v * v
            w_i += w * c
            w_q += w * s
        if not np.isfinite(a_i + a_q + w_i + w_q):
            return NONFINITE, b
        inv = 1.0 / steps_per_block
        out[b, 0] = 2.0 * a_i * inv
        out[b, 1] = 2.0 * a_q * inv
        out[b, 2] = a_p * inv
        out[b, 3] = 2.0 * w_i * inv
        out[b, 4] = 2.0 * w_q * inv
        # contact of the body edge (beamgyro.structure.contact; once per block, at the block end)
        wc, vc = contact_point_about(x, s0, p)
        if wc >= 1.0:
            return DRIVE_CONTACT, b + 1
        if vc >= 1.0:
            return SENSE_CONTACT, b + 1
    return OK, n_blocks
