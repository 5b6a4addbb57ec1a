"""Periodic orbits of the full reduced-order model: shooting, Floquet multipliers, continuation.

Thesis chapter 5 (and §1.5.2): a T-periodic orbit of the non-autonomous system ẋ = f(t, x) with
forcing period T = 2π/Ω̂_e is a fixed point of the period map, i.e. a zero of

    P(x₀) = Φ_T(x₀) − x₀                                             (thesis eq. 1.6)

solved by Newton with the Jacobian ∂P/∂x₀ = Φ(T) − I, where the state-transition matrix Φ solves
the variational equations Φ̇ = ∂f/∂x Φ, Φ(0) = I. Φ(T) is the monodromy matrix; its eigenvalues
are the Floquet multipliers μ (the orbit is asymptotically stable iff all |μ| < 1). The system is
non-autonomous, so there is no trivial multiplier +1. Branches of orbits are continued in the
forcing frequency (frequency-response, parameter σ [Hz]) or in V_AC (force-response) with the one
continuation engine, :func:`beamgyro.continuation.continue_branch` (``stability_kind =
"discrete"``): a multiplier through +1 at a fold of the branch is a cyclic fold (jump point),
through −1 a period-doubling, a complex pair leaving the unit circle a Neimark-Sacker bifurcation.

Two paths compute the period map and its derivatives:

``method="compiled"`` (default, fast)
    :mod:`beamgyro._shooting_kernels`: the ROM's right-hand side, its variational equations and
    the parameter sensitivity in the forcing phase τ = Ω̂_e t̂ ∈ [0, 2π], fixed-step 8th-order
    Runge-Kutta, numba-compiled (first call compiles, then cached on disk).
``method="scipy"`` (plain reference, used by the tests)
    :func:`scipy.integrate.solve_ivp` (DOP853) on ``rom.rhs`` / ``rom.jacobian`` plus the
    variational equations in physical (nondimensional) time t̂ ∈ [0, T]. The same machinery runs
    on any :class:`ForcedSystem` (generic right-hand side and Jacobian), see :func:`shoot` and
    :func:`continue_orbits`.

Conventions (as :mod:`beamgyro.response`): σ [Hz] is measured from the effective drive frequency
f_q = ``rom.effective_frequencies_hz()[0]``, Ω̂_e = ``rom.groups.nondim_from_hz(f_q + σ)``;
the ROM state is x = (q, p, q̇, ṗ) (modal coordinates, nondimensional time); the orbit is given
from forcing phase 0 (V_w = V_DC + V_AC at t̂ = 0). Amplitudes are body-centre displacements
w_c = γ q, v_c = χ p as gap fractions: ``drive_max`` = max over the period (static part
included), dynamic amplitude = (max − min)/2. Contact (w_c or v_c reaching the gap during the
period — in practice ``contact_threshold`` = 0.99 of it, where the 1/(1 − w_c)² force is singular —
or Newton driven there) is an outcome of the result, never an exception: a branch stops there
with a message and a ``"contact"`` special point.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np
from scipy.integrate import solve_ivp

from .continuation import ContinuationResult, continue_branch
from .device import DeviceError, check_number
from .response import ResponseBranch, ResponsePoint, ResponseResult

__all__ = [
    "ForcedSystem",
    "Orbit",
    "OrbitBranch",
    "OrbitsResult",
    "PeriodicSolution",
    "ShootingOptions",
    "continue_orbits",
    "floquet_multipliers",
    "force_response",
    "frequency_response",
    "linear_orbit",
    "periodic_orbit",
    "periodic_orbits",
    "shoot",
]

Method = Literal["compiled", "scipy"]
_TWO_PI = 2.0 * math.pi


# =============================================================================================
# errors and small helpers
# =============================================================================================
class _Contact(Exception):
    """The trajectory reached w_c = 1 or v_c = 1 (or left the domain) during the period."""


def floquet_multipliers(monodromy: np.ndarray) -> np.ndarray:
    """Floquet multipliers μ: eigenvalues of the monodromy matrix Φ(T), sorted by |μ| (desc).

    Parameters
    ----------
    monodromy : (N, N) state-transition matrix over one forcing period (thesis §1.5.2).
    """
    mu = np.linalg.eigvals(np.asarray(monodromy, dtype=float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _multiplier_pairs(mu: np.ndarray) -> list[list[float]]:
    return [[float(m.real), float(m.imag)] for m in np.asarray(mu, dtype=complex)]


def _hermite_extremes(tau: np.ndarray, y: np.ndarray, dy: np.ndarray) -> tuple[float, float]:
    """Max and min of a sampled smooth signal y(τ) (with dy/dτ) by cubic Hermite refinement.

    Every interval's cubic Hermite interpolant is maximised/minimised in closed form (error
    O(h⁴) instead of the O(h²) of the samples alone).
    """
    h = np.diff(tau)
    y0, y1 = y[:-1], y[1:]
    m0, m1 = dy[:-1] * h, dy[1:] * h
    # p(s) = a s³ + b s² + c s + d, s ∈ [0, 1]
    a = 2 * y0 - 2 * y1 + m0 + m1
    b = -3 * y0 + 3 * y1 - 2 * m0 - m1
    c = m0
    cand = [y]
    disc = b * b - 3 * a * c
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        for sgn in (1.0, -1.0):
            s = np.where(np.abs(a) > 1e-300, (-b + sgn * sq) / (3 * a),
                         np.where(np.abs(b) > 1e-300, -c / (2 * b), -1.0))
            good = ok & (s > 0) & (s < 1)
            val = ((a * s + b) * s + c) * s + y0
            cand.append(np.where(good, val, y0))
    allv = np.concatenate(cand)
    return float(np.max(allv)), float(np.min(allv))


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
                raise _Contact("the initial state is beyond a terminal event (contact)")
        sol = solve_ivp(fun, (0.0, period), y0, method="DOP853", rtol=self.rtol,
                        atol=self.atol, dense_output=dense, events=events or None)
        if sol.status == 1 or not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise _Contact(sol.message if sol.status != 1 else "terminal event (contact)")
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
@dataclass(frozen=True, eq=False)
class PeriodicSolution:
    """A periodic orbit found by shooting (thesis eq. 1.6).

    Attributes
    ----------
    state : (N,) x(0) on the orbit (start of the forcing period).
    parameter : parameter value p.
    period : T(p).
    monodromy : (N, N) Φ(T).
    multipliers : Floquet multipliers (eigenvalues of Φ(T)), sorted by modulus, descending.
    stable : all |μ| < 1.
    residual_norm : |Φ_T(x) − x| at the returned state.
    n_iterations : Newton iterations.
    outcome : "converged", "contact", "no-convergence" or "singular".
    success, message : as usual.
    t, trajectory : sampled orbit over one period (``None`` if not requested / not converged).
    """

    state: np.ndarray
    parameter: float
    period: float
    monodromy: np.ndarray
    multipliers: np.ndarray
    stable: bool
    residual_norm: float
    n_iterations: int
    outcome: str
    success: bool
    message: str
    t: np.ndarray | None = None
    trajectory: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "state": self.state.tolist(), "parameter": self.parameter, "period": self.period,
            "multipliers": _multiplier_pairs(self.multipliers), "stable": self.stable,
            "residual_norm": self.residual_norm, "n_iterations": self.n_iterations,
            "outcome": self.outcome, "success": self.success, "message": self.message,
        }


def _newton(flow: Callable, x0: np.ndarray, p: float, tol: float, max_iter: int,
            max_step: float = 0.2) -> tuple[np.ndarray, np.ndarray | None, float, int, str, str]:
    """Newton on P(x) = Φ_T(x) − x with a step limit and backtracking away from contact.

    ``max_step`` bounds max|Δx| of one iteration (states are O(gap) for the ROM).
    Returns (x, Φ(T) or None, |P|, iterations, outcome, message).
    """
    x = np.array(x0, dtype=float)
    n = x.size
    eye = np.eye(n)
    try:
        xt, phi, _ = flow(x, p)
    except _Contact as exc:
        return x, None, math.inf, 0, "contact", f"the initial guess reaches contact ({exc})"
    for it in range(1, max_iter + 1):
        r = xt - x
        rn = float(np.linalg.norm(r))
        try:
            dx = np.linalg.solve(phi - eye, -r)
        except np.linalg.LinAlgError:
            return x, phi, rn, it, "singular", "Φ(T) − I is singular (a multiplier is +1)"
        big = float(np.max(np.abs(dx)))
        lam = min(1.0, max_step / big) if big > 0 else 1.0
        while True:
            xn = x + lam * dx
            try:
                xt_n, phi_n, _ = flow(xn, p)
                break
            except _Contact as exc:
                lam *= 0.5
                if lam < 1e-4:
                    return x, phi, rn, it, "contact", (
                        f"Newton is driven to contact with the electrode ({exc}): no periodic "
                        "orbit near the initial guess (dynamic pull-in)")
        x, xt, phi = xn, xt_n, phi_n
        step = float(np.max(np.abs(lam * dx)))
        if step <= tol * (1.0 + float(np.max(np.abs(x)))):
            rn = float(np.linalg.norm(xt - x))
            return x, phi, rn, it, "converged", f"converged in {it} Newton iterations"
        if not np.all(np.isfinite(x)):
            return x, None, math.inf, it, "no-convergence", "Newton diverged"
    rn = float(np.linalg.norm(xt - x))
    return x, phi, rn, max_iter, "no-convergence", f"no convergence in {max_iter} iterations"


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
        except _Contact:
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
) -> PeriodicSolution:
    """Periodic orbit of a generic forced system by shooting (plain SciPy path, eq. 1.6).

    Parameters
    ----------
    system : the forced system (period T(p), right-hand side, Jacobian).
    x0 : initial guess of x(0).
    p : parameter value.
    tol : Newton tolerance on max|Δx| relative to 1 + max|x|.
    max_iter : Newton iterations.
    rtol, atol : solve_ivp (DOP853) tolerances of the variational integration.
    samples : points of the returned trajectory (0: none).
    max_step : bound on max|Δx| of one Newton iteration (damped Newton far from the orbit).

    Returns
    -------
    PeriodicSolution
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
    return PeriodicSolution(x, float(p), period, phi, mu, bool(ok and np.all(np.abs(mu) < 1)),
                            rn, it, outcome, ok, msg, t, traj)


