"""Compiled loop electronics and the two plant fidelities of the gyroscope in operation.

The electronics are discrete-time and shared by both fidelities (:func:`electronics`): one
update per sample from the demodulated body-centre deflections z = I − iQ (w = Re(z e^{iθ}),
θ the drive NCO phase):

* drive PLL: phase detector e_φ = atan2(I, Q) (zero when the displacement lags the force
  cos θ by 90°), PI loop filter, NCO frequency ω = ω_c + K_p e_φ + ∫K_i e_φ (held while the
  amplitude is below the gate fraction of the set-point);
* AGC: PI on the amplitude error A* − abs(z_d) commanding V_AC ∈ [0, V_max] (conditional
  integration: no wind-up);
* readout: ``AM`` ratio estimate (z_s/z_d)/r̃ (r̃ the calibrated sense/drive ratio per °/s:
  real part = rate, minus the imaginary part = quadrature, so that a stiffness coupling K_pq
  reads K_pq/(ω G_pq) as in docs/imperfections.md); ``rebalance`` a complex PI nulling z_s with
  the sense-electrode voltage Re(ũ e^{iθ}), rate = Re(ũ/z_d · b) (b = −P₀/r̃; with quadrature
  nulling off only the Coriolis-phase component is nulled); ``FM`` the drive oscillator
  keeps the forward whirl (w + iv) and a second PLL + AGC the backward whirl (w − iv) at
  resonance, each with its own NCO, through both electrodes (:mod:`beamgyro.gyro.readout`;
  ``fm_modes = "axes"``: the drive and sense axes instead, each through its own electrode);
  the split of the two NCO frequencies is the FM output; a first-order low-pass on the rate
  and quadrature.

Plants: :func:`run_full` — the carrier-resolved ROM, one NCO cycle per sample
(:func:`beamgyro.numerics.closed_loop.loop_cycle`); :func:`run_envelope` — the complex
envelope a (s = s₀ + Re(a e^{iθ})) of the linearised ROM with the backbone nonlinearity,
first-order averaging (2iωM + C_e) ȧ = f − (K_e − ω²M + iωC_e) a − N(a) (the diagonal of
2iωM + C_e set to place each mode's pole exactly, the impedance exact: right for a mode far
from the carrier, :mod:`beamgyro.gyro.envelope`), RK4 steps with the
thermal force held over each step (the increment ΔW/Δt) and electronics noise added to the
sense demodulator per step (docs/gyro.md).

Records: every ``rec_every`` samples one row of :data:`N_REC` channels (means over the block,
time = block end, channel 15 = block maximum of w_c).
"""

from __future__ import annotations

import math

import numpy as np

from beamgyro._core.compiling import njit
from beamgyro.gyro.inputs import rate_value
from beamgyro.numerics.closed_loop import (
    N_DEMOD,
    X_DC2,
    X_PH,
    X_RATE,
    X_SC1,
    X_SC2,
    X_SS1,
    X_SS2,
    X_WS,
    loop_cycle,
)
from beamgyro.numerics.packed import P_OM, P_VAC
from beamgyro.numerics.status import DRIVE_CONTACT, NONFINITE, OK, SENSE_CONTACT

__all__ = ["N_CFG", "N_REC", "N_STATE", "electronics", "run_envelope", "run_full"]

# -- configuration vector (cfg) ---------------------------------------------------------------
AM, REBALANCE, FM = 0, 1, 2
C_MODE, C_GATE, C_QNULL, C_LP, C_DEG = 0, 1, 2, 3, 4
# oscillator blocks (drive at C_OSC_D, FM sense at C_OSC_S): ω_c, Kp, Ki, Ka_p, Ka_i, A*, V_max
C_OSC_D, C_OSC_S = 5, 12
C_REF, C_P0I, C_FB = 19, 21, 23  # complex pairs: r̃ per deg/s, 1/P₀, b
C_RKP, C_RKI, C_UMAX, C_KS, C_RHO, C_FMAX = 25, 26, 27, 28, 29, 30
C_RKPI = 31  # imaginary part of the rebalance K_p (the zero on the detuned sense pole)
N_CFG = 32
# -- state vector (st) ------------------------------------------------------------------------
# oscillator blocks: ω, PLL integrator, V, AGC integrator, phase error, amplitude
S_OSC_D, S_OSC_S = 0, 6
S_U, S_RI = 12, 14  # complex pairs: feedback ũ, rebalance integrator
S_RATE, S_QUAD, S_RAW, S_RAWQ, S_PHS = 16, 17, 18, 19, 20
N_STATE = 21
N_REC = 16


