"""Generic shooting: forced systems, the plain SciPy flow, Newton on the period map,
Floquet multipliers and continuation of periodic orbits (thesis eq. 1.6, chapter 5).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from beamgyro._core.result import Result
from beamgyro.continuation import ContinuationResult, continue_branch
from beamgyro.numerics.newton import MapContact, NewtonOptions, solve_period_map
from beamgyro.numerics.orbit import PeriodicOrbit

Method = Literal["compiled", "scipy"]
_TWO_PI = 2.0 * math.pi


# =============================================================================================
# errors and small helpers
# =============================================================================================
Contact = MapContact
"""The trajectory reached w_c = 1 or v_c = 1 (or left the domain) during the period."""

PeriodicSolution = PeriodicOrbit
"""Former name of the periodic-orbit result of :func:`shoot` (now :class:`PeriodicOrbit`)."""


def floquet_multipliers(monodromy: np.ndarray) -> np.ndarray:
    """Floquet multipliers μ: eigenvalues of the monodromy matrix Φ(T), sorted by ``|μ|`` (desc).

    Parameters
    ----------
    monodromy : ndarray
        The (N, N) state-transition matrix over one forcing period (thesis §1.5.2).

    Returns
    -------
    ndarray
        The (N,) complex multipliers, largest modulus first.
    """
    mu = np.linalg.eigvals(np.asarray(monodromy, dtype=float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def neimark_sacker_ratio(multipliers: np.ndarray) -> float:
    """Frequency ratio θ/2π ∈ (0, 1/2) of a Neimark-Sacker point.

    θ = ``|arg μ|`` of the complex multiplier pair closest to the unit circle (the pair that
    crosses it): the torus born there turns by θ per period of the map, so its second
    frequency is θ/2π times the map's frequency (strong resonances at 1/2, 1/3, 1/4).
    NaN when no complex multiplier is present.

    Parameters
    ----------
    multipliers : ndarray
        Floquet multipliers of the orbit.

    Returns
    -------
    float
        θ/2π, or NaN.
    """
    mu = np.asarray(multipliers, dtype=complex).ravel()
    cand = mu[np.abs(mu.imag) > 1e-12 * np.maximum(1.0, np.abs(mu))]
    if cand.size == 0:
        return math.nan
    m = cand[int(np.argmin(np.abs(np.abs(cand) - 1.0)))]
    return float(abs(np.angle(m)) / _TWO_PI)


# =============================================================================================
# generic forced systems (plain SciPy path)
# =============================================================================================
@dataclass(frozen=True, eq=False)
class ForcedSystem:
    """A T(p)-periodically forced system ẋ = f(t, x, p) for generic shooting (SciPy path).

    Attributes
    ----------
    rhs : ``rhs(t, x, p) -> (N,)``.
    jacobian : ``jacobian(t, x, p) -> (N, N)`` = ∂f/∂x.
    period : ``period(p) -> T`` (forcing period; the orbit's period).
    param_derivative : ``param_derivative(t, x, p) -> (N,)`` = ∂f/∂p at fixed t, x (central
        differences of ``rhs`` if ``None``).
    period_derivative : ``period_derivative(p) -> dT/dp`` (central differences if ``None``).
    events : solve_ivp events; a terminal event ends the integration as *contact*.
    """

    rhs: Callable[[float, np.ndarray, float], np.ndarray]
    jacobian: Callable[[float, np.ndarray, float], np.ndarray]
    period: Callable[[float], float]
    param_derivative: Callable[[float, np.ndarray, float], np.ndarray] | None = None
    period_derivative: Callable[[float], float] | None = None
    events: tuple = ()

    def dfdp(self, t: float, x: np.ndarray, p: float) -> np.ndarray:
        if self.param_derivative is not None:
            return np.asarray(self.param_derivative(t, x, p), dtype=float)
        h = 1e-6 * max(1.0, abs(p))
        return (np.asarray(self.rhs(t, x, p + h)) - np.asarray(self.rhs(t, x, p - h))) / (2 * h)

    def dTdp(self, p: float) -> float:
        if self.period_derivative is not None:
            return float(self.period_derivative(p))
        h = 1e-6 * max(1.0, abs(p))
        return (self.period(p + h) - self.period(p - h)) / (2 * h)


class _ScipyFlow:
    """Period map of a :class:`ForcedSystem` with variational equations by solve_ivp."""

    def __init__(self, system: ForcedSystem, dim: int, rtol: float = 1e-11,
                 atol: float = 1e-13) -> None:
        self.system = system
        self.dim = dim
        self.rtol = rtol
        self.atol = atol

    def _solve(self, x: np.ndarray, p: float, variational: bool, dense: bool):
        sysm, n = self.system, self.dim
        period = float(sysm.period(p))
        if variational:
            y0 = np.concatenate([x, np.eye(n).ravel(), np.zeros(n)])

            def fun(t: float, y: np.ndarray) -> np.ndarray:
                xx = y[:n]
                a = np.asarray(sysm.jacobian(t, xx, p), dtype=float)
                phi = y[n:n + n * n].reshape(n, n)
                return np.concatenate([np.asarray(sysm.rhs(t, xx, p), dtype=float),
                                       (a @ phi).ravel(), a @ y[n + n * n:] + sysm.dfdp(t, xx, p)])
        else:
            y0 = np.array(x, dtype=float)

            def fun(t: float, y: np.ndarray) -> np.ndarray:
                return np.asarray(sysm.rhs(t, y, p), dtype=float)

        events = [self._wrap_event(ev, p) for ev in sysm.events]
        for ev in events:
            if ev(0.0, y0) <= 0.0:
                raise Contact("the initial state is beyond a terminal event (contact)")
        from scipy.integrate import solve_ivp  # the reference path only (slow to import)

        sol = solve_ivp(fun, (0.0, period), y0, method="DOP853", rtol=self.rtol,
                        atol=self.atol, dense_output=dense, events=events or None)
        if sol.status == 1 or not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise Contact(sol.message if sol.status != 1 else "terminal event (contact)")
        return sol, period

    @staticmethod
    def _wrap_event(ev: Callable, p: float) -> Callable:
        def wrapped(t: float, y: np.ndarray) -> float:
            return ev(t, y, p)

        wrapped.terminal = getattr(ev, "terminal", True)  # type: ignore[attr-defined]
        wrapped.direction = getattr(ev, "direction", 0)  # type: ignore[attr-defined]
        return wrapped

    def __call__(self, x: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x(T), Φ(T), ∂P/∂p) for the start state x at parameter p."""
        n = self.dim
        sol, period = self._solve(np.asarray(x, dtype=float), p, True, False)
        y = sol.y[:, -1]
        xt = y[:n]
        dpdp = y[n + n * n:] + np.asarray(self.system.rhs(period, xt, p)) * self.system.dTdp(p)
        return xt.copy(), y[n:n + n * n].reshape(n, n).copy(), dpdp

    def trajectory(self, x: np.ndarray, p: float, samples: int = 401
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, X (samples, N), Ẋ (samples, N)) over one period."""
        sol, period = self._solve(np.asarray(x, dtype=float), p, False, True)
        t = np.linspace(0.0, period, samples)
        xs = sol.sol(t).T
        dx = np.array([self.system.rhs(ti, xi, p) for ti, xi in zip(t, xs, strict=True)])
        return t, xs, dx


# =============================================================================================
# generic shooting (Newton on P) and continuation
# =============================================================================================
def _newton(flow: Callable, x0: np.ndarray, p: float, tol: float, max_iter: int,
            max_step: float = 0.2) -> tuple[np.ndarray, np.ndarray | None, float, int, str, str]:
    """Newton on P(x) = Φ_T(x) − x at parameter p (:func:`~beamgyro.numerics.newton.
    solve_period_map` with the analytic monodromy, step limit ``max_step``, backtracking away
    from contact). Returns (x, Φ(T) or None, |P|, iterations, outcome, message).
    """
    res = solve_period_map(lambda x, _jac: flow(x, p)[:2], x0,
                           NewtonOptions(tol=tol, max_iter=max_iter, max_step=max_step))
    return res.x, res.jacobian, res.residual_norm, res.n_iterations, res.outcome, res.message


def _settle(flow: Any, x0: np.ndarray, p: float, tol: float, max_iter: int,
            max_periods: int = 3000, chunk: int = 25
            ) -> tuple[np.ndarray, np.ndarray | None, float, int, str, str]:
    """Newton from x0; if it fails, integrate the motion from x0 forward (long-time integration,
    as in thesis §5.6.2) and retry Newton every ``chunk`` periods until it converges.

    Contact during the integration is the outcome "contact" (dynamic pull-in from x0).
    """
    res = _newton(flow, x0, p, tol, max_iter)
    if res[4] == "converged" or not hasattr(flow, "advance"):
        return res
    y = np.array(x0, dtype=float)
    done = 0
    while done < max_periods:
        try:
            y = flow.advance(y, p, chunk)
        except Contact:
            return (y, None, math.inf, res[3], "contact",
                    f"Newton did not converge from the initial state and the motion from it "
                    f"reaches the electrode within {done + chunk} forcing periods (contact: "
                    "dynamic pull-in)")
        done += chunk
        r2 = _newton(flow, y, p, tol, 10)
        if r2[4] == "converged":
            return (*r2[:5], f"converged after {done} periods of time integration from the "
                    f"initial state ({r2[5]})")
    return (*res[:5], f"{res[5]}; no periodic orbit reached after {max_periods} periods of "
            "time integration")


def shoot(
    system: ForcedSystem,
    x0: np.ndarray,
    p: float,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    samples: int = 401,
    max_step: float = math.inf,
) -> PeriodicOrbit:
    """Periodic orbit of a generic forced system by shooting (plain SciPy path, eq. 1.6).

    Parameters
    ----------
    system : ForcedSystem
        The forced system (period T(p), right-hand side, Jacobian).
    x0 : ndarray
        Initial guess of x(0).
    p : float
        Parameter value.
    tol : float, optional
        Newton tolerance on max|Δx| relative to 1 + max|x|.
    max_iter : int, optional
        Newton iterations.
    rtol, atol : float, optional
        Tolerances of the variational integration (solve_ivp, DOP853).
    samples : int, optional
        Points of the returned trajectory (0: none).
    max_step : float, optional
        Bound on max|Δx| of one Newton iteration (damped Newton far from the orbit).

    Returns
    -------
    PeriodicOrbit
        (:meth:`PeriodicOrbit.generic`: ``parameter``, ``t`` and ``trajectory`` are set.)
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    flow = _ScipyFlow(system, x0.size, rtol, atol)
    x, phi, rn, it, outcome, msg = _newton(flow, x0, p, tol, max_iter, max_step)
    period = float(system.period(p))
    if phi is None:
        phi = np.full((x.size, x.size), np.nan)
        mu = np.full(x.size, np.nan, dtype=complex)
    else:
        mu = floquet_multipliers(phi)
    ok = outcome == "converged"
    t = traj = None
    if ok and samples:
        t, traj, _ = flow.trajectory(x, p, samples)
    return PeriodicOrbit.generic(x, float(p), period, phi, mu,
                                 stable=bool(ok and np.all(np.abs(mu) < 1)), residual_norm=rn,
                                 n_iterations=it, outcome=outcome, message=msg, t=t,
                                 trajectory=traj)


@dataclass(frozen=True, eq=False, repr=False)
class OrbitBranch(Result):
    """A continued branch of periodic orbits (generic; see :func:`continue_orbits`).

    Attributes
    ----------
    state : (n_points, N) x(0) along the branch.
    parameter : (n_points,) parameter values.
    multipliers : (n_points, N) Floquet multipliers (complex), sorted by modulus.
    stable : (n_points,) bool.
    special_points : list of (kind, parameter, state, multipliers) dicts; kinds "fold"
        (cyclic fold: a multiplier through +1 at a turning point), "period-doubling",
        "neimark-sacker", "branch-point" (+1 not at a turning point), "contact".
    success, message : continuation outcome; contact (the orbit reaching the gap) ends a
        branch with ``success=True`` and ``outcome="contact"``.
    outcome : "bound", "contact", "interrupted", "failed", "max-steps", "closed-loop".
    continuation : the engine's raw result.
    period_multiple : the orbits' period in forcing periods (1: T-periodic; 2: the branch
        born at a period-doubling, continued on the 2T map; see
        :mod:`beamgyro.shooting.branch_switching`). The
        state, multipliers and stability are those of the ``period_multiple``·T map.
    """

    state: np.ndarray
    parameter: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    special_points: list[dict]
    success: bool
    message: str
    outcome: str
    continuation: ContinuationResult = field(repr=False)
    period_multiple: int = 1

    @property
    def folds(self) -> list[dict]:
        """Special points of kind "fold"."""
        return [sp for sp in self.special_points if sp["kind"] == "fold"]

    @property
    def n_points(self) -> int:
        """Number of branch points."""
        return int(self.parameter.shape[0])


_KIND_NAMES = {"fold": "fold", "period-doubling": "period-doubling",
               "neimark-sacker": "neimark-sacker", "stability": "branch-point", "hopf": "hopf"}


class _CachedProblem:
    """Residual/Jacobian/stability callbacks of P(x, p) = Φ_T(x; p) − x for the engine."""

    def __init__(self, flow: Callable, dim: int) -> None:
        self.flow = flow
        self.dim = dim
        self.eye = np.eye(dim)
        self.key: tuple | None = None
        self.value: tuple | None = None
        self.contacts = 0  # contact events since the last accepted point
        self.last_contact: str = ""
        self.last_exact: tuple | None = None  # (u, p, J_u, J_p) of the last variational call

    def _eval(self, u: np.ndarray, p: float) -> tuple:
        key = (u.tobytes(), float(p))
        if key != self.key:
            try:
                self.value = self.flow(u, p)
            except Contact as exc:
                self.contacts += 1
                self.last_contact = str(exc)
                self.value = None
            self.key = key
            if self.value is not None:
                self.last_exact = (u.copy(), float(p), self.value[1] - self.eye,
                                   self.value[2])
        return self.value  # type: ignore[return-value]

    def full(self, u: np.ndarray, p: float) -> tuple | None:
        """(x(T), Φ(T), ∂P/∂p) at (u, p), or None at contact."""
        return self._eval(u, p)

    def state(self, u: np.ndarray, p: float) -> np.ndarray | None:
        """x(T) alone at (u, p) (no variational equations), or None at contact."""
        try:
            return self.flow.state_map(u, p)
        except Contact as exc:
            self.contacts += 1
            self.last_contact = str(exc)
            return None

    def residual(self, u: np.ndarray, p: float) -> np.ndarray:
        val = self._eval(u, p)
        if val is None:
            return np.full(self.dim, np.nan)
        return val[0] - u

    def jacobian(self, u: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        val = self._eval(u, p)
        if val is None:
            return np.full((self.dim, self.dim), np.nan), np.full(self.dim, np.nan)
        return val[1] - self.eye, val[2]

    def stability(self, u: np.ndarray, p: float, ju: np.ndarray) -> np.ndarray:
        return floquet_multipliers(ju + self.eye)


def _continue(
    flow: Callable,
    dim: int,
    x0: np.ndarray,
    p0: float,
    *,
    p_min: float,
    p_max: float,
    direction: int,
    ds: float,
    ds_min: float,
    ds_max: float,
    max_steps: int,
    parameter_scale: float,
    tol: float,
    max_newton: int = 10,
    progress: Callable | None = None,
    u_bounds: Callable | None = None,
    pname: str = "p",
    period_multiple: int = 1,
    corrector: str = "newton",
) -> OrbitBranch:
    prob = _CachedProblem(flow, dim)
    custom = None
    if corrector == "broyden" and hasattr(flow, "state_map"):
        from beamgyro.shooting.corrector import BroydenCorrector

        keep = getattr(flow, "keep", None)
        if keep is not None:
            flow.keep_trajectories()
        custom = BroydenCorrector(prob.full, prob.state, lambda: prob.last_exact, dim,
                                  parameter_scale, tol, max_newton, keep)

    def prog(step: int, p: float, u: np.ndarray) -> None:
        prob.contacts = 0
        if progress is not None:
            progress(step, p, u)

    res = continue_branch(
        prob.residual, x0, p0, jacobian=prob.jacobian, stability=prob.stability,
        stability_kind="discrete", ds=ds, ds_min=ds_min, ds_max=ds_max, direction=direction,
        p_min=p_min, p_max=p_max, u_bounds=u_bounds, max_steps=max_steps, tol=tol,
        max_newton=max_newton, progress=prog, parameter_scale=parameter_scale,
        detect_loops=False, corrector=custom,
    )
    mus = (np.array([np.asarray(e) for e in res.eigenvalues]) if res.eigenvalues
           else np.empty((0, dim), dtype=complex))
    specials = []
    for sp in res.special_points:
        ev = sp.eigenvalues
        if ev is None:
            try:
                ev = floquet_multipliers(flow(sp.u, sp.parameter)[1])
            except Contact:
                ev = np.full(dim, np.nan, dtype=complex)
        entry = {"kind": _KIND_NAMES.get(sp.kind, sp.kind), "parameter": sp.parameter,
                 "state": sp.u, "multipliers": np.asarray(ev), "index": sp.index,
                 "period_multiple": int(period_multiple)}
        if entry["kind"] == "neimark-sacker":
            entry["frequency_ratio"] = neimark_sacker_ratio(np.asarray(ev))
        specials.append(entry)
    msg = res.message
    if res.message == "interrupted":
        outcome, success = "interrupted", False
    elif not res.success and prob.contacts > 0:
        p_last = float(res.parameter[-1]) if res.n_points else p0
        outcome, success = "contact", True
        msg = (f"contact: beyond {pname} = {p_last:.8g} the periodic orbit reaches the electrode "
               f"(dynamic pull-in); branch stopped [{prob.last_contact}]")
        if res.n_points:
            specials.append({"kind": "contact", "parameter": p_last, "state": res.u[-1],
                             "multipliers": mus[-1], "index": res.n_points - 1,
                             "period_multiple": int(period_multiple)})
    elif res.success and res.message.startswith("reached parameter bound"):
        outcome, success = "bound", True
    elif res.success and res.message == "max_steps reached":
        outcome, success = "max-steps", True
    elif res.success:
        outcome, success = "stopped", True
    else:
        outcome, success = "failed", False
    stable = res.stable if res.stable is not None else np.zeros(res.n_points, dtype=bool)
    return OrbitBranch(res.u, res.parameter, mus, stable, specials, success, msg, outcome, res,
                       int(period_multiple))


def continue_orbits(
    system: ForcedSystem,
    x0: np.ndarray,
    p0: float,
    *,
    p_min: float = -math.inf,
    p_max: float = math.inf,
    direction: int = 1,
    ds: float = 1e-2,
    ds_min: float = 1e-7,
    ds_max: float = 5e-2,
    max_steps: int = 500,
    parameter_scale: float = 1.0,
    tol: float = 1e-10,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> OrbitBranch:
    """Continue periodic orbits of a generic :class:`ForcedSystem` in its parameter p.

    Pseudo-arclength continuation (:func:`beamgyro.continuation.continue_branch`, discrete
    stability = Floquet multipliers) of P(x, p) = Φ_T(x; p) − x; the parameter derivative
    ∂P/∂p = S(T) + f(T, x(T)) dT/dp comes from the sensitivity equations (plain SciPy path).
    Folds (cyclic folds), period-doubling and Neimark-Sacker points are located.

    Parameters
    ----------
    system : ForcedSystem
        The forced system.
    x0 : ndarray
        A periodic orbit's x(0) at ``p0`` (or a guess close to it).
    p0 : float
        Start parameter.
    p_min, p_max : float, optional
        Parameter bounds of the branch.
    direction : {1, -1}, optional
        Initial direction of the parameter.
    ds, ds_min, ds_max : float, optional
        Initial, smallest and largest arclength steps.
    max_steps : int, optional
        Most continuation steps.
    parameter_scale : float, optional
        Weight of the parameter in the arclength.
    tol : float, optional
        Newton tolerance of the corrector.
    rtol, atol : float, optional
        Tolerances of the variational integration.
    progress : callable, optional
        ``progress(step, p, x0)`` after every point; KeyboardInterrupt returns the partial
        branch (``outcome="interrupted"``).

    Returns
    -------
    OrbitBranch
        The branch with its multipliers, stability and special points.
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    flow = _ScipyFlow(system, x0.size, rtol, atol)
    return _continue(flow, x0.size, x0, p0, p_min=p_min, p_max=p_max, direction=direction,
                     ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps,
                     parameter_scale=parameter_scale, tol=tol, progress=progress)