@dataclass(frozen=True, eq=False)
class OrbitBranch:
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

    def _eval(self, u: np.ndarray, p: float) -> tuple:
        key = (u.tobytes(), float(p))
        if key != self.key:
            try:
                self.value = self.flow(u, p)
            except _Contact as exc:
                self.contacts += 1
                self.last_contact = str(exc)
                self.value = None
            self.key = key
        return self.value  # type: ignore[return-value]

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
) -> OrbitBranch:
    prob = _CachedProblem(flow, dim)

    def prog(step: int, p: float, u: np.ndarray) -> None:
        prob.contacts = 0
        if progress is not None:
            progress(step, p, u)

    res = continue_branch(
        prob.residual, x0, p0, jacobian=prob.jacobian, stability=prob.stability,
        stability_kind="discrete", ds=ds, ds_min=ds_min, ds_max=ds_max, direction=direction,
        p_min=p_min, p_max=p_max, u_bounds=u_bounds, max_steps=max_steps, tol=tol,
        max_newton=max_newton, progress=prog, parameter_scale=parameter_scale,
        detect_loops=False,
    )
    mus = (np.array([np.asarray(e) for e in res.eigenvalues]) if res.eigenvalues
           else np.empty((0, dim), dtype=complex))
    specials = []
    for sp in res.special_points:
        ev = sp.eigenvalues
        if ev is None:
            try:
                ev = floquet_multipliers(flow(sp.u, sp.parameter)[1])
            except _Contact:
                ev = np.full(dim, np.nan, dtype=complex)
        specials.append({"kind": _KIND_NAMES.get(sp.kind, sp.kind), "parameter": sp.parameter,
                         "state": sp.u, "multipliers": np.asarray(ev), "index": sp.index})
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
                             "multipliers": mus[-1], "index": res.n_points - 1})
    elif res.success and res.message.startswith("reached parameter bound"):
        outcome, success = "bound", True
    elif res.success and res.message == "max_steps reached":
        outcome, success = "max-steps", True
    elif res.success:
        outcome, success = "stopped", True
    else:
        outcome, success = "failed", False
    stable = res.stable if res.stable is not None else np.zeros(res.n_points, dtype=bool)
    return OrbitBranch(res.u, res.parameter, mus, stable, specials, success, msg, outcome, res)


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

    ``progress(step, p, x0)`` is called after every point; KeyboardInterrupt returns the partial
    branch (``outcome="interrupted"``).
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    flow = _ScipyFlow(system, x0.size, rtol, atol)
    return _continue(flow, x0.size, x0, p0, p_min=p_min, p_max=p_max, direction=direction,
                     ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps,
                     parameter_scale=parameter_scale, tol=tol, progress=progress)


