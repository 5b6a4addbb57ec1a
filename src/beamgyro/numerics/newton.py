"""The one Newton solver for fixed points of a period map, P(x) = Φ_T(x) − x = 0 (eq. 1.6).

Shooting (analytic monodromy from the variational equations) and attractor refinement in
global dynamics (finite-difference Jacobian of an m-period Poincaré map) both call
:func:`solve_period_map`; they differ only in the options they pass:

* ``backtrack="contact"`` — a trial step whose orbit reaches the electrode is halved (the
  map raises :class:`MapContact`); otherwise the full (step-limited) Newton step is taken.
* ``backtrack="residual"`` — a trial step is halved until the scaled residual decreases
  (robust next to cyclic folds, where the map is strongly nonlinear).

Convergence: the accepted step satisfies max abs(scale·Δx) ≤ ``tol``·(1 + max abs(x)), or the scaled
residual max abs(scale·P(x)) is below ``residual_tol``. ``accept_tol`` (> 0) accepts a point whose
residual is that small when the iteration stalls (backtracking exhausted or ``max_iter``
reached). ``scale`` weights the state components (default ones).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from beamgyro._core.result import Result

__all__ = ["MapContact", "NewtonOptions", "NewtonResult", "finite_difference_map",
           "solve_period_map"]


class MapContact(Exception):
    """Raised by a period map whose orbit reaches the electrode (contact is an outcome)."""


@dataclass(frozen=True)
class NewtonOptions:
    """Options of :func:`solve_period_map` (see the module doc).

    Attributes
    ----------
    tol : relative step tolerance.
    max_iter : Newton iterations.
    max_step : bound of max abs(scale·Δx) for one iteration (states are O(gap) for the ROM).
    backtrack : "contact" or "residual".
    residual_tol : converged when the scaled residual is below it (0: off).
    accept_tol : accept a stalled iteration whose scaled residual is below it (0: off).
    max_halvings : trial-step halvings of the residual backtracking.
    """

    tol: float = 1e-10
    max_iter: int = 30
    max_step: float = 0.2
    backtrack: Literal["contact", "residual"] = "contact"
    residual_tol: float = 0.0
    accept_tol: float = 0.0
    max_halvings: int = 10


@dataclass(frozen=True, eq=False, repr=False)
class NewtonResult(Result):
    """Outcome of :func:`solve_period_map`.

    Attributes
    ----------
    x : the last iterate (the fixed point when ``success``).
    jacobian : ∂Φ_T/∂x at ``x`` (the monodromy matrix for a one-period map), or None.
    residual_norm : abs(Φ_T(x) − x) (2-norm, unscaled) at ``x``.
    n_iterations : Newton iterations done.
    outcome : "converged", "contact", "singular" or "no-convergence".
    message : what happened, for people.
    """

    x: np.ndarray
    jacobian: np.ndarray | None
    residual_norm: float
    n_iterations: int
    outcome: str
    message: str

    @property
    def success(self) -> bool:
        """True when converged."""
        return self.outcome == "converged"


PeriodMap = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None]]


def finite_difference_map(batch_map: Callable[[np.ndarray], np.ndarray], eps: np.ndarray
                          ) -> PeriodMap:
    """A period map with a forward-difference Jacobian from a batched map.

    ``batch_map(X)`` maps the rows of X (k, m) and raises :class:`MapContact` when any row
    reaches contact; ``eps`` (m,) are the difference steps.

    Parameters
    ----------
    batch_map : callable
        ``batch_map(X)`` maps the rows of X (k, m); raises :class:`MapContact` when any row
        reaches contact.
    eps : ndarray
        (m,) forward-difference steps.

    Returns
    -------
    callable
        ``period_map(x, jacobian) -> (Φ_T(x), ∂Φ_T/∂x or None)`` for :func:`solve_period_map`.
    """
    eps = np.asarray(eps, dtype=float)

    def period_map(x: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        if not jacobian:
            return batch_map(x[None, :])[0], None
        X1 = batch_map(np.vstack([x, x + np.diag(eps)]))
        return X1[0], (X1[1:] - X1[0]).T / eps

    return period_map


def solve_period_map(period_map: PeriodMap, x0: np.ndarray,
                     options: NewtonOptions | None = None,
                     scale: np.ndarray | None = None) -> NewtonResult:
    """Newton iteration on P(x) = Φ_T(x) − x.

    Parameters
    ----------
    period_map : callable
        ``period_map(x, jacobian) -> (Φ_T(x), ∂Φ_T/∂x or None)``; the Jacobian is needed only
        when ``jacobian`` is True (a map with a free Jacobian may always give it). Raises
        :class:`MapContact` when the orbit from x reaches the electrode.
    x0 : ndarray
        Initial guess.
    options : NewtonOptions, optional
        Tolerances, iteration limits and the backtracking rule.
    scale : ndarray, optional
        Weights of the state components in the step and residual norms.

    Returns
    -------
    NewtonResult
        The last iterate, the Jacobian there, the residual and the outcome.
    """
    opt = options or NewtonOptions()
    x = np.array(x0, dtype=float)
    m = x.size
    w = np.ones(m) if scale is None else np.asarray(scale, dtype=float)
    eye = np.eye(m)

    def norm(v: np.ndarray) -> float:
        return float(np.max(np.abs(w * v)))

    try:
        xt, jac = period_map(x, True)
    except MapContact as exc:
        return NewtonResult(x, None, math.inf, 0, "contact",
                            f"the initial guess reaches contact ({exc})")
    for it in range(1, opt.max_iter + 1):
        r = xt - x
        rn = norm(r)
        if opt.residual_tol > 0 and rn < opt.residual_tol:
            return NewtonResult(x, jac, float(np.linalg.norm(r)), it - 1, "converged",
                                f"converged in {it - 1} Newton iterations")
        try:
            dx = np.linalg.solve(jac - eye, -r)
        except np.linalg.LinAlgError:
            return NewtonResult(x, jac, float(np.linalg.norm(r)), it, "singular",
                                "Φ(T) − I is singular (a multiplier is +1)")
        big = norm(dx)
        lam = min(1.0, opt.max_step / big) if big > 0 else 1.0
        halvings = 0
        while True:
            xn = x + lam * dx
            try:
                xt_n, jac_n = period_map(xn, opt.backtrack == "contact")
            except MapContact as exc:
                lam *= 0.5
                halvings += 1
                if lam < 1e-4 or (opt.backtrack == "residual" and halvings > opt.max_halvings):
                    return NewtonResult(x, jac, float(np.linalg.norm(r)), it, "contact", (
                        f"Newton is driven to contact with the electrode ({exc}): no periodic "
                        "orbit near the initial guess (dynamic pull-in)"))
                continue
            if opt.backtrack == "contact" or norm(xt_n - xn) < rn:
                break
            lam *= 0.5
            halvings += 1
            if halvings >= opt.max_halvings:
                ok = opt.accept_tol > 0 and rn < opt.accept_tol
                return NewtonResult(x, jac, float(np.linalg.norm(r)), it,
                                    "converged" if ok else "no-convergence",
                                    "converged (residual below the acceptance tolerance)" if ok
                                    else "the residual does not decrease along the Newton step")
        if jac_n is None:
            try:
                xt_n, jac_n = period_map(xn, True)
            except MapContact as exc:
                return NewtonResult(x, jac, float(np.linalg.norm(r)), it, "contact",
                                    f"contact while differencing the map ({exc})")
        x, xt, jac = xn, xt_n, jac_n
        if not np.all(np.isfinite(x)):
            return NewtonResult(x, None, math.inf, it, "no-convergence", "Newton diverged")
        if lam * big <= opt.tol * (1.0 + float(np.max(np.abs(x)))):
            return NewtonResult(x, jac, float(np.linalg.norm(xt - x)), it, "converged",
                                f"converged in {it} Newton iterations")
    r = xt - x
    ok = opt.accept_tol > 0 and norm(r) < opt.accept_tol
    return NewtonResult(x, jac, float(np.linalg.norm(r)), opt.max_iter,
                        "converged" if ok else "no-convergence",
                        "converged (residual below the acceptance tolerance)" if ok
                        else f"no convergence in {opt.max_iter} iterations")
