"""Quasi-Newton (Broyden) corrector of shooting continuation: one variational period per point.

The engine's Newton corrector integrates the variational equations (the monodromy matrix
Φ(T) and the parameter sensitivity ∂x(T)/∂p) at every iterate: about three variational periods
per branch point on the thesis branch. A period of the state alone costs less than half of one
with the variational equations (58 µs against 135 µs of CPU for one mode per axis, 64 steps),
and the Jacobian [Φ(T) − I, ∂P/∂p] changes smoothly along the branch, so this corrector

1. starts from the engine's tangent predictor plus the curvature terms of the cubic
   z(τ) = z_ref + τ t + τ² c₂ + τ³ c₃ (c ⊥ t, τ the arclength along the tangent t) through the
   last two accepted points (a parabola through one while there is only one): on the thesis
   branch at its largest steps its error is 470 times smaller than the tangent's (median);
2. takes its first Jacobian from the exact Jacobians of the last converged points,
   interpolated (quadratic Lagrange) in τ;
3. iterates with the state alone, updating the Jacobian by Broyden's rank-one secant formula
   (C. G. Broyden, *A class of methods for solving nonlinear simultaneous equations*, Math.
   Comp. 19 (1965) 577-593);
4. integrates the variational equations at the iterate it predicts to be converged (the
   last step times the ratio of the last two steps below the tolerance; the first step's
   ratio is that of the previous correction). That evaluation is the check: its exact
   Newton step must pass the engine's tolerance, as the last step of Newton does. It also
   gives what the point needs anyway: the Floquet multipliers and the next tangent.

The result has the semantics of the engine's Newton corrector: the returned point is the
last iterate minus an exact Newton step below the tolerance, and the Jacobian is the exact
one of that last iterate. A check that does not pass, or a secant iteration whose steps shrink
by less than :data:`SWITCH_RATIO`, hands over to Newton (a variational period per iterate) for
the rest of the correction. The iteration count the engine's step control reads (grow the step
after at most 3, shrink it after 6 or more) and the iteration limit are the correction's work
in variational periods, a state-only period counting :data:`STATE_COST`: so the step sequence
follows Newton's (on the thesis branch at V_AC = 1.2 V the first branch's 126 points are
Newton's, to 1e-14).

The corrector works in the engine's scaled variables z = (u, p / parameter_scale) and its
bordered system ``[R(z) = 0; border · (z − z_ref) = s]``
(:func:`beamgyro.continuation.continue_branch`, argument ``corrector``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["HISTORY", "STATE_COST", "SWITCH_RATIO", "BroydenCorrector"]

#: a secant iteration whose steps shrink by less than this factor hands over to Newton
SWITCH_RATIO = 0.5
#: the converged points whose exact Jacobians are kept for the first Jacobian
HISTORY = 5
#: the work of a state-only period in variational periods (its cost: 0.43 for one mode per
#: axis), read by the engine's step control and the iteration limit
STATE_COST = 0.5


def _solve(a: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """a⁻¹ rhs by LAPACK's dgesv (numpy.linalg.solve's routine without its wrapper's cost;
    the same result), or None if a is singular."""
    from scipy.linalg.lapack import dgesv  # loaded with numba's first kernel anyway

    _, _, x, info = dgesv(a, rhs)
    return None if info > 0 else x


class BroydenCorrector:
    """Bordered quasi-Newton corrector for :func:`beamgyro.continuation.continue_branch`.

    Parameters
    ----------
    full : callable
        ``full(u, p) -> (x(T), Φ(T), ∂P/∂p)`` (the period map with the variational
        equations), or ``None`` where it cannot be evaluated (contact).
    state : callable
        ``state(u, p) -> x(T)`` (the state alone), or ``None`` where it cannot be evaluated.
    start_jacobian : callable
        ``start_jacobian() -> (u, p, J_u, J_p)`` or ``None``: the exact Jacobian (J_u =
        Φ(T) − I, J_p = ∂P/∂p) of the branch's start point (the engine's own Newton
        corrects it), used until this corrector has converged points of its own.
    dim : int
        State dimension n.
    scale : float
        The engine's parameter scale (z = (u, p / scale)).
    tol : float
        Newton tolerance: ``max|dz| <= tol * (1 + max|z|)``.
    max_iter : int
        Period integrations per correction.
    on_converged : callable, optional
        ``on_converged(u, p, u_eval, p_eval)`` after a converged correction: the returned
        point and the point of its last variational integration (where its Jacobian is).
    """

    def __init__(self, full: Callable[[np.ndarray, float], Any],
                 state: Callable[[np.ndarray, float], np.ndarray | None],
                 start_jacobian: Callable[[], tuple | None], dim: int, scale: float,
                 tol: float, max_iter: int, on_converged: Callable | None = None) -> None:
        self.full = full
        self.state = state
        self.start_jacobian = start_jacobian
        self.n = dim
        self.scale = float(scale)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.on_converged = on_converged
        self.first_ratio = 1.0  # |dz₂|/|dz₁| of the last correction that had both
        self._refs: list[np.ndarray] = []  # the last three reference (accepted) points
        self._history: list[tuple[np.ndarray, np.ndarray]] = []  # (z, exact [J_u, J_q])
        self._points = np.empty((HISTORY, dim + 1))  # the history's z, stacked
        self._eye = np.eye(dim)
        self._A = np.empty((dim + 1, dim + 1))
        self._rhs = np.empty(dim + 1)

    # -- the first iterate and its Jacobian -----------------------------------------------------
    def _start(self, z_guess: np.ndarray, z_ref: np.ndarray, border: np.ndarray,
               s: float) -> np.ndarray:
        """The tangent predictor ``z_guess`` plus the curvature terms of the polynomial
        z(τ) = z_ref + τ t + τ² c₂ + τ³ c₃ (c ⊥ t) through the last two reference points (the
        parabola through the last one while there is only one; ``z_guess`` itself when it is
        no tangent predictor: an event sample, a bound)."""
        refs = self._refs
        if not refs or (refs[-1] is not z_ref and not np.array_equal(refs[-1], z_ref)):
            refs.append(z_ref)  # the engine never changes a stored point
            del refs[:-3]
        if len(refs) < 2:
            return z_guess
        d = z_guess - z_ref
        d -= s * border
        if max(map(abs, d.tolist())) > 1e-12 * (1.0 + max(map(abs, z_guess.tolist()))):
            return z_guess
        back = np.array(refs[-2:-4:-1]) - z_ref  # the previous points, newest first
        taus = (back @ border).tolist()  # < 0: behind along the tangent
        t1 = taus[0]
        if t1 >= 0.0:
            return z_guess
        perp = back - np.multiply.outer(taus, border)  # their offsets normal to t
        if len(taus) == 2 and taus[1] < 1.5 * t1:  # z(τ) through both previous points
            t2 = taus[1]
            det = t1 * t1 * t2 * t2 * (t2 - t1)
            w = [s * s * t2 * t2 * (t2 - s) / det, s * s * t1 * t1 * (s - t1) / det]
        else:
            w = [s * s / (t1 * t1), 0.0][: len(taus)]
        bend = np.asarray(w) @ perp
        if math.sqrt(float(bend @ bend)) > 0.25 * abs(s):  # a sharp turn: no polynomial
            return z_guess
        return z_guess + bend

    def _initial(self, z: np.ndarray, z_ref: np.ndarray, border: np.ndarray
                 ) -> np.ndarray | None:
        """[J_u, J_q] at z: the exact Jacobians of up to three known converged points,
        Lagrange-interpolated in τ = border · (z_k − z_ref) (None: no point known)."""
        n = self.n
        hist = self._history
        if not hist:
            start = self.start_jacobian()
            if start is None:
                return None
            u, p, ju, jp = start
            b = np.empty((n, n + 1))
            b[:, :n] = ju
            b[:, n] = np.asarray(jp, dtype=float) * self.scale
            self._remember(np.append(u, p / self.scale), b)
        if len(hist) == 1:
            return hist[0][1].copy()
        base = float(border @ z_ref)
        target = float(border @ z) - base
        taus = (self._points[: len(hist)] @ border - base).tolist()
        order = sorted(range(len(hist)), key=lambda i: abs(taus[i] - target))
        first = order[0]
        gap = 0.3 * abs(taus[first] - target)  # distinct nodes: no two from one place
        if gap == 0.0:
            return hist[first][1].copy()
        nodes = [first]
        for i in order[1:]:
            if all(abs(taus[i] - taus[j]) > gap for j in nodes):
                nodes.append(i)
                if len(nodes) == 3:
                    break
        out = None
        for i in nodes:
            w = 1.0
            for j in nodes:
                if j != i:
                    w *= (target - taus[j]) / (taus[i] - taus[j])
            out = w * hist[i][1] if out is None else out + w * hist[i][1]
        return out

    def _remember(self, z: np.ndarray, b: np.ndarray) -> None:
        """Keep the exact Jacobian ``b`` of the converged point z (the last HISTORY)."""
        hist = self._history
        if len(hist) == HISTORY:
            del hist[0]
            self._points[:-1] = self._points[1:]
        self._points[len(hist)] = z
        hist.append((z, b))

    def _exact(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(residual, exact [J_u, J_q]) at z from one variational integration."""
        n = self.n
        val = self.full(z[:n], float(z[n] * self.scale))
        if val is None:
            return None
        b = np.empty((n, n + 1))
        b[:, :n] = val[1]
        b[:, :n] -= self._eye
        b[:, n] = val[2]
        b[:, n] *= self.scale
        return val[0] - z[:n], b

    # -- the correction --------------------------------------------------------------------------
    def __call__(self, z_guess: np.ndarray, z_ref: np.ndarray, border: np.ndarray, s: float,
                 max_dev: float, final_jacobian: bool = False
                 ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, int, str]:
        """Quasi-Newton on ``[R(z) = 0; border · (z − z_ref) = s]`` from ``z_guess``.

        Parameters
        ----------
        z_guess : ndarray
            The predicted point (scaled variables).
        z_ref : ndarray
            The reference point of the arclength condition.
        border : ndarray
            The arclength condition's normal (the last tangent).
        s : float
            The arclength step.
        max_dev : float
            Trust region: the largest distance of an iterate from ``z_guess``.
        final_jacobian : bool, optional
            Return the Jacobian of the returned point itself (one more variational period).

        Returns
        -------
        tuple
            ``(z, J_u, J_q, iterations, reason)`` as the engine's corrector: ``z`` is ``None``
            on failure (``reason`` says why); the Jacobians are exact, those of the last
            iterate, whose exact Newton step to ``z`` passed the tolerance (of ``z`` itself
            if ``final_jacobian``); ``iterations`` counts the period integrations.
        """
        n = self.n
        A, rhs = self._A, self._rhs
        A[n, :] = border
        z_guess = np.asarray(z_guess, dtype=float)
        z = self._start(z_guess, z_ref, border, s)
        b = self._initial(z, z_ref, border)
        exact = b is None  # no Jacobian known: Newton from the start
        r_prev = z_prev = None
        steps: list[float] = []
        secant = 0  # secant (state-only) iterates so far
        work = 0.0  # in variational periods: a state-only period counts STATE_COST
        while True:
            work += 1.0 if exact else STATE_COST
            if work > self.max_iter:
                return self._failed(self.max_iter, f"no convergence in {self.max_iter} Newton "
                                    "iterations (variational periods)")
            p = float(z[n] * self.scale)
            if exact:
                ev = self._exact(z)
                if ev is None:
                    return self._failed(work, f"non-finite residual at p={p:.9g}")
                r, b = ev
            else:
                xt = self.state(z[:n], p)
                if xt is None:
                    return self._failed(work, f"non-finite residual at p={p:.9g}")
                r = xt - z[:n]
                if r_prev is not None:  # Broyden's secant update of [J_u, J_q]
                    dzv = z - z_prev
                    b += (r - r_prev - b @ dzv)[:, None] * (dzv / float(dzv @ dzv))
            if not math.isfinite(sum(r.tolist())):
                return self._failed(work, f"non-finite residual at p={p:.9g}")
            A[:n, :] = b
            rhs[:n] = r
            rhs[n] = float(border @ (z - z_ref)) - s
            dz = _solve(A, rhs)
            if dz is None:
                return self._failed(work, f"singular bordered Jacobian at p={p:.9g}")
            dzl = dz.tolist()
            if not math.isfinite(sum(dzl)):
                return self._failed(work, "non-finite Newton step")
            z_new = z - dz
            dev = z_new - z_guess
            if math.sqrt(float(dev @ dev)) > max_dev:
                return self._failed(work, "corrector left the trust region")
            step = max(map(abs, dzl))
            steps.append(step)
            if len(steps) == 2 and secant and steps[0] > 0.0:
                self.first_ratio = min(step / steps[0], 1.0)  # how the first step contracts
            limit = self.tol * (1.0 + max(map(abs, z_new.tolist())))
            if exact and step <= limit:  # converged: the exact Jacobian of z, |z_new − z| small
                if final_jacobian:  # the Jacobian of the returned point itself
                    ev = self._exact(z_new)
                    if ev is None:
                        return self._failed(work, "non-finite residual at the converged point")
                    b, z = ev[1], z_new
                self._remember(z, b)
                if self.on_converged is not None:
                    self.on_converged(z_new[:n], float(z_new[n] * self.scale), z[:n],
                                      float(z[n] * self.scale))
                return z_new, b[:, :n].copy(), b[:, n].copy(), math.ceil(work), ""
            if not exact:
                secant += 1
                ratio = min(step / steps[-2] if len(steps) > 1 else self.first_ratio, 1.0)
                # Newton when the secant steps shrink too slowly; the check when the next
                # iterate is predicted converged
                exact = ((len(steps) > 1 and ratio > SWITCH_RATIO) or step <= limit
                         or ratio * step <= limit)
            r_prev, z_prev = r, z
            z = z_new

    @staticmethod
    def _failed(work: float, why: str) -> tuple[None, None, None, int, str]:
        return None, None, None, math.ceil(work), why