# =============================================================================================
# the gyroscope ROM: compiled and SciPy flows
# =============================================================================================
@dataclass(frozen=True)
class ShootingOptions:
    """Numerical options of the ROM shooting (all optional keyword arguments).

    Attributes
    ----------
    method : "compiled" (numba, default) or "scipy" (reference path).
    n_steps : Runge-Kutta steps per forcing period (compiled path); raised automatically for
        orbits close to contact.
    rtol, atol : solve_ivp tolerances (scipy path).
    tol : Newton tolerance (relative step size).
    max_iter : Newton iterations of a single orbit.
    ds, ds_min, ds_max : continuation arclength steps (scaled by ``parameter_scale``).
    parameter_scale : parameter unit in the arclength (default: the bandwidth f_q/Q_D in Hz for
        σ, 0.5 V for V_AC).
    max_steps : maximal continuation steps per branch.
    two_sided : also continue from the other end of the range when the first branch does not
        return to the orbit found there (other branches, or beyond a contact gap).
    samples : points of each stored orbit trajectory (``periodic_orbit``).
    ac_squared : keep the V_AC² cos²(Ω_e t) part of the electrostatic force (the exact model,
        default). ``False`` drops it (V_w² → V_DC² + 2 V_DC V_AC cos Ω_e t): the reading that
        reproduces the thesis' chapter-5 numbers (docs/errata_shooting.md).
    contact_threshold : an orbit whose w_c or v_c reaches this gap fraction counts as contact
        (dynamic pull-in): the force ∝ 1/(1 − w_c)² is singular at 1 and the orbit is touching
        for any practical purpose. 1.0 = only the gap itself.
    """

    method: Method = "compiled"
    n_steps: int = 64
    rtol: float = 1e-11
    atol: float = 1e-13
    tol: float = 1e-10
    max_iter: int = 30
    ds: float | None = None
    ds_min: float = 1e-6
    ds_max: float | None = None
    parameter_scale: float | None = None
    max_steps: int = 3000
    two_sided: bool = True
    samples: int = 257
    ac_squared: bool = True
    contact_threshold: float = 0.99


def _options(**kw: Any) -> ShootingOptions:
    names = {f.name for f in fields(ShootingOptions)}
    for k, v in kw.items():
        if k not in names:
            raise DeviceError(f"{k} = {v!r}: unknown shooting option (known: "
                              f"{', '.join(sorted(names))})")
    opts = ShootingOptions(**kw)
    if opts.method not in ("compiled", "scipy"):
        raise DeviceError(f"method = {opts.method!r}: must be 'compiled' or 'scipy'")
    if opts.n_steps < 16:
        raise DeviceError(f"n_steps = {opts.n_steps}: must be at least 16")
    if not 0.0 < opts.contact_threshold <= 1.0:
        raise DeviceError(f"contact_threshold = {opts.contact_threshold}: must be in (0, 1]")
    return opts


