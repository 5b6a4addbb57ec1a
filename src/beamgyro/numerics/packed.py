"""The one packed-model format of the compiled kernels and the compiled equations of motion.

Every compiled kernel (shooting, time simulation and basins, noise; the closed-loop gyroscope
to come) receives the reduced-order model as ONE flat ``float64`` vector ``p`` laid out by
:data:`SCALARS`, :data:`ARRAYS` and :data:`TRAILER` below (a flat vector, not a tuple of
arrays: numba passes it about ten times faster). :func:`pack` is the only place that builds it,
:func:`unpack` reads it back; the compiled accessors use the ``P_*`` indices and the ``o_*``
offsets that follow from the same tables (the tests check the correspondence).

The equations (thesis eqs. 5.3-5.6, re-derived in :mod:`beamgyro.rom.derive`; Python reference
:meth:`beamgyro.rom.model.ReducedOrderModel.rhs`) are

    s̈ = M⁻¹ (f_rate + f_el(s, t̂) − C_eff ṡ − K_eff s),   C_eff = C + Ω̂ G,  K_eff = K + K_Ω(Ω̂),

with the exact parallel-plate force at the body centre (the one formula, compiled here once;
the Python one is :meth:`ReducedOrderModel.electrostatic_force`)

    f_el,q = β_w V_w² γ / (1 − w_c)²,
    f_el,p = (β_v V_v² / (1 − v_c)² + λ̂ β_w V_w² / (1 − w_c)²) χ,
    V_w² = V_DC² + 2 V_DC V_AC cos θ + k₂ V_AC² cos² θ,   θ = Ω̂_e t̂,

k₂ = 1 the exact model, 0 the thesis' chapter-5 reading without the V_AC² term. w_c = γ·q,
v_c = χ·p are the body-centre deflections (gap fractions); at w_c or v_c ≥ 1 the force is
singular (the right-hand sides return the contact code). Contact itself is the packed contact
point (the ``contact`` block: the body's far edge, :mod:`beamgyro.contact`) reaching the
packed ``contact_threshold``, checked by the drivers (:mod:`beamgyro.numerics.integrate`,
:mod:`beamgyro.numerics.closed_loop`).
Imperfections (:mod:`beamgyro.rom.imperfections`): the coupling damping and stiffness are
inside the ``damping`` and ``stiffness`` blocks (full n × n matrices), the drive-force leak λ̂
is the trailer entry ``drive_force_leak`` (0: the perfect device, the same arithmetic).

Two time variables are offered: :func:`rhs` in nondimensional time t̂ (simulation, basins) and
:func:`phase_derivative` in the forcing phase τ = Ω̂_e t̂ ∈ [0, 2π] (shooting: fixed period),
optionally with the variational equations Φ' = (∂g/∂x) Φ and one parameter sensitivity
(:func:`phase_rhs` / :func:`phase_variational` are its two forms as plain functions).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from .status import DRIVE_CONTACT, OK, SENSE_CONTACT

__all__ = [
    "ARRAYS",
    "P_HEAD",
    "P_LEAK",
    "SCALARS",
    "TRAILER",
    "centre",
    "centre_about",
    "contact_point",
    "contact_point_about",
    "drive_voltage_squared",
    "pack",
    "phase_derivative",
    "phase_rhs",
    "phase_variational",
    "plate_force",
    "rhs",
    "unpack",
    "with_forcing",
]

# -- the specification ------------------------------------------------------------------------
SCALARS = ("n", "n_drive", "beta_drive", "beta_sense", "drive_dc", "drive_ac", "sense_dc",
           "omega_e", "ac_squared")
"""Header entries, in order (counts and flags stored as floats)."""
ARRAYS = (("minv", "n*n"), ("damping", "n*n"), ("stiffness", "n*n"), ("rate_force", "n"),
          ("gamma", "n_drive"), ("chi", "n-n_drive"), ("minv_stiffness", "n*n"),
          ("minv_damping", "n*n"), ("minv_rate_force", "n"), ("minv_gamma", "n"),
          ("minv_chi", "n"), ("contact", "n"))
"""Blocks after the header, in order: M⁻¹, C_eff = C + Ω̂G, K_eff = K + K_Ω (row-major),
f_rate, γ, χ (γ and χ contiguous: the body-centre factors of all n coordinates), then the
same premultiplied by M⁻¹ for the first-order form: M⁻¹K_eff, M⁻¹C_eff, M⁻¹f_rate,
M⁻¹[γ; λ̂χ] (the generalized direction of the drive electrode force, leak included),
M⁻¹[0; χ], and last the coefficients of the contact point (drive then sense): the body's far
edge e_i = ψ_i(1) + 2ê ψ_i'(1) (:mod:`beamgyro.contact`), or γ, χ for the centre criterion.
Last, it leaves every offset before it where it was."""
TRAILER = ("drive_force_leak", "contact_threshold", "sensitivity")
"""Entries after the blocks (index −3, −2, −1): the drive-force leak λ̂ (the sense forces get
λ̂ β_w V_w² χ/(1 − w_c)²; read by the time form and the noise kernel, the phase form has it in
M⁻¹[γ; λ̂χ]), the gap fraction at which the fixed-step driver reports contact, and the parameter
of the variational sensitivity (0 = Ω̂_e, 1 = V_AC). Trailing, they leave the header and the
blocks where they were before they existed."""

P_N, P_ND, P_BW, P_BV, P_VDC, P_VAC, P_VV, P_OM, P_K2 = range(9)
P_HEAD = len(SCALARS)
P_LEAK, P_THR, P_SENS = -3, -2, -1


def _sizes(n: int, nd: int) -> dict[str, int]:
    env = {"n": n, "n_drive": nd}
    return {name: int(eval(size, {}, env)) for name, size in ARRAYS}  # noqa: S307 (own table)


@njit(cache=True, inline="always")
def o_minv(n):
    return P_HEAD


@njit(cache=True, inline="always")
def o_damping(n):
    return P_HEAD + n * n


@njit(cache=True, inline="always")
def o_stiffness(n):
    return P_HEAD + 2 * n * n


@njit(cache=True, inline="always")
def o_force(n):
    return P_HEAD + 3 * n * n


@njit(cache=True, inline="always")
def o_gamma(n):
    return P_HEAD + 3 * n * n + n


@njit(cache=True, inline="always")
def o_contact(n):
    """Offset of the contact-point coefficients (the last block)."""
    return P_HEAD + 5 * n * n + 5 * n


@njit(cache=True, inline="always")
def o_first_order(n):
    """Offset of M⁻¹K_eff; M⁻¹C_eff, M⁻¹f_rate, M⁻¹[γ;0], M⁻¹[0;χ] follow."""
    return P_HEAD + 3 * n * n + 2 * n


# -- Python side ------------------------------------------------------------------------------
def pack(rom: Any, omega_e: float, *, drive_ac: float | None = None, ac_squared: bool = True,
         contact_threshold: float = 1.0, sensitivity: int = 0,
         contact: str = "edge") -> np.ndarray:
    """The packed vector of ``rom`` (a :class:`~beamgyro.rom.model.ReducedOrderModel`).

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point (DC voltages, rate, damping).
    omega_e : float
        Nondimensional forcing frequency Ω̂_e.
    drive_ac : float, optional
        AC drive amplitude V_AC [V] (default: the model's).
    ac_squared : bool, optional
        Keep the V_AC² cos² θ part of V_w² (exact model).
    contact_threshold : float, optional
        Gap fraction of the contact point at which the integrators report contact (1: the
        body edge touches the electrode).
    sensitivity : int, optional
        Parameter of the variational sensitivity (0: Ω̂_e, 1: V_AC).
    contact : {"edge", "centre"}, optional
        The contact point (:meth:`ReducedOrderModel.contact_factors`): the body's far edge
        (the one criterion, :mod:`beamgyro.contact`) or its centre (thesis chapter 5).

    Returns
    -------
    ndarray
        The contiguous float64 vector: the :data:`SCALARS` header, the :data:`ARRAYS` blocks
        (row-major) and the :data:`TRAILER`.
    """
    cf = rom.coefficients
    values = {
        "n": rom.n_dof, "n_drive": rom.n_drive, "beta_drive": cf["beta_drive"],
        "beta_sense": cf["beta_sense"], "drive_dc": rom.drive_dc,
        "drive_ac": rom.drive_ac if drive_ac is None else drive_ac, "sense_dc": rom.sense_dc,
        "omega_e": omega_e, "ac_squared": 1.0 if ac_squared else 0.0,
        "contact_threshold": contact_threshold, "sensitivity": sensitivity,
        "drive_force_leak": float(getattr(rom, "drive_force_leak", 0.0)),
    }
    minv = np.linalg.inv(rom.mass)
    n, nd = rom.n_dof, rom.n_drive
    damping = rom.damping + rom.rate_hat * rom.gyroscopic
    stiffness = rom.rate_stiffness()
    rate_force = rom.rate_force()
    e_gamma = np.zeros(n)
    e_gamma[:nd] = rom.gamma
    if values["drive_force_leak"]:
        e_gamma[nd:] = values["drive_force_leak"] * rom.chi
    e_chi = np.zeros(n)
    e_chi[nd:] = rom.chi
    blocks = {
        "minv": minv, "damping": damping, "stiffness": stiffness, "rate_force": rate_force,
        "gamma": rom.gamma, "chi": rom.chi, "minv_stiffness": minv @ stiffness,
        "minv_damping": minv @ damping, "minv_rate_force": minv @ rate_force,
        "minv_gamma": minv @ e_gamma, "minv_chi": minv @ e_chi,
        "contact": np.concatenate(rom.contact_factors(contact)),
    }
    sizes = _sizes(rom.n_dof, rom.n_drive)
    parts = [np.array([float(values[k]) for k in SCALARS])]
    for name, _ in ARRAYS:
        block = np.asarray(blocks[name], dtype=float).ravel()
        if block.size != sizes[name]:
            raise ValueError(f"packed block {name}: {block.size} values, expected {sizes[name]}")
        parts.append(block)
    parts.append(np.array([float(values[k]) for k in TRAILER]))
    return np.ascontiguousarray(np.concatenate(parts))


def unpack(p: np.ndarray) -> dict[str, Any]:
    """The packed vector as a dict of header scalars and (reshaped) blocks.

    Parameters
    ----------
    p : ndarray
        A packed model (:func:`pack`).

    Returns
    -------
    dict
        The :data:`SCALARS` and :data:`TRAILER` entries as floats and the :data:`ARRAYS` blocks
        as arrays ((n, n) for the matrices).

    Raises
    ------
    ValueError
        When the length of ``p`` does not match its layout.
    """
    p = np.asarray(p, dtype=float)
    n, nd = int(p[P_N]), int(p[P_ND])
    out: dict[str, Any] = {k: float(p[i]) for i, k in enumerate(SCALARS)}
    off = P_HEAD
    for name, size in _sizes(n, nd).items():
        block = p[off:off + size].copy()
        out[name] = block.reshape(n, n) if dict(ARRAYS)[name] == "n*n" else block
        off += size
    for k in TRAILER:
        out[k] = float(p[off])
        off += 1
    if off != p.size:
        raise ValueError(f"packed model has {p.size} values, the layout {off}")
    return out


def with_forcing(p: np.ndarray, *, omega_e: float | None = None, drive_ac: float | None = None,
                 ac_squared: bool | None = None,
                 contact_threshold: float | None = None,
                 sensitivity: int | None = None) -> np.ndarray:
    """A copy of ``p`` with other forcing (cheap: the matrices are reused).

    Parameters
    ----------
    p : ndarray
        A packed model (:func:`pack`).
    omega_e : float, optional
        New nondimensional forcing frequency Ω̂_e (None: unchanged, as for every keyword).
    drive_ac : float, optional
        New AC drive amplitude V_AC [V].
    ac_squared : bool, optional
        Keep (True) or drop the V_AC² cos² θ term.
    contact_threshold : float, optional
        New contact threshold of the fixed-step integrator [gap fraction].
    sensitivity : int, optional
        New sensitivity parameter (0: Ω̂_e, 1: V_AC).

    Returns
    -------
    ndarray
        The modified copy.
    """
    q = p.copy()
    if omega_e is not None:
        q[P_OM] = omega_e
    if drive_ac is not None:
        q[P_VAC] = drive_ac
    if ac_squared is not None:
        q[P_K2] = 1.0 if ac_squared else 0.0
    if contact_threshold is not None:
        q[P_THR] = contact_threshold
    if sensitivity is not None:
        q[P_SENS] = sensitivity
    return q


# -- compiled building blocks -----------------------------------------------------------------
_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, inline="always")
def plate_force(beta: float, voltage_squared: float, deflection: float) -> float:
    """Parallel-plate force factor β V² / (1 − x)² at centre deflection x (gap fraction).

    Parameters
    ----------
    beta : float
        Electrostatic coefficient β_w or β_v (nondimensional).
    voltage_squared : float
        The squared voltage V² [V²].
    deflection : float
        Centre deflection x = w_c or v_c [gap fraction].

    Returns
    -------
    float
        β V² / (1 − x)² (multiplied by γ or χ it is the modal force).
    """
    gap = 1.0 - deflection
    return beta * voltage_squared / (gap * gap)


@njit(cache=True, inline="always")
def drive_voltage_squared(vdc: float, vac: float, cos_phase: float, ac_squared: float) -> float:
    """V_w² for V_w = V_DC + V_AC cos θ; ``ac_squared`` = 1 keeps the V_AC² cos² θ term.

    Parameters
    ----------
    vdc : float
        DC drive voltage V_DC [V].
    vac : float
        AC drive amplitude V_AC [V].
    cos_phase : float
        The value cos θ of the forcing phase.
    ac_squared : float
        Factor k₂ of the V_AC² cos² θ term (1: exact, 0: dropped).

    Returns
    -------
    float
        V_DC² + 2 V_DC V_AC cos θ + k₂ V_AC² cos² θ [V²].
    """
    vac_cs = vac * cos_phase
    return vdc * vdc + 2.0 * vdc * vac_cs + ac_squared * vac_cs * vac_cs


@njit(cache=True, inline="always")
def centre(y, p):
    """(w_c, v_c) of a state whose first n entries are s = (q, p).

    Parameters
    ----------
    y : ndarray, shape (≥ n,)
        A state whose first n entries are the modal coordinates s.
    p : ndarray
        Packed model (γ, χ).

    Returns
    -------
    wc, vc : float
        Body-centre deflections w_c = γ·q and v_c = χ·p [gap fractions].
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_g = o_gamma(n)
    wc = 0.0
    for i in range(nd):
        wc += p[o_g + i] * y[i]
    vc = 0.0
    for j in range(nd, n):
        vc += p[o_g + j] * y[j]
    return wc, vc


@njit(cache=True, inline="always")
def contact_point(y, p):
    """(w_k, v_k): deflections of the contact point of a state whose first n entries are s.

    The point is the body's far edge (:mod:`beamgyro.contact`) or, for a model packed with
    ``contact="centre"``, its centre; contact is w_k or v_k reaching the packed
    ``contact_threshold``.

    Parameters
    ----------
    y : ndarray, shape (≥ n,)
        A state whose first n entries are the modal coordinates s.
    p : ndarray
        Packed model (its ``contact`` block).

    Returns
    -------
    wk, vk : float
        Drive and sense deflections of the contact point [gap fractions].
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_c = o_contact(n)
    wk = 0.0
    for i in range(nd):
        wk += p[o_c + i] * y[i]
    vk = 0.0
    for j in range(nd, n):
        vk += p[o_c + j] * y[j]
    return wk, vk


@njit(cache=True, inline="always")
def contact_point_about(y, s0, p):
    """(w_k, v_k) of the contact point of s = s0 + y (:func:`contact_point`).

    Parameters
    ----------
    y : ndarray, shape (≥ n,)
        Deviation from ``s0`` (first n entries used).
    s0 : ndarray, shape (n,)
        Static equilibrium s_s.
    p : ndarray
        Packed model (its ``contact`` block).

    Returns
    -------
    wk, vk : float
        Drive and sense deflections of the contact point of s0 + y [gap fractions].
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_c = o_contact(n)
    wk = 0.0
    for i in range(nd):
        wk += p[o_c + i] * (s0[i] + y[i])
    vk = 0.0
    for j in range(nd, n):
        vk += p[o_c + j] * (s0[j] + y[j])
    return wk, vk


@njit(cache=True, inline="always")
def centre_about(y, s0, p):
    """(w_c, v_c) of s = s0 + y (a state measured from the static equilibrium s0).

    Parameters
    ----------
    y : ndarray, shape (≥ n,)
        Deviation from ``s0`` (first n entries used).
    s0 : ndarray, shape (n,)
        Static equilibrium s_s.
    p : ndarray
        Packed model (γ, χ).

    Returns
    -------
    wc, vc : float
        Body-centre deflections of s0 + y [gap fractions].
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    o_g = o_gamma(n)
    wc = 0.0
    for i in range(nd):
        wc += p[o_g + i] * (s0[i] + y[i])
    vc = 0.0
    for j in range(nd, n):
        vc += p[o_g + j] * (s0[j] + y[j])
    return wc, vc


@njit(cache=True, fastmath=_FM, inline="always")
def rhs(t, y, out, row, p):
    """Time derivative dy/dt̂ of y = (s, ṡ) into ``out[row]``.

    Parameters
    ----------
    t : float
        Nondimensional time t̂ (forcing phase θ = Ω̂_e t̂).
    y : ndarray, shape (2n,)
        State (s, ṡ).
    out : ndarray, shape (rows, 2n)
        Receives the derivative in row ``row`` (e.g. a stage row of the Runge-Kutta scratch).
    row : int
        Row of ``out`` written.
    p : ndarray
        Packed model.

    Returns
    -------
    int
        OK, or the contact code (``DRIVE_CONTACT``, ``SENSE_CONTACT``) at the gap (``out`` not
        written then).
    """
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
            return DRIVE_CONTACT
        if vc >= 1.0:
            return SENSE_CONTACT
        cs = np.cos(p[P_OM] * t)
        vdc = p[P_VDC]
        vac = p[P_VAC]
        aw = plate_force(p[P_BW], drive_voltage_squared(vdc, vac, cs, p[P_K2]), wc)
        fw = aw * p[o_g]
        leak = p[p.shape[0] + P_LEAK]
        if leak == 0.0:
            fv = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc) * p[o_g + 1]
        else:
            fv = (plate_force(p[P_BV], p[P_VV] * p[P_VV], vc) + leak * aw) * p[o_g + 1]
        f0 = (p[o_f] + fw - p[o_dg] * y[2] - p[o_dg + 1] * y[3] - p[o_k] * y[0]
              - p[o_k + 1] * y[1])
        f1 = (p[o_f + 1] + fv - p[o_dg + 2] * y[2] - p[o_dg + 3] * y[3] - p[o_k + 2] * y[0]
              - p[o_k + 3] * y[1])
        out[row, 0] = y[2]
        out[row, 1] = y[3]
        out[row, 2] = p[P_HEAD] * f0 + p[P_HEAD + 1] * f1
        out[row, 3] = p[P_HEAD + 2] * f0 + p[P_HEAD + 3] * f1
        return OK
    wc = 0.0
    for i in range(nd):
        wc += p[o_g + i] * y[i]
    vc = 0.0
    for j in range(nd, n):
        vc += p[o_g + j] * y[j]
    if wc >= 1.0:
        return DRIVE_CONTACT
    if vc >= 1.0:
        return SENSE_CONTACT
    cs = np.cos(p[P_OM] * t)
    vdc = p[P_VDC]
    vac = p[P_VAC]
    fw = plate_force(p[P_BW], drive_voltage_squared(vdc, vac, cs, p[P_K2]), wc)
    fv = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc)
    leak = p[p.shape[0] + P_LEAK]
    if leak != 0.0:
        fv += leak * fw
    for i in range(n):
        out[row, i] = y[n + i]
        out[row, n + i] = 0.0
    for k in range(n):
        force = p[o_f + k] + (fw if k < nd else fv) * p[o_g + k]
        for j in range(n):
            force -= p[o_dg + k * n + j] * y[n + j] + p[o_k + k * n + j] * y[j]
        for i in range(n):
            out[row, n + i] += p[P_HEAD + i * n + k] * force
    return OK


@njit(cache=True, fastmath=_FM, inline="always")
def phase_derivative(tau, y, out, row, p, variational):
    """Phase derivative dy/dτ (τ = Ω̂_e t̂) of the augmented state y = (x, Φ row-major, S).

    x = (s, ṡ) with ṡ = ds/dt̂; dx/dτ = g = f(x, τ)/Ω̂_e. With ``variational`` also
    Φ' = (1/Ω̂_e) A Φ, A = [[0, I], [−M⁻¹K_eff + k_w M⁻¹γ̃ γ̃ᵀ + k_v M⁻¹χ̃ χ̃ᵀ, −M⁻¹C_eff]]
    (k_w = ∂(β_w V_w²/(1 − w_c)²)/∂w_c, γ̃ = [γ; 0], χ̃ = [0; χ]), and S' = (1/Ω̂_e) A S + ∂g/∂p
    for the packed ``sensitivity`` parameter: Ω̂_e (0: ∂g/∂Ω̂_e = −g/Ω̂_e) or V_AC (1). Uses
    the premultiplied (first-order) blocks.

    Parameters
    ----------
    tau : float
        Forcing phase τ.
    y : ndarray
        Augmented state: (2n,) x alone, or (2n + 4n² + 2n,) (x, Φ, S) with ``variational``.
    out : ndarray
        Receives dy/dτ in row ``row``.
    row : int
        Row of ``out`` written.
    p : ndarray
        Packed model (its ``sensitivity`` trailer entry selects the parameter of S).
    variational : bool
        Also the variational equations and the parameter sensitivity.

    Returns
    -------
    int
        OK or the contact code.
    """
    n = int(p[P_N])
    nd = int(p[P_ND])
    nn = 2 * n
    o_mk = o_first_order(n)
    o_mc = o_mk + n * n
    o_mf = o_mc + n * n
    o_mg = o_mf + n
    o_mh = o_mg + n
    inv = 1.0 / p[P_OM]
    wc, vc = centre(y, p)
    dw = 1.0 - wc
    dv = 1.0 - vc
    if dw <= 0.0:
        return DRIVE_CONTACT
    if dv <= 0.0:
        return SENSE_CONTACT
    cs = math.cos(tau)
    vdc = p[P_VDC]
    vac = p[P_VAC]
    aw = plate_force(p[P_BW], drive_voltage_squared(vdc, vac, cs, p[P_K2]), wc)
    av = plate_force(p[P_BV], p[P_VV] * p[P_VV], vc)
    for i in range(n):
        out[row, i] = y[n + i] * inv
        acc = p[o_mf + i] + aw * p[o_mg + i] + av * p[o_mh + i]
        for k in range(n):
            acc -= p[o_mk + i * n + k] * y[k] + p[o_mc + i * n + k] * y[n + k]
        out[row, n + i] = acc * inv
    if not variational:
        return OK
    o_g = o_gamma(n)
    kw = 2.0 * aw / dw  # ∂(aw)/∂w_c
    kv = 2.0 * av / dv
    off = nn
    soff = nn + nn * nn
    for c in range(nn):
        gw = 0.0
        for i in range(nd):
            gw += p[o_g + i] * y[off + i * nn + c]
        gv = 0.0
        for j in range(nd, n):
            gv += p[o_g + j] * y[off + j * nn + c]
        for i in range(n):
            out[row, off + i * nn + c] = y[off + (n + i) * nn + c] * inv
            acc = kw * p[o_mg + i] * gw + kv * p[o_mh + i] * gv
            for k in range(n):
                acc -= (p[o_mk + i * n + k] * y[off + k * nn + c]
                        + p[o_mc + i * n + k] * y[off + (n + k) * nn + c])
            out[row, off + (n + i) * nn + c] = acc * inv
    gw = 0.0
    for i in range(nd):
        gw += p[o_g + i] * y[soff + i]
    gv = 0.0
    for j in range(nd, n):
        gv += p[o_g + j] * y[soff + j]
    for i in range(n):
        out[row, soff + i] = y[soff + n + i] * inv
        acc = kw * p[o_mg + i] * gw + kv * p[o_mh + i] * gv
        for k in range(n):
            acc -= p[o_mk + i * n + k] * y[soff + k] + p[o_mc + i * n + k] * y[soff + n + k]
        out[row, soff + n + i] = acc * inv
    if p[p.shape[0] + P_SENS] == 0.0:  # p = Ω̂_e: ∂g/∂Ω̂_e = −g/Ω̂_e
        for i in range(nn):
            out[row, soff + i] -= out[row, i] * inv
    else:  # p = V_AC: ∂g/∂V_AC = (0, M⁻¹γ̃ ∂(aw)/∂V_AC)/Ω̂_e
        daw = p[P_BW] * (2.0 * vdc * cs + 2.0 * p[P_K2] * vac * cs * cs) / (dw * dw)
        for i in range(n):
            out[row, soff + n + i] += daw * p[o_mg + i] * inv
    return OK


@njit(cache=True, fastmath=_FM)
def phase_rhs(tau, y, out, row, p):
    """Phase derivative dx/dτ of the state x = (s, ṡ) alone into ``out[row]``.

    See :func:`phase_variational` and :func:`phase_derivative`.

    Parameters
    ----------
    tau : float
        Forcing phase τ.
    y : ndarray, shape (2n,)
        State x = (s, ṡ).
    out : ndarray
        Receives dx/dτ in row ``row``.
    row : int
        Row of ``out`` written.
    p : ndarray
        Packed model.

    Returns
    -------
    int
        OK or the contact code.
    """
    return phase_derivative(tau, y, out, row, p, False)


@njit(cache=True, fastmath=_FM)
def phase_variational(tau, y, out, row, p):
    """Phase derivative dy/dτ of y = (x, Φ, S) into ``out[row]``.

    The state, the variational equations and the parameter sensitivity (see the module doc and
    :func:`phase_derivative`).

    Parameters
    ----------
    tau : float
        Forcing phase τ.
    y : ndarray, shape (2n + 4n² + 2n,)
        Augmented state (x, Φ row-major, S).
    out : ndarray
        Receives dy/dτ in row ``row``.
    row : int
        Row of ``out`` written.
    p : ndarray
        Packed model.

    Returns
    -------
    int
        OK or the contact code.
    """
    return phase_derivative(tau, y, out, row, p, True)