@njit(cache=True, inline="always")
def _oscillator(dt, zre, zim, st, cfg, so, co, gate):
    """One PLL + AGC update of the oscillator block ``so`` (state) / ``co`` (configuration)."""
    i_ch = zre
    q_ch = -zim
    amp = math.sqrt(i_ch * i_ch + q_ch * q_ch)
    perr = math.atan2(i_ch, q_ch)
    st[so + 4] = perr
    st[so + 5] = amp
    aset = cfg[co + 5]
    if amp > gate * aset:
        st[so + 1] += cfg[co + 2] * perr * dt
        st[so] = cfg[co] + cfg[co + 1] * perr + st[so + 1]
    e = aset - amp
    v = cfg[co + 3] * e + st[so + 3]
    vmax = cfg[co + 6]
    if v > vmax:
        v = vmax
        if e < 0.0:
            st[so + 3] += cfg[co + 4] * e * dt
    elif v < 0.0:
        v = 0.0
        if e > 0.0:
            st[so + 3] += cfg[co + 4] * e * dt
    else:
        st[so + 3] += cfg[co + 4] * e * dt
    st[so + 2] = v


@njit(cache=True)
def electronics(dt, zd, zs, st, cfg):
    """One sample of the loop electronics (module doc); updates ``st`` in place.

    Parameters
    ----------
    dt : float
        Sample time dt̂ [nondimensional time].
    zd : complex
        Demodulated drive body-centre deflection z_d = I − iQ [gap].
    zs : complex
        Demodulated sense deflection z_s [gap] (against the sense NCO in FM).
    st : numpy.ndarray
        Electronics state, shape (N_STATE,) (layout: the ``S_*`` offsets).
    cfg : numpy.ndarray
        Electronics configuration, shape (N_CFG,) (layout: the ``C_*`` offsets;
        :func:`beamgyro.gyro.readout.electronics_setup`).
    """
    gate = cfg[C_GATE]
    _oscillator(dt, zd.real, zd.imag, st, cfg, S_OSC_D, C_OSC_D, gate)
    mode = int(cfg[C_MODE])
    aset = cfg[C_OSC_D + 5]
    ok = abs(zd) > gate * aset
    est = 0.0 + 0.0j
    if mode == FM:
        _oscillator(dt, zs.real, zs.imag, st, cfg, S_OSC_S, C_OSC_S, gate)
        est = complex((st[S_OSC_S] - st[S_OSC_D]) / cfg[C_DEG], 0.0)
        ok = True
    elif mode == AM:
        ref = complex(cfg[C_REF], cfg[C_REF + 1])
        if ok:
            est = zs / zd / ref
    else:
        ref = complex(cfg[C_REF], cfg[C_REF + 1])
        e = zs
        if cfg[C_QNULL] == 0.0 and ok:
            d = ref * zd
            d = d / abs(d)
            e = (e * np.conj(d)).real * d
        ri = complex(st[S_RI], st[S_RI + 1])
        p0i = complex(cfg[C_P0I], cfg[C_P0I + 1])
        kp = complex(cfg[C_RKP], cfg[C_RKPI])
        u = -p0i * (kp * e + ri + cfg[C_RKI] * e * dt)
        umax = cfg[C_UMAX]
        if abs(u) <= umax:
            ri += cfg[C_RKI] * e * dt
        else:
            u = u * (umax / abs(u))
        st[S_RI] = ri.real
        st[S_RI + 1] = ri.imag
        st[S_U] = u.real
        st[S_U + 1] = u.imag
        if ok:
            est = u / zd * complex(cfg[C_FB], cfg[C_FB + 1])
    st[S_RAW] = est.real
    st[S_RAWQ] = -est.imag  # quadrature = K_pq/(ω G_pq): 90° behind the Coriolis phase
    if not ok:
        return
    wlp = cfg[C_LP]
    alpha = 1.0 if wlp <= 0.0 else 1.0 - math.exp(-wlp * dt)
    st[S_RATE] += alpha * (est.real - st[S_RATE])
    st[S_QUAD] += alpha * (-est.imag - st[S_QUAD])