class _RomData:
    """Numeric coefficients of the ROM handed to the compiled kernel."""

    def __init__(self, rom: Any) -> None:
        n, nd = rom.n_dof, rom.n_drive
        self.rom = rom
        self.n = n
        self.nd = nd
        minv = np.linalg.inv(rom.mass)
        self.mk = np.ascontiguousarray(minv @ rom.rate_stiffness())
        self.mc = np.ascontiguousarray(minv @ (rom.damping + rom.rate_hat * rom.gyroscopic))
        self.mf = np.ascontiguousarray(minv @ rom.rate_force())
        e = np.zeros(n)
        e[:nd] = rom.gamma
        self.mg = np.ascontiguousarray(minv @ e)
        e = np.zeros(n)
        e[nd:] = rom.chi
        self.mh = np.ascontiguousarray(minv @ e)
        self.gamma = np.ascontiguousarray(rom.gamma, dtype=float)
        self.chi = np.ascontiguousarray(rom.chi, dtype=float)
        self.bw = float(rom.coefficients["beta_drive"])
        self.bv = float(rom.coefficients["beta_sense"])
        self.f_q = float(rom.effective_frequencies_hz()[0])
        self.domega_dsigma = float(rom.groups.nondim_from_hz(1.0))

    def omega(self, sigma_hz: float) -> float:
        """Ω̂_e for the detuning σ [Hz]."""
        return float(self.rom.groups.nondim_from_hz(self.f_q + sigma_hz))

    def center(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w_c, v_c) of states x (..., 2n)."""
        x = np.asarray(x)
        return x[..., : self.nd] @ self.gamma, x[..., self.nd: self.n] @ self.chi


class _RomFlow:
    """Period map of the ROM for parameter ``pname`` ("sigma_hz" or "vac_v").

    ``fixed`` is the other parameter (V_AC for σ, σ for V_AC).
    """

    def __init__(self, data: _RomData, pname: str, fixed: float, opts: ShootingOptions) -> None:
        self.d = data
        self.pname = pname
        self.fixed = float(fixed)
        self.opts = opts
        self.n_steps = opts.n_steps
        self._scipy: dict[float, Any] = {}

    def point(self, p: float) -> tuple[float, float]:
        """(σ [Hz], V_AC [V]) at parameter p."""
        return (p, self.fixed) if self.pname == "sigma_hz" else (self.fixed, p)

    def period(self, p: float) -> float:
        return _TWO_PI / self.d.omega(self.point(p)[0])

    # -- compiled path -----------------------------------------------------------------------
    def _kernel(self, x: np.ndarray, p: float, variational: bool, store: bool,
                n_steps: int | None = None):
        from ._shooting_kernels import STATUS_OK, integrate_period

        d = self.d
        sigma, vac = self.point(p)
        par = np.array([d.bw, d.bv, d.rom.drive_dc, vac, d.rom.sense_dc, d.omega(sigma),
                        1.0 if self.opts.ac_squared else 0.0, self.opts.contact_threshold])
        pidx = 0 if self.pname == "sigma_hz" else 1
        out = integrate_period(np.ascontiguousarray(x, dtype=float), d.mk, d.mc, d.mf, d.mg,
                               d.mh, d.gamma, d.chi, par, pidx, n_steps or self.n_steps,
                               variational, store)
        if out[1] != STATUS_OK:
            sigma_s = f"σ = {sigma:.6g} Hz, V_AC = {vac:.6g} V"
            thr = self.opts.contact_threshold
            raise _Contact((f"w_c or v_c reached {thr:g} of the gap during the period"
                            if out[1] == 1 else "non-finite state") + f" at {sigma_s}")
        return out

    def __call__(self, x: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x(T), Φ(T), ∂P/∂p)."""
        if self.opts.method == "scipy":
            return self._scipy_flow(p)(x, p)
        n2 = 2 * self.d.n
        y, _, _, _, ext = self._kernel(x, p, True, False)
        self._adapt(ext)
        xt = y[:n2].copy()
        phi = y[n2:n2 + n2 * n2].reshape(n2, n2).copy()
        sens = y[n2 + n2 * n2:].copy()
        if self.pname == "sigma_hz":
            sens *= self.d.domega_dsigma
        return xt, phi, sens

    def _adapt(self, ext: np.ndarray) -> None:
        """More steps for orbits close to the gap (the force varies like 1/(1 − w_c)²)."""
        closest = 1.0 - max(ext[0], ext[2])
        want = self.opts.n_steps
        if closest < 0.4:
            want = int(self.opts.n_steps * min(8.0, math.sqrt(0.4 / max(closest, 1e-3))) + 0.5)
        if want > self.n_steps:
            self.n_steps = want

    def advance(self, x: np.ndarray, p: float, periods: int) -> np.ndarray:
        """State after ``periods`` forcing periods from x (time integration; _Contact raised)."""
        y = np.asarray(x, dtype=float)
        if self.opts.method == "scipy":
            flow = self._scipy_flow(p)
            for _ in range(periods):
                sol, _ = flow._solve(y, p, False, False)
                y = sol.y[:, -1].copy()
            return y
        for _ in range(periods):
            y = self._kernel(y, p, False, False)[0][: 2 * self.d.n].copy()
        return y

    # -- trajectories --------------------------------------------------------------------------
    def trajectory(self, x: np.ndarray, p: float, samples: int = 257
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t̂, X (samples, 2n), dX/dt̂) over one period from x at parameter p."""
        omega = self.d.omega(self.point(p)[0])
        if self.opts.method == "scipy":
            return self._scipy_flow(p).trajectory(x, p, samples)
        steps = max(samples - 1, self.n_steps)
        _, _, traj, dtraj, _ = self._kernel(x, p, False, True, steps)
        tau = np.linspace(0.0, _TWO_PI, steps + 1)
        return tau / omega, traj, dtraj * omega

    # -- scipy reference path --------------------------------------------------------------------
    def _scipy_flow(self, p: float) -> _ScipyFlow:
        return _ScipyFlow(self._scipy_system(), 2 * self.d.n, self.opts.rtol, self.opts.atol)

    def _scipy_system(self) -> ForcedSystem:
        if "system" in self._scipy:
            return self._scipy["system"]
        d = self.d
        n = d.n
        minv = np.linalg.inv(d.rom.mass)
        roms: dict[float, Any] = {}

        def rom_at(vac: float) -> Any:
            if vac not in roms:
                roms.clear()
                roms[vac] = d.rom.with_operation(check=False, drive_ac=vac)
            return roms[vac]

        k2 = 1.0 if self.opts.ac_squared else 0.0
        zeros = np.zeros(n)

        def rhs(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            out = rom_at(vac).rhs(t, x, om)
            if not k2:  # drop the V_AC² cos² part of the force (f_el,q ∝ V_w²)
                a = vac * math.cos(om * t)
                out[n:] -= minv @ (a * a * d.rom.electrostatic_force(x[:n], 1.0, 0.0))
            return out

        def jac(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            out = rom_at(vac).jacobian(t, x, om)
            if not k2:
                a = vac * math.cos(om * t)
                out[n:, :n] -= minv @ d.rom.electrostatic_stiffness(x[:n], a, 0.0)
            return out

        def dfdp(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            a = vac * math.cos(om * t)
            # V_w² = V_DC² + 2 V_DC a + k₂ a², a = V_AC cos Ω̂t; f_el,q = β V_w² γ/(1 − w_c)²
            df_da = (2.0 * d.rom.drive_dc + 2.0 * k2 * a) * d.rom.electrostatic_force(
                x[:n], 1.0, 0.0)
            if self.pname == "sigma_hz":
                da = -vac * t * math.sin(om * t) * d.domega_dsigma
            else:
                da = math.cos(om * t)
            return np.concatenate([zeros, minv @ (df_da * da)])

        def period(p: float) -> float:
            return self.period(p)

        def dperiod(p: float) -> float:
            if self.pname != "sigma_hz":
                return 0.0
            om = d.omega(p)
            return -_TWO_PI / om**2 * d.domega_dsigma

        thr = self.opts.contact_threshold

        def drive_contact(t: float, x: np.ndarray, p: float) -> float:
            return thr - float(d.gamma @ x[: d.nd])

        def sense_contact(t: float, x: np.ndarray, p: float) -> float:
            return thr - float(d.chi @ x[d.nd: n])

        for ev in (drive_contact, sense_contact):
            ev.terminal = True  # type: ignore[attr-defined]
            ev.direction = -1  # type: ignore[attr-defined]
        system = ForcedSystem(rhs, jac, period, dfdp, dperiod, (drive_contact, sense_contact))
        self._scipy["system"] = system
        return system


# =============================================================================================
# the gyroscope ROM: orbits
# =============================================================================================
@dataclass(frozen=True, eq=False)
class Orbit:
    """A periodic orbit of the gyroscope ROM at (σ, V_AC) with its Floquet multipliers.

    Attributes
    ----------
    sigma_hz : detuning σ [Hz] from the effective drive frequency f_q.
    vac_v : AC drive amplitude [V].
    frequency_hz : forcing frequency f_q + σ [Hz].
    period : forcing period T = 2π/Ω̂_e [nondimensional time].
    state : x(0) = (q, p, q̇, ṗ) at forcing phase 0 (modal coordinates, nondimensional time).
    center_state : (w_c, ẇ_c, v_c, v̇_c) at t̂ = 0 (gap fractions, nondimensional velocities).
    multipliers : Floquet multipliers (eigenvalues of the monodromy matrix), by modulus.
    monodromy : Φ(T).
    stable : all |μ| < 1.
    t : nondimensional time t̂ over one period (t = κ t̂).
    drive, sense : w_c(t̂), v_c(t̂) [gap fraction].
    drive_max, drive_min, sense_max, sense_min : extremes over the period [gap fraction].
    outcome : "converged", "contact", "no-convergence" or "singular".
    success, message, n_iterations, residual_norm : Newton diagnostics.
    """

    sigma_hz: float
    vac_v: float
    frequency_hz: float
    period: float
    state: np.ndarray
    center_state: np.ndarray
    multipliers: np.ndarray
    monodromy: np.ndarray
    stable: bool
    t: np.ndarray
    drive: np.ndarray
    sense: np.ndarray
    drive_max: float
    drive_min: float
    sense_max: float
    sense_min: float
    outcome: str
    success: bool
    message: str
    n_iterations: int = 0
    residual_norm: float = math.nan

    @property
    def drive_dynamic_amplitude(self) -> float:
        """(max − min)/2 of w_c [gap fraction]."""
        return 0.5 * (self.drive_max - self.drive_min)

    @property
    def sense_dynamic_amplitude(self) -> float:
        """(max − min)/2 of v_c [gap fraction]."""
        return 0.5 * (self.sense_max - self.sense_min)

    @property
    def multipliers_abs_max(self) -> float:
        """Largest |μ|."""
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else math.nan

    def to_dict(self) -> dict:
        """JSON shape of one orbit of ``beamgyro orbit --json``."""
        return {
            "sigma_hz": self.sigma_hz, "vac_v": self.vac_v, "frequency_hz": self.frequency_hz,
            "stable": bool(self.stable), "multipliers": _multiplier_pairs(self.multipliers),
            "multipliers_abs_max": self.multipliers_abs_max,
            "drive_max": self.drive_max, "drive_min": self.drive_min,
            "sense_max": self.sense_max, "sense_min": self.sense_min,
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
            "initial_center_state": self.center_state.tolist(),
            "period": self.period, "t": self.t.tolist(), "drive": self.drive.tolist(),
            "sense": self.sense.tolist(), "outcome": self.outcome, "success": self.success,
            "message": self.message,
        }


@dataclass(frozen=True, eq=False)
class OrbitsResult:
    """Every periodic orbit found at one point (σ, V_AC) (``beamgyro orbit``)."""

    sigma_hz: float
    vac_v: float
    orbits: list[Orbit]
    success: bool
    message: str
    seconds: float = 0.0

    def to_dict(self) -> dict:
        """``{"orbits": [...], "sigma_hz": ..., "vac_v": ..., "success": ..., ...}``."""
        return {"sigma_hz": self.sigma_hz, "vac_v": self.vac_v,
                "orbits": [o.to_dict() for o in self.orbits], "success": self.success,
                "message": self.message, "seconds": self.seconds}


def _check_rom(rom: Any) -> None:
    if not hasattr(rom, "rhs") or not hasattr(rom, "gamma"):
        raise DeviceError(f"rom = {type(rom).__name__}: must be a ReducedOrderModel")


def _check_vac(vac: float) -> float:
    vac = check_number("vac", vac)
    if vac < 0:
        raise DeviceError(f"vac = {vac!r}: must be >= 0 V")
    return vac


def linear_orbit(rom: Any, sigma_hz: float, vac: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forced response of the ROM linearised about its static equilibrium (small-V_AC limit).

    The static equilibrium s_s at V_DC, the tangent stiffness K_t = K_eff − ∂f_el/∂s and the
    first-harmonic forcing 2 V_DC V_AC ∂f_el/∂(V²) give s(t̂) = s_s + Re(X e^{iΩ̂_e t̂}) with
    (K_t − Ω̂_e² M + iΩ̂_e C_eff) X = F (thesis eqs. 3.48-3.49 with damping and forcing; the V_AC²
    terms are dropped).

    Returns
    -------
    x0 : (2n,) state at forcing phase 0 (an initial guess for shooting).
    static : (n,) s_s.
    X : (n,) complex modal amplitudes; |γ·X_q| is the linear drive dynamic amplitude.
    """
    vac = rom.drive_ac if vac is None else vac
    s0 = rom.static_equilibrium_cached
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] + sigma_hz)
    kt = rom.rate_stiffness() - rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    ceff = rom.damping + rom.rate_hat * rom.gyroscopic
    f1 = 2.0 * rom.drive_dc * vac * rom.electrostatic_force(s0, 1.0, 0.0)
    z = kt - om**2 * rom.mass + 1j * om * ceff
    amp = np.linalg.solve(z, f1.astype(complex))
    x0 = np.concatenate([s0 + amp.real, -om * amp.imag])
    return x0, s0, amp


