"""Branch switching on the one continuation engine: simple branch points and hyperplane starts.

At a simple branch point (BP) of ``R(u, p) = 0`` two branches cross transversally. The
augmented Jacobian ``J = [R_u, R_q]`` (``q = p / parameter_scale``, ``n × (n + 1)``) then has
rank ``n − 1``: a two-dimensional right null space ``span{φ₁, φ₂}`` and a left null vector
``ψ``. Every branch tangent through the point is ``τ = α φ₁ + β φ₂`` with ``(α, β)`` a root of
the *algebraic branching equation* (Keller 1977; Kuznetsov, *Elements of Applied Bifurcation
Theory*, §10.2.2; the AUTO-07p and BifurcationKit branch switching)

    a₁₁ α² + 2 a₁₂ α β + a₂₂ β² = 0,     a_ij = ψᵀ D²R(z)[φ_i, φ_j],

a quadratic form with two real roots at a simple BP (``a₁₂² > a₁₁ a₂₂``). One root is the
tangent of the known branch; the other is the branch to switch to. The second derivatives are
central differences of the Jacobian callback along ``φ_j`` (the Jacobian of a shooting problem
comes from the variational equations, so only one level of differencing is numerical).

A switched branch is started on the hyperplane ``d · (z − z₀) = s`` through the predictor
``z₀ + s d`` (:func:`correct_on_hyperplane`, the engine's bordered Newton corrector), then
continued with :func:`~beamgyro.continuation.continue_branch`; its direction (the sign of
``dp/ds`` the engine wants) comes from the tangent oriented along ``d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beamgyro.continuation.corrector import _Solver
from beamgyro.continuation.results import JacobianFn, ResidualFn

__all__ = ["BranchPointTangents", "HyperplaneStart", "branch_point_tangents",
           "correct_on_hyperplane"]


@dataclass(frozen=True, eq=False)
class HyperplaneStart:
    """A point of a new branch corrected on a hyperplane (:func:`correct_on_hyperplane`).

    Attributes
    ----------
    u : state on the branch, shape ``(n,)``.
    parameter : parameter value (unscaled).
    tangent : unit tangent ``(du/ds, dq/ds)`` in the scaled variables, oriented along the
        hyperplane normal ``d`` (away from the reference point).
    direction : sign of ``dp/ds`` of that tangent (``+1`` if it is zero), the ``direction``
        argument of :func:`~beamgyro.continuation.continue_branch` that continues away.
    n_iterations : Newton iterations.
    """

    u: np.ndarray
    parameter: float
    tangent: np.ndarray
    direction: int
    n_iterations: int


@dataclass(frozen=True, eq=False)
class BranchPointTangents:
    """Tangents at a simple branch point (:func:`branch_point_tangents`).

    Attributes
    ----------
    known, new : unit tangents (scaled variables, ``(n + 1,)``) of the known branch (the root
        of the branching equation closest to the given tangent) and of the other branch.
    coefficients : ``(a₁₁, a₁₂, a₂₂)`` of the branching equation in the basis ``φ₁`` = known
        tangent projected on the null space, ``φ₂`` ⟂ ``φ₁``.
    singular_values : the two smallest singular values of ``[R_u, R_q]`` (the smaller one
        ≈ 0 at a branch point; the second measures how well the point is located).
    transversal : ``a₁₂² > a₁₁ a₂₂`` (two distinct real roots: a simple branch point).
    """

    known: np.ndarray
    new: np.ndarray
    coefficients: tuple[float, float, float]
    singular_values: tuple[float, float]
    transversal: bool


def _full_jacobian(solver: _Solver, z: np.ndarray) -> np.ndarray:
    f = solver.residual(z)
    ju, jq = solver.jacobian(z, f)
    return np.column_stack([ju, jq])


def branch_point_tangents(
    residual: ResidualFn,
    u: np.ndarray,
    p: float,
    known_tangent: np.ndarray,
    *,
    jacobian: JacobianFn | None = None,
    parameter_scale: float = 1.0,
    step: float | None = None,
) -> BranchPointTangents:
    """Tangents of both branches through a simple branch point (algebraic branching equation).

    Parameters
    ----------
    residual : callable
        ``residual(u, p)`` as in :func:`~beamgyro.continuation.continue_branch`.
    u : ndarray
        (n,) state of the located branch point (e.g. a ``"stability"`` special point of the
        engine).
    p : float
        Its parameter value (unscaled).
    known_tangent : ndarray
        Tangent ``(du/ds, dq/ds)`` of the branch the point was found on, in the scaled
        variables (e.g. ``ContinuationResult.tangent[index]``).
    jacobian : callable, optional
        ``jacobian(u, p) -> (R_u, R_p)`` as in :func:`~beamgyro.continuation.continue_branch`
        (default: finite differences).
    parameter_scale : float, optional
        As in :func:`~beamgyro.continuation.continue_branch`.
    step : float, optional
        Difference step of the second derivatives along the unit null vectors (default
        ``1e-4 (1 + |z|)``).

    Returns
    -------
    BranchPointTangents
        Unit tangents of the known and the new branch, the branching-equation coefficients
        and the transversality check.
    """
    u = np.array(u, dtype=float).ravel()
    n = u.size
    scale = float(parameter_scale)
    solver = _Solver(residual, jacobian, n, scale, 1e-10, 1, "central")
    z = np.append(u, float(p) / scale)
    J = _full_jacobian(solver, z)
    U, sv, Vt = np.linalg.svd(J)  # Vt is (n + 1) x (n + 1): the last two rows span the null space
    psi = U[:, -1]
    null = Vt[-2:]
    t0 = np.asarray(known_tangent, dtype=float).ravel()
    c = null @ t0
    if not np.any(c):
        c = np.array([1.0, 0.0])
    phi1 = c @ null
    phi1 /= np.linalg.norm(phi1)
    phi2 = null[0] - (null[0] @ phi1) * phi1
    if np.linalg.norm(phi2) < 0.5:
        phi2 = null[1] - (null[1] @ phi1) * phi1
    phi2 /= np.linalg.norm(phi2)
    h = step if step is not None else 1e-4 * (1.0 + float(np.linalg.norm(z)))

    def d2(a: np.ndarray, b: np.ndarray) -> float:
        """ψᵀ D²R[a, b] by central differences of the Jacobian along b."""
        jp = _full_jacobian(solver, z + h * b)
        jm = _full_jacobian(solver, z - h * b)
        return float(psi @ ((jp - jm) @ a)) / (2.0 * h)

    a11 = d2(phi1, phi1)
    a22 = d2(phi2, phi2)
    a12 = 0.5 * (d2(phi1, phi2) + d2(phi2, phi1))
    A = np.array([[a11, a12], [a12, a22]])
    lam, E = np.linalg.eigh(A)  # ascending: lam[0] <= lam[1]
    transversal = bool(a12 * a12 > a11 * a22)
    if lam[0] < 0.0 < lam[1]:
        roots = [math.sqrt(-lam[0]) * E[:, 1] + s * math.sqrt(lam[1]) * E[:, 0]
                 for s in (1.0, -1.0)]
    else:  # degenerate (not a simple BP): take the direction orthogonal to the known one
        roots = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    roots = [r / np.linalg.norm(r) for r in roots]
    # the known branch is the root closest to (1, 0)
    k = int(np.argmax([abs(r[0]) for r in roots]))
    known = roots[k][0] * phi1 + roots[k][1] * phi2
    new = roots[1 - k][0] * phi1 + roots[1 - k][1] * phi2
    if known @ t0 < 0.0:
        known = -known
    return BranchPointTangents(known / np.linalg.norm(known), new / np.linalg.norm(new),
                               (a11, a12, a22), (float(sv[-1]), float(sv[-2]) if n > 1 else 0.0),
                               transversal)


def correct_on_hyperplane(
    residual: ResidualFn,
    u_ref: np.ndarray,
    p_ref: float,
    direction: np.ndarray,
    step: float,
    *,
    jacobian: JacobianFn | None = None,
    parameter_scale: float = 1.0,
    tol: float = 1e-10,
    max_newton: int = 15,
    max_deviation: float | None = None,
    guess: tuple[np.ndarray, float] | None = None,
) -> tuple[HyperplaneStart | None, str]:
    """Newton (the engine's bordered corrector) on ``R(z) = 0``, ``d · (z − z_ref) = step``.

    The predictor is ``z_ref + step d`` with ``z = (u, p / parameter_scale)`` and ``d`` the unit
    ``direction`` (shape ``(n + 1,)``, scaled variables): the classic start of a switched
    branch from a branch point or a period-doubling point.

    Parameters
    ----------
    residual : callable
        ``residual(u, p)`` as in :func:`~beamgyro.continuation.continue_branch`.
    u_ref : ndarray
        (n,) state of the reference (bifurcation) point.
    p_ref : float
        Its parameter value (unscaled).
    direction : ndarray
        (n + 1,) predictor direction in the scaled variables (normalised here).
    step : float
        Distance along ``direction`` (scaled arclength units).
    jacobian : callable, optional
        ``jacobian(u, p)`` as in :func:`~beamgyro.continuation.continue_branch` (default:
        finite differences).
    parameter_scale, tol : float, optional
        As in :func:`~beamgyro.continuation.continue_branch`.
    max_newton : int, optional
        Most Newton iterations.
    max_deviation : float, optional
        Largest allowed ``|z − predictor|`` during Newton (default ``|step|``): a larger
        correction is rejected (the iteration heads for another branch).
    guess : tuple of (ndarray, float), optional
        ``(u, p)`` predictor instead of ``z_ref + step d`` (e.g. extrapolated from a start
        at a smaller step).

    Returns
    -------
    start : HyperplaneStart or None
        The corrected point; ``None`` when Newton fails.
    reason : str
        Why it failed (empty on success).
    """
    u_ref = np.array(u_ref, dtype=float).ravel()
    n = u_ref.size
    scale = float(parameter_scale)
    d = np.asarray(direction, dtype=float).ravel()
    if d.size != n + 1 or not np.all(np.isfinite(d)) or not np.any(d):
        raise ValueError("direction must be a finite nonzero vector of size n + 1")
    d = d / np.linalg.norm(d)
    solver = _Solver(residual, jacobian, n, scale, float(tol), int(max_newton), "central")
    z_ref = np.append(u_ref, float(p_ref) / scale)
    dev = abs(step) if max_deviation is None else float(max_deviation)
    z0 = z_ref + step * d
    if guess is not None:
        z0 = np.append(np.asarray(guess[0], dtype=float).ravel(), float(guess[1]) / scale)
    z, ju, jq, nit, reason = solver.correct(z0, z_ref, d, float(step),
                                            max_dev=dev, final_jacobian=True)
    if z is None:
        return None, reason
    try:
        t = solver.tangent(ju, jq, d if step >= 0 else -d)
    except np.linalg.LinAlgError as exc:
        return None, f"singular bordered Jacobian at the start ({exc})"
    direction_sign = -1 if t[n] < 0.0 else 1
    return HyperplaneStart(z[:n].copy(), solver.p_of(z), t, direction_sign, nit), ""