@njit(cache=True, inline="always")
def _accumulate(acc, st, rate, zs, wmax):
    acc[1] += rate
    acc[2] += st[S_RATE]
    acc[3] += st[S_QUAD]
    acc[4] += st[S_OSC_D + 5]
    acc[5] += st[S_OSC_D + 4]
    acc[6] += st[S_OSC_D]
    acc[7] += st[S_OSC_D + 2]
    acc[8] += zs.real
    acc[9] += zs.imag
    acc[10] += st[S_U] if st[S_OSC_S + 2] == 0.0 else st[S_OSC_S + 2]
    acc[11] += st[S_U + 1]
    acc[12] += st[S_OSC_S]
    acc[13] += st[S_OSC_S + 5]
    acc[14] += st[S_OSC_S + 4]
    acc[15] = max(acc[15], wmax)


@njit(cache=True, inline="always")
def _dump(acc, rec, row, count, t_s):
    for c in range(1, N_REC - 1):
        rec[row, c] = acc[c] / count
        acc[c] = 0.0
    rec[row, 0] = t_s
    rec[row, N_REC - 1] = acc[N_REC - 1]
    acc[N_REC - 1] = -np.inf


@njit(cache=True)
def run_full(y, p, x, st, cfg, t_hat, n_samples, n_steps, kappa, rcode, rprm, rtab_t,
             rtab_r, rec_every, rec, acc):
    """Carrier-resolved closed loop for ``n_samples`` drive-NCO cycles from time ``t_hat``.

    Parameters
    ----------
    y : numpy.ndarray
        Plant state (s, ṡ), shape (2n,), advanced in place [gap, gap per unit time].
    p : numpy.ndarray
        Packed model at zero rate (:mod:`beamgyro.numerics.packed`); its Ω̂_e and V_AC
        entries are overwritten every cycle.
    x : numpy.ndarray
        Loop vector of :func:`beamgyro.numerics.closed_loop.loop_cycle` (the ``X_*`` offsets).
    st, cfg : numpy.ndarray
        Electronics state and configuration (:func:`electronics`).
    t_hat : float
        Start time t̂ [nondimensional time].
    n_samples : int
        Drive-NCO cycles to run.
    n_steps : int
        DOP853 steps per cycle.
    kappa : float
        Seconds per unit of nondimensional time.
    rcode : int
        Rate-input kind (:mod:`beamgyro.gyro.inputs`).
    rprm : numpy.ndarray
        Rate-input parameters [deg/s, s, Hz].
    rtab_t, rtab_r : numpy.ndarray
        Tabulated rate input: times [s] and rates [deg/s] (CSV inputs).
    rec_every : int
        Samples per record row.
    rec : numpy.ndarray
        Record rows, shape (rows, N_REC), written in place.
    acc : numpy.ndarray
        The open block's sums, shape (N_REC + 1,) (``acc[N_REC]`` counts its samples).

    Returns
    -------
    tuple
        (status code, t̂ reached, samples done, rows written).
    """
    m = y.shape[0]
    K = np.empty((13, m))
    ynew = np.empty(m)
    ytmp = np.empty(m)
    dem = np.empty(N_DEMOD)
    rows = 0
    deg = cfg[C_DEG]
    mode = int(cfg[C_MODE])
    for k in range(n_samples):
        w = st[S_OSC_D]
        period = 2.0 * math.pi / w
        p[P_OM] = w
        p[P_VAC] = st[S_OSC_D + 2]
        rate = rate_value((t_hat + 0.5 * period) * kappa, rcode, rprm, rtab_t, rtab_r)
        x[X_RATE] = rate * deg
        v1 = st[S_OSC_D + 2]
        if mode == FM:  # forward whirl at θ, backward whirl at φ (module doc)
            v2 = st[S_OSC_S + 2]
            axes = cfg[C_FMAX] != 0.0  # or: drive axis at θ, sense axis at φ
            x[X_SC1] = 0.0
            x[X_SS1] = 0.0 if axes else cfg[C_KS] * v1
            x[X_SC2] = v2 if axes else 0.0
            x[X_SS2] = 0.0 if axes else -cfg[C_KS] * v2
            x[X_DC2] = 0.0 if axes else v2
            x[X_PH] = st[S_PHS]
            x[X_WS] = st[S_OSC_S]
        else:
            x[X_SC1] = st[S_U]
            x[X_SS1] = -st[S_U + 1]
            x[X_PH] = 0.0
            x[X_WS] = w
        flag = loop_cycle(y, p, x, n_steps, K, ynew, ytmp, dem)
        if flag != OK:
            return flag, t_hat, k, rows
        t_hat += period
        if mode == FM:
            st[S_PHS] = (st[S_PHS] + st[S_OSC_S] * period) % (2.0 * math.pi)
            zw1 = complex(dem[0], -dem[1])
            zv1 = complex(dem[2], -dem[3])
            zw2 = complex(dem[4], -dem[5])
            zv2 = complex(dem[6], -dem[7])
            if cfg[C_FMAX] != 0.0:
                zd = zw1
                zs = zv2
            else:
                zd = 0.5 * (zw1 + 1j * cfg[C_RHO] * zv1)
                zs = 0.5 * (zw2 - 1j * cfg[C_RHO] * zv2)
        else:
            zd = complex(dem[0], -dem[1])
            zs = complex(dem[2], -dem[3])
        electronics(period, zd, zs, st, cfg)
        _accumulate(acc, st, rate, zs, dem[8])
        acc[N_REC] += 1.0
        if acc[N_REC] >= rec_every:
            _dump(acc, rec, rows, acc[N_REC], t_hat * kappa)
            acc[N_REC] = 0.0
            rows += 1
    return OK, t_hat, n_samples, rows