def _build_orbit(flow: _RomFlow, x: np.ndarray, p: float, phi: np.ndarray | None, outcome: str,
                 message: str, it: int, rn: float, samples: int) -> Orbit:
    d = flow.d
    sigma, vac = flow.point(p)
    n = x.size
    period = flow.period(p)
    wc0, vc0 = d.center(x)
    center = np.array([wc0, float(d.gamma @ x[d.n: d.n + d.nd]), vc0,
                       float(d.chi @ x[d.n + d.nd:])], dtype=float)
    ok = outcome == "converged"
    if phi is None:
        phi = np.full((n, n), np.nan)
    mu = floquet_multipliers(phi) if np.all(np.isfinite(phi)) else np.full(n, np.nan, complex)
    t = drive = sense = np.empty(0)
    ext = (math.nan,) * 4
    if ok:
        try:
            t, traj, dtraj = flow.trajectory(x, p, samples)
            drive, sense = d.center(traj)
            ddrive, dsense = d.center(dtraj)
            ext = (*_hermite_extremes(t, drive, ddrive), *_hermite_extremes(t, sense, dsense))
        except _Contact as exc:
            ok, outcome, message = False, "contact", str(exc)
    return Orbit(float(sigma), float(vac), d.f_q + float(sigma), period, x.copy(), center, mu,
                 phi, bool(ok and np.all(np.abs(mu) < 1.0)), t, drive, sense, ext[0], ext[1],
                 ext[2], ext[3], outcome, ok, message, it, rn)


