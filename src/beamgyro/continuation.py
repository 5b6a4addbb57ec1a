"""Generic pseudo-arclength continuation of solution branches ``R(u, p) = 0``.

The engine traces a one-parameter family of solutions of ``n`` equations in ``n``
unknowns ``u`` and one scalar parameter ``p``, detects and locates folds (limit points in
``p``) and, given a stability callback, changes of stability of continuous-time equilibria
(eigenvalues) or discrete-time fixed points (e.g. Floquet multipliers of periodic orbits
computed by shooting). It knows nothing about gyroscopes; units are those of the caller.

Decision on external packages: we evaluated (from their documentation) ``bice``, ``pacopy``,
``PyCont-Lite`` (``pycont-lite``). ``bice`` is a class-based PDE/ODE framework pulling in findiff,
numdifftools and matplotlib; ``pacopy`` requires a problem class, offers neither stability
classification nor fold location; ``PyCont-Lite`` is young, matrix-free (Newton-Krylov,
no user Jacobian) and has no notion of discrete (multiplier) stability. None offers the
combination we need (residual callback + analytic Jacobian + continuous/discrete stability
callback + accurate fold location + partial-branch return) in a light dependency, so this
small engine (numpy only) is maintained here instead.

Algorithm
---------
Keller pseudo-arclength continuation in the scaled variables ``z = (u, p / parameter_scale)``:
tangent predictor, Newton corrector on the bordered system
``[R(z) = 0; t_prev . (z - z_prev) - ds = 0]``, tangent from
``[J_u, J_q; t_prev^T] t = e_{n+1}`` (orientation automatically continuous), adaptive step
length (growth after easy convergence, halving on failure or on excessive turning).

Folds are detected by a sign change of the parameter component of the tangent and located
by an Illinois (safeguarded regula falsi) iteration on that component along the arclength,
each sample being fully corrected. Stability changes are detected with the classical
sign-changing test functions (Kuznetsov, *Elements of Applied Bifurcation Theory*, ch. 10):

* continuous kind: ``prod(lambda)`` (real eigenvalue through 0) and the bialternate product
  ``prod_{i<j}(lambda_i + lambda_j)`` (complex pair through the imaginary axis: Hopf);
* discrete kind: ``prod(mu - 1)`` (real multiplier through +1), ``prod(mu + 1)``
  (multiplier through -1: period doubling) and ``prod_{i<j}(mu_i mu_j - 1)`` (complex pair
  through the unit circle: Neimark-Sacker),

combined with the change of the number of unstable eigenvalues to reject neutral saddles;
they are located with the same Illinois iteration.

Callback contract
-----------------
``jacobian(u, p)`` is always called immediately after ``residual(u, p)`` with identical
arguments, so an expensive shared computation (e.g. one variational integration that yields
both ``Phi_T(x) - x`` and the monodromy matrix) can be cached by the caller on the last
``(u, p)``. Arrays passed to callbacks are fresh copies.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "SPECIAL_POINT_KINDS",
    "ContinuationResult",
    "SpecialPoint",
    "continue_branch",
    "locate_fold",
]

ResidualFn = Callable[[np.ndarray, float], np.ndarray]
JacobianFn = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]
StabilityFn = Callable[[np.ndarray, float, np.ndarray], np.ndarray]

#: Kinds of special points that :func:`continue_branch` can report.
SPECIAL_POINT_KINDS = ("fold", "stability", "period-doubling", "neimark-sacker", "hopf")

_EPS = np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class SpecialPoint:
    """A located special point on a branch.

    Attributes
    ----------
    kind : str
        ``"fold"`` (limit point in the parameter), ``"stability"`` (real eigenvalue through 0
        or real multiplier through +1 not at a fold: a branch point is likely),
        ``"period-doubling"`` (multiplier through -1), ``"neimark-sacker"`` (complex
        multiplier pair leaves the unit circle) or ``"hopf"`` (complex eigenvalue pair crosses
        the imaginary axis).
    index : int
        Index of the branch point just before the event (``-1`` for a point located by
        :func:`locate_fold` on its own).
    u : numpy.ndarray
        Located state, shape ``(n,)``.
    parameter : float
        Located parameter value.
    eigenvalues : numpy.ndarray or None
        Stability callback output at the located point (``None`` without a callback or when
        the point was not located accurately).
    """

    kind: str
    index: int
    u: np.ndarray
    parameter: float
    eigenvalues: np.ndarray | None


@dataclass(frozen=True, eq=False)
class ContinuationResult:
    """Branch computed by :func:`continue_branch`.

    Attributes
    ----------
    u : numpy.ndarray
        States along the branch, shape ``(n_points, n)``.
    parameter : numpy.ndarray
        Parameter values, shape ``(n_points,)``.
    stable : numpy.ndarray or None
        Boolean stability flag per point, ``None`` without a stability callback.
    eigenvalues : list of numpy.ndarray or None
        Stability callback output per point, ``None`` without a stability callback.
    tangent : numpy.ndarray
        Unit tangents ``(du/ds, dq/ds)``, shape ``(n_points, n + 1)``, in the scaled variables
        ``q = p / parameter_scale`` (ordinary unit tangents for ``parameter_scale = 1``).
    special_points : list of SpecialPoint
        Located events, ordered along the branch.
    success : bool
        ``False`` when the run stopped on an error (corrector failure, callback error,
        interruption); ``True`` when it reached a bound, ``max_steps``, a closed loop, or
        ``u_bounds`` returned ``False``.
    message : str
        Why the run stopped.
    n_steps : int
        Number of accepted continuation steps (``n_points - 1`` for a started branch).
    n_newton_iterations : int
        Total Newton iterations, including those spent locating special points.
    """

    u: np.ndarray
    parameter: np.ndarray
    stable: np.ndarray | None
    eigenvalues: list[np.ndarray] | None
    tangent: np.ndarray
    special_points: list[SpecialPoint]
    success: bool
    message: str
    n_steps: int
    n_newton_iterations: int

    @property
    def folds(self) -> list[SpecialPoint]:
        """Special points of kind ``"fold"``."""
        return [sp for sp in self.special_points if sp.kind == "fold"]

    @property
    def n_points(self) -> int:
        """Number of stored branch points."""
        return int(self.parameter.shape[0])


# --------------------------------------------------------------------------------------
# stability test functions
# --------------------------------------------------------------------------------------
@lru_cache(maxsize=32)
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(m, 1)


def _normalized_product(v: np.ndarray) -> float:
    """Real part of ``prod(v_k / (1 + |v_k|))``: same sign as ``prod(v)``, no overflow."""
    if v.size == 0:
        return 1.0
    return float(np.real(np.prod(v / (1.0 + np.abs(v)))))


def _stability_info(eig: np.ndarray, kind: str) -> tuple[bool, int, np.ndarray]:
    """Return ``(stable, n_unstable, test_values)`` for one point.

    Test values, continuous kind: ``[prod(lambda), prod_{i<j}(lambda_i + lambda_j)]``;
    discrete kind: ``[prod(mu - 1), prod(mu + 1), prod_{i<j}(mu_i mu_j - 1)]``
    (all normalised, real).
    """
    lam = np.asarray(eig, dtype=complex).ravel()
    m = lam.size
    if m >= 2:
        i, j = _pairs(m)
    if kind == "continuous":
        re = lam.real
        stable = bool(np.all(re < 0.0))
        n_unstable = int(np.count_nonzero(re > 0.0))
        bialt = _normalized_product(lam[i] + lam[j]) if m >= 2 else 1.0
        tests = np.array([_normalized_product(lam), bialt])
    else:
        mod = np.abs(lam)
        stable = bool(np.all(mod < 1.0))
        n_unstable = int(np.count_nonzero(mod > 1.0))
        ns = _normalized_product(lam[i] * lam[j] - 1.0) if m >= 2 else 1.0
        tests = np.array([_normalized_product(lam - 1.0), _normalized_product(lam + 1.0), ns])
    return stable, n_unstable, tests


# --------------------------------------------------------------------------------------
# core numerical machinery
# --------------------------------------------------------------------------------------
class _Solver:
    """Callbacks in scaled variables ``z = (u, p / scale)`` plus bordered Newton."""

    def __init__(
        self,
        residual: ResidualFn,
        jacobian: JacobianFn | None,
        n: int,
        scale: float,
        tol: float,
        max_newton: int,
        fd_method: str,
    ) -> None:
        self.res = residual
        self.jac = jacobian
        self.n = n
        self.scale = scale
        self.tol = tol
        self.max_newton = max_newton
        self.fd_central = fd_method == "central"
        self.n_newton = 0
        self.A = np.empty((n + 1, n + 1))
        self.rhs = np.empty(n + 1)
        self.e_last = np.zeros(n + 1)
        self.e_last[n] = 1.0

    # -- callbacks ---------------------------------------------------------------------
    def p_of(self, z: np.ndarray) -> float:
        return float(z[self.n] * self.scale)

    def residual(self, z: np.ndarray) -> np.ndarray:
        n = self.n
        r = np.asarray(self.res(z[:n].copy(), float(z[n] * self.scale)), dtype=float)
        if r.shape != (n,):
            r = r.reshape(n)
        return r

    def jacobian(self, z: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(J_u, J_q)`` at ``z``; ``f`` is the residual just computed at ``z``."""
        n = self.n
        if self.jac is None:
            return self._fd_jacobian(z, f)
        ju, jp = self.jac(z[:n].copy(), float(z[n] * self.scale))
        ju = np.asarray(ju, dtype=float).reshape(n, n)
        jq = np.asarray(jp, dtype=float).reshape(n) * self.scale
        return ju, jq

    def _fd_jacobian(self, z: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        jac = np.empty((n, n + 1))
        if self.fd_central:
            h = _EPS ** (1.0 / 3.0) * np.maximum(1.0, np.abs(z))
            for k in range(n + 1):
                zp = z.copy()
                zm = z.copy()
                zp[k] += h[k]
                zm[k] -= h[k]
                jac[:, k] = (self.residual(zp) - self.residual(zm)) / (zp[k] - zm[k])
        else:
            h = math.sqrt(_EPS) * np.maximum(1.0, np.abs(z))
            for k in range(n + 1):
                zp = z.copy()
                zp[k] += h[k]
                jac[:, k] = (self.residual(zp) - f) / (zp[k] - z[k])
        return jac[:, :n], jac[:, n].copy()

    # -- linear algebra ----------------------------------------------------------------
    def _fill(self, ju: np.ndarray, jq: np.ndarray, border: np.ndarray) -> np.ndarray:
        n = self.n
        A = self.A
        A[:n, :n] = ju
        A[:n, n] = jq
        A[n, :] = border
        return A

    def tangent(self, ju: np.ndarray, jq: np.ndarray, border: np.ndarray) -> np.ndarray:
        """Unit tangent with ``t . border > 0`` (raises ``LinAlgError`` if singular)."""
        t = np.linalg.solve(self._fill(ju, jq, border), self.e_last)
        nrm = math.sqrt(float(t @ t))
        if not math.isfinite(nrm) or nrm == 0.0:
            raise np.linalg.LinAlgError("degenerate tangent")
        return t / nrm

    def correct(
        self,
        z_guess: np.ndarray,
        z_ref: np.ndarray,
        border: np.ndarray,
        s: float,
        max_dev: float,
        final_jacobian: bool = False,
    ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, int, str]:
        """Newton on ``[R(z) = 0; border . (z - z_ref) = s]`` from ``z_guess``.

        Returns ``(z, J_u, J_q, iterations, reason)``; ``z`` is ``None`` on failure and
        ``reason`` says why. The Jacobians are those of the last evaluated iterate (of the
        converged point itself if ``final_jacobian``).
        """
        n = self.n
        z = z_guess
        rhs = self.rhs
        for k in range(1, self.max_newton + 1):
            try:
                f = self.residual(z)
                if not np.all(np.isfinite(f)):
                    return None, None, None, k, f"non-finite residual at p={self.p_of(z):.9g}"
                ju, jq = self.jacobian(z, f)
                rhs[:n] = f
                rhs[n] = float(border @ (z - z_ref)) - s
                dz = np.linalg.solve(self._fill(ju, jq, border), rhs)
            except np.linalg.LinAlgError:
                return None, None, None, k, f"singular bordered Jacobian at p={self.p_of(z):.9g}"
            except Exception as exc:  # noqa: BLE001 - user callback failure -> partial branch
                return None, None, None, k, f"{type(exc).__name__} in callback: {exc}"
            self.n_newton += 1
            if not np.all(np.isfinite(dz)):
                return None, None, None, k, "non-finite Newton step"
            z = z - dz
            if float(np.linalg.norm(z - z_guess)) > max_dev:
                return None, None, None, k, "corrector left the trust region"
            if float(np.max(np.abs(dz))) <= self.tol * (1.0 + float(np.max(np.abs(z)))):
                if final_jacobian:
                    try:
                        f = self.residual(z)
                        ju, jq = self.jacobian(z, f)
                    except Exception as exc:  # noqa: BLE001
                        return None, None, None, k, f"{type(exc).__name__} in callback: {exc}"
                return z, ju, jq, k, ""
        return (
            None,
            None,
            None,
            self.max_newton,
            (f"no convergence in {self.max_newton} Newton iterations"),
        )

    def correct_fixed_parameter(
        self, u: np.ndarray, q: float
    ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, str]:
        """Newton in ``u`` at fixed scaled parameter ``q`` (least squares if singular)."""
        n = self.n
        z = np.append(np.asarray(u, dtype=float), q)
        for _ in range(self.max_newton):
            try:
                f = self.residual(z)
                if not np.all(np.isfinite(f)):
                    return None, None, None, "non-finite residual"
                ju, jq = self.jacobian(z, f)
                try:
                    du = np.linalg.solve(ju, f)
                except np.linalg.LinAlgError:
                    du = np.linalg.lstsq(ju, f, rcond=None)[0]
            except Exception as exc:  # noqa: BLE001
                return None, None, None, f"{type(exc).__name__} in callback: {exc}"
            self.n_newton += 1
            if not np.all(np.isfinite(du)):
                return None, None, None, "non-finite Newton step"
            z = z.copy()
            z[:n] -= du
            if float(np.max(np.abs(du), initial=0.0)) <= self.tol * (
                1.0 + float(np.max(np.abs(z[:n]), initial=0.0))
            ):
                return z, ju, jq, ""
        return None, None, None, f"no convergence in {self.max_newton} Newton iterations"


def _illinois(
    func: Callable[[float], tuple[float, object]],
    a: float,
    fa: float,
    b: float,
    fb: float,
    xtol: float,
    maxiter: int = 40,
) -> tuple[float, object] | None:
    """Illinois (modified regula falsi) root of ``func`` bracketed by ``fa * fb < 0``.

    ``func(s)`` returns ``(value, payload)``; ``value`` NaN means the sample failed (a
    bisection step is tried instead). Returns ``(s, payload)`` of the last good sample, or
    ``None`` if no sample succeeded.
    """
    best: tuple[float, object] | None = None
    side = 0
    c_prev = math.inf
    for _ in range(maxiter):
        c = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
        lo, hi = (a, b) if a < b else (b, a)
        if not (lo < c < hi):
            c = 0.5 * (a + b)
        fc, payload = func(c)
        if not math.isfinite(fc):
            c = 0.5 * (a + b)
            fc, payload = func(c)
            if not math.isfinite(fc):
                return best
        best = (c, payload)
        if fc == 0.0:
            return best
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == +1:
                fb *= 0.5
            side = +1
        if abs(b - a) <= xtol or abs(c - c_prev) <= xtol:
            return best
        c_prev = c
    return best


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def continue_branch(
    residual: ResidualFn,
    u0: np.ndarray,
    p0: float,
    *,
    jacobian: JacobianFn | None = None,
    stability: StabilityFn | None = None,
    stability_kind: str = "continuous",
    ds: float = 1e-2,
    ds_min: float = 1e-8,
    ds_max: float = 1e-1,
    direction: int = +1,
    p_min: float = -math.inf,
    p_max: float = math.inf,
    u_bounds: Callable[[np.ndarray], bool] | None = None,
    max_steps: int = 1000,
    tol: float = 1e-10,
    max_newton: int = 12,
    locate_special_points: bool = True,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    parameter_scale: float = 1.0,
    max_turn: float = 0.35,
    fd_method: str = "central",
    detect_loops: bool = True,
) -> ContinuationResult:
    """Trace the solution branch of ``residual(u, p) = 0`` by pseudo-arclength continuation.

    Parameters
    ----------
    residual : callable
        ``residual(u, p) -> ndarray (n,)``. May raise or return NaN where it cannot be
        evaluated; the step is then rejected (and the run ends with a partial branch if the
        step length cannot be reduced further).
    u0 : array_like, shape (n,)
        State on or near the branch; it is first corrected by Newton at fixed ``p0``.
    p0 : float
        Starting parameter value (must lie in ``[p_min, p_max]``).
    jacobian : callable, optional
        ``jacobian(u, p) -> (J_u (n, n), J_p (n,))``. Always called right after
        ``residual(u, p)`` with the same arguments. Finite differences if ``None``.
    stability : callable, optional
        ``stability(u, p, J_u) -> eigenvalues`` (continuous kind) or multipliers (discrete
        kind). ``J_u`` is the Jacobian of the residual at (numerically at) the point.
    stability_kind : {"continuous", "discrete"}
        Stable iff all ``Re(lambda) < 0``, resp. all ``|mu| < 1``.
    ds, ds_min, ds_max : float
        Initial, minimal and maximal step length in the scaled arclength
        ``ds^2 = |du|^2 + (dp / parameter_scale)^2``.
    direction : {+1, -1}
        Sign of ``dp/ds`` at the start.
    p_min, p_max : float
        Parameter bounds. When a step leaves them, the last point is corrected at the bound
        exactly and the run stops with ``success=True``.
    u_bounds : callable, optional
        ``u_bounds(u) -> bool``; ``False`` stops the run before that point is stored
        (``success=True``, the message says so).
    max_steps : int
        Maximal number of continuation steps.
    tol : float
        Newton tolerance: ``max|dz| <= tol * (1 + max|z|)``.
    max_newton : int
        Maximal Newton iterations per correction.
    locate_special_points : bool
        Locate folds and stability changes accurately (else linear interpolation between
        the bracketing points is reported, with ``eigenvalues=None``).
    progress : callable, optional
        ``progress(step, p, u)`` called after every stored point (``step = 0`` for the
        start). It may raise ``KeyboardInterrupt`` to stop the run.
    parameter_scale : float
        Typical magnitude of parameter changes relative to state changes; the arclength
        uses ``p / parameter_scale``.
    max_turn : float
        Maximal angle (radians) between consecutive tangents; larger turns are rejected and
        the step halved (unless already at ``ds_min``).
    fd_method : {"central", "forward"}
        Finite-difference scheme when ``jacobian`` is ``None``.
    detect_loops : bool
        Stop when the branch returns to its starting point (isolas).

    Returns
    -------
    ContinuationResult
        The branch computed so far. Failures of the corrector, errors raised by the
        callbacks and ``KeyboardInterrupt`` never propagate; they end the run with
        ``success=False`` and an explanatory ``message`` (``"interrupted"`` for
        ``KeyboardInterrupt``).
    """
    u0 = np.array(u0, dtype=float).ravel()
    n = u0.size
    if stability_kind not in ("continuous", "discrete"):
        raise ValueError("stability_kind must be 'continuous' or 'discrete'")
    if fd_method not in ("central", "forward"):
        raise ValueError("fd_method must be 'central' or 'forward'")
    if direction == 0 or not math.isfinite(direction):
        raise ValueError("direction must be +1 or -1")
    if not (0.0 < ds_min <= ds_max) or parameter_scale <= 0.0:
        raise ValueError("need 0 < ds_min <= ds_max and parameter_scale > 0")
    ds = min(max(abs(float(ds)), ds_min), ds_max)
    scale = float(parameter_scale)
    solver = _Solver(residual, jacobian, n, scale, float(tol), int(max_newton), fd_method)
    cos_turn = math.cos(max_turn)
    cos_grow = math.cos(0.5 * max_turn)

    zs: list[np.ndarray] = []
    ts: list[np.ndarray] = []
    eigs: list[np.ndarray] = []
    infos: list[tuple[bool, int, np.ndarray]] = []
    specials: list[SpecialPoint] = []
    state = {"n_steps": 0}

    def build(success: bool, message: str) -> ContinuationResult:
        if zs:
            Z = np.array(zs)
            T = np.array(ts)
        else:
            Z = np.empty((0, n + 1))
            T = np.empty((0, n + 1))
        return ContinuationResult(
            u=Z[:, :n].copy(),
            parameter=Z[:, n] * scale,
            stable=None if stability is None else np.array([i[0] for i in infos], dtype=bool),
            eigenvalues=None if stability is None else list(eigs),
            tangent=T,
            special_points=list(specials),
            success=success,
            message=message,
            n_steps=state["n_steps"],
            n_newton_iterations=solver.n_newton,
        )

    def eval_stability(z: np.ndarray, ju: np.ndarray) -> np.ndarray:
        return np.asarray(stability(z[:n].copy(), solver.p_of(z), ju.copy()))

    try:
        return _run(
            solver,
            u0,
            float(p0),
            stability,
            stability_kind,
            ds,
            ds_min,
            ds_max,
            direction,
            p_min,
            p_max,
            u_bounds,
            max_steps,
            locate_special_points,
            progress,
            cos_turn,
            cos_grow,
            detect_loops,
            zs,
            ts,
            eigs,
            infos,
            specials,
            state,
            build,
            eval_stability,
        )
    except KeyboardInterrupt:
        # callbacks run only between complete appends, so the stored lists are consistent
        state["n_steps"] = max(len(zs) - 1, 0)
        return build(False, "interrupted")


def _run(
    solver: _Solver,
    u0: np.ndarray,
    p0: float,
    stability: StabilityFn | None,
    kind: str,
    ds: float,
    ds_min: float,
    ds_max: float,
    direction: float,
    p_min: float,
    p_max: float,
    u_bounds: Callable[[np.ndarray], bool] | None,
    max_steps: int,
    locate: bool,
    progress: Callable[[int, float, np.ndarray], object] | None,
    cos_turn: float,
    cos_grow: float,
    detect_loops: bool,
    zs: list[np.ndarray],
    ts: list[np.ndarray],
    eigs: list[np.ndarray],
    infos: list[tuple[bool, int, np.ndarray]],
    specials: list[SpecialPoint],
    state: dict[str, int],
    build: Callable[[bool, str], ContinuationResult],
    eval_stability: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> ContinuationResult:
    n = solver.n
    scale = solver.scale

    def callback_error(name: str, exc: Exception) -> ContinuationResult:
        return build(False, f"{name} callback raised {type(exc).__name__}: {exc}")

    # ---------------------------------------------------------------- starting point
    if not (p_min <= p0 <= p_max):
        return build(False, f"p0={p0:.9g} outside [p_min, p_max]")
    z, ju, jq, reason = solver.correct_fixed_parameter(u0, p0 / scale)
    if z is None:
        return build(False, f"initial correction at p0={p0:.9g} failed: {reason}")
    try:
        _, _, vh = np.linalg.svd(np.column_stack([ju, jq]))
    except np.linalg.LinAlgError as exc:
        return build(False, f"initial tangent failed: {exc}")
    t = vh[-1].copy()
    sgn = 1.0 if direction > 0 else -1.0
    if t[n] * sgn < 0.0 or (t[n] == 0.0 and sgn < 0.0):
        t = -t
    if u_bounds is not None:
        try:
            inside = bool(u_bounds(z[:n].copy()))
        except Exception as exc:  # noqa: BLE001
            return callback_error("u_bounds", exc)
        if not inside:
            return build(False, "initial point violates u_bounds")
    if stability is not None:
        try:
            ev = eval_stability(z, ju)
        except Exception as exc:  # noqa: BLE001
            return callback_error("stability", exc)
        info = _stability_info(ev, kind)
    zs.append(z)
    ts.append(t)
    if stability is not None:
        eigs.append(ev)
        infos.append(info)
    if progress is not None:
        try:
            progress(0, solver.p_of(z), z[:n].copy())
        except Exception as exc:  # noqa: BLE001
            return callback_error("progress", exc)

    z_start, t_start = z, t
    q_sign = 1.0 if t[n] >= 0.0 else -1.0  # last nonzero sign of dq/ds
    q_lo, q_hi = p_min / scale, p_max / scale

    # ---------------------------------------------------------------- main loop
    while state["n_steps"] < max_steps:
        # ---- predictor / corrector with step control
        while True:
            z_pred = z + ds * t
            z_new, ju_n, jq_n, nit, reason = solver.correct(z_pred, z, t, ds, max_dev=ds)
            t_new = None
            if z_new is not None:
                try:
                    t_new = solver.tangent(ju_n, jq_n, t)
                except np.linalg.LinAlgError:
                    reason = "singular bordered Jacobian for the tangent"
                if t_new is not None and float(t_new @ t) < cos_turn and ds > ds_min:
                    reason = "tangent turned too much"
                    t_new = None
            if t_new is not None:
                break
            if ds <= ds_min:
                return build(False, f"corrector failed at ds={ds:.3g}: {reason}")
            ds = max(0.5 * ds, ds_min)
        s_new = ds

        # ---- parameter bounds: final correction on the bound
        hit_bound = None
        if z_new[n] > q_hi or z_new[n] < q_lo:
            qb = q_hi if z_new[n] > q_hi else q_lo
            hit_bound = qb * scale
            frac = (qb - z[n]) / (z_new[n] - z[n])
            z_guess = z + frac * (z_new - z)
            z_b, ju_b, jq_b, _, reason = solver.correct(
                z_guess, z, solver.e_last, qb - z[n], max_dev=2.0 * ds
            )
            t_b = None
            if z_b is not None:
                try:
                    t_b = solver.tangent(ju_b, jq_b, t)
                except np.linalg.LinAlgError:
                    t_b = None
            if t_b is None:
                return build(
                    True,
                    f"reached parameter bound {hit_bound:.9g} "
                    f"(final correction at the bound failed: {reason})",
                )
            z_b = z_b.copy()
            z_b[n] = qb  # exact (it already equals qb up to rounding)
            z_new, ju_n, jq_n, t_new = z_b, ju_b, jq_b, t_b
            s_new = float(t @ (z_new - z))
            if s_new <= 1e-3 * ds_min:  # started on the bound, heading out
                return build(True, f"reached parameter bound {hit_bound:.9g}")

        # ---- state bounds
        if u_bounds is not None:
            try:
                inside = bool(u_bounds(z_new[:n].copy()))
            except Exception as exc:  # noqa: BLE001
                return callback_error("u_bounds", exc)
            if not inside:
                return build(True, f"u_bounds returned False at p={solver.p_of(z_new):.9g}")

        # ---- stability
        if stability is not None:
            try:
                ev_new = eval_stability(z_new, ju_n)
            except Exception as exc:  # noqa: BLE001
                return callback_error("stability", exc)
            info_new = _stability_info(ev_new, kind)

        # ---- events between the last point and the new one
        i = len(zs) - 1
        new_sign = q_sign if t_new[n] == 0.0 else (1.0 if t_new[n] > 0.0 else -1.0)
        fold = new_sign != q_sign
        try:
            if fold:
                specials.append(
                    _locate_event(
                        solver,
                        "fold",
                        i,
                        z,
                        t,
                        z_new,
                        s_new,
                        t[n],
                        t_new[n],
                        None,
                        stability,
                        kind,
                        locate,
                        eval_stability,
                    )
                )
            if stability is not None:
                for ev_kind, k in _classify(infos[-1], info_new, kind, fold):
                    specials.append(
                        _locate_event(
                            solver,
                            ev_kind,
                            i,
                            z,
                            t,
                            z_new,
                            s_new,
                            infos[-1][2][k],
                            info_new[2][k],
                            k,
                            stability,
                            kind,
                            locate,
                            eval_stability,
                        )
                    )
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - stability callback during location
            return callback_error("stability", exc)
        q_sign = new_sign

        # ---- store
        zs.append(z_new)
        ts.append(t_new)
        if stability is not None:
            eigs.append(ev_new)
            infos.append(info_new)
        state["n_steps"] += 1
        if progress is not None:
            try:
                progress(state["n_steps"], solver.p_of(z_new), z_new[:n].copy())
            except Exception as exc:  # noqa: BLE001
                return callback_error("progress", exc)
        if hit_bound is not None:
            return build(True, f"reached parameter bound {hit_bound:.9g}")

        # ---- closed loop (isola) detection
        if detect_loops and state["n_steps"] >= 3:
            d = z_new - z
            dd = float(d @ d)
            if dd > 0.0:
                tau = min(max(float((z_start - z) @ d) / dd, 0.0), 1.0)
                dist = float(np.linalg.norm(z + tau * d - z_start))
                if dist < 0.1 * math.sqrt(dd) and float(d @ t_start) > 0.9 * math.sqrt(dd):
                    return build(True, "closed loop: the branch returned to its starting point")

        # ---- step-size control
        cos_t = float(t_new @ t)
        if nit <= 3 and cos_t > cos_grow:
            ds = min(1.5 * ds, ds_max)
        elif nit >= 6:
            ds = max(0.7 * ds, ds_min)
        z, t = z_new, t_new

    return build(True, "max_steps reached")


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
    residual, jacobian, stability : callable
        As in :func:`continue_branch`.
    u : array_like, shape (n,)
        State near the fold.
    p : float
        Parameter near the fold.
    tol : float
        Newton tolerance on ``max|dz| <= tol * (1 + max|z|)``.
    max_iter : int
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
