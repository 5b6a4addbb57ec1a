"""Bracketed scalar root finding: Brent's method, in plain Python (no SciPy import).

:func:`brentq` is the van Wijngaarden-Dekker-Brent method (Brent 1973, ch. 4) as SciPy's
``scipy/optimize/Zeros/brentq.c`` (Charles Harris) implements it: inverse quadratic
interpolation or the secant step when it is safe, bisection otherwise. It follows that code
operation for operation, so it returns the same root, bit for bit, after the same number of
function calls as :func:`scipy.optimize.brentq` (``tests/test_roots.py`` checks that on a
set of functions). Why our own: importing :mod:`scipy.optimize` takes about 0.25 s (its
array-API docstring machinery), which was a tenth of a cold ``beamgyro`` command whose only
use of it was the frequency scan's root polishing (:mod:`beamgyro.structure.modes`). Every bracketed
scalar root of the package goes through this one function.

References
----------
R. P. Brent, *Algorithms for Minimization Without Derivatives*, Prentice-Hall, 1973, ch. 3-4.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["RootError", "brentq"]

#: defaults of :func:`scipy.optimize.brentq`
XTOL = 2e-12
RTOL = 4 * 2.220446049250313e-16
MAXITER = 100


def _div(num: float, den: float) -> float:
    """num / den with IEEE semantics (±inf, NaN) where Python raises ZeroDivisionError, as
    the C code divides: a step that comes out non-finite is rejected for bisection there."""
    if den != 0.0:
        return num / den
    if num == 0.0 or math.isnan(num):
        return math.nan
    return math.copysign(math.inf, num) * math.copysign(1.0, den)


class RootError(RuntimeError):
    """No convergence within ``maxiter`` iterations (a programming or bracketing problem)."""


def brentq(f: Callable[[float], float], a: float, b: float, *, xtol: float = XTOL,
           rtol: float = RTOL, maxiter: int = MAXITER) -> float:
    """A root of ``f`` in the bracket [a, b] by Brent's method.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``, continuous, with f(a) and f(b) of opposite signs.
    a, b : float
        The bracket.
    xtol, rtol : float, optional
        The root is within ``xtol + rtol |x|`` of the returned x (``rtol >= 4 eps``).
    maxiter : int, optional
        Iteration limit.

    Returns
    -------
    float
        The root (the same value :func:`scipy.optimize.brentq` returns).

    Raises
    ------
    ValueError
        f(a), f(b) of the same sign, ``f`` returned NaN, or a tolerance out of range.
    RootError
        No convergence within ``maxiter`` iterations.

    Examples
    --------
    >>> brentq(lambda x: x * x - 2.0, 0.0, 2.0, xtol=1e-15, rtol=1e-15)
    1.414213562373095
    """
    if not xtol > 0:
        raise ValueError(f"xtol = {xtol!r}: must be > 0")
    if not rtol >= RTOL:
        raise ValueError(f"rtol = {rtol!r}: must be >= 4 eps = {RTOL:g}")

    def call(x: float) -> float:
        y = float(f(x))
        if math.isnan(y):
            raise ValueError(f"the function value at x = {x!r} is NaN")
        return y

    xpre, xcur = float(a), float(b)
    fpre, fcur = call(xpre), call(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError(f"f(a) = {fpre!r} and f(b) = {fcur!r} must have different signs")
    xblk = fblk = spre = scur = 0.0
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre)
                                            != math.copysign(1.0, fcur)):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate (secant)
                stry = _div(-fcur * (xcur - xpre), fcur - fpre)
            else:  # extrapolate (inverse quadratic)
                dpre = _div(fpre - fcur, xpre - xcur)
                dblk = _div(fblk - fcur, xblk - xcur)
                stry = _div(-fcur * (fblk * dblk - fpre * dpre), dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry  # good short step
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = call(xcur)
    raise RootError(f"brentq: no convergence in {maxiter} iterations (last x = {xcur!r})")
