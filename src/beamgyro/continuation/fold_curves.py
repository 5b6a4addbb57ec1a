"""Two-parameter continuation of folds (limit points) with the minimally augmented system.

A fold of ``R(u; p1, p2) = 0`` (``u`` in R^n, two scalar parameters) is a solution where the
Jacobian ``J = R_u`` is singular. Folds form curves in (u, p1, p2); this module traces them
with the ONE pseudo-arclength engine (:func:`beamgyro.continuation.continue_branch`), the
unknowns being ``y = (u, p1 / scale_1)`` and the engine's parameter ``p2``.

Minimally augmented system (Govaerts, *Numerical Methods for Bifurcations of Dynamical
Equilibria*, SIAM 2000, §4.3; Kuznetsov, *Elements of Applied Bifurcation Theory*, §10.2.2)::

    R(u, p1, p2) = 0,      g(u, p1, p2) = 0,

where ``g`` is the last component of the solution of the bordered system::

    [ J   b ] [ v ]   [ 0 ]            [ J^T  c ] [ w ]   [ 0 ]
    [ c^T 0 ] [ g ] = [ 1 ],           [ b^T  0 ] [ g ] = [ 1 ]

(``b``, ``c`` approximate left/right null vectors of J; the bordered matrix is regular near a
simple fold, ``g = 0`` iff J is singular, then ``v`` and ``w`` are its right and left null
vectors). The gradient of g is ``g_z = -w^T J_z v``. The second derivatives are directional
finite differences of the Jacobian callback: ``w^T (dJ/du_k) v = w^T (dJ/du)[v] e_k`` (the
second derivative is symmetric), so one pair of Jacobians at ``u ± h v`` gives the whole row
``g_u``; a pair at ``p_k ± h`` gives ``g_pk`` and, from the residuals, ``R_pk``. The borders
are reset to the null vectors after every accepted point (the zero set of g does not depend
on them, so the traced curve and its tangents are unchanged).

Cusp
----
Along a fold curve the quadratic coefficient of the fold normal form is
``a = w^T B(v, v) / 2`` with ``B = R_uu`` (Kuznetsov, eq. 8.13); a cusp is a simple zero of
``a``. The test function::

    cusp_test = w^T B(v, v) / (w^T R_q1 |v|^2) = -g_u . v / (w^T R_q1 |v|^2),   q1 = p1/scale_1,

is free (``g_u`` is already computed) and independent of the signs and scales of v, w and
so of the borders: it is minus the curvature d²q1/ds² of the one-parameter branch (in p1 at
fixed p2) at its fold, ``w^T R_q1 != 0`` being the fold's transversality condition. It
changes sign at a cusp (a maximum and a minimum of p1 merge); the cusp is located by an
Illinois iteration on it between the bracketing points, each sample corrected onto the fold
curve. At a cusp the fold curve's tangent is the null vector (``dp1 = dp2 = 0``): the
projected locus has a turning point with both parameters (the two fold branches meet).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result
from beamgyro.continuation.corrector import _illinois, _Solver
from beamgyro.continuation.engine import continue_branch
from beamgyro.continuation.results import ContinuationResult

__all__ = ["CuspPoint", "FoldCurve", "FoldSystem", "continue_fold_curve"]

#: ``evaluate(u, p) -> (R (n,), J_u (n, n))`` with ``p = (p1, p2)``; may raise or return NaN
Evaluate = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True, eq=False)
class CuspPoint:
    """A located cusp on a fold curve: state ``u``, parameters ``(p1, p2)``, index before it.

    Attributes
    ----------
    index : index of the curve point before the cusp (the test changes sign between it and
        the next point).
    u : (n,) state at the cusp.
    parameters : (2,) values of (p1, p2) at the cusp.
    cusp_test : value of the cusp test function there (≈ 0).
    """

    index: int
    u: np.ndarray
    parameters: np.ndarray
    cusp_test: float


@dataclass(frozen=True, eq=False, repr=False)
class FoldCurve(Result):
    """A continued curve of folds of ``R(u; p1, p2) = 0``.

    Attributes
    ----------
    u : (m, n) states at the folds.
    parameters : (m, 2) values of (p1, p2).
    cusp_test : (m,) the normalised quadratic coefficient ``w^T B(v, v) / (w^T R_q1 |v|^2)``.
    cusps : located cusps (sign changes of ``cusp_test``).
    success, message : outcome of the engine run(s).
    n_evaluations : calls of ``evaluate``.
    runs : the engine's raw results (one per direction).
    """

    u: np.ndarray
    parameters: np.ndarray
    cusp_test: np.ndarray
    cusps: list[CuspPoint]
    success: bool
    message: str
    n_evaluations: int
    runs: tuple[ContinuationResult, ...]

    @property
    def n_points(self) -> int:
        """Number of points on the curve."""
        return int(self.parameters.shape[0])


class FoldSystem:
    """The minimally augmented fold system as engine callbacks (unknowns ``y = (u, q1)``).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(u, p) -> (R, J_u)`` at ``p = (p1, p2)`` (numpy arrays).
    n : int
        Dimension of u.
    scale_1 : float
        Unit of p1 in the unknowns (``q1 = p1 / scale_1``).
    steps : tuple of float
        Finite-difference steps ``(h_u, h_p1, h_p2)``; ``h_u`` is relative to
        ``max(1, |u|_inf)`` along the unit null vector, ``h_pk`` absolute.
    central : bool, optional
        Central differences (else forward, half the evaluations).
    scale_2 : float, optional
        Unit of p2 in the engine (its ``parameter_scale``).
    reuse : float, optional
        Radius (scaled units) within which the finite-difference parts of the Jacobian are
        reused (0: never).
    """

    def __init__(self, evaluate: Evaluate, n: int, scale_1: float,
                 steps: tuple[float, float, float], central: bool = True,
                 scale_2: float = 1.0, reuse: float = 0.0) -> None:
        self.evaluate = evaluate
        self.n = n
        self.s1 = float(scale_1)
        self.s2 = float(scale_2)
        self.reuse = float(reuse)
        self._fd: tuple | None = None
        self._val_fresh = False
        self.steps = steps
        self.central = central
        self.b = np.zeros(n)
        self.c = np.zeros(n)
        self.b[0] = self.c[0] = 1.0
        self.n_evaluations = 0
        self.last_p2 = math.nan
        self._key: tuple | None = None
        self._val: tuple | None = None

    # -- helpers ----------------------------------------------------------------------------
    def _call(self, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.n_evaluations += 1
        r, j = self.evaluate(u, p)
        return np.asarray(r, dtype=float).reshape(self.n), np.asarray(j, dtype=float).reshape(
            self.n, self.n)

    def split(self, y: np.ndarray, p2: float) -> tuple[np.ndarray, np.ndarray]:
        """(u, (p1, p2)) from the engine's unknowns."""
        return y[: self.n], np.array([y[self.n] * self.s1, p2])

    def null_vectors(self, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(v, w, g) of the bordered systems with the current borders."""
        n = self.n
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = J
        M[:n, n] = self.b
        M[n, :n] = self.c
        e = np.zeros(n + 1)
        e[n] = 1.0
        vg = np.linalg.solve(M, e)
        wg = np.linalg.solve(M.T, e)
        return vg[:n], wg[:n], float(vg[n])

    def init_borders(self, u: np.ndarray, p: np.ndarray) -> None:
        """Borders from the singular vectors of J at (u, p) (smallest singular value)."""
        _, J = self._call(u, p)
        U, _, Vt = np.linalg.svd(J)
        self.b, self.c = U[:, -1].copy(), Vt[-1].copy()

    def accept(self, y: np.ndarray, p2: float) -> float:
        """At an accepted point: its cusp test; the borders reset to its null vectors."""
        val = self._full(y, p2, fresh=True)
        if val is None:
            return math.nan
        v, w = val[4], val[5]
        nv, nw = float(np.linalg.norm(v)), float(np.linalg.norm(w))
        if nv > 0 and nw > 0 and math.isfinite(nv) and math.isfinite(nw):
            self.c, self.b = v / nv, w / nw
            self._key = None  # g changed definition
        return float(val[8])

    # -- the system ---------------------------------------------------------------------------
    def _full(self, y: np.ndarray, p2: float, fresh: bool = False) -> tuple | None:
        """Everything at (y, p2): R, J, g, g_u, v, w, R_p, g_p, cusp test.

        The finite-difference parts (g_u, R_p, g_p) are reused from the last fresh
        evaluation when (y, p2) lies within ``reuse`` of it (scaled units) and ``fresh`` is
        not asked: the Newton iterations after the first then cost one evaluation each (the
        bulk J and the residual are always exact, so only the convergence rate is affected).
        """
        key = (y.tobytes(), float(p2), self.b.tobytes(), self.c.tobytes())
        if key == self._key and (not fresh or self._val_fresh):
            return self._val
        self._key = key
        self._val = None
        self.last_p2 = float(p2)
        y = np.asarray(y, dtype=float)
        u, p = self.split(y, p2)
        R0, J0 = self._call(u, p)
        if not (np.all(np.isfinite(R0)) and np.all(np.isfinite(J0))):
            return None
        try:
            v, w, g = self.null_vectors(J0)
        except np.linalg.LinAlgError:
            return None
        z = np.append(y, p2 / self.s2)
        old = self._fd
        if (not fresh and old is not None and self.reuse > 0
                and float(np.max(np.abs(z - old[0]))) <= self.reuse
                and old[1] == (self.b.tobytes(), self.c.tobytes())):
            g_u, Rp, g_p = old[2], old[3], old[4]
            self._val_fresh = False
        else:
            g_u, Rp, g_p = self._derivatives(u, p, R0, J0, v, w)
            self._fd = (z, (self.b.tobytes(), self.c.tobytes()), g_u, Rp, g_p)
            self._val_fresh = True
        nv = float(np.linalg.norm(v))
        tr = float(w @ Rp[:, 0]) * self.s1
        cusp = -float(g_u @ v) / (tr * nv * nv) if tr != 0.0 else math.nan
        vals = (R0, J0, g, g_u, v, w, Rp, g_p, cusp)
        if not all(np.all(np.isfinite(x)) for x in vals[:8]):
            return None
        self._val = vals
        return vals

    def _derivatives(self, u: np.ndarray, p: np.ndarray, R0: np.ndarray, J0: np.ndarray,
                     v: np.ndarray, w: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(g_u, R_p (n, 2), g_p (2,)) by finite differences of the Jacobian callback."""
        nv = float(np.linalg.norm(v))
        hu = self.steps[0] * max(1.0, float(np.max(np.abs(u)))) / max(nv, 1e-300)
        if self.central:
            Bv = (self._call(u + hu * v, p)[1] - self._call(u - hu * v, p)[1]) / (2.0 * hu)
        else:
            Bv = (self._call(u + hu * v, p)[1] - J0) / hu
        g_u = -(w @ Bv)
        Rp = np.empty((self.n, 2))
        g_p = np.empty(2)
        for k in range(2):
            hk = self.steps[1 + k]
            dp = np.zeros(2)
            dp[k] = hk
            Rk, Jk = self._call(u, p + dp)
            if self.central:
                Rm, Jm = self._call(u, p - dp)
                Rp[:, k] = (Rk - Rm) / (2.0 * hk)
                g_p[k] = -float(w @ ((Jk - Jm) @ v)) / (2.0 * hk)
            else:
                Rp[:, k] = (Rk - R0) / hk
                g_p[k] = -float(w @ ((Jk - J0) @ v)) / hk
        return g_u, Rp, g_p

    def residual(self, y: np.ndarray, p2: float) -> np.ndarray:
        """[R; g] at the unknowns ``y = (u, q1)`` and ``p2`` (NaN where not evaluable)."""
        val = self._full(y, p2)
        if val is None:
            return np.full(self.n + 1, np.nan)
        return np.append(val[0], val[2])

    def jacobian(self, y: np.ndarray, p2: float) -> tuple[np.ndarray, np.ndarray]:
        """(d[R; g]/dy, d[R; g]/dp2)."""
        val = self._full(y, p2)
        n = self.n
        if val is None:
            return np.full((n + 1, n + 1), np.nan), np.full(n + 1, np.nan)
        _, J0, _, g_u, _, _, Rp, g_p, _ = val
        A = np.empty((n + 1, n + 1))
        A[:n, :n] = J0
        A[:n, n] = Rp[:, 0] * self.s1
        A[n, :n] = g_u
        A[n, n] = g_p[0] * self.s1
        return A, np.append(Rp[:, 1], g_p[1])

    def cusp_test(self, y: np.ndarray, p2: float) -> float:
        """The normalised quadratic coefficient at (y, p2) (NaN where not evaluable)."""
        val = self._full(y, p2, fresh=True)
        return math.nan if val is None else float(val[8])


def _locate_cusps(fs: FoldSystem, res: ContinuationResult, tests: np.ndarray, scale_2: float,
                  tol: float, max_newton: int) -> list[CuspPoint]:
    n1 = fs.n + 1
    solver = _Solver(fs.residual, fs.jacobian, n1, scale_2, tol, max_newton, "central")
    out: list[CuspPoint] = []
    for i in range(len(tests) - 1):
        fa, fb = tests[i], tests[i + 1]
        if not (math.isfinite(fa) and math.isfinite(fb)) or fa * fb >= 0.0:
            continue
        z_a = np.append(res.u[i], res.parameter[i] / scale_2)
        z_b = np.append(res.u[i + 1], res.parameter[i + 1] / scale_2)
        t_a = res.tangent[i]
        s_b = float(t_a @ (z_b - z_a))
        if not s_b > 0:
            s_b = float(np.linalg.norm(z_b - z_a))

        def sample(s: float, z_a: np.ndarray = z_a, z_b: np.ndarray = z_b, t_a: np.ndarray = t_a,
                   s_b: float = s_b) -> tuple[float, object]:
            z_g = z_a + (s / s_b) * (z_b - z_a)
            z, _, _, _, _ = solver.correct(z_g, z_a, t_a, s, max_dev=max(abs(s_b), 1e-12))
            if z is None:
                return math.nan, None
            return fs.cusp_test(z[:n1], float(z[n1] * scale_2)), z

        found = _illinois(sample, 0.0, float(fa), s_b, float(fb),
                          1e-12 * (1.0 + float(np.max(np.abs(z_a)))))
        if found is None or found[1] is None:
            frac = fa / (fa - fb)
            z = z_a + frac * (z_b - z_a)
            val = math.nan
        else:
            z = found[1]  # type: ignore[assignment]
            val = fs.cusp_test(z[:n1], float(z[n1] * scale_2))
        if not abs(val) <= 1e-2 * min(abs(fa), abs(fb)):
            continue  # not a zero: the test passed through a pole (w^T R_q1 = 0, a turning
            # point of the locus in p2 that is not a cusp) or could not be located
        u, p = fs.split(z[:n1], float(z[n1] * scale_2))
        out.append(CuspPoint(i, u.copy(), p, float(val)))
    return out


def continue_fold_curve(
    evaluate: Evaluate,
    u0: np.ndarray,
    p0: tuple[float, float],
    *,
    scales: tuple[float, float] = (1.0, 1.0),
    p1_bounds: tuple[float, float] = (-math.inf, math.inf),
    p2_bounds: tuple[float, float] = (-math.inf, math.inf),
    u_bounds: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    directions: tuple[int, ...] = (-1, +1),
    ds: float = 0.02,
    ds_min: float = 1e-6,
    ds_max: float = 0.1,
    max_steps: int = 500,
    tol: float = 1e-10,
    max_newton: int = 10,
    fd_steps: tuple[float, float, float] | None = None,
    central: bool = True,
    reuse: float = 0.0,
    progress: Callable[[int, np.ndarray, np.ndarray], object] | None = None,
) -> FoldCurve:
    """Trace the curve of folds of ``R(u; p1, p2) = 0`` through a fold near ``(u0, p0)``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(u, p) -> (R (n,), J_u (n, n))`` at ``p = (p1, p2)``.
    u0 : ndarray
        (n,) state of a fold (or a point near one) found on a one-parameter branch in p1 at
        fixed p2; it is first corrected at fixed p2 (Newton on the augmented system in
        (u, p1)).
    p0 : tuple of float
        Its parameters (p1, p2).
    scales : tuple of float, optional
        Units of (p1, p2) in the arclength (typical parameter changes per unit of u).
    p1_bounds, p2_bounds : tuple of float, optional
        The run stops where the curve leaves them.
    u_bounds : callable, optional
        ``u_bounds(u, p) -> bool``; False stops the run (e.g. contact). ``p[1]`` is the p2
        of the last evaluation (the corrector's last iterate, within its tolerance).
    directions : tuple of int, optional
        Signs of dp2/ds of the runs from the start; runs are joined into one curve (the
        first reversed), e.g. ``(-1, +1)``.
    ds, ds_min, ds_max : float, optional
        Initial, smallest and largest step (engine settings, scaled arclength).
    max_steps : int, optional
        Most steps per direction.
    tol : float, optional
        Newton tolerance.
    max_newton : int, optional
        Most Newton iterations per point.
    fd_steps : tuple of float, optional
        (h_u, h_p1, h_p2) of the second derivatives (default: 1e-6 relative, and 1e-6 ×
        scales for the parameters).
    central : bool, optional
        Central differences (default) or forward (half the evaluations).
    reuse : float, optional
        Reuse the finite-difference parts of the Jacobian within this scaled distance of
        their last evaluation (0: never; e.g. 0.01 for expensive ``evaluate``).
    progress : callable, optional
        ``progress(step, u, p)`` after every point.

    Returns
    -------
    FoldCurve
        Points along the curve with the cusp test function and the located cusps.
    """
    u0 = np.asarray(u0, dtype=float).ravel()
    n = u0.size
    s1, s2 = float(scales[0]), float(scales[1])
    steps = fd_steps or (1e-6, 1e-6 * s1, 1e-6 * s2)
    fs = FoldSystem(evaluate, n, s1, steps, central, s2, reuse)
    p_start = np.array([float(p0[0]), float(p0[1])])
    fs.init_borders(u0, p_start)
    y0 = np.append(u0, p_start[0] / s1)

    def inside(y: np.ndarray) -> bool:
        p1 = float(y[n] * s1)
        if not p1_bounds[0] <= p1 <= p1_bounds[1]:
            return False
        if u_bounds is None:
            return True
        return bool(u_bounds(y[:n].copy(), np.array([p1, fs.last_p2])))

    runs: list[ContinuationResult] = []
    state = {"step": 0}

    def run(y_start: np.ndarray, p2_start: float, d: int) -> tuple[ContinuationResult,
                                                                    np.ndarray]:
        u_s, p_s = fs.split(y_start, p2_start)
        fs.init_borders(u_s, p_s)
        tests: list[float] = []

        def prog(step: int, p2: float, y: np.ndarray) -> None:
            tests.append(fs.accept(y, p2))
            state["step"] += 1
            if progress is not None:
                u, p = fs.split(y, p2)
                progress(state["step"], u, p)

        res = continue_branch(
            fs.residual, y_start, p2_start, jacobian=fs.jacobian, ds=ds, ds_min=ds_min,
            ds_max=ds_max, direction=d, p_min=p2_bounds[0], p_max=p2_bounds[1],
            u_bounds=inside, max_steps=max_steps, tol=tol, max_newton=max_newton,
            locate_special_points=False, progress=prog, parameter_scale=s2,
            detect_loops=False)
        t = np.array(tests, dtype=float)
        if t.size != res.n_points:  # a point stored without a progress call
            t = np.array([fs.cusp_test(res.u[i], float(res.parameter[i]))
                          for i in range(res.n_points)])
        return res, t

    # one direction = one run, continued without Jacobian reuse when the corrector failed
    sides: list[tuple[np.ndarray, np.ndarray, np.ndarray, list[CuspPoint]]] = []
    finals: list[ContinuationResult] = []  # the run that ended each direction
    for d in directions:
        fs.reuse = float(reuse)
        res, tests = run(y0, float(p_start[1]), d)
        segs = [(res, tests)]
        runs.append(res)
        if (not res.success and res.message != "interrupted" and reuse > 0
                and res.n_points >= 2):
            fs.reuse = 0.0
            t_last = res.tangent[-1]
            d2 = 1 if t_last[-1] > 0 else -1 if t_last[-1] < 0 else d
            res2, tests2 = run(res.u[-1].copy(), float(res.parameter[-1]), d2)
            if res2.n_points > 1:
                segs.append((res2, tests2))
            runs.append(res2)
            finals.append(res2)
        else:
            finals.append(res)
        ys, ps, ts, cs = [], [], [], []
        off = 0
        for j, (r, t) in enumerate(segs):
            if r.n_points == 0:
                continue
            skip = 1 if j > 0 else 0
            ys.append(r.u[skip:, :n])
            ps.append(np.column_stack([r.u[skip:, n] * s1, r.parameter[skip:]]))
            ts.append(t[skip:])
            cs += [CuspPoint(off - skip + c.index, c.u, c.parameters, c.cusp_test)
                   for c in _locate_cusps(fs, r, t, s2, tol, max_newton)]
            off += r.n_points - skip
        if ys:
            sides.append((np.concatenate(ys), np.concatenate(ps), np.concatenate(ts), cs))
        if runs[-1].message == "interrupted":
            break
    parts_u, parts_p, parts_t, cusps = [], [], [], []
    offset = 0
    for k, (y, P, tests, found) in enumerate(sides):
        if k == 0 and len(sides) > 1:  # reversed: the first side ends where the curve starts
            m = y.shape[0]
            parts_u.append(y[::-1])
            parts_p.append(P[::-1])
            parts_t.append(tests[::-1])
            cusps += [CuspPoint(m - 2 - c.index, c.u, c.parameters, c.cusp_test)
                      for c in found]
            offset = m
        else:
            skip = 1 if offset else 0  # the shared start point
            parts_u.append(y[skip:])
            parts_p.append(P[skip:])
            parts_t.append(tests[skip:])
            cusps += [CuspPoint(offset - skip + c.index, c.u, c.parameters, c.cusp_test)
                      for c in found]
            offset += y.shape[0] - skip
    U = np.concatenate(parts_u) if parts_u else np.empty((0, n))
    P = np.concatenate(parts_p) if parts_p else np.empty((0, 2))
    T = np.concatenate(parts_t) if parts_t else np.empty(0)
    # success: every direction ended well (a failed run followed by a good restart is fine)
    ok = bool(finals) and all(r.success for r in finals)
    msg = "; ".join(r.message for r in runs)
    return FoldCurve(U, P, T, cusps, ok, msg, fs.n_evaluations, tuple(runs))