def _center_to_state(data: _RomData, center: np.ndarray, rom: Any) -> np.ndarray:
    """(w_c, ẇ_c, v_c, v̇_c) → (q, p, q̇, ṗ) (single mode per axis; the rest at rest/static)."""
    center = np.asarray(center, dtype=float).ravel()
    if center.size != 4:
        raise DeviceError(f"initial = {center.tolist()}: needs 4 values (w_c, ẇ_c, v_c, v̇_c)")
    if not np.all(np.isfinite(center)):
        raise DeviceError(f"initial = {center.tolist()}: values must be finite")
    if center[0] >= 1 or center[2] >= 1:
        raise DeviceError(f"initial = {center.tolist()}: w_c and v_c must be < 1 (the gap)")
    n, nd = data.n, data.nd
    x = np.zeros(2 * n)
    x[:n] = rom.static_equilibrium_cached
    # put the body-centre values on the first mode of each axis
    g0, c0 = data.gamma[0], data.chi[0]
    x[0] += (center[0] - float(data.gamma @ x[:nd])) / g0
    x[nd] += (center[2] - float(data.chi @ x[nd:n])) / c0
    x[n] = center[1] / g0
    x[n + nd] = center[3] / c0
    return x


def periodic_orbit(
    rom: Any,
    sigma_hz: float,
    vac: float | None = None,
    *,
    initial: np.ndarray | None = None,
    initial_center: np.ndarray | None = None,
    **options: Any,
) -> Orbit:
    """One periodic orbit of the ROM at (σ, V_AC) by shooting from an initial guess.

    Parameters
    ----------
    rom : ReducedOrderModel.
    sigma_hz : detuning σ [Hz] from f_q (forcing frequency f_q + σ).
    vac : AC amplitude [V] (default: the ROM's).
    initial : guess of x(0) = (q, p, q̇, ṗ) (modal, nondimensional time); default: the linear
        forced response (:func:`linear_orbit`, with a V_AC ramp if Newton fails from it).
        Newton starts from the guess; if it does not converge, the motion from the guess is
        integrated forward (long-time integration, thesis §5.6.2) until Newton converges on
        the orbit it settles on, or until contact (``outcome="contact"``).
    initial_center : the same as body-centre values (w_c, ẇ_c, v_c, v̇_c) at forcing phase 0,
        velocities in nondimensional time.
    **options : :class:`ShootingOptions` fields.

    Returns
    -------
    Orbit
        With ``outcome="contact"`` when Newton is driven to the electrode (no crash).
    """
    _check_rom(rom)
    opts = _options(**options)
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = _check_vac(rom.drive_ac if vac is None else vac)
    data = _RomData(rom)
    if data.f_q + sigma_hz <= 0:
        raise DeviceError(f"sigma_hz = {sigma_hz}: the forcing frequency f_q + σ must be > 0")
    flow = _RomFlow(data, "sigma_hz", vac, opts)
    if initial_center is not None:
        x0 = _center_to_state(data, initial_center, rom)
    elif initial is not None:
        x0 = np.asarray(initial, dtype=float).ravel()
        if x0.size != 2 * data.n:
            raise DeviceError(f"initial = {x0.tolist()}: needs {2 * data.n} values")
    else:
        # linear forced response as the guess; if Newton fails, ramp V_AC up from 0 at this σ
        start, msg0 = _start(flow, sigma_hz, opts)
        if start is None:
            x0 = linear_orbit(rom, sigma_hz, vac)[0]
            return _build_orbit(flow, x0, sigma_hz, None, "no-convergence", msg0, 0, math.nan,
                                opts.samples)
        x0 = start
    x, phi, rn, it, outcome, msg = _settle(flow, x0, sigma_hz, opts.tol, opts.max_iter)
    return _build_orbit(flow, x, sigma_hz, phi, outcome, msg, it, rn, opts.samples)


# =============================================================================================
# the gyroscope ROM: frequency- and force-response by continuation
# =============================================================================================
def _branch_arrays(flow: _RomFlow, br: OrbitBranch) -> dict[str, np.ndarray]:
    """Amplitudes of every branch point (one stored integration per point)."""
    d = flow.d
    m = br.n_points
    out = {k: np.full(m, np.nan) for k in ("dmax", "dmin", "smax", "smin")}
    for i in range(m):
        try:
            t, traj, dtraj = flow.trajectory(br.state[i], float(br.parameter[i]),
                                             flow.n_steps + 1)
        except _Contact:
            continue
        except KeyboardInterrupt:  # keep the branch; the remaining amplitudes stay NaN
            break
        w, v = d.center(traj)
        dw, dv = d.center(dtraj)
        out["dmax"][i], out["dmin"][i] = _hermite_extremes(t, w, dw)
        out["smax"][i], out["smin"][i] = _hermite_extremes(t, v, dv)
    return out


def _response_branch(flow: _RomFlow, br: OrbitBranch) -> ResponseBranch:
    a = _branch_arrays(flow, br)
    mu = br.multipliers
    return ResponseBranch(
        parameter_name=flow.pname,  # type: ignore[arg-type]
        parameter=br.parameter.copy(),
        drive_amplitude=a["dmax"], sense_amplitude=a["smax"],
        drive_dynamic_amplitude=0.5 * (a["dmax"] - a["dmin"]),
        sense_dynamic_amplitude=0.5 * (a["smax"] - a["smin"]),
        stable=np.asarray(br.stable, dtype=bool),
        multipliers_abs_max=(np.max(np.abs(mu), axis=1) if mu.size else np.empty(0)),
        extra={"state": br.state.copy(), "multipliers_real": mu.real.copy(),
               "multipliers_imag": mu.imag.copy(), "drive_min": a["dmin"],
               "sense_min": a["smin"]},
    )


