"""Compiled (numba) building blocks of the reduced-order model shared by every fast kernel.

The exact electrostatic force lives in :meth:`ReducedOrderModel.electrostatic_force`; the
compiled integrators of shooting, global dynamics and noise call these functions so the
formula exists once in compiled form too (tests compare each kernel with the Python model):

    f_el,q = β_w V_w² γ / (1 − w_c)²,   f_el,p = β_v V_v² χ / (1 − v_c)²,
    V_w² = V_DC² + 2 V_DC V_AC cos τ + k₂ V_AC² cos² τ  (k₂ = 1 exact; 0 drops the V_AC² term).
"""

from __future__ import annotations

from numba import njit

__all__ = ["body_centre", "body_centre_about", "drive_voltage_squared", "plate_force"]


@njit(cache=True, inline="always")
def plate_force(beta: float, voltage_squared: float, deflection: float) -> float:
    """Parallel-plate force factor β V² / (1 − x)² at centre deflection x (gap fraction)."""
    gap = 1.0 - deflection
    return beta * voltage_squared / (gap * gap)


@njit(cache=True, inline="always")
def drive_voltage_squared(vdc: float, vac: float, cos_phase: float, ac_squared: float) -> float:
    """V_w² for V_w = V_DC + V_AC cos τ; ``ac_squared`` = 1 keeps the V_AC² cos² τ term."""
    vac_cs = vac * cos_phase
    return vdc * vdc + 2.0 * vdc * vac_cs + ac_squared * vac_cs * vac_cs


@njit(cache=True, inline="always")
def body_centre(y, gamma, chi, nd):
    """(w_c, v_c) = (γ·q, χ·p) of a state whose first n entries are s = (q, p)."""
    wc = 0.0
    for i in range(nd):
        wc += gamma[i] * y[i]
    vc = 0.0
    for j in range(chi.shape[0]):
        vc += chi[j] * y[nd + j]
    return wc, vc


@njit(cache=True, inline="always")
def body_centre_about(y, s0, gamma, chi, nd):
    """(w_c, v_c) of s = s0 + y (a state measured from the static equilibrium s0)."""
    wc = 0.0
    for i in range(nd):
        wc += gamma[i] * (s0[i] + y[i])
    vc = 0.0
    for j in range(chi.shape[0]):
        vc += chi[j] * (s0[nd + j] + y[nd + j])
    return wc, vc
