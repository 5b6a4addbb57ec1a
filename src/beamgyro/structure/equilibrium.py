"""Exact static equilibrium of the beam - rigid body under the electrostatic force at its centre.

The structure is linear (thesis section 3.2.1, 3.3.1), so the whole static problem reduces to the
*compliance* C of the centre of mass under a unit nondimensional force there. With rotation rate Ω̂
about the beam axis the field equation is (eq. 3.40 / 3.42, re-derived from the energies)

    s w'''' − j_B Ω̂² w'' − Ω̂² w = 0,

with w(0) = w'(0) = 0 and, at x̂ = 1 (eqs. 3.41 / 3.43, re-derived; see docs/errata.md)

    s w''(1)  − ê M̂ Ω̂² w_c + (Ĵ_ξξ − Ĵ_other) Ω̂² w'(1) = ê F̂,
    s w'''(1) − j_B Ω̂² w'(1) + M̂ Ω̂² w_c              = −F̂,

where w_c = w(1) + ê w'(1), s the axis stiffness (1 or Δ²) and j_B the section rotary inertia.
The boundary-value problem is solved through the fundamental matrix exp(A x̂), exact at Ω̂ = 0
(where C = (1 + 3ê + 3ê²)/(3 s), the closed form behind eqs. 3.12-3.24).

The equilibrium under DC voltage V then obeys the lumped parallel-plate relation
w_c (1 − w_c)² = C β V², so the exact static pull-in is at w_c = 1/3 with V_P² = 4/(27 C β).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from beamgyro.structure.contact import edge_deflection
from beamgyro.structure.groups import AxisParameters, NondimensionalModel

__all__ = [
    "StaticStructure",
    "equilibrium_deflections",
    "pull_in_voltage",
    "static_structure",
]


def pull_in_voltage(compliance: float, beta: float) -> float:
    """Static pull-in voltage [V] of w_c (1 − w_c)² = C β V²: V_P = sqrt(4/(27 C β)).

    NaN when C β <= 0 (no static stiffness, e.g. beyond the rotation-rate stability limit:
    :func:`beamgyro.structure.validity.rotation_limit`).

    Parameters
    ----------
    compliance : float
        Static compliance C of the axis (w_c per unit nondimensional force).
    beta : float
        Electrostatic coefficient β of the axis.

    Returns
    -------
    float
        V_P [V]; NaN when C β <= 0 (no static stiffness, e.g. beyond the rotation-rate stability
        limit: :func:`beamgyro.structure.validity.rotation_limit`).
    """
    load = compliance * beta
    return math.sqrt(4.0 / (27.0 * load)) if load > 0 else float("nan")


def _field_matrix(stiffness: float, a: float, c: float) -> np.ndarray:
    """Companion matrix of s y'''' = a y + c y'' for the state (y, y', y'', y''')."""
    return np.array(
        [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [a / stiffness, 0.0,
         c / stiffness, 0.0]]
    )


@dataclass(frozen=True)
class StaticStructure:
    """Linear static response of one axis to a unit force at the body's centre of mass.

    Attributes
    ----------
    compliance : w_c per unit nondimensional force (C).
    tip_ratio : (w(1) + 2ê w'(1)) / w_c, deflection of the structure's tip (the body's far end,
        the contact point of :mod:`beamgyro.structure.contact`) relative to its centre of mass.
    beam_end_ratio : w(1) / w_c, deflection of the beam's end relative to the centre of mass.
    initial_state : (0, 0, w''(0), w'''(0)) per unit force.
    matrix : field matrix A (state derivative = A state).
    """

    compliance: float
    tip_ratio: float
    beam_end_ratio: float
    initial_state: np.ndarray
    matrix: np.ndarray

    def shape(self, x: np.ndarray | float) -> np.ndarray:
        """Deflection w(x̂) per unit force, at points ``x`` in [0, 1]."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        return np.array([(expm(self.matrix * xi) @ self.initial_state)[0] for xi in xs])


def static_structure(
    groups: NondimensionalModel, axis: AxisParameters, rate_hat: float = 0.0
) -> StaticStructure:
    """Solve the linear static problem of ``axis`` with rotation rate Ω̂ (eqs. 3.40-3.43).

    Memoised on the five numbers it depends on (a pure function: the same floats give the
    same result object; its arrays are read-only).

    Parameters
    ----------
    groups : NondimensionalModel
        The device's nondimensional groups.
    axis : AxisParameters
        The axis (:meth:`NondimensionalModel.axis`).
    rate_hat : float, optional
        Nondimensional rotation rate Ω̂ = κ Ω.

    Returns
    -------
    StaticStructure
        The compliance, tip and beam-end ratios and the field matrix.
    """
    return _static_structure(float(axis.stiffness), float(axis.beam_spin_inertia),
                             float(groups.eccentricity), float(groups.mass_ratio),
                             float(axis.spin_inertia_difference), float(rate_hat))


@functools.lru_cache(maxsize=1024)
def _static_structure(s: float, jb: float, e: float, mass: float, dj: float,
                      rate_hat: float) -> StaticStructure:
    w2 = rate_hat**2
    A = _field_matrix(s, w2, jb * w2)
    phi = expm(A)
    # columns: response at x=1 to unit w''(0) and unit w'''(0)
    cols = phi[:, 2:4]
    y, dy, ddy, dddy = cols
    wc = y + e * dy
    # boundary residuals: rows = equations, columns = unknowns; rhs = unit force terms
    m = np.array(
        [
            s * ddy - e * mass * w2 * wc + dj * w2 * dy,
            s * dddy - jb * w2 * dy + mass * w2 * wc,
        ]
    )
    rhs = np.array([e, -1.0])
    coef = np.linalg.solve(m, rhs)
    y0 = np.array([0.0, 0.0, coef[0], coef[1]])
    y1 = phi @ y0
    y0.flags.writeable = False
    A.flags.writeable = False
    compliance = y1[0] + e * y1[1]
    tip = edge_deflection(y1[0], y1[1], e)  # the one contact formula (beamgyro.structure.contact)
    return StaticStructure(
        compliance=float(compliance),
        tip_ratio=float(tip / compliance),
        beam_end_ratio=float(y1[0] / compliance),
        initial_state=y0,
        matrix=A,
    )


def equilibrium_deflections(compliance_beta: float, voltage: float) -> tuple[float, float]:
    """Stable and unstable centre deflections solving w_c (1 − w_c)² = C β V².

    Returns ``(stable, unstable)``; both NaN beyond pull-in (C β V² > 4/27). At V = 0 the
    unstable branch starts at w_c = 1 (contact).

    Parameters
    ----------
    compliance_beta : float
        The product C β of the axis.
    voltage : float
        DC voltage [V].

    Returns
    -------
    tuple of float
        ``(stable, unstable)`` centre deflections [gap]; both NaN beyond pull-in (C β V² >
        4/27). At V = 0 the unstable branch starts at w_c = 1 (contact).
    """
    load = compliance_beta * voltage**2
    if load > 4.0 / 27.0 * (1.0 + 1e-14):
        return (float("nan"), float("nan"))
    if load >= 4.0 / 27.0:
        return (1.0 / 3.0, 1.0 / 3.0)
    roots = np.roots([1.0, -2.0, 1.0, -load])
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    real = real[(real >= -1e-14) & (real <= 1.0 + 1e-14)]
    if real.size == 1:  # load == 0: double root at 1 collapses
        return (float(max(real[0], 0.0)), 1.0)
    stable = float(real[0]) if real[0] < 1.0 / 3.0 else float(real[-2])
    unstable = float(real[1]) if real.size >= 2 else 1.0
    # refine by Newton on f(u) = u(1-u)^2 - load (roots are simple away from pull-in)
    out = []
    for u in (stable, unstable):
        for _ in range(3):
            f = u * (1 - u) ** 2 - load
            df = (1 - u) * (1 - 3 * u)
            if df == 0:
                break
            u -= f / df
        out.append(float(u))
    return out[0], out[1]
