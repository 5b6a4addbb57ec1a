"""Kinematics helpers of the symbolic ROM derivation: small-angle expansions, the section frame
(3-2-1 angles), truncation in the small parameter, time derivatives by the chain rule, the
kinetic-energy density, and the names of the modal integrals (:mod:`beamgyro.rom.derive`).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from beamgyro.rom.names import _LINEAR_NAMES, _QUADRATIC_NAMES


# --------------------------------------------------------------------------------------------
# Kinematics helpers
# --------------------------------------------------------------------------------------------
def _sin2(a: sp.Expr) -> sp.Expr:
    """sin(a) to second order in a small angle (error O(a^3))."""
    return a


def _cos2(a: sp.Expr) -> sp.Expr:
    """cos(a) to second order in a small angle (error O(a^4))."""
    return 1 - a**2 / 2


def _section_frame(psi: sp.Expr, theta: sp.Expr) -> sp.Matrix:
    """Rows = base-frame components of (e_xi, e_eta, e_zeta) for 3-2-1 angles (psi, theta, 0).

    ``T = T_theta T_psi`` of thesis eqs. 2.11, 2.13, 2.19 with the twist angle set to zero; the
    trigonometric functions are replaced by their second-order Taylor polynomials.
    """
    cps, sps, cth, sth = _cos2(psi), _sin2(psi), _cos2(theta), _sin2(theta)
    t_psi = sp.Matrix([[cps, sps, 0], [-sps, cps, 0], [0, 0, 1]])
    t_theta = sp.Matrix([[cth, 0, -sth], [0, 1, 0], [sth, 0, cth]])
    return t_theta * t_psi


def _truncate(expr: sp.Expr, eps: sp.Symbol, order: int = 2) -> sp.Expr:
    """Expand ``expr`` (a polynomial in ``eps``) and drop powers of ``eps`` above ``order``."""
    expr = sp.expand(expr)
    keep = [t for t in sp.Add.make_args(expr) if sp.degree(t, eps) <= order]
    return sp.Add(*keep)


def _chain_dt(expr: sp.Expr, pairs: Sequence[tuple[sp.Symbol, sp.Symbol]]) -> sp.Expr:
    """Total time derivative by the chain rule over ``(variable, its rate)`` pairs."""
    return sp.Add(*[sp.diff(expr, var) * rate for var, rate in pairs])


def _kinetic_density(
    eps: sp.Symbol,
    omega: Sequence[sp.Symbol],
    pos: Sequence[sp.Expr],
    vel_rel: Sequence[sp.Expr],
    omega_sec: Sequence[sp.Expr],
    mass: sp.Expr,
    inertia: Sequence[sp.Expr],
) -> sp.Expr:
    """½ mass |v_rel + Ω×r|² + ½ Σ J_k ω_k², truncated at second order in ``eps``."""
    om = sp.Matrix(omega)
    v_abs = sp.Matrix(vel_rel) + om.cross(sp.Matrix(pos))
    rot = sum((jk * wk**2 for jk, wk in zip(inertia, omega_sec, strict=True)), sp.S.Zero)
    return _truncate(mass * v_abs.dot(v_abs) / 2 + rot / 2, eps)


# --------------------------------------------------------------------------------------------
# Modal-integral naming
# --------------------------------------------------------------------------------------------
def _quadratic_name(fa: tuple[str, int], i: int, fb: tuple[str, int], j: int) -> str:
    """Name of ∫ f_a,i f_b,j dx̂ (indices 1-based); symmetric families use sorted indices."""
    if (fa, fb) not in _QUADRATIC_NAMES:
        fa, fb, i, j = fb, fa, j, i
    try:
        base = _QUADRATIC_NAMES[(fa, fb)]
    except KeyError as exc:  # pragma: no cover - guarded by the derivation itself
        raise NotImplementedError(f"no modal integral defined for {fa} x {fb}") from exc
    if fa == fb and i > j:
        i, j = j, i
    return f"{base}_{i}_{j}"


def _linear_name(power: int, fa: tuple[str, int], i: int) -> str:
    """Name of ∫ x̂^power f_a,i dx̂."""
    try:
        return f"{_LINEAR_NAMES[(power, fa)]}_{i}"
    except KeyError as exc:  # pragma: no cover - guarded by the derivation itself
        raise NotImplementedError(f"no modal integral defined for x^{power} {fa}") from exc
