"""Newton corrector of pseudo-arclength continuation (bordered system) and the Illinois root finder.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from beamgyro.continuation.results import _EPS, CorrectorFn, JacobianFn, ResidualFn
from beamgyro.numerics.newton import NewtonOptions, newton_solve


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
        corrector: CorrectorFn | None = None,
    ) -> None:
        self.res = residual
        self.custom = corrector
        self.jac = jacobian
        self.n = n
        self.scale = scale
        self.tol = tol
        self.max_newton = max_newton
        self.fd_central = fd_method == "central"
        self.n_newton = 0
        self.n_corrections = 0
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
        self.n_corrections += 1
        if self.custom is not None:  # the caller's corrector (e.g. quasi-Newton)
            try:
                out = self.custom(z_guess, z_ref, border, s, max_dev, final_jacobian)
            except Exception as exc:  # noqa: BLE001 - user callback failure -> partial branch
                return None, None, None, 1, f"{type(exc).__name__} in callback: {exc}"
            self.n_newton += out[3]
            return out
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
        """Newton in ``u`` at fixed scaled parameter ``q`` (least squares if singular).

        The one dense Newton (:func:`beamgyro.numerics.newton.newton_solve`: full steps,
        ``max|du| <= tol (1 + max|u|)``); the Jacobians returned are those of the last
        evaluated iterate.
        """
        n = self.n
        zq = np.append(np.zeros(n), q)
        last: dict[str, np.ndarray] = {}  # f and J_q of the last evaluated iterate

        def z_of(u: np.ndarray) -> np.ndarray:
            z = zq.copy()
            z[:n] = u
            return z

        def fun(u: np.ndarray) -> np.ndarray:
            last["f"] = f = self.residual(z_of(u))
            if not np.all(np.isfinite(f)):
                raise _NonFinite
            return f

        def jac(u: np.ndarray) -> np.ndarray:  # right after fun(u): the engine's contract
            ju, last["jq"] = self.jacobian(z_of(u), last["f"])
            self.n_newton += 1
            return ju

        try:
            res = newton_solve(fun, jac, np.asarray(u, dtype=float), NewtonOptions(
                tol=self.tol, max_iter=self.max_newton, max_step=math.inf, backtrack="none",
                singular="lstsq"))
        except _NonFinite:
            return None, None, None, "non-finite residual"
        except Exception as exc:  # noqa: BLE001
            return None, None, None, f"{type(exc).__name__} in callback: {exc}"
        if res.outcome == "converged":
            return z_of(res.x), res.jacobian, last["jq"], ""
        if res.message == "Newton diverged":
            return None, None, None, "non-finite Newton step"
        return None, None, None, f"no convergence in {self.max_newton} Newton iterations"


class _NonFinite(Exception):
    """A non-finite residual in the fixed-parameter corrector."""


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
