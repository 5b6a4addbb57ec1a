"""Compiled (numba) integrator of the reduced-order model for long runs and basins.

Internal to :mod:`beamgyro.dynamics`. One explicit Runge-Kutta scheme: DOP853 (Dormand-Prince
8(5,3), the coefficients and the error estimate of :class:`scipy.integrate.DOP853`) with
per-trajectory step-size control. Steps are shortened to land exactly on the sampling
(Poincaré-section) times, so no dense output is needed.

The equations are those of :meth:`beamgyro.rom.model.ReducedOrderModel.rhs`,

    s̈ = M⁻¹ (f_rate + f_el(s, t) − (C + Ω̂ G) ṡ − K_Ω s),
    f_el,q = β_w (V_DC + V_AC cos Ω̂_e t)² γ / (1 − γ·q)²,  f_el,p = β_v V_v² χ / (1 − χ·p)²,

packed into one flat float vector ``p`` by :func:`beamgyro.dynamics.compiled_model`:
``(n, n_drive, β_w, β_v, V_DC, V_AC, V_v, Ω̂_e, k₂, M⁻¹, C + Ω̂ G, K + K_Ω, f_rate, γ, χ)``
(matrices row-major; V_w² = V_DC² + 2 V_DC V_AC cos + k₂ V_AC² cos², k₂ = 1 for the exact
model, 0 for the thesis' chapter-5 reading without the V_AC² term). A flat vector, not a tuple
of arrays: numba passes it ~10× faster. One mode per axis has an unrolled fast path.
The model's own ``rhs`` stays the reference path: the tests compare the two.

Contact (w_c = γ·q ≥ 1 or v_c = χ·p ≥ 1) is an outcome: a step whose stages reach the
electrode is retried with a quarter of the step; the trajectory is stopped with the contact
status once the state is within ``CONTACT_EPS`` of the gap or the step underflows next to it.

Status codes: 0 ok, 1 drive contact, 2 sense contact, 3 step-size underflow, 4 too many steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..rom.compiled import drive_voltage_squared, plate_force

__all__ = ["advance_batch", "basin_batch", "simulate_one"]

N_STAGES = 12
A = np.ascontiguousarray(_dop.A[:N_STAGES, :N_STAGES], dtype=np.float64)
B = np.ascontiguousarray(_dop.B, dtype=np.float64)
C = np.ascontiguousarray(_dop.C[:N_STAGES], dtype=np.float64)
E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)

_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0
CONTACT_EPS = 1e-6
H_MIN = 1e-11

OK, DRIVE_CONTACT, SENSE_CONTACT, UNDERFLOW, MAX_STEPS = 0, 1, 2, 3, 4


# layout of the flat parameter vector ``p`` (see beamgyro.dynamics.compiled_model)
P_N, P_ND, P_BW, P_BV, P_VDC, P_VAC, P_VV, P_OM, P_K2 = range(9)
P_HEAD = 9


@njit(cache=True, fastmath=_FM)
def _rhs(t, y, out, row, p):
    """dy/dt into ``out[row]``; returns 0, or 1/2 when the drive/sense centre is at the gap."""
    n = int(p[P_N])
    nd = int(p[P_ND])
    nn = n * n
    o_dg = P_HEAD + nn
    o_k = P_HEAD + 2 * nn
    o_f = P_HEAD + 3 * nn
    o_g = o_f + n
    if n == 2 and nd == 1:  # one mode per axis (default): unrolled
        wc = p[o_g] * y[0]
        vc = p[o_g + 1] * y[1]
        if wc >= 1.0:
            return 1
        if vc >= 1.0:
            return 2
        cs = np.cos(p[P_OM] * t)
        vdc = p[P_VDC]
        vac = p[P_VAC]
        fw = plate_force(p[P_BW], drive_voltage_squared(vdc, vac, cs, p[P_K2]), wc) * p[o_g]
        fv = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc) * p[o_g + 1]
        f0 = (p[o_f] + fw - p[o_dg] * y[2] - p[o_dg + 1] * y[3] - p[o_k] * y[0]
              - p[o_k + 1] * y[1])
        f1 = (p[o_f + 1] + fv - p[o_dg + 2] * y[2] - p[o_dg + 3] * y[3] - p[o_k + 2] * y[0]
              - p[o_k + 3] * y[1])
        out[row, 0] = y[2]
        out[row, 1] = y[3]
        out[row, 2] = p[P_HEAD] * f0 + p[P_HEAD + 1] * f1
        out[row, 3] = p[P_HEAD + 2] * f0 + p[P_HEAD + 3] * f1
        return 0
    wc = 0.0
    for i in range(nd):
        wc += p[o_g + i] * y[i]
    vc = 0.0
    for j in range(nd, n):
        vc += p[o_g + j] * y[j]
    if wc >= 1.0:
        return 1
    if vc >= 1.0:
        return 2
    cs = np.cos(p[P_OM] * t)
    vdc = p[P_VDC]
    vac = p[P_VAC]
    fw = plate_force(p[P_BW], drive_voltage_squared(vdc, vac, cs, p[P_K2]), wc)
    fv = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc)
    for i in range(n):
        out[row, i] = y[n + i]
        out[row, n + i] = 0.0
    for k in range(n):
        force = p[o_f + k] + (fw if k < nd else fv) * p[o_g + k]
        for j in range(n):
            force -= p[o_dg + k * n + j] * y[n + j] + p[o_k + k * n + j] * y[j]
        for i in range(n):
            out[row, n + i] += p[P_HEAD + i * n + k] * force
    return 0


@njit(cache=True, fastmath=_FM)
def _centre(y, p):
    """(w_c, v_c) of the state ``y``."""
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_g = P_HEAD + 3 * n * n + n
    wc = 0.0
    for i in range(nd):
        wc += p[o_g + i] * y[i]
    vc = 0.0
    for j in range(nd, n):
        vc += p[o_g + j] * y[j]
    return wc, vc


@njit(cache=True, fastmath=_FM)
def _step(t, y, h, K, ynew, ytmp, model):
    """One DOP853 step of size h from (t, y) with K[0] = f(t, y); fills K and ynew."""
    m = y.shape[0]
    for s in range(1, N_STAGES):
        for i in range(m):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        flag = _rhs(t + C[s] * h, ytmp, K, s, model)
        if flag != 0:
            return flag
    for i in range(m):
        acc = 0.0
        for j in range(N_STAGES):
            acc += B[j] * K[j, i]
        ynew[i] = y[i] + h * acc
    return _rhs(t + h, ynew, K, N_STAGES, model)


@njit(cache=True, fastmath=_FM)
def _error_norm(K, h, y, ynew, rtol, atol):
    m = y.shape[0]
    e5 = 0.0
    e3 = 0.0
    for i in range(m):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        a5 = 0.0
        a3 = 0.0
        for j in range(N_STAGES + 1):
            a5 += E5[j] * K[j, i]
            a3 += E3[j] * K[j, i]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * m)


@njit(cache=True, fastmath=_FM)
def _advance(y, f, t, t_end, h_abs, rtol, atol, max_steps, model, K, ynew, ytmp):
    """Integrate in place from t to t_end. Returns (status, t, h_abs, n_steps).

    ``f`` (1, m) holds f(t, y) on entry and on exit (first-same-as-last).
    """
    m = y.shape[0]
    steps = 0
    while t < t_end:
        if steps >= max_steps:
            return MAX_STEPS, t, h_abs, steps
        remaining = t_end - t
        h = h_abs if h_abs < remaining else remaining
        clamped = h < h_abs
        for i in range(m):
            K[0, i] = f[0, i]
        flag = _step(t, y, h, K, ynew, ytmp, model)
        steps += 1
        if flag != 0:
            # a stage reached the electrode: retry with a shorter step
            h_abs = 0.25 * h
            if h_abs < H_MIN * max(1.0, abs(t)):
                return flag, t, h_abs, steps
            continue
        err = _error_norm(K, h, y, ynew, rtol, atol)
        if err < 1.0:
            factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
            h_new = h * factor
            if clamped:
                h_abs = max(h_abs, h_new)
            else:
                h_abs = h_new
            t = t + h
            for i in range(m):
                y[i] = ynew[i]
                f[0, i] = K[N_STAGES, i]
            wc, vc = _centre(y, model)
            if wc >= 1.0 - CONTACT_EPS:
                return DRIVE_CONTACT, t, h_abs, steps
            if vc >= 1.0 - CONTACT_EPS:
                return SENSE_CONTACT, t, h_abs, steps
        else:
            h_abs = h * max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
            if h_abs < H_MIN * max(1.0, abs(t)):
                wc, vc = _centre(y, model)
                if wc > 0.99:
                    return DRIVE_CONTACT, t, h_abs, steps
                if vc > 0.99:
                    return SENSE_CONTACT, t, h_abs, steps
                return UNDERFLOW, t, h_abs, steps
    return OK, t, h_abs, steps


@njit(cache=True, fastmath=_FM)
def _initial_step(y, f, t, period, model):
    """A safe first step: a small fraction of the period (the controller adapts it)."""
    return period * 1e-3


@njit(cache=True, fastmath=_FM)
def simulate_one(x0, t0, period, n_cycles, samples_per_cycle, model, rtol, atol, max_steps):
    """One trajectory sampled ``samples_per_cycle`` times per period for ``n_cycles`` periods.

    Returns (times, states, n_filled, status, t_stop). ``states[:n_filled]`` are valid; on
    contact the last valid row is the state at contact (time ``t_stop``).
    """
    m = x0.shape[0]
    n_samples = n_cycles * samples_per_cycle + 1
    times = np.empty(n_samples + 1)
    states = np.empty((n_samples + 1, m))
    y = x0.copy()
    f = np.empty((1, m))
    K = np.empty((N_STAGES + 1, m))
    ynew = np.empty(m)
    ytmp = np.empty(m)
    flag = _rhs(t0, y, f, 0, model)
    times[0] = t0
    states[0] = y
    if flag != 0:
        return times, states, 1, flag, t0
    t = t0
    h_abs = _initial_step(y, f, t, period, model)
    dt = period / samples_per_cycle
    steps_left = max_steps
    for k in range(1, n_samples):
        t_end = t0 + k * dt
        status, t, h_abs, steps = _advance(y, f, t, t_end, h_abs, rtol, atol, steps_left,
                                           model, K, ynew, ytmp)
        steps_left -= steps
        if status != OK:
            times[k] = t
            states[k] = y
            return times, states, k + 1, status, t
        t = t_end
        times[k] = t
        states[k] = y
    return times, states, n_samples, OK, t


@njit(cache=True, parallel=True, fastmath=_FM)
def advance_batch(X0, t0, t1, model, rtol, atol, max_steps):
    """Advance every row of X0 from t0 to t1. Returns (X1, status, t_stop)."""
    n_traj, m = X0.shape
    X1 = X0.copy()
    status = np.zeros(n_traj, dtype=np.int64)
    t_stop = np.full(n_traj, t1)
    for i in prange(n_traj):
        y = X1[i]
        f = np.empty((1, m))
        K = np.empty((N_STAGES + 1, m))
        ynew = np.empty(m)
        ytmp = np.empty(m)
        flag = _rhs(t0, y, f, 0, model)
        if flag != 0:
            status[i] = flag
            t_stop[i] = t0
            continue
        st, t, h, steps = _advance(y, f, t0, t1, (t1 - t0) * 1e-3, rtol, atol, max_steps,
                                   model, K, ynew, ytmp)
        status[i] = st
        t_stop[i] = t
    return X1, status, t_stop


@njit(cache=True, fastmath=_FM)
def _scaled_distance(a, b, scale):
    d = 0.0
    for i in range(a.shape[0]):
        d += (scale[i] * (a[i] - b[i])) ** 2
    return np.sqrt(d)


@njit(cache=True, parallel=True, fastmath=_FM)
def basin_batch(X0, t0, period, n_cycles, model, rtol, atol, max_steps_per_cycle,
                attractors, scale, capture_radius, capture_cycles, repeat_tol, max_period):
    """Integrate every row of X0 for up to ``n_cycles`` forcing periods, stopping early.

    A trajectory stops at contact (label −1), when its Poincaré point (t = t0 + kT) has stayed
    within ``capture_radius`` (scaled distance) of row j of ``attractors`` for
    ``capture_cycles`` consecutive periods (label j), or, with ``repeat_tol > 0``, when its
    Poincaré points repeat with some period m ≤ ``max_period`` to ``repeat_tol`` (label −3,
    ``period`` = m). Otherwise the label is −2 (bounded, undecided) at the end.

    Returns (labels, cycles_done, t_stop, final, period, nearest, nearest_distance, status).
    """
    n_traj, m = X0.shape
    n_att = attractors.shape[0]
    labels = np.full(n_traj, -2, dtype=np.int64)
    cycles_done = np.zeros(n_traj, dtype=np.int64)
    t_stop = np.zeros(n_traj)
    final = X0.copy()
    per = np.zeros(n_traj, dtype=np.int64)
    nearest = np.full(n_traj, -1, dtype=np.int64)
    nearest_d = np.full(n_traj, np.inf)
    status = np.zeros(n_traj, dtype=np.int64)
    for i in prange(n_traj):
        y = final[i]
        f = np.empty((1, m))
        K = np.empty((N_STAGES + 1, m))
        ynew = np.empty(m)
        ytmp = np.empty(m)
        hist = np.empty((max_period + 1, m))
        t = t0
        flag = _rhs(t, y, f, 0, model)
        if flag != 0:
            labels[i] = -1
            status[i] = flag
            t_stop[i] = t0
            continue
        h_abs = period * 1e-3
        inside = 0
        last_j = -1
        for k in range(max_period + 1):
            for c in range(m):
                hist[k, c] = y[c]
        for k in range(1, n_cycles + 1):
            st, t, h_abs, steps = _advance(y, f, t, t0 + k * period, h_abs, rtol, atol,
                                           max_steps_per_cycle, model, K, ynew, ytmp)
            if st != OK:
                status[i] = st
                t_stop[i] = t
                cycles_done[i] = k - 1
                labels[i] = -1 if st == DRIVE_CONTACT or st == SENSE_CONTACT else -4
                break
            t = t0 + k * period
            cycles_done[i] = k
            t_stop[i] = t
            # nearest known attractor
            best = -1
            best_d = np.inf
            for j in range(n_att):
                d = _scaled_distance(y, attractors[j], scale)
                if d < best_d:
                    best_d = d
                    best = j
            nearest[i] = best
            nearest_d[i] = best_d
            if best >= 0 and best_d < capture_radius:
                inside = inside + 1 if best == last_j else 1
                last_j = best
                if inside >= capture_cycles:
                    labels[i] = best
                    break
            else:
                inside = 0
                last_j = -1
            if repeat_tol > 0.0:
                slot = k % (max_period + 1)
                for c in range(m):
                    hist[slot, c] = y[c]
                found = 0
                for mp in range(1, max_period + 1):
                    if k >= mp:
                        prev = (k - mp) % (max_period + 1)
                        if _scaled_distance(y, hist[prev], scale) < repeat_tol:
                            found = mp
                            break
                if found > 0:
                    labels[i] = -3
                    per[i] = found
                    break
    return labels, cycles_done, t_stop, final, per, nearest, nearest_d, status