@njit(cache=True)
def _invert(a, out):
    """out = a⁻¹ (small complex matrix, Gauss-Jordan with partial pivoting)."""
    n = a.shape[0]
    w = a.copy()
    for i in range(n):
        for j in range(n):
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(w[r, c]) > abs(w[piv, c]):
                piv = r
        if piv != c:
            for j in range(n):
                w[c, j], w[piv, j] = w[piv, j], w[c, j]
                out[c, j], out[piv, j] = out[piv, j], out[c, j]
        d = w[c, c]
        for j in range(n):
            w[c, j] /= d
            out[c, j] /= d
        for r in range(n):
            if r != c:
                f = w[r, c]
                for j in range(n):
                    w[r, j] -= f * w[c, j]
                    out[r, j] -= f * out[c, j]


@njit(cache=True)
def _slope(a, out, binv, kz, kdd, bd, vac, fs, nd, kap, gam, tmp):
    """out = B⁻¹ (f − Z a − N(a)) (complex envelope derivative)."""
    n = a.shape[0]
    zw = 0.0j
    for i in range(nd):
        zw += gam[i] * a[i]
    a2 = zw.real * zw.real + zw.imag * zw.imag
    fac = 2.0 * kap * a2 + kap * kap * a2 * a2
    for i in range(n):
        acc = bd[i] * vac + fs[i]
        for k in range(n):
            acc -= kz[i, k] * a[k]
        if i < nd and fac != 0.0:
            for k in range(nd):
                acc -= fac * kdd[i, k] * a[k]
        tmp[i] = acc
    for i in range(n):
        acc = 0.0j
        for k in range(n):
            acc += binv[i, k] * tmp[k]
        out[i] = acc


