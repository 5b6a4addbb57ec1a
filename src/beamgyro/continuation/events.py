"""Classification and location of special points (folds, bifurcations) between two branch points.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from beamgyro.continuation.corrector import _illinois, _Solver
from beamgyro.continuation.results import _EPS, JacobianFn, ResidualFn, SpecialPoint, StabilityFn
from beamgyro.continuation.stability import _stability_info


def _classify(
    info_a: tuple[bool, int, np.ndarray],
    info_b: tuple[bool, int, np.ndarray],
    kind: str,
    fold: bool,
) -> list[tuple[str, int]]:
    """Events (kind, test index) between two points from their stability summaries."""
    _, na, ta = info_a
    _, nb, tb = info_b
    flips = (ta * tb) < 0.0
    dn = nb - na
    out: list[tuple[str, int]] = []
    if kind == "continuous":
        real_tests = ((0, "stability"),)
        osc = (1, "hopf")
    else:
        real_tests = ((0, "stability"), (1, "period-doubling"))
        osc = (2, "neimark-sacker")
    r = 0
    for k, name in real_tests:
        if flips[k]:
            r += 1
            if not (fold and k == 0):  # a fold already accounts for the real crossing
                out.append((name, k))
    k, name = osc
    # a sign change of the pair test without the matching change of the number of
    # unstable eigenvalues is a neutral saddle (lambda_i = -lambda_j, mu_i mu_j = 1)
    if flips[k] and dn not in range(-r, r + 1, 2):
        out.append((name, k))
    return out


def _locate_event(
    solver: _Solver,
    ev_kind: str,
    i: int,
    z_a: np.ndarray,
    t_a: np.ndarray,
    z_b: np.ndarray,
    s_b: float,
    f_a: float,
    f_b: float,
    test_index: int | None,
    stability: StabilityFn | None,
    kind: str,
    locate: bool,
    eval_stability: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> SpecialPoint:
    """Locate a sign change of a test function between branch points ``i`` and ``i + 1``.

    The test function is the tangent's parameter component (``test_index is None``: fold)
    or stability test ``test_index``; samples are corrected on the hyperplane
    ``t_a . (z - z_a) = s``, ``0 < s < s_b``.
    """
    n = solver.n
    dz = z_b - z_a

    def interpolated() -> SpecialPoint:
        frac = f_a / (f_a - f_b) if f_a != f_b else 0.5
        zi = z_a + frac * dz
        return SpecialPoint(ev_kind, i, zi[:n].copy(), solver.p_of(zi), None)

    if not locate:
        return interpolated()

    def sample(s: float) -> tuple[float, object]:
        z_g = z_a + (s / s_b) * dz
        z, ju, jq, _, _ = solver.correct(
            z_g, z_a, t_a, s, max_dev=max(abs(s_b), 1e-12), final_jacobian=True
        )
        if z is None:
            return math.nan, None
        try:
            tz = solver.tangent(ju, jq, t_a)
        except np.linalg.LinAlgError:
            return math.nan, None
        ev = eval_stability(z, ju) if stability is not None else None
        if test_index is None:
            return float(tz[n]), (z, ev)
        return float(_stability_info(ev, kind)[2][test_index]), (z, ev)

    xtol = 1e-13 * (1.0 + float(np.max(np.abs(z_a))))
    found = _illinois(sample, 0.0, float(f_a), float(s_b), float(f_b), xtol)
    if found is None:
        return interpolated()
    z, ev = found[1]
    return SpecialPoint(ev_kind, i, z[:n].copy(), solver.p_of(z), ev)


def locate_fold(
    residual: ResidualFn,
    u: np.ndarray,
    p: float,
    *,
    jacobian: JacobianFn | None = None,
    stability: StabilityFn | None = None,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> SpecialPoint:
    """Locate a fold near ``(u, p)`` with the minimally augmented system.

    Solves ``R(u, p) = 0``, ``g(u, p) = 0`` where ``g`` is the last component of the
    solution of the bordered system ``[J_u b; c^T 0] [v; g] = [0; 1]`` (``b``, ``c``
    approximate left/right null vectors of ``J_u``, updated every iteration). The gradient
    of ``g``, ``-w^T (d J_u / d(u, p)) v``, is computed by central differences of the
    Jacobian callback (finite differences of finite differences if ``jacobian`` is
    ``None``, which limits the attainable accuracy).

    Parameters
    ----------
    residual : callable
        As in :func:`continue_branch`.
    u : array_like, shape (n,)
        State near the fold.
    p : float
        Parameter near the fold.
    jacobian, stability : callable, optional
        As in :func:`continue_branch`.
    tol : float, optional
        Newton tolerance on ``max|dz| <= tol * (1 + max|z|)``.
    max_iter : int, optional
        Maximal Newton iterations.

    Returns
    -------
    SpecialPoint
        ``kind="fold"``, ``index=-1``.

    Raises
    ------
    RuntimeError
        If Newton does not converge.
    """
    z = np.append(np.array(u, dtype=float).ravel(), float(p))
    n = z.size - 1
    solver = _Solver(residual, jacobian, n, 1.0, tol, max_iter, "central")
    f = solver.residual(z)
    ju, jp = solver.jacobian(z, f)
    U, _, Vt = np.linalg.svd(ju)
    b, c = U[:, -1].copy(), Vt[-1].copy()
    M = np.zeros((n + 1, n + 1))
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    for _ in range(max_iter):
        f = solver.residual(z)
        ju, jp = solver.jacobian(z, f)
        M[:n, :n] = ju
        M[:n, n] = b
        M[n, :n] = c
        vg = np.linalg.solve(M, rhs)
        wg = np.linalg.solve(M.T, rhs)
        v, g, w = vg[:n], vg[n], wg[:n]
        grad = np.empty(n + 1)
        for k in range(n + 1):
            h = _EPS ** (1.0 / 3.0) * max(1.0, abs(z[k]))
            zp = z.copy()
            zm = z.copy()
            zp[k] += h
            zm[k] -= h
            jpp = solver.jacobian(zp, solver.residual(zp))[0]
            jmm = solver.jacobian(zm, solver.residual(zm))[0]
            grad[k] = -float(w @ ((jpp - jmm) @ v)) / (zp[k] - zm[k])
        G = np.empty((n + 1, n + 1))
        G[:n, :n] = ju
        G[:n, n] = jp
        G[n, :] = grad
        dz = np.linalg.solve(G, np.append(f, g))
        z = z - dz
        solver.n_newton += 1
        nv, nw = np.linalg.norm(v), np.linalg.norm(w)
        if nv > 0.0 and nw > 0.0:
            c, b = v / nv, w / nw
        if not np.all(np.isfinite(z)):
            break
        if float(np.max(np.abs(dz))) <= tol * (1.0 + float(np.max(np.abs(z)))):
            ev = None
            if stability is not None:
                f = solver.residual(z)
                ju = solver.jacobian(z, f)[0]
                ev = np.asarray(stability(z[:n].copy(), float(z[n]), ju))
            return SpecialPoint("fold", -1, z[:n].copy(), float(z[n]), ev)
    raise RuntimeError("locate_fold: Newton on the minimally augmented system did not converge")