def _special_points(flow: _RomFlow, br: OrbitBranch) -> tuple[list[ResponsePoint],
                                                                list[ResponsePoint]]:
    folds, others = [], []
    for sp in br.special_points:
        p = float(sp["parameter"])
        dmax = smax = math.nan
        try:
            t, traj, dtraj = flow.trajectory(sp["state"], p, flow.n_steps + 1)
            w, v = flow.d.center(traj)
            dw, dv = flow.d.center(dtraj)
            dmax = _hermite_extremes(t, w, dw)[0]
            smax = _hermite_extremes(t, v, dv)[0]
        except _Contact:
            pass
        pt = ResponsePoint(flow.pname, p, dmax, smax, sp["kind"])  # type: ignore[arg-type]
        (folds if sp["kind"] == "fold" else others).append(pt)
    return folds, others


def _start(flow: _RomFlow, p: float, opts: ShootingOptions, avoid: np.ndarray | None = None
           ) -> tuple[np.ndarray | None, str]:
    """Periodic orbit at the branch start: linear guess + Newton, else a V_AC ramp from 0.

    ``avoid``: an orbit already known at p (the end of another branch); a start converging to
    it is rejected in favour of the ramp.
    """
    d = flow.d
    sigma, vac = flow.point(p)
    x0 = linear_orbit(d.rom, sigma, vac)[0]
    x, phi, _, _, outcome, msg = _newton(flow, x0, p, opts.tol, opts.max_iter)
    if outcome == "converged" and (avoid is None or not _same_orbit(x, avoid)):
        return x, msg
    if outcome == "converged":
        msg = "the linear guess converges to the orbit already on the first branch"
    if flow.pname == "vac_v":
        return None, msg
    # ramp V_AC from 0 at this σ (force-response) and take its end point
    ramp = _RomFlow(d, "vac_v", sigma, opts)
    ramp.n_steps = flow.n_steps
    br = _continue(ramp, 2 * d.n, np.concatenate([d.rom.static_equilibrium_cached,
                                                  np.zeros(d.n)]), 0.0,
                   p_min=-1e-12, p_max=vac, direction=1, ds=0.05, ds_min=opts.ds_min,
                   ds_max=0.2, max_steps=opts.max_steps, parameter_scale=0.5, tol=opts.tol,
                   pname="vac_v")
    if br.outcome == "bound" and abs(br.parameter[-1] - vac) < 1e-9:
        x = br.state[-1].copy()
        if avoid is None or not _same_orbit(x, avoid):
            return x, "started from a V_AC ramp"
        return None, f"{msg}; the V_AC ramp ends on the same orbit"
    return None, f"{msg}; V_AC ramp: {br.message}"


def _collect(flow: _RomFlow, branches: list[OrbitBranch], kind: str, fixed: dict, t0: float,
             extra_msg: str = "") -> ResponseResult:
    rbs, folds, others = [], [], []
    for br in branches:
        if br.n_points == 0:
            continue
        rbs.append(_response_branch(flow, br))
        f, o = _special_points(flow, br)
        folds += f
        others += o
    success = bool(branches) and all(b.success for b in branches)
    msg = "; ".join(f"branch {i}: {b.message}" for i, b in enumerate(branches))
    if extra_msg:
        msg = f"{extra_msg}; {msg}" if msg else extra_msg
    return ResponseResult(kind, "shooting", rbs, folds, fixed, success, msg,  # type: ignore[arg-type]
                          others, time.perf_counter() - t0)


def _same_orbit(a: np.ndarray, b: np.ndarray) -> bool:
    return float(np.max(np.abs(a - b))) <= 1e-6 * (1.0 + float(np.max(np.abs(a))))


def _sweep(flow: _RomFlow, lo: float, hi: float, opts: ShootingOptions, scale: float,
           ds_default: float, ds_max_default: float, progress: Callable | None,
           start_high: bool) -> tuple[list[OrbitBranch], str]:
    """Continue from one end of [lo, hi]; then from the other end if that is a new orbit."""
    n2 = 2 * flow.d.n
    ends = (hi, lo) if start_high else (lo, hi)
    branches: list[OrbitBranch] = []
    notes = []
    for k, p_start in enumerate(ends):
        if k == 1 and not opts.two_sided:
            break
        avoid = None
        if k == 1 and branches:
            last = branches[0]
            if last.n_points and abs(last.parameter[-1] - p_start) < 1e-9 * max(1, abs(p_start)):
                avoid = last.state[-1]  # the first branch already ends here on this orbit
        x0, msg = _start(flow, p_start, opts, avoid)
        if x0 is None:
            if k == 0 or avoid is None:
                notes.append(f"no periodic orbit found to start from at {flow.pname} = "
                             f"{p_start:g} ({msg})")
            continue
        try:
            br = _continue(flow, n2, x0, p_start, p_min=lo, p_max=hi,
                           direction=-1 if p_start == hi else 1,
                           ds=opts.ds or ds_default, ds_min=opts.ds_min,
                           ds_max=opts.ds_max or ds_max_default, max_steps=opts.max_steps,
                           parameter_scale=scale, tol=opts.tol, progress=progress,
                           pname=flow.pname)
        except KeyboardInterrupt:  # pragma: no cover - the engine already catches it
            break
        branches.append(br)
        if br.outcome == "interrupted":
            break
    return branches, "; ".join(notes)


def frequency_response(
    rom: Any,
    vac: float | None = None,
    sigma_hz: tuple[float, float] = (-300.0, 200.0),
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    **options: Any,
) -> ResponseResult:
    """Frequency-response of the full ROM by shooting + continuation in σ (thesis §5.3).

    Parameters
    ----------
    rom : ReducedOrderModel (operating point: DC voltages, rate, Q; V_AC from ``vac``).
    vac : AC drive amplitude [V] (default: the ROM's ``drive_ac``).
    sigma_hz : (lo, hi) detuning range [Hz] from the effective drive frequency.
    progress : ``progress(step, sigma_hz, x0)`` after every continued point; KeyboardInterrupt
        (also raised from it) returns the partial result.
    **options : :class:`ShootingOptions` fields.

    Returns
    -------
    ResponseResult
        ``method="shooting"``, ``kind="frequency-response"``, ``fixed={"vac_v": V_AC}``; each
        branch carries ``multipliers_abs_max`` per point and, in ``extra``, the states and the
        multipliers. Folds are cyclic folds (a multiplier through +1); ``special_points`` holds
        period-doubling / Neimark-Sacker / branch points and ``kind="contact"`` where a branch
        reached the electrode (dynamic pull-in; the branch stops there, success stays True).
    """
    _check_rom(rom)
    opts = _options(**options)
    vac = _check_vac(rom.drive_ac if vac is None else vac)
    lo, hi = (check_number("sigma_hz", s) for s in sigma_hz)
    if not lo < hi:
        raise DeviceError(f"sigma_hz = {tuple(sigma_hz)}: needs lo < hi")
    t0 = time.perf_counter()
    data = _RomData(rom)
    if data.f_q + lo <= 0:
        raise DeviceError(f"sigma_hz = {tuple(sigma_hz)}: the forcing frequency f_q + σ must "
                          "stay > 0")
    flow = _RomFlow(data, "sigma_hz", vac, opts)
    bw = data.f_q / rom.device.operation.quality_factor_drive
    scale = opts.parameter_scale or bw
    branches, note = _sweep(flow, lo, hi, opts, scale, 0.02, 0.08, progress, True)
    return _collect(flow, branches, "frequency-response", {"vac_v": vac}, t0, note)


