"""Harmonic balance of generic forced systems: one orbit by Newton, branches by continuation.

Both run on the one continuation engine (:func:`beamgyro.continuation.continue_branch`):
a single orbit is its fixed-parameter Newton correction, a branch its pseudo-arclength run
with the Hill multipliers as the discrete stability (folds from the tangent, period-doubling
and Neimark-Sacker points from the multipliers).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from beamgyro._core.result import Result
from beamgyro.continuation import ContinuationResult, continue_branch
from beamgyro.harmonic.core import Basis, HarmonicProblem, SecondOrderSystem

__all__ = ["HarmonicBranch", "continue_harmonic", "harmonic_orbit"]

_KIND_NAMES = {"fold": "fold", "period-doubling": "period-doubling",
               "neimark-sacker": "neimark-sacker", "stability": "branch-point", "hopf": "hopf"}


@dataclass(frozen=True, eq=False, repr=False)
class HarmonicBranch(Result):
    """A continued branch of harmonic-balance orbits.

    Attributes
    ----------
    coefficients : (n_points, 2H+1, n) Fourier coefficients (rows c₀, a₁, b₁, a₂, ...).
    parameter : (n_points,) parameter values.
    multipliers : (n_points, 2n) Floquet multipliers (Hill's method), sorted by modulus.
    stable : (n_points,) bool.
    special_points : dicts with kind ("fold", "period-doubling", "neimark-sacker",
        "branch-point", "contact"), parameter, coefficients, multipliers, index.
    success, message, outcome : as the shooting branches ("bound", "contact", "interrupted",
        "failed", "max-steps", "stopped").
    harmonics : number of harmonics H.
    continuation : the engine's :class:`~beamgyro.continuation.ContinuationResult`.
    """

    coefficients: np.ndarray
    parameter: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    special_points: list[dict]
    success: bool
    message: str
    outcome: str
    harmonics: int
    continuation: ContinuationResult = field(repr=False)

    @property
    def n_points(self) -> int:
        """Number of branch points."""
        return int(self.parameter.shape[0])

    @property
    def folds(self) -> list[dict]:
        """Special points of kind "fold"."""
        return [sp for sp in self.special_points if sp["kind"] == "fold"]


def continue_harmonic(
    system: SecondOrderSystem,
    coefficients0: np.ndarray,
    p0: float,
    *,
    harmonics: int,
    samples: int | None = None,
    p_min: float = -math.inf,
    p_max: float = math.inf,
    direction: int = 1,
    ds: float = 1e-2,
    ds_min: float = 1e-7,
    ds_max: float = 5e-2,
    max_steps: int = 1000,
    parameter_scale: float = 1.0,
    tol: float = 1e-10,
    max_newton: int = 12,
    stability: bool = True,
    u_bounds: Callable[[np.ndarray], bool] | None = None,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    problem: HarmonicProblem | None = None,
    pname: str = "p",
) -> HarmonicBranch:
    """Continue the H-harmonic periodic orbits of ``system`` in its parameter p.

    Parameters
    ----------
    system : SecondOrderSystem
        The forced system (:class:`~beamgyro.harmonic.core.SecondOrderSystem`).
    coefficients0 : ndarray
        (2H'+1, n) starting coefficients (any H'; padded or truncated to H).
    p0 : float
        Starting parameter (the start is corrected by Newton at p0).
    harmonics : int
        Number of harmonics H.
    samples : int, optional
        AFT phase samples N (default :func:`default_samples`).
    p_min, p_max : float, optional
        Parameter window of the branch (the engine's settings,
        :func:`beamgyro.continuation.continue_branch`, as are the next ones).
    direction : int, optional
        Sign (+1 or −1) of dp/ds at the start.
    ds, ds_min, ds_max : float, optional
        Initial, smallest and largest arclength step.
    max_steps : int, optional
        Most continuation steps.
    parameter_scale, tol : float, optional
        Scale of p in the arclength, ds² = ‖du‖² + (dp / parameter_scale)², and the Newton
        tolerance.
    max_newton : int, optional
        Most Newton iterations per point.
    stability : bool, optional
        Compute Hill multipliers (and so locate PD / NS points).
    u_bounds : callable, optional
        ``u_bounds(coefficients (2H+1, n)) -> bool``; False stops the branch there (outcome
        "contact").
    progress : callable, optional
        ``progress(step, p, u)`` after every point; KeyboardInterrupt stops the run.
    problem : HarmonicProblem, optional
        A prepared :class:`HarmonicProblem` of ``system`` (reused between branches).
    pname : str, optional
        The parameter's name in messages.

    Returns
    -------
    HarmonicBranch
        The branch: coefficients, parameter, multipliers, stability, special points and
        outcome.
    """
    basis = problem.b if problem is not None else Basis(harmonics, samples)
    prob = problem or HarmonicProblem(system, basis)
    u0 = resize(coefficients0, basis.harmonics).ravel()
    bounded = {"hit": False}

    def ub(u: np.ndarray) -> bool:
        ok = u_bounds is None or bool(u_bounds(prob.coefficients(u)))
        if not ok:
            bounded["hit"] = True
        return ok

    def prog(step: int, p: float, u: np.ndarray) -> None:
        prob.contacts = 0
        if progress is not None:
            progress(step, p, u)

    res = continue_branch(
        prob.residual, u0, p0, jacobian=prob.jacobian,
        stability=prob.stability if stability else None, stability_kind="discrete",
        ds=ds, ds_min=ds_min, ds_max=ds_max, direction=direction, p_min=p_min, p_max=p_max,
        u_bounds=ub, max_steps=max_steps, tol=tol, max_newton=max_newton, progress=prog,
        parameter_scale=parameter_scale, detect_loops=False)
    return _branch(prob, res, bounded["hit"], p0, pname)


def _branch(prob: HarmonicProblem, res: ContinuationResult, bounded: bool, p0: float,
            pname: str = "p") -> HarmonicBranch:
    n2 = 2 * prob.n
    mus = (np.array([np.asarray(e) for e in res.eigenvalues]) if res.eigenvalues
           else np.full((res.n_points, n2), np.nan, dtype=complex))
    coeffs = res.u.reshape(-1, prob.m, prob.n)
    specials = []
    for sp in res.special_points:
        ev = sp.eigenvalues
        specials.append({"kind": _KIND_NAMES.get(sp.kind, sp.kind), "parameter": sp.parameter,
                         "coefficients": prob.coefficients(sp.u).copy(),
                         "multipliers": (np.asarray(ev) if ev is not None
                                         else np.full(n2, np.nan, dtype=complex)),
                         "index": sp.index})
    msg = res.message
    p_last = float(res.parameter[-1]) if res.n_points else p0
    if res.message == "interrupted":
        outcome, success = "interrupted", False
    elif bounded or (not res.success and prob.contacts > 0):
        outcome, success = "contact", True
        msg = (f"contact: beyond {pname} = {p_last:.8g} the reconstructed orbit reaches the "
               "electrode (dynamic pull-in); branch stopped")
        if res.n_points:
            specials.append({"kind": "contact", "parameter": p_last,
                             "coefficients": coeffs[-1].copy(), "multipliers": mus[-1],
                             "index": res.n_points - 1})
    elif res.success and res.message.startswith("reached parameter bound"):
        outcome, success = "bound", True
    elif res.success and res.message == "max_steps reached":
        outcome, success = "max-steps", True
    elif res.success:
        outcome, success = "stopped", True
    else:
        outcome, success = "failed", False
    stable = (res.stable if res.stable is not None
              else np.zeros(res.n_points, dtype=bool))
    return HarmonicBranch(coeffs, res.parameter.copy(), mus, np.asarray(stable, bool), specials,
                          success, msg, outcome, prob.b.harmonics, res)


def resize(coefficients: np.ndarray, harmonics: int) -> np.ndarray:
    """Coefficients (2H'+1, n) padded with zeros or truncated to H harmonics."""
    c = np.atleast_2d(np.asarray(coefficients, dtype=float))
    m = 2 * harmonics + 1
    out = np.zeros((m, c.shape[1]))
    k = min(m, c.shape[0])
    out[:k] = c[:k]
    return out


def harmonic_orbit(system: SecondOrderSystem, coefficients0: np.ndarray, p: float, *,
                   harmonics: int, samples: int | None = None, tol: float = 1e-10,
                   max_newton: int = 30) -> tuple[np.ndarray, np.ndarray, bool, str]:
    """One H-harmonic orbit at parameter p by Newton from ``coefficients0``.

    Parameters
    ----------
    system : SecondOrderSystem
        The forced system.
    coefficients0 : ndarray
        (2H'+1, n) starting coefficients (any H'; padded or truncated to H).
    p : float
        The parameter (fixed).
    harmonics : int
        Number of harmonics H.
    samples : int, optional
        AFT phase samples N (default :func:`default_samples`).
    tol : float, optional
        Newton tolerance.
    max_newton : int, optional
        Most Newton iterations.

    Returns
    -------
    tuple of (ndarray, ndarray, bool, str)
        Coefficients (2H+1, n), Hill multipliers (2n,) (NaN when not converged), converged,
        message.
    """
    prob = HarmonicProblem(system, Basis(harmonics, samples))
    res = continue_branch(prob.residual, resize(coefficients0, harmonics).ravel(), p,
                          jacobian=prob.jacobian, stability=prob.stability,
                          stability_kind="discrete", max_steps=0, tol=tol,
                          max_newton=max_newton, p_min=p, p_max=p)
    if not res.n_points:
        return (resize(coefficients0, harmonics), np.full(2 * prob.n, np.nan, dtype=complex),
                False, res.message)
    return prob.coefficients(res.u[0]).copy(), np.asarray(res.eigenvalues[0]), True, "converged"
