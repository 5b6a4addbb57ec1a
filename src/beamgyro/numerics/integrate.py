"""The one compiled Runge-Kutta integrator: DOP853 steps, adaptive and fixed-step drivers.

One step routine (:func:`rk_step`, the 12-stage 8th-order Dormand-Prince method with the
first-same-as-last derivative, coefficients in :mod:`beamgyro.numerics.tableau`) serves two
drivers:

* :func:`advance` — adaptive step-size control with Hairer's 5th/3rd-order error estimate
  (E. Hairer, S. P. Nørsett, G. Wanner, *Solving ODEs I*, §II.10), the controller of
  ``dop853.f`` / SciPy's ``DOP853`` (safety 0.9, factor limits 0.2-10, exponent −1/8); steps
  are shortened to land exactly on the requested end time (sampling / Poincaré times), so no
  dense output is needed. Time variable t̂ (:func:`beamgyro.numerics.equations.rhs`).
* :func:`integrate_fixed` — fixed steps over one forcing period in the phase τ
  (:func:`beamgyro.numerics.equations.phase_rhs`), optionally with the variational equations: a
  fixed step keeps the period map smooth in the state and the parameters, which Newton and the
  continuation's fold location need.

The stage loop is written once, :func:`make_step`: it returns the step of one right-hand
side ``f(t, y, out, row, p, extra)``, bound at import time (a closure), so numba compiles each
step for its one right-hand side, inlined, exactly as a copy written for it: the time form
(:func:`rk_step_time`, :func:`~beamgyro.numerics.equations.rhs`, state and t̂), the phase form
(:func:`rk_step_phase`, :func:`~beamgyro.numerics.equations.phase_derivative`, state or state +
monodromy + parameter sensitivity, τ) and the closed-loop plant
(:mod:`beamgyro.numerics.closed_loop`). A run-time dispatch over the right-hand sides made the
phase step four times slower; a step taking the right-hand side as a first-class argument
is 5-70 % slower warm, compiles up to twice as long and cannot be cached on disk by numba
("dynamic globals"): ``benchmarks/bench_dop853_step.py`` measures the three.

Contact is an outcome (status codes of :mod:`beamgyro.numerics.status`). The contact point is
the packed one (the body's far edge, :mod:`beamgyro.structure.contact`, or the centre) and contact
is
its deflection reaching the packed ``contact_threshold``. An adaptive step that carries it
past the threshold is shortened (secant in time) until it lands within :data:`CONTACT_EPS`
of it, where the trajectory stops with the contact code; a step whose stages reach the
parallel-plate singularity (the centre at the gap) is retried with a quarter of the step,
and one that underflows next to it is contact too. The fixed-step driver stops at a step
point whose contact point reaches the threshold, or whose maximum between two step points
(the parabola through the value and the slopes at the two ends) does.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro._core.compiling import njit
from beamgyro.numerics.equations import phase_derivative, rhs
from beamgyro.numerics.packed import P_THR, centre, contact_point
from beamgyro.numerics.status import (
    DRIVE_CONTACT,
    MAX_STEPS,
    NONFINITE,
    OK,
    SENSE_CONTACT,
    UNDERFLOW,
)
from beamgyro.numerics.tableau import E3, E5, N_STAGES, A, B, C

__all__ = ["CONTACT_EPS", "advance", "error_norm", "integrate_fixed", "make_step",
           "rk_step_phase", "rk_step_time"]

_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0
CONTACT_EPS = 1e-6
H_MIN = 1e-11


@njit(cache=True, fastmath=_FM, inline="always")
def _stage_state(s, y, h, K, ytmp):
    """ytmp = y + h Σ_j A[s, j] K[j] (the state at which stage s is evaluated).

    The sum runs stage by stage over the contiguous rows K[j] (the components innermost,
    accumulated in ``ytmp``): the same additions in the same order as a per-component sum
    over j, so the same bits, with a loop the compiler vectorises. A 24-component
    variational period (one mode per axis) takes 165-180 µs instead of 220 µs.
    """
    m = y.shape[0]
    a0 = A[s, 0]
    for i in range(m):
        ytmp[i] = a0 * K[0, i]
    for j in range(1, s):
        a = A[s, j]
        for i in range(m):
            ytmp[i] += a * K[j, i]
    for i in range(m):
        ytmp[i] = y[i] + h * ytmp[i]


@njit(cache=True, fastmath=_FM, inline="always")
def _solution(y, h, K, ynew):
    """ynew = y + h Σ_j B[j] K[j] (the 8th-order solution)."""
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(N_STAGES):
            acc += B[j] * K[j, i]
        ynew[i] = y[i] + h * acc


def make_step(f: Any) -> Any:
    """The DOP853 step of the right-hand side ``f``: the one stage loop of the package.

    Parameters
    ----------
    f : numba dispatcher
        ``f(t, y, out, row, p, extra) -> status``: writes y' at (t, y) into ``out[row]``
        (``@njit``, ideally ``inline="always"``); ``extra`` is passed through.

    Returns
    -------
    numba dispatcher
        ``step(t, y, h, K, ynew, ytmp, p, extra) -> status``: one step of size h from
        (t, y) with K[0] = f(t, y) on entry; fills K[1..12] with the stages, ``ynew`` with the
        8th-order solution and K[12] with f(t + h, ynew) (first-same-as-last). Not cached
        itself: it is compiled into, and cached with, the drivers that call it.
    """

    @njit(fastmath=_FM)
    def step(t, y, h, K, ynew, ytmp, p, extra):  # pragma: no cover - compiled
        for s in range(1, N_STAGES):
            _stage_state(s, y, h, K, ytmp)
            flag = f(t + C[s] * h, ytmp, K, s, p, extra)
            if flag != OK:
                return flag
        _solution(y, h, K, ynew)
        return f(t + h, ynew, K, N_STAGES, p, extra)

    return step


@njit(cache=True, fastmath=_FM, inline="always")
def _time_rhs(t, y, out, row, p, extra):
    return rhs(t, y, out, row, p)


_phase_step = make_step(phase_derivative)  # extra: variational
_time_step = make_step(_time_rhs)


@njit(cache=True, fastmath=_FM, inline="always")
def rk_step_phase(variational, t, y, h, K, ynew, ytmp, p):
    """One DOP853 step of size h of the phase form y' = g(τ, y) from (t, y), K[0] = g(t, y).

    Fills K[1..12] with the stages, ``ynew`` with the 8th-order solution and K[12] with
    g(t + h, ynew) (first-same-as-last): :func:`make_step` of
    :func:`~beamgyro.numerics.equations.phase_derivative`.

    Parameters
    ----------
    variational : bool
        Whether y is the augmented state (x, Φ, S) of
        :func:`~beamgyro.numerics.equations.phase_derivative`.
    t : float
        Phase τ at the start of the step.
    y : ndarray, shape (m,)
        State at ``t``.
    h : float
        Step size.
    K : ndarray, shape (13, m)
        Stage derivatives; row 0 holds g(t, y) on entry.
    ynew : ndarray, shape (m,)
        Receives the 8th-order solution at t + h.
    ytmp : ndarray, shape (m,)
        Scratch (stage states).
    p : ndarray
        Packed model.

    Returns
    -------
    int
        OK or the status of a failed stage.
    """
    return _phase_step(t, y, h, K, ynew, ytmp, p, variational)


@njit(cache=True, fastmath=_FM, inline="always")
def rk_step_time(t, y, h, K, ynew, ytmp, p):
    """:func:`rk_step_phase` for the time form y' = rhs(t̂, y) (the same stages and solution).

    Parameters
    ----------
    t : float
        Nondimensional time t̂ at the start of the step.
    y : ndarray, shape (2n,)
        State (s, ṡ) at ``t``.
    h : float
        Step size.
    K : ndarray, shape (13, 2n)
        Stage derivatives; row 0 holds rhs(t, y) on entry, row 12 receives rhs(t + h, ynew).
    ynew : ndarray, shape (2n,)
        Receives the 8th-order solution at t + h.
    ytmp : ndarray, shape (2n,)
        Scratch (stage states).
    p : ndarray
        Packed model.

    Returns
    -------
    int
        OK or the status of a failed stage.
    """
    return _time_step(t, y, h, K, ynew, ytmp, p, 0.0)


@njit(cache=True, fastmath=_FM)
def error_norm(K, h, y, ynew, rtol, atol):
    """Hairer's combined 5th/3rd-order error estimate of the last step (≤ 1: accept).

    Parameters
    ----------
    K : ndarray, shape (13, m)
        Stage derivatives of the step (row 12 the derivative at the new point).
    h : float
        Step size.
    y, ynew : ndarray, shape (m,)
        States before and after the step.
    rtol, atol : float
        Relative and absolute tolerances (scale atol + rtol·max(abs(y), abs(ynew))).

    Returns
    -------
    float
        The scaled error norm.
    """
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
def advance(y, f, t, t_end, h_abs, rtol, atol, max_steps, p, K, ynew, ytmp):
    """Integrate y' = rhs(t̂, y) in place from t to t_end with step-size control.

    Parameters
    ----------
    y : ndarray, shape (m,)
        State (s, ṡ), m = 2n; advanced in place.
    f : ndarray, shape (1, m)
        The derivative f(t, y) on entry and on exit (first-same-as-last).
    t, t_end : float
        Start and end time t̂.
    h_abs : float
        Initial step size (the controller adapts it).
    rtol, atol : float
        Relative and absolute tolerances.
    max_steps : int
        Step budget (``MAX_STEPS`` when exceeded).
    p : ndarray
        Packed model.
    K : ndarray, shape (13, m)
        Scratch (stage derivatives).
    ynew, ytmp : ndarray, shape (m,)
        Scratch.

    Returns
    -------
    status : int
        A :mod:`beamgyro.numerics.status` code (OK, contact, ``MAX_STEPS``, ``UNDERFLOW``).
    t : float
        Time reached (t_end when OK).
    h_abs : float
        Step size to continue with.
    n_steps : int
        Steps attempted (rejected ones included).
    """
    m = y.shape[0]
    steps = 0
    thr = p[p.shape[0] + P_THR]
    wk, vk = contact_point(y, p)
    if wk >= thr - CONTACT_EPS:  # the start is at or beyond contact
        return DRIVE_CONTACT, t, h_abs, steps
    if vk >= thr - CONTACT_EPS:
        return SENSE_CONTACT, t, h_abs, steps
    while t < t_end:
        if steps >= max_steps:
            return MAX_STEPS, t, h_abs, steps
        remaining = t_end - t
        h = h_abs if h_abs < remaining else remaining
        clamped = h < h_abs
        for i in range(m):
            K[0, i] = f[0, i]
        flag = rk_step_time(t, y, h, K, ynew, ytmp, p)
        steps += 1
        if flag != OK:
            # a stage reached the electrode: retry with a shorter step
            h_abs = 0.25 * h
            if h_abs < H_MIN * max(1.0, abs(t)):
                return flag, t, h_abs, steps
            continue
        err = error_norm(K, h, y, ynew, rtol, atol)
        if err < 1.0:
            factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
            h_new = h * factor
            if clamped:
                h_abs = max(h_abs, h_new)
            else:
                h_abs = h_new
            wk, vk = contact_point(ynew, p)
            over = max(wk, vk) - thr
            if over > CONTACT_EPS and h > H_MIN * max(1.0, abs(t)):
                # the contact point crossed the threshold inside the step: land on it (secant)
                w0, v0 = contact_point(y, p)
                k0 = w0 if wk - thr >= vk - thr else v0
                rise = over + thr - k0
                frac = (thr - k0) / rise if rise > 0.0 else 0.5
                h_abs = h * min(0.99, max(0.01, frac))
                continue
            t = t + h
            for i in range(m):
                y[i] = ynew[i]
                f[0, i] = K[N_STAGES, i]
            if wk >= thr - CONTACT_EPS:
                return DRIVE_CONTACT, t, h_abs, steps
            if vk >= thr - CONTACT_EPS:
                return SENSE_CONTACT, t, h_abs, steps
        else:
            h_abs = h * max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
            if h_abs < H_MIN * max(1.0, abs(t)):
                wc, vc = centre(y, p)
                if wc > 0.99:
                    return DRIVE_CONTACT, t, h_abs, steps
                if vc > 0.99:
                    return SENSE_CONTACT, t, h_abs, steps
                return UNDERFLOW, t, h_abs, steps
    return OK, t, h_abs, steps


@njit(cache=True, fastmath=_FM)
def _fixed(variational, size, x0, p, n_steps, store):
    nn = x0.shape[0]
    y = np.zeros(size)
    for i in range(nn):
        y[i] = x0[i]
    if variational:  # Φ(0) = I, S(0) = 0
        for i in range(nn):
            y[nn + i * nn + i] = 1.0
    h = 2.0 * math.pi / n_steps
    K = np.empty((N_STAGES + 1, size))
    ynew = np.empty(size)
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
    threshold = p[p.shape[0] + P_THR]
    wk_prev, vk_prev, dw_prev, dv_prev = 0.0, 0.0, 0.0, 0.0
    flag = phase_derivative(0.0, y, K, 0, p, variational)
    if flag != OK:
        return y, flag, traj, dtraj, ext
    for step in range(n_steps + 1):
        wc, vc = centre(y, p)
        if not (math.isfinite(wc) and math.isfinite(vc)):
            return y, NONFINITE, traj, dtraj, ext
        wk, vk = contact_point(y, p)
        dw, dv = contact_point(K[0], p)  # their phase derivatives (the FSAL stage)
        if step > 0:  # a maximum between the step points: the parabola of the two slopes
            if dw < 0.0 < dw_prev:
                wk = max(wk, wk_prev - dw_prev * dw_prev * h / (2.0 * (dw - dw_prev)))
            if dv < 0.0 < dv_prev:
                vk = max(vk, vk_prev - dv_prev * dv_prev * h / (2.0 * (dv - dv_prev)))
        if wk >= threshold:
            return y, DRIVE_CONTACT, traj, dtraj, ext
        if vk >= threshold:
            return y, SENSE_CONTACT, traj, dtraj, ext
        wk_prev, vk_prev, dw_prev, dv_prev = contact_point(y, p) + (dw, dv)
        ext[0] = max(ext[0], wc)
        ext[1] = min(ext[1], wc)
        ext[2] = max(ext[2], vc)
        ext[3] = min(ext[3], vc)
        if store:
            for i in range(nn):
                traj[step, i] = y[i]
                dtraj[step, i] = K[0, i]
        if step == n_steps:
            break
        flag = rk_step_phase(variational, step * h, y, h, K, ynew, ytmp, p)
        if flag != OK:
            return y, flag, traj, dtraj, ext
        for m in range(size):
            y[m] = ynew[m]
            K[0, m] = K[N_STAGES, m]
    for m in range(size):
        if not math.isfinite(y[m]):
            return y, NONFINITE, traj, dtraj, ext
    return y, OK, traj, dtraj, ext


@njit(cache=True, fastmath=_FM)
def integrate_fixed(x0, p, variational, n_steps, store):
    """Integrate one forcing period τ ∈ [0, 2π] in ``n_steps`` fixed DOP853 steps.

    Parameters
    ----------
    x0 : ndarray, shape (2n,)
        State (s, ṡ) at τ = 0 (ṡ = ds/dt̂).
    p : ndarray
        Packed model (:func:`beamgyro.numerics.packed.pack`); its contact threshold applies at
        the step points.
    variational : bool
        Also integrate Φ(τ), Φ(0) = I, and the sensitivity S = ∂x/∂p, S(0) = 0, to
        the packed ``sensitivity`` parameter (Ω̂_e or V_AC).
    n_steps : int
        Number of fixed steps over the period (step 2π/n_steps).
    store : bool
        Keep the state and dx/dτ at every step point.

    Returns
    -------
    y : ndarray
        Augmented state at τ = 2π (x, Φ row-major, S), or at the step of failure.
    status : int
        A :mod:`beamgyro.numerics.status` code.
    traj, dtraj : ndarray, shape (n_steps + 1, 2n)
        States and dx/dτ at τ_k = 2πk/n_steps (empty unless store).
    extremes : ndarray, shape (4,)
        The values (max w_c, min w_c, max v_c, min v_c) over the step points.
    """
    nn = x0.shape[0]
    if variational:
        return _fixed(True, nn + nn * nn + nn, x0, p, n_steps, store)
    return _fixed(False, nn, x0, p, n_steps, store)