@njit(cache=True)
def run_envelope(a, mass, damp, stiff, gyro, k2, bd, bs, gam, chi, nd, kap, sig_th, st, cfg,
                 t_hat, n_samples, dt, kappa, rcode, rprm, rtab_t, rtab_r, rec_every, rec,
                 acc, thermal, elec, w0, edge, edge0):
    """Envelope closed loop for ``n_samples`` steps of dt̂ from ``t_hat`` (module doc).

    Parameters
    ----------
    a : numpy.ndarray
        Complex envelope a (s = s₀ + Re(a e^{iθ})), shape (n,), advanced in place [gap].
    mass, damp, stiff, gyro, k2 : numpy.ndarray
        Matrices of the linearisation, shape (n, n): M, C, the tangent K, G and K₂ (the
        rate-squared stiffness).
    bd, bs : numpy.ndarray
        First-harmonic generalized force per volt of the drive and sense electrodes, (n,).
    gam, chi : numpy.ndarray
        Read-outs γ̃ and χ̃ of the drive and sense body-centre deflections, shape (n,).
    nd : int
        Number of drive coordinates.
    kap : float
        Backbone coefficient κ (ω = ω_q(1 + κA²)).
    sig_th : numpy.ndarray
        Thermal-force increment scale √(4θC dt̂), shape (n,).
    st, cfg : numpy.ndarray
        Electronics state and configuration (:func:`electronics`).
    t_hat : float
        Start time t̂ [nondimensional time].
    n_samples : int
        Steps to run.
    dt : float
        Step dt̂ [nondimensional time].
    kappa : float
        Seconds per unit of nondimensional time.
    rcode : int
        Rate-input kind (:mod:`beamgyro.gyro.inputs`).
    rprm : numpy.ndarray
        Rate-input parameters [deg/s, s, Hz].
    rtab_t, rtab_r : numpy.ndarray
        Tabulated rate input: times [s] and rates [deg/s] (CSV inputs).
    rec_every : int
        Steps per record row.
    rec : numpy.ndarray
        Record rows, shape (rows, N_REC), written in place.
    acc : numpy.ndarray
        The open block's sums, shape (N_REC + 1,) (``acc[N_REC]`` counts its samples).
    thermal : numpy.ndarray
        Standard-normal thermal draws, shape (n_samples, 2n).
    elec : numpy.ndarray
        Scaled electronics noise of the sense demodulator, shape (n_samples, 2) [gap].
    w0 : float
        Static body-centre deflection w_c of the drive [gap].
    edge : numpy.ndarray
        Coefficients of the body's far edge, drive then sense, shape (n,)
        (:attr:`beamgyro.rom.reduced.ReducedOrderModel.edge_factors`).
    edge0 : numpy.ndarray
        Static edge deflections (w_edge, v_edge) [gap]; the run stops with the contact code
        when the static edge deflection plus the modulus of the edge envelope (e_q·a or
        e_p·a) reaches the gap (:mod:`beamgyro.structure.contact`).

    Returns
    -------
    tuple
        (status code, t̂ reached, samples done, rows written).
    """
    n = a.shape[0]
    binv = np.empty((n, n), dtype=np.complex128)
    bmat = np.empty((n, n), dtype=np.complex128)
    kz = np.empty((n, n), dtype=np.complex128)
    kdd = np.zeros((n, n), dtype=np.complex128)
    for i in range(nd):
        for k in range(nd):
            kdd[i, k] = stiff[i, k]
    k1 = np.empty(n, dtype=np.complex128)
    k2s = np.empty(n, dtype=np.complex128)
    k3 = np.empty(n, dtype=np.complex128)
    k4 = np.empty(n, dtype=np.complex128)
    at = np.empty(n, dtype=np.complex128)
    fs = np.zeros(n, dtype=np.complex128)
    tmp = np.empty(n, dtype=np.complex128)
    rows = 0
    deg = cfg[C_DEG]
    mode = int(cfg[C_MODE])
    dphi = st[S_PHS]  # FM: sense NCO phase relative to the drive NCO
    w_b, om_b = -1.0, 0.0
    for k in range(n_samples):
        w = st[S_OSC_D]
        rate = rate_value((t_hat + 0.5 * dt) * kappa, rcode, rprm, rtab_t, rtab_r)
        om = rate * deg
        for i in range(n):
            for j in range(n):
                ce = damp[i, j] + om * gyro[i, j]
                kz[i, j] = complex(stiff[i, j] + om * om * k2[i, j] - w * w * mass[i, j],
                                   w * ce)
        # B = 2iωM + C_e maps forces to ȧ: refreshed when ω moved by 1e-7 or the rate changed
        # (Z = K_e − ω²M + iωC_e is exact every step: the steady state is the linear one).
        # Its diagonal places each mode's pole exactly, B_ii = Z_ii/(c_ii/(2m_ii) − iΔ_i),
        # Δ_i = ω_i − ω, ω_i = √(k_ii/m_ii): 2iωm_ii + c_ii to first order in Δ_i, exact for a
        # mode far from the carrier (first-order averaging alone misplaces it by Δ²/(2ω), and
        # 2ωm(ω_i − ω) in Z instead would scale its static gain by 2ω/(ω_i + ω))
        if abs(w - w_b) > 1e-7 * w or om != om_b:
            w_b, om_b = w, om
            for i in range(n):
                for j in range(n):
                    bmat[i, j] = complex(damp[i, j] + om * gyro[i, j], 2.0 * w * mass[i, j])
                kd = stiff[i, i] + om * om * k2[i, i]
                den = complex(0.5 * (damp[i, i] + om * gyro[i, i]) / mass[i, i],
                              -(math.sqrt(kd / mass[i, i]) - w)) if kd > 0.0 else 0.0j
                if abs(den) > 0.0:
                    bmat[i, i] = kz[i, i] / den
            if n == 2:
                det = bmat[0, 0] * bmat[1, 1] - bmat[0, 1] * bmat[1, 0]
                binv[0, 0] = bmat[1, 1] / det
                binv[1, 1] = bmat[0, 0] / det
                binv[0, 1] = -bmat[0, 1] / det
                binv[1, 0] = -bmat[1, 0] / det
            else:
                _invert(bmat, binv)
        vac = complex(st[S_OSC_D + 2], 0.0)
        if mode == FM:  # whirl-mode forces (module doc), the backward one at Δφ
            ph = dphi + 0.5 * (st[S_OSC_S] - w) * dt
            e2 = complex(math.cos(ph), math.sin(ph))
            v2 = st[S_OSC_S + 2]
            if cfg[C_FMAX] != 0.0:
                u = v2 * e2
            else:
                u = cfg[C_KS] * (-1j * vac + 1j * v2 * e2)
                vac = vac + v2 * e2
        else:
            u = complex(st[S_U], st[S_U + 1])
        for i in range(n):
            fs[i] = bs[i] * u
        if thermal.shape[0] > 0:  # the thermal force held over the step (module doc)
            for i in range(n):
                fs[i] += sig_th[i] / dt * complex(thermal[k, 2 * i], thermal[k, 2 * i + 1])
        _slope(a, k1, binv, kz, kdd, bd, vac, fs, nd, kap, gam, tmp)
        for i in range(n):
            at[i] = a[i] + 0.5 * dt * k1[i]
        _slope(at, k2s, binv, kz, kdd, bd, vac, fs, nd, kap, gam, tmp)
        for i in range(n):
            at[i] = a[i] + 0.5 * dt * k2s[i]
        _slope(at, k3, binv, kz, kdd, bd, vac, fs, nd, kap, gam, tmp)
        for i in range(n):
            at[i] = a[i] + dt * k3[i]
        _slope(at, k4, binv, kz, kdd, bd, vac, fs, nd, kap, gam, tmp)
        for i in range(n):
            a[i] += dt / 6.0 * (k1[i] + 2.0 * k2s[i] + 2.0 * k3[i] + k4[i])
        t_hat += dt
        zd = 0.0j
        zs = 0.0j
        for i in range(nd):
            zd += gam[i] * a[i]
        for j in range(nd, n):
            zs += chi[j - nd] * a[j]
        if not (math.isfinite(zd.real) and math.isfinite(zd.imag) and math.isfinite(zs.real)
                and math.isfinite(zs.imag)):
            return NONFINITE, t_hat, k, rows
        ze = 0.0j
        for i in range(nd):
            ze += edge[i] * a[i]
        if edge0[0] + abs(ze) >= 1.0:
            return DRIVE_CONTACT, t_hat, k, rows
        ze = 0.0j
        for j in range(nd, n):
            ze += edge[j] * a[j]
        if edge0[1] + abs(ze) >= 1.0:
            return SENSE_CONTACT, t_hat, k, rows
        if elec.shape[0] > 0:
            zs += complex(elec[k, 0], -elec[k, 1])
        wmax = w0 + abs(zd)
        if mode == FM:
            dphi = (dphi + (st[S_OSC_S] - w) * dt) % (2.0 * math.pi)
            e2 = complex(math.cos(dphi), -math.sin(dphi))
            if cfg[C_FMAX] != 0.0:
                zs = zs * e2
            else:
                zw, zv = zd, zs
                zd = 0.5 * (zw + 1j * cfg[C_RHO] * zv)
                zs = 0.5 * (zw - 1j * cfg[C_RHO] * zv) * e2
        electronics(dt, zd, zs, st, cfg)
        _accumulate(acc, st, rate, zs, wmax)
        acc[N_REC] += 1.0
        if acc[N_REC] >= rec_every:
            _dump(acc, rec, rows, acc[N_REC], t_hat * kappa)
            acc[N_REC] = 0.0
            rows += 1
    st[S_PHS] = dphi
    return OK, t_hat, n_samples, rows
