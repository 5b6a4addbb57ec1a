"""Closed-loop right-hand side on the packed model: time-varying rate and a sense-electrode voltage.

An additive extension of :mod:`beamgyro.numerics.packed` for the gyroscope in operation
(:mod:`beamgyro.gyro`). The plant is the packed model ``p`` packed at **zero rate**; its drive
voltage V_DC + V_AC cos(Ω̂_e t̂) is the numerically controlled oscillator (NCO) of the drive
loop over one of its cycles (the loop electronics are discrete-time: they update V_AC and
Ω̂_e = ω_NCO once per drive cycle, at NCO phase 0, so within a cycle t̂ is the time since the
cycle began and the packed forcing is exact). Two terms are added to
:func:`beamgyro.numerics.equations.rhs`, read from the loop vector ``x`` (:func:`pack_loop`):

* the base rate Ω̂ (held over the cycle): −M⁻¹ (Ω̂ G ṡ + Ω̂² K₂ s), K₂ = ∂²K_Ω/∂Ω̂² / 2
  (K_Ω is quadratic in the rate about the beam axis);
* a voltage V_s(t̂) = c₁ cos θ + s₁ sin θ + c₂ cos φ + s₂ sin φ on the sense electrode
  (θ = Ω̂_e t̂ the drive NCO phase, φ = φ₀ + ω₂ t̂ a second NCO; force rebalance, FM whirl-mode
  excitation): the exact extra plate force β_v ((V_v + V_s)² − V_v²)/(1 − v_c)² on the sense
  rows, through the packed M⁻¹[0; χ];
* a second drive-electrode AC voltage d₂ cos φ (FM): the exact extra plate force
  β_w ((V_w + d₂ cos φ)² − V_w²)/(1 − w_c)², V_w = V_DC + V_AC cos θ, through M⁻¹[γ; 0].

Everything else (the exact electrostatic force, the device's matrices — and whatever the
packed model adds to them) is the packed right-hand side itself. :func:`loop_cycle` integrates
one NCO cycle with fixed DOP853 steps (the stage and solution helpers of
:mod:`beamgyro.numerics.integrate`) and returns the integrate-and-dump demodulation of the
body-centre deflections over the cycle; it stops with the contact code at the step where the
body's far edge (the packed contact point, :mod:`beamgyro.structure.contact`) reaches the electrode.

Loop vector ``x`` layout (:data:`LOOP_SCALARS`, then M⁻¹G and M⁻¹K₂ row-major, n × n each).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro._core.compiling import njit
from beamgyro.numerics.equations import rhs
from beamgyro.numerics.integrate import make_step
from beamgyro.numerics.packed import (
    P_BV,
    P_BW,
    P_N,
    P_OM,
    P_THR,
    P_VAC,
    P_VDC,
    P_VV,
    centre,
    contact_point,
    o_first_order,
)
from beamgyro.numerics.status import DRIVE_CONTACT, NONFINITE, OK, SENSE_CONTACT
from beamgyro.numerics.tableau import N_STAGES

__all__ = ["LOOP_SCALARS", "N_DEMOD", "loop_cycle", "loop_rhs", "pack_loop"]

N_DEMOD = 10
"""Length of the demodulation vector of :func:`loop_cycle`."""

_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}

LOOP_SCALARS = ("rate_hat", "sense_cos_1", "sense_sin_1", "sense_cos_2", "sense_sin_2",
                "phase_2", "omega_2", "drive_cos_2", "drive_centre_static",
                "sense_centre_static")
"""Entries of the loop vector before its two n × n blocks (M⁻¹G, M⁻¹K₂)."""
X_RATE, X_SC1, X_SS1, X_SC2, X_SS2, X_PH, X_WS, X_DC2, X_W0, X_V0 = range(10)
X_HEAD = len(LOOP_SCALARS)


def pack_loop(rom: Any, s0: np.ndarray) -> np.ndarray:
    """The loop vector of ``rom`` (rate and sense voltage zero) about the static state ``s0``.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model (its mass, gyroscopic and rate-stiffness matrices and body-centre
        read-outs).
    s0 : ndarray, shape (n,)
        The static equilibrium the body-centre deflections are demodulated about.

    Returns
    -------
    ndarray
        The contiguous float64 loop vector: the :data:`LOOP_SCALARS` header (zero but the
        static centre deflections w_c0, v_c0 [gaps]), then M⁻¹G and M⁻¹K₂ row-major
        (n × n each, K₂ = K_Ω(Ω̂ = 1) − K_Ω(0)).
    """
    minv = np.linalg.inv(rom.mass)
    k0 = rom.rate_stiffness((0.0, 0.0, 0.0))
    k2 = rom.rate_stiffness((1.0, 0.0, 0.0)) - k0
    wc0, vc0 = rom.center_deflections(s0)
    head = np.zeros(X_HEAD)
    head[X_W0], head[X_V0] = float(wc0), float(vc0)
    return np.ascontiguousarray(np.concatenate(
        [head, (minv @ rom.gyroscopic).ravel(), (minv @ k2).ravel()]))


@njit(cache=True, fastmath=_FM, inline="always")
def loop_rhs(t, y, out, row, p, x):
    """Time derivative dy/dt̂ of y = (s, ṡ): the packed right-hand side plus the loop terms.

    :func:`~beamgyro.numerics.equations.rhs` with the rate terms −M⁻¹(Ω̂ G ṡ + Ω̂² K₂ s) and
    the extra sense- and drive-electrode plate forces (module doc) added to the velocity
    rows.

    Parameters
    ----------
    t : float
        Nondimensional time t̂ since the start of the NCO cycle (drive phase θ = Ω̂_e t̂).
    y : ndarray, shape (2n,)
        State (s, ṡ).
    out : ndarray, shape (rows, 2n)
        Receives the derivative in row ``row``.
    row : int
        Row of ``out`` written.
    p : ndarray
        Packed model at zero rate (:func:`~beamgyro.numerics.packed.pack`).
    x : ndarray
        Loop vector (:func:`pack_loop`, with the rate and sense voltages set).

    Returns
    -------
    int
        OK, or the contact code of :func:`~beamgyro.numerics.equations.rhs` (``out`` not
        written then).
    """
    flag = rhs(t, y, out, row, p)
    if flag != OK:
        return flag
    n = int(p[P_N])
    rate = x[X_RATE]
    if rate != 0.0:
        og = X_HEAD
        ok2 = X_HEAD + n * n
        r2 = rate * rate
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += rate * x[og + i * n + k] * y[n + k] + r2 * x[ok2 + i * n + k] * y[k]
            out[row, n + i] -= acc
    o_mg = o_first_order(n) + 2 * n * n + n
    o_mh = o_mg + n
    if x[X_SC1] != 0.0 or x[X_SS1] != 0.0 or x[X_SC2] != 0.0 or x[X_SS2] != 0.0 \
            or x[X_DC2] != 0.0:
        th = p[P_OM] * t
        ph = x[X_PH] + x[X_WS] * t
        cth, sth = math.cos(th), math.sin(th)
        cph, sph = math.cos(ph), math.sin(ph)
        wc, vc = centre(y, p)
        vs = x[X_SC1] * cth + x[X_SS1] * sth + x[X_SC2] * cph + x[X_SS2] * sph
        gap = 1.0 - vc
        vv = p[P_VV]
        df = p[P_BV] * ((vv + vs) * (vv + vs) - vv * vv) / (gap * gap)
        vw = p[P_VDC] + p[P_VAC] * cth
        vd = x[X_DC2] * cph
        gw = 1.0 - wc
        dfw = p[P_BW] * ((vw + vd) * (vw + vd) - vw * vw) / (gw * gw)
        for i in range(n):
            out[row, n + i] += df * p[o_mh + i] + dfw * p[o_mg + i]
    return OK


_step = make_step(loop_rhs)  # the one DOP853 step (numerics.integrate), extra: the loop vector


@njit(cache=True, fastmath=_FM)
def loop_cycle(y, p, x, n_steps, K, ynew, ytmp, dem):
    """Integrate one NCO cycle t̂ ∈ [0, 2π/Ω̂_e] (Ω̂_e = ``p``'s forcing frequency) in place.

    ``n_steps`` fixed DOP853 steps; ``K`` (13, 2n), ``ynew``, ``ytmp`` (2n,) scratch. The
    body-centre deflections about their static values, w = w_c − w_c0 and v = v_c − v_c0, are
    demodulated over the cycle at the step ends (rectangle rule, exact for the harmonics
    below n_steps/2) against θ = Ω̂_e t̂ (the drive NCO) and φ = φ₀ + ω₂ t̂ (the second NCO):
    ``dem`` = (2⟨w cos θ⟩, 2⟨w sin θ⟩, 2⟨v cos θ⟩, 2⟨v sin θ⟩, 2⟨w cos φ⟩, 2⟨w sin φ⟩,
    2⟨v cos φ⟩, 2⟨v sin φ⟩, max w_c, max v_c).

    Parameters
    ----------
    y : ndarray, shape (2n,)
        State (s, ṡ) at the start of the cycle; overwritten with the state at its end.
    p : ndarray
        Packed model at zero rate; its forcing frequency is the NCO frequency Ω̂_e and its
        V_AC the drive amplitude of the cycle.
    x : ndarray
        Loop vector (:func:`pack_loop`).
    n_steps : int
        Fixed DOP853 steps per cycle.
    K : ndarray, shape (13, 2n)
        Scratch for the stage derivatives.
    ynew : ndarray, shape (2n,)
        Scratch (the solution of a step).
    ytmp : ndarray, shape (2n,)
        Scratch (stage states).
    dem : ndarray, shape (N_DEMOD,)
        Receives the demodulation of the cycle (above; gaps).

    Returns
    -------
    int
        A :mod:`beamgyro.numerics.status` code: OK, ``NONFINITE``, ``DRIVE_CONTACT`` or
        ``SENSE_CONTACT`` (at a step end where the packed contact point, the body's far edge
        of :mod:`beamgyro.structure.contact`, reaches the packed ``contact_threshold``).
    """
    m = y.shape[0]
    h = 2.0 * math.pi / p[P_OM] / n_steps
    for i in range(8):
        dem[i] = 0.0
    dem[8] = -np.inf
    dem[9] = -np.inf
    flag = loop_rhs(0.0, y, K, 0, p, x)
    if flag != OK:
        return flag
    scale = 2.0 / n_steps
    thr = p[p.shape[0] + P_THR]
    for k in range(n_steps):
        flag = _step(k * h, y, h, K, ynew, ytmp, p, x)
        if flag != OK:
            return flag
        for i in range(m):
            y[i] = ynew[i]
            K[0, i] = K[N_STAGES, i]
        wc, vc = centre(y, p)
        if not (math.isfinite(wc) and math.isfinite(vc)):
            return NONFINITE
        wk, vk = contact_point(y, p)  # the body edge (beamgyro.structure.contact)
        if wk >= thr:
            return DRIVE_CONTACT
        if vk >= thr:
            return SENSE_CONTACT
        dem[8] = max(dem[8], wc)
        dem[9] = max(dem[9], vc)
        th = 2.0 * math.pi * (k + 1) / n_steps
        ph = x[X_PH] + x[X_WS] * (k + 1) * h
        w = (wc - x[X_W0]) * scale
        v = (vc - x[X_V0]) * scale
        cth, sth = math.cos(th), math.sin(th)
        cph, sph = math.cos(ph), math.sin(ph)
        dem[0] += w * cth
        dem[1] += w * sth
        dem[2] += v * cth
        dem[3] += v * sth
        dem[4] += w * cph
        dem[5] += w * sph
        dem[6] += v * cph
        dem[7] += v * sph
    return OK
