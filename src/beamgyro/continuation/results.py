"""Result types of the continuation engine: special points and continued branches.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result

ResidualFn = Callable[[np.ndarray, float], np.ndarray]
JacobianFn = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]
StabilityFn = Callable[[np.ndarray, float, np.ndarray], np.ndarray]
CorrectorFn = Callable[..., tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, int,
                                  str]]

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


@dataclass(frozen=True, eq=False, repr=False)
class ContinuationResult(Result):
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
    n_corrections : int
        Corrector runs (accepted steps, rejected steps, special-point samples).
    n_rejected : int
        Rejected steps (corrector failure or a tangent that turned too much; the step was
        halved and retried).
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
    n_corrections: int = 0
    n_rejected: int = 0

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