def force_response(
    rom: Any,
    sigma_hz: float,
    vac_max: float = 5.0,
    vac_min: float = 0.0,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    **options: Any,
) -> ResponseResult:
    """Force-response (V_AC swept at fixed σ) of the full ROM by shooting (thesis §5.4).

    Starts from the static equilibrium at ``vac_min`` (the periodic orbit at V_AC = 0) or from
    the linear forced response, and continues through the turning points (cyclic folds) up to
    ``vac_max`` or contact.

    Parameters
    ----------
    rom : ReducedOrderModel.
    sigma_hz : detuning σ [Hz] from the effective drive frequency.
    vac_max, vac_min : V_AC range [V].
    progress, **options : as :func:`frequency_response`.

    Returns
    -------
    ResponseResult
        ``kind="force-response"``, parameter ``vac_v``, ``fixed={"sigma_hz": σ}``.
    """
    _check_rom(rom)
    opts = _options(**options)
    sigma_hz = check_number("sigma_hz", sigma_hz)
    lo, hi = _check_vac(vac_min), _check_vac(vac_max)
    if not lo < hi:
        raise DeviceError(f"vac_min, vac_max = {lo}, {hi}: needs vac_min < vac_max")
    t0 = time.perf_counter()
    data = _RomData(rom)
    if data.f_q + sigma_hz <= 0:
        raise DeviceError(f"sigma_hz = {sigma_hz}: the forcing frequency f_q + σ must be > 0")
    flow = _RomFlow(data, "vac_v", sigma_hz, opts)
    scale = opts.parameter_scale or 0.5
    # low end first: at V_AC = 0 the orbit is the static equilibrium
    branches, note = _sweep(flow, lo, hi, opts, scale, 0.02, 0.08, progress, False)
    return _collect(flow, branches, "force-response", {"sigma_hz": sigma_hz}, t0, note)


def _orbits_on_response(flow: _RomFlow, fr: ResponseResult, sigma_hz: float,
                        opts: ShootingOptions) -> list[Orbit]:
    """Refine every crossing of σ by the branches of ``fr`` with Newton at fixed σ."""
    found: list[np.ndarray] = []
    orbits: list[Orbit] = []
    for b in fr.branches:
        s = b.parameter
        st = b.extra["state"]
        for i in range(len(s) - 1):
            if (s[i] - sigma_hz) * (s[i + 1] - sigma_hz) > 0 or s[i] == s[i + 1]:
                continue
            frac = (sigma_hz - s[i]) / (s[i + 1] - s[i])
            guess = st[i] + frac * (st[i + 1] - st[i])
            x, phi, rn, it, outcome, msg = _newton(flow, guess, sigma_hz, opts.tol, opts.max_iter)
            if outcome != "converged" or any(_same_orbit(x, f) for f in found):
                continue
            found.append(x)
            orbits.append(_build_orbit(flow, x, sigma_hz, phi, outcome, msg, it, rn,
                                       opts.samples))
    orbits.sort(key=lambda o: o.drive_max)
    return orbits


def periodic_orbits(
    rom: Any,
    sigma_hz: float,
    vac: float | None = None,
    *,
    initial_center: np.ndarray | None = None,
    sigma_range_hz: tuple[float, float] | None = None,
    response: ResponseResult | None = None,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    **options: Any,
) -> OrbitsResult:
    """Every periodic orbit at (σ, V_AC) found on the frequency-response branch(es).

    Without ``initial_center`` the frequency-response is continued over ``sigma_range_hz``
    (default σ ± 400 Hz, at least [−400, 300] Hz) from both ends (or ``response``, a shooting
    frequency-response of the same ROM and V_AC, is reused); every crossing of σ is refined by
    Newton at fixed σ (stable and unstable orbits), sorted by ``drive_max``. With
    ``initial_center`` = (w_c, ẇ_c, v_c, v̇_c) at forcing phase 0 (gap fractions, velocities in
    nondimensional time) only the orbit Newton converges to from that guess is returned.
    """
    _check_rom(rom)
    t0 = time.perf_counter()
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = _check_vac(rom.drive_ac if vac is None else vac)
    if initial_center is not None:
        o = periodic_orbit(rom, sigma_hz, vac, initial_center=initial_center, **options)
        return OrbitsResult(sigma_hz, vac, [o] if o.success else [], o.success, o.message,
                            time.perf_counter() - t0)
    opts = _options(**options)
    if response is None:
        lo, hi = sigma_range_hz or (min(sigma_hz - 400.0, -400.0),
                                    max(sigma_hz + 400.0, 300.0))
        if not lo < sigma_hz < hi:
            raise DeviceError(f"sigma_range_hz = {(lo, hi)}: must contain sigma_hz = {sigma_hz}")
        response = frequency_response(rom, vac, (lo, hi), progress, **options)
    flow = _RomFlow(_RomData(rom), "sigma_hz", vac, opts)
    orbits = _orbits_on_response(flow, response, sigma_hz, opts)
    msg = f"{len(orbits)} periodic orbit(s) at σ = {sigma_hz:g} Hz ({response.message})"
    return OrbitsResult(sigma_hz, vac, orbits, bool(orbits), msg, time.perf_counter() - t0)
