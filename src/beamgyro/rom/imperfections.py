"""Fabrication imperfections of the drive/sense pair as ROM coupling terms (docs/imperfections.md).

The device's ``[imperfections]`` table (:class:`beamgyro.device.Imperfections`) enters the
reduced-order model as three additive terms, all zero for the perfect device:

* a coupling damping matrix C_c and a coupling stiffness matrix K_c (n × n, off-diagonal
  drive/sense blocks only), added to the ROM's damping and stiffness;
* the drive-force leak λ̂: the sense coordinates feel λ̂ times the drive electrode force
  factor, f_el,p += λ̂ β_w V_w² χ / (1 − w_c)².

Nondimensional form. The q equations are the Lagrange equations of the Lagrangian divided by
E₀ = E I_w g_w² / L³ and the p equations are further divided by r² (r = g_v / g_w; see
:mod:`beamgyro.rom.derive`). A symmetric dimensional coupling k_qp Q P between the physical
modal amplitudes Q = g_w q, P = g_v p therefore appears as K_c[q, p] = r κ and K_c[p, q] = κ / r
with κ = k_qp g_w² / E₀ / r; for k_qp = ζ_k √(k_q k_p) this is κ = ζ_k √(K_qq K_pp) with the
nondimensional diagonal entries (likewise for damping). The leak of a physical force F_y = λ F_z
at the body centre is λ̂ = λ / r.

Sidewall skew. A parallelogram section (top and bottom edges of width a along y, height b along
z, sidewalls at angle θ to z: y ∈ [−a/2 + z tan θ, a/2 + z tan θ]) keeps its area and I_yy =
a b³ / 12 = I_w, and has the product of inertia I_yz = ∫ y z dA = tan θ · a b³ / 12. The bending
strain energy U = ½ ∫ E (I_zz v''² + 2 I_yz v'' w'' + I_yy w''²) dx gives, with the assumed
modes, K_c[q_i, p_j] = r tan θ Π''_ij and K_c[p_j, q_i] = tan θ Π''_ij / r, Π''_ij = ∫₀¹ ψ_i''
φ_j'' dx̂ (I_yz / I_w = tan θ). The O(θ²) change of I_zz is neglected.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro.device import DeviceError
from beamgyro.structure.modes import ModeShape, gauss_legendre

__all__ = [
    "coupling_terms",
    "curvature_overlap",
    "section_product_of_inertia",
    "skew_stiffness",
]


def section_product_of_inertia(width: float, thickness: float, skew: float) -> float:
    """Product of inertia I_yz = ∫ y z dA [m⁴] of the parallelogram beam section.

    Parameters
    ----------
    width : float
        Edge length a [m], horizontal (along y).
    thickness : float
        Height b [m] (along z).
    skew : float
        Sidewall angle θ [rad] from the z axis; positive when y grows with z.

    Returns
    -------
    float
        I_yz = tan θ · a b³ / 12 [m⁴].
    """
    return math.tan(skew) * width * thickness**3 / 12.0


def curvature_overlap(drive_shapes: tuple[ModeShape, ...], sense_shapes: tuple[ModeShape, ...],
                      n_quad: int = 200) -> np.ndarray:
    """Π''_ij = ∫₀¹ ψ_i'' φ_j'' dx̂ (n_drive × n_sense), Gauss-Legendre.

    Parameters
    ----------
    drive_shapes : tuple of ModeShape
        Assumed drive mode shapes ψ_i (callables ``shape(x, derivative)``).
    sense_shapes : tuple of ModeShape
        Assumed sense mode shapes φ_j.
    n_quad : int, optional
        Gauss-Legendre points on [0, 1].

    Returns
    -------
    ndarray
        (n_drive, n_sense) curvature overlaps Π''_ij (nondimensional).
    """
    x, w = gauss_legendre(n_quad)
    d = np.array([np.asarray(s(x, 2), float) for s in drive_shapes])
    s = np.array([np.asarray(f(x, 2), float) for f in sense_shapes])
    return (d * w) @ s.T


def skew_stiffness(rom: Any) -> np.ndarray:
    """Coupling stiffness K_c (n × n) of the sidewall skew of ``rom``'s device (module doc).

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM (its device's ``imperfections.sidewall_skew``, assumed modes and gap ratio).

    Returns
    -------
    ndarray
        (n_dof, n_dof) nondimensional K_c, nonzero only in the off-diagonal drive/sense
        blocks; zeros without skew.
    """
    dev = rom.device
    n, nd = rom.n_dof, rom.n_drive
    out = np.zeros((n, n))
    theta = dev.imperfections.sidewall_skew
    if theta == 0.0:
        return out
    ratio = section_product_of_inertia(dev.beam.width, dev.beam.thickness, theta) / (
        dev.beam.width * dev.beam.thickness**3 / 12.0)  # I_yz / I_w = tan θ
    r = rom.groups.gap_ratio
    pi2 = curvature_overlap(rom.drive_shapes, rom.sense_shapes)
    out[:nd, nd:] = r * ratio * pi2
    out[nd:, :nd] = ratio * pi2.T / r
    return out


def coupling_terms(rom: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """(C_c, K_c, λ̂) of ``rom``'s device imperfections (module doc), ``rom`` perfect.

    ``rom`` is the perfect model at the operating point (its damping diagonal). The DC-loaded
    modal stiffnesses k_q, k_p are the diagonal of K − ∂f_el/∂s at the static equilibrium under
    the operating DC voltages at zero rate (so the coupling does not change with the rate); when
    that equilibrium does not exist (beyond pull-in, a ROM built without the operating-point
    check) the unloaded K is used.

    Parameters
    ----------
    rom : ReducedOrderModel
        The perfect ROM at the operating point.

    Returns
    -------
    tuple of (ndarray, ndarray, float)
        The coupling damping C_c and stiffness K_c, both (n_dof, n_dof) nondimensional, and
        the drive-force leak λ̂ = λ / r.
    """
    imp = rom.device.imperfections
    n, nd = rom.n_dof, rom.n_drive
    r = rom.groups.gap_ratio
    cc = np.zeros((n, n))
    kc = skew_stiffness(rom)
    if imp.damping_coupling != 0.0:
        c = imp.damping_coupling * math.sqrt(rom.damping[0, 0] * rom.damping[nd, nd])
        cc[0, nd], cc[nd, 0] = r * c, c / r
    if imp.stiffness_coupling != 0.0:
        k0 = rom.rate_stiffness((0.0, 0.0, 0.0))
        try:
            s0 = rom.static_equilibrium((0.0, 0.0, 0.0))
            k0 = k0 - rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
        except DeviceError:
            pass
        k = imp.stiffness_coupling * math.sqrt(k0[0, 0] * k0[nd, nd])
        kc[0, nd] += r * k
        kc[nd, 0] += k / r
    return cc, kc, imp.drive_force_leak / r
