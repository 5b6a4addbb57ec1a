"""Compiled (numba) one-period flow of the reduced-order model with its variational equations.

Used by :mod:`beamgyro.shooting` (the fast path); the plain SciPy reference path lives there.

The ROM (thesis eqs. 5.3-5.6, re-derived in :mod:`beamgyro.rom.derive`)

    M s̈ + C_eff ṡ + K_eff s = f_rate + f_el(s, τ),   τ = Ω̂_e t̂  (forcing phase),

is integrated in the phase variable τ ∈ [0, 2π], so that the period is fixed and the forcing
frequency Ω̂_e enters only as the factor 1/Ω̂_e:  dx/dτ = g(τ, x) = f(τ, x)/Ω̂_e, x = (s, ṡ).
Together with x the kernel integrates the state-transition matrix Φ (dΦ/dτ = ∂g/∂x Φ, Φ(0) = I,
thesis eq. 1.6's monodromy at τ = 2π) and the sensitivity S = ∂x/∂p to one parameter
(dS/dτ = ∂g/∂x S + ∂g/∂p, S(0) = 0), p = Ω̂_e (``pidx = 0``) or V_AC (``pidx = 1``).

Exact electrostatic force at the body centre (the one place for it is
``ReducedOrderModel.electrostatic_force``; the kernel receives its coefficients):
f_el,q = β_w V_w² γ/(1 − γ·q)², f_el,p = β_v V_v² χ/(1 − χ·p)², V_w = V_DC + V_AC cos τ
(optionally without the V_AC² cos² τ part of V_w², see ``par``).

Integration: fixed-step explicit Runge-Kutta of order 8 (the 12-stage Dormand-Prince 8(5,3)
tableau of SciPy's DOP853, used here without step control): the fixed step keeps P(x) smooth in
x and p, which Newton and the continuation's fold location need.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..rom.compiled import body_centre, drive_voltage_squared, plate_force

__all__ = ["STATUS_CONTACT", "STATUS_NONFINITE", "STATUS_OK", "integrate_period"]

_NS = 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS], dtype=np.float64)
_B = np.ascontiguousarray(_dop.B[:_NS], dtype=np.float64)
_C = np.ascontiguousarray(_dop.C[:_NS], dtype=np.float64)

STATUS_OK = 0
STATUS_CONTACT = 1
STATUS_NONFINITE = 2


@njit(cache=True, fastmath=False)
def _deriv(tau, y, dy, mk, mc, mf, mg, mh, gamma, chi, par, pidx, variational):
    """dy/dτ of the augmented state y = (x, Φ (row-major), S). Returns False at contact."""
    n = mk.shape[0]
    nn = 2 * n
    nd = gamma.shape[0]
    bw = par[0]
    bv = par[1]
    vdc = par[2]
    vac = par[3]
    vv = par[4]
    om = par[5]
    inv = 1.0 / om
    wc, vc = body_centre(y, gamma, chi, nd)
    dw = 1.0 - wc
    dv = 1.0 - vc
    if dw <= 0.0 or dv <= 0.0:
        return False
    cs = math.cos(tau)
    vac_cs = vac * cs
    vw2 = drive_voltage_squared(vdc, vac, cs, par[6])  # V_w² (par[6] = 1: exact)
    aw = plate_force(bw, vw2, wc)
    av = plate_force(bv, vv * vv, vc)
    # state
    for i in range(n):
        dy[i] = y[n + i] * inv
        acc = mf[i] + aw * mg[i] + av * mh[i]
        for k in range(n):
            acc -= mk[i, k] * y[k] + mc[i, k] * y[n + k]
        dy[n + i] = acc * inv
    if not variational:
        return True
    kw = 2.0 * aw / dw  # d(aw)/d(wc)
    kv = 2.0 * av / dv
    off = nn
    soff = nn + nn * nn
    # Φ' = (1/ω) A Φ with A = [[0, I], [Bm, Dm]], Bm = -MK + kw mg γᵀ + kv mh χᵀ, Dm = -MC
    for c in range(nn):
        gw = 0.0
        for i in range(nd):
            gw += gamma[i] * y[off + i * nn + c]
        gv = 0.0
        for j in range(n - nd):
            gv += chi[j] * y[off + (nd + j) * nn + c]
        for i in range(n):
            dy[off + i * nn + c] = y[off + (n + i) * nn + c] * inv
            acc = kw * mg[i] * gw + kv * mh[i] * gv
            for k in range(n):
                acc -= mk[i, k] * y[off + k * nn + c] + mc[i, k] * y[off + (n + k) * nn + c]
            dy[off + (n + i) * nn + c] = acc * inv
    # S' = (1/ω) A S + ∂g/∂p
    gw = 0.0
    for i in range(nd):
        gw += gamma[i] * y[soff + i]
    gv = 0.0
    for j in range(n - nd):
        gv += chi[j] * y[soff + nd + j]
    for i in range(n):
        dy[soff + i] = y[soff + n + i] * inv
        acc = kw * mg[i] * gw + kv * mh[i] * gv
        for k in range(n):
            acc -= mk[i, k] * y[soff + k] + mc[i, k] * y[soff + n + k]
        dy[soff + n + i] = acc * inv
    if pidx == 0:  # p = Ω̂_e: ∂g/∂ω = -g/ω
        for i in range(nn):
            dy[soff + i] -= dy[i] * inv
    else:  # p = V_AC: ∂g/∂V_AC = (0, 2 β_w V_w cos τ γ/(1-w_c)² M⁻¹...)/ω
        daw = bw * (2.0 * vdc * cs + 2.0 * par[6] * vac_cs * cs) / (dw * dw)
        for i in range(n):
            dy[soff + n + i] += daw * mg[i] * inv
    return True


@njit(cache=True, fastmath=False)
def integrate_period(x0, mk, mc, mf, mg, mh, gamma, chi, par, pidx, n_steps, variational,
                     store):
    """Integrate one forcing period τ ∈ [0, 2π] with a fixed-step 8th-order Runge-Kutta.

    Parameters
    ----------
    x0 : (2n,) state (s, ṡ) at τ = 0 (ṡ is d/dt̂, nondimensional time).
    mk, mc : (n, n) M⁻¹K_eff and M⁻¹C_eff (C_eff = C + Ω̂ G).
    mf, mg, mh : (n,) M⁻¹f_rate, M⁻¹[γ; 0], M⁻¹[0; χ].
    gamma, chi : body-centre factors.
    par : (β_w, β_v, V_DC, V_AC, V_v, Ω̂_e, k₂, threshold):
        V_w² = V_DC² + 2 V_DC V_AC cos τ + k₂ V_AC² cos² τ (k₂ = 1 exact; k₂ = 0 drops the
        V_AC² term, the reading that reproduces thesis ch. 5),
        contact threshold (w_c or v_c at a step point ≥ it counts as contact; ≤ 1).
    pidx : 0 sensitivity to Ω̂_e, 1 to V_AC.
    n_steps : steps per period.
    variational : integrate Φ and S as well.
    store : keep the state and its τ-derivative at every step point.

    Returns
    -------
    y : augmented state at τ = 2π (x, Φ row-major, S), or at the step of failure.
    status : STATUS_OK, STATUS_CONTACT (w_c or v_c reached the threshold), STATUS_NONFINITE.
    traj, dtraj : (n_steps + 1, 2n) states and dx/dτ at τ_k = 2πk/n_steps (empty unless store).
    extremes : (max w_c, min w_c, max v_c, min v_c) over the step points.
    """
    n = mk.shape[0]
    nn = 2 * n
    size = nn + nn * nn + nn if variational else nn
    y = np.zeros(size)
    for i in range(nn):
        y[i] = x0[i]
    if variational:
        for i in range(nn):
            y[nn + i * nn + i] = 1.0
    nd = gamma.shape[0]
    h = 2.0 * math.pi / n_steps
    k = np.empty((_NS, size))
    ytmp = np.empty(size)
    if store:
        traj = np.empty((n_steps + 1, nn))
        dtraj = np.empty((n_steps + 1, nn))
    else:
        traj = np.empty((0, nn))
        dtraj = np.empty((0, nn))
    ext = np.empty(4)
    ext[0] = -np.inf
    ext[1] = np.inf
    ext[2] = -np.inf
    ext[3] = np.inf
    status = STATUS_OK
    for step in range(n_steps + 1):
        tau = step * h
        # extremes and storage at the step point
        wc, vc = body_centre(y, gamma, chi, nd)
        if not (math.isfinite(wc) and math.isfinite(vc)):
            return y, STATUS_NONFINITE, traj, dtraj, ext
        if wc >= par[7] or vc >= par[7]:
            return y, STATUS_CONTACT, traj, dtraj, ext
        ext[0] = max(ext[0], wc)
        ext[1] = min(ext[1], wc)
        ext[2] = max(ext[2], vc)
        ext[3] = min(ext[3], vc)
        if step == n_steps:
            if store:
                for i in range(nn):
                    traj[step, i] = y[i]
                _deriv(tau, y, k[0], mk, mc, mf, mg, mh, gamma, chi, par, pidx, False)
                for i in range(nn):
                    dtraj[step, i] = k[0, i]
            break
        # stages
        for s in range(_NS):
            for m in range(size):
                acc = y[m]
                for r in range(s):
                    acc += h * _A[s, r] * k[r, m]
                ytmp[m] = acc
            ok = _deriv(tau + _C[s] * h, ytmp, k[s], mk, mc, mf, mg, mh, gamma, chi, par, pidx,
                        variational)
            if not ok:
                return y, STATUS_CONTACT, traj, dtraj, ext
        if store:
            for i in range(nn):
                traj[step, i] = y[i]
                dtraj[step, i] = k[0, i]
        for m in range(size):
            acc = 0.0
            for s in range(_NS):
                acc += _B[s] * k[s, m]
            y[m] += h * acc
    for m in range(size):
        if not math.isfinite(y[m]):
            status = STATUS_NONFINITE
            break
    return y, status, traj, dtraj, ext
