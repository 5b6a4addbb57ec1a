"""The one dense Newton solver, f(x) = 0, and its period-map form P(x) = Φ_T(x) − x = 0.

:func:`newton_solve` is the package's Newton iteration for dense systems. Its callers differ
only in the :class:`NewtonOptions` they pass: the period map of shooting and of attractor
refinement (:func:`solve_period_map`, eq. 1.6), the static equilibrium of the ROM, the
steady states of the slow flow, the fixed-parameter corrector of the continuation engine.

One iteration at x: f = f(x), J = jac(x) (``jac`` is always called right after ``fun`` at
the same x, so a caller may share work between them), the Newton step Δx = −J⁻¹ f (least
squares where J is singular with ``singular="lstsq"``), damped to λ = min(1, max_step /
max abs(w·Δx)), then

* ``backtrack="none"`` — the step is taken; f and J at the new point are evaluated by the
  next iteration (a converged run does not evaluate them at the solution: its ``jacobian``
  is the last one evaluated);
* ``backtrack="contact"`` — the trial point x + λΔx is evaluated at once; where ``fun``
  raises one of ``failures`` (the period map: :class:`MapContact`, the orbit reaches the
  electrode) λ is halved, down to 1e-4;
* ``backtrack="residual"`` — λ is also halved until the scaled residual decreases (at most
  ``max_halvings`` times; robust next to cyclic folds, where the map is strongly
  nonlinear).

With backtracking the accepted point's Jacobian is evaluated before the stopping test, so
the result carries f and J at the solution.

Stopping rule (the only one): converged when, before a step, the scaled residual max abs(w·f)
is below ``residual_tol`` (> 0), or when the accepted step satisfies max abs(w·λΔx) ≤
``tol``·(1 + max abs(x)) — or ≤ ``step_atol`` where that is set (an absolute step
tolerance); otherwise after ``max_iter`` iterations (or a stalled backtracking) the run
fails, unless ``accept_tol`` (> 0) accepts a point whose scaled residual is that small. A
trial point outside ``valid`` or a non-finite iterate stops the run. ``scale`` (w) weights
the components (default ones).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from beamgyro._core.result import Result

__all__ = ["MapContact", "NewtonOptions", "NewtonResult", "finite_difference_map",
           "newton_solve", "solve_period_map"]


class MapContact(Exception):
    """Raised by a period map whose orbit reaches the electrode (contact is an outcome)."""


@dataclass(frozen=True)
class NewtonOptions:
    """Options of :func:`newton_solve` and :func:`solve_period_map` (see the module doc).

    The defaults are the period map's (:func:`solve_period_map`); :func:`newton_solve`
    without options takes full steps, ``NewtonOptions(max_step=inf, backtrack="none")``.

    Attributes
    ----------
    tol : relative step tolerance: max abs(w·Δx) ≤ tol·(1 + max abs(x)).
    max_iter : Newton iterations.
    max_step : bound of max abs(scale·Δx) for one iteration (states are O(gap) for the ROM).
    backtrack : "none", "contact" or "residual" (module doc).
    residual_tol : converged when the scaled residual is below it (0: off).
    accept_tol : accept a stalled iteration whose scaled residual is below it (0: off).
    max_halvings : trial-step halvings of the residual backtracking.
    step_atol : absolute step tolerance, max abs(w·Δx) ≤ step_atol, in place of the relative
        one (None: the relative rule).
    singular : "stop" (outcome "singular") or "lstsq" (least-squares step) where J is
        singular.
    """

    tol: float = 1e-10
    max_iter: int = 30
    max_step: float = 0.2
    backtrack: Literal["none", "contact", "residual"] = "contact"
    residual_tol: float = 0.0
    accept_tol: float = 0.0
    max_halvings: int = 10
    step_atol: float | None = None
    singular: Literal["stop", "lstsq"] = "stop"


DENSE = NewtonOptions(max_step=math.inf, backtrack="none")
"""Plain Newton: full steps, no backtracking (the default of :func:`newton_solve`)."""


@dataclass(frozen=True, eq=False, repr=False)
class NewtonResult(Result):
    """Outcome of :func:`newton_solve` / :func:`solve_period_map`.

    Attributes
    ----------
    x : the last iterate (the solution when ``success``).
    jacobian : the Jacobian at ``x`` (of f for :func:`newton_solve` — with backtracking
        "none", of the last evaluated iterate —; ∂Φ_T/∂x, the monodromy matrix for a
        one-period map, for :func:`solve_period_map`), or None.
    residual_norm : abs(f) (2-norm, unscaled) at the last evaluated iterate.
    n_iterations : Newton iterations done.
    outcome : "converged", "singular", "no-convergence", "invalid" (an iterate outside
        ``valid``) or, where ``fun`` raised one of ``failures``, "failed-start" (at x0),
        "failed-step" (along every damped step), "failed-jacobian" (evaluating J at the
        accepted point); :func:`solve_period_map` calls the last three "contact".
    message : what happened, for people.
    error : the exception of a failed evaluation (None otherwise).
    """

    x: np.ndarray
    jacobian: np.ndarray | None
    residual_norm: float
    n_iterations: int
    outcome: str
    message: str
    error: BaseException | None = None

    @property
    def success(self) -> bool:
        """True when converged."""
        return self.outcome == "converged"


def newton_solve(fun: Callable[[np.ndarray], np.ndarray],
                 jac: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
                 options: NewtonOptions | None = None, *, scale: np.ndarray | None = None,
                 failures: tuple[type[BaseException], ...] = (),
                 valid: Callable[[np.ndarray], bool] | None = None) -> NewtonResult:
    """Newton's method on the dense system f(x) = 0 (the one stopping rule: module doc).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> f`` (m,).
    jac : callable
        ``jac(x) -> J`` (m, m), called right after ``fun(x)`` at the same x.
    x0 : ndarray
        Initial guess.
    options : NewtonOptions, optional
        Tolerances, iteration limit, damping and backtracking (default: :data:`DENSE`).
    scale : ndarray, optional
        Weights w of the components in the step and residual norms.
    failures : tuple of exception types, optional
        Exceptions of ``fun`` / ``jac`` that mean "cannot be evaluated here": a trial step is
        halved ("contact" / "residual" backtracking), elsewhere the run stops with a
        "failed-..." outcome. Other exceptions propagate.
    valid : callable, optional
        ``valid(x) -> bool`` after every step; False stops the run (outcome "invalid").

    Returns
    -------
    NewtonResult
        The last iterate, the Jacobian, the residual and the outcome.
    """
    opt = DENSE if options is None else options
    x = np.array(x0, dtype=float)
    w = np.ones(x.size) if scale is None else np.asarray(scale, dtype=float)
    eager = opt.backtrack != "none"

    def norm(v: np.ndarray) -> float:
        return float(np.max(np.abs(w * v)))

    def done(outcome: str, message: str, it: int, error: BaseException | None = None
             ) -> NewtonResult:
        return NewtonResult(x, j, float(np.linalg.norm(f)), it, outcome, message, error)

    try:
        f = np.asarray(fun(x), dtype=float)
        j = np.asarray(jac(x), dtype=float) if eager else None
    except failures as exc:
        return NewtonResult(x, None, math.inf, 0, "failed-start",
                            f"the initial guess cannot be evaluated ({exc})", exc)
    for it in range(1, opt.max_iter + 1):
        if f is None:
            try:
                f = np.asarray(fun(x), dtype=float)
            except failures as exc:
                return NewtonResult(x, None, math.inf, it - 1, "failed-step",
                                    f"the Newton step leads where f cannot be evaluated ({exc})",
                                    exc)
        rn = norm(f)
        if opt.residual_tol > 0 and rn < opt.residual_tol:
            return done("converged", f"converged in {it - 1} Newton iterations", it - 1)
        if j is None:
            try:
                j = np.asarray(jac(x), dtype=float)
            except failures as exc:
                return done("failed-jacobian", f"the Jacobian cannot be evaluated ({exc})",
                            it - 1, exc)
        try:
            dx = np.linalg.solve(j, -f)
        except np.linalg.LinAlgError:
            if opt.singular != "lstsq":
                return done("singular", "the Jacobian is singular", it)
            dx = np.linalg.lstsq(j, -f, rcond=None)[0]
        big = norm(dx)
        lam = min(1.0, opt.max_step / big) if big > 0 else 1.0
        if eager:
            halvings = 0
            while True:
                xn = x + lam * dx
                try:
                    fn = np.asarray(fun(xn), dtype=float)
                except failures as exc:
                    lam *= 0.5
                    halvings += 1
                    if lam < 1e-4 or (opt.backtrack == "residual"
                                      and halvings > opt.max_halvings):
                        return done("failed-step", f"every damped step fails ({exc})", it, exc)
                    continue
                if opt.backtrack == "contact" or norm(fn) < rn:
                    break
                lam *= 0.5
                halvings += 1
                if halvings >= opt.max_halvings:
                    if opt.accept_tol > 0 and rn < opt.accept_tol:
                        return done("converged",
                                    "converged (residual below the acceptance tolerance)", it)
                    return done("no-convergence",
                                "the residual does not decrease along the Newton step", it)
            try:
                jn = np.asarray(jac(xn), dtype=float)
            except failures as exc:
                return done("failed-jacobian", f"the Jacobian cannot be evaluated ({exc})",
                            it, exc)
            x, f, j = xn, fn, jn
        else:
            x = x + lam * dx
            f_last, j_last = f, j
            f, j = None, None
        if not np.all(np.isfinite(x)):
            return NewtonResult(x, None, math.inf, it, "no-convergence", "Newton diverged")
        if valid is not None and not valid(x):
            if f is None:
                f, j = f_last, j_last
            return done("invalid", "an iterate left the valid region", it)
        limit = (opt.tol * (1.0 + float(np.max(np.abs(x)))) if opt.step_atol is None
                 else opt.step_atol)
        if lam * big <= limit:
            if f is None:
                f, j = f_last, j_last
            return done("converged", f"converged in {it} Newton iterations", it)
    if f is None:
        if opt.accept_tol > 0:
            f = np.asarray(fun(x), dtype=float)
            j = None
        else:
            f, j = f_last, j_last
    ok = opt.accept_tol > 0 and norm(f) < opt.accept_tol
    return done("converged" if ok else "no-convergence",
                "converged (residual below the acceptance tolerance)" if ok
                else f"no convergence in {opt.max_iter} iterations", opt.max_iter)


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
    """Newton iteration on P(x) = Φ_T(x) − x (:func:`newton_solve` on the period map).

    Parameters
    ----------
    period_map : callable
        ``period_map(x, jacobian) -> (Φ_T(x), ∂Φ_T/∂x or None)``; the Jacobian is needed only
        when ``jacobian`` is True (a map with a free Jacobian may always give it). Raises
        :class:`MapContact` when the orbit from x reaches the electrode.
    x0 : ndarray
        Initial guess.
    options : NewtonOptions, optional
        Tolerances, iteration limits and the backtracking rule (default: damped steps of at
        most 0.2, halved away from contact).
    scale : ndarray, optional
        Weights of the state components in the step and residual norms.

    Returns
    -------
    NewtonResult
        The last iterate, the Jacobian ∂Φ_T/∂x there, the residual and the outcome
        ("contact" where the orbit reaches the electrode).
    """
    opt = options or NewtonOptions()
    eye = np.eye(np.size(x0))
    last: dict[str, np.ndarray | None] = {"x": None, "jac": None}
    first = [True]
    pairs: list[tuple[np.ndarray, np.ndarray]] = []  # (Φ'(T) − I, Φ'(T)) handed out

    def fun(x: np.ndarray) -> np.ndarray:
        # the first evaluation and every trial point of the contact rule carry Φ'(T) at once
        xt, jac = period_map(x, first[0] or opt.backtrack == "contact")
        first[0] = False
        last["x"], last["jac"] = x, jac
        return xt - x

    def jacobian(x: np.ndarray) -> np.ndarray:
        if last["x"] is not x or last["jac"] is None:
            _, last["jac"] = period_map(x, True)
            last["x"] = x
        raw = np.asarray(last["jac"], dtype=float)
        pairs.append((raw - eye, raw))
        return pairs[-1][0]

    res = newton_solve(fun, jacobian, x0, opt, scale=scale, failures=(MapContact,))
    mono = next((raw for j, raw in reversed(pairs) if j is res.jacobian), None)
    messages = {
        "failed-start": f"the initial guess reaches contact ({res.error})",
        "failed-step": (f"Newton is driven to contact with the electrode ({res.error}): no "
                        "periodic orbit near the initial guess (dynamic pull-in)"),
        "failed-jacobian": f"contact while differencing the map ({res.error})",
        "singular": "Φ(T) − I is singular (a multiplier is +1)"}
    if res.outcome in messages:
        outcome = "singular" if res.outcome == "singular" else "contact"
        return NewtonResult(res.x, mono, res.residual_norm, res.n_iterations, outcome,
                            messages[res.outcome], res.error)
    return NewtonResult(res.x, mono, res.residual_norm, res.n_iterations, res.outcome,
                        res.message, res.error)
