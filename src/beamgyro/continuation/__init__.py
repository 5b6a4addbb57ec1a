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

Two-parameter continuation of folds (:func:`continue_fold_curve`, :mod:`.folds`) runs the
same engine on the minimally augmented system and locates cusps on the fold curves.

The settings the response methods share (steps, bounds, tolerance, two-sided sweeps) are one
frozen :class:`ContinuationOptions` (:mod:`.options`), embedded as the field ``continuation``
of ``ShootingOptions``, ``HarmonicOptions``, ``PerturbationOptions`` and ``SwitchOptions``.

Callback contract
-----------------
``jacobian(u, p)`` is always called immediately after ``residual(u, p)`` with identical
arguments, so an expensive shared computation (e.g. one variational integration that yields
both ``Phi_T(x) - x`` and the monodromy matrix) can be cached by the caller on the last
``(u, p)``. Arrays passed to callbacks are fresh copies.
"""

from __future__ import annotations

from beamgyro.continuation.engine import continue_branch
from beamgyro.continuation.events import locate_fold
from beamgyro.continuation.fold_curves import CuspPoint, FoldCurve, continue_fold_curve
from beamgyro.continuation.options import ContinuationOptions
from beamgyro.continuation.results import SPECIAL_POINT_KINDS, ContinuationResult, SpecialPoint

__all__ = [
    "SPECIAL_POINT_KINDS",
    "ContinuationOptions",
    "ContinuationResult",
    "CuspPoint",
    "FoldCurve",
    "SpecialPoint",
    "continue_branch",
    "continue_fold_curve",
    "locate_fold",
]

