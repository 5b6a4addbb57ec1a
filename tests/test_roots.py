"""The one bracketed scalar root finder (numerics.roots.brentq) against SciPy's brentq."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq as scipy_brentq

from beamgyro.numerics.roots import RTOL, RootError, brentq

_FUNCTIONS = [
    (lambda x: x * x - 2.0, 0.0, 2.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: x**3 - 2.0 * x - 5.0, 2.0, 3.0),
    (lambda x: math.exp(x) - 10.0, 0.0, 5.0),
    (lambda x: math.tan(x) - 1e3, 0.0, 1.5707),
    (lambda x: (x - 1.0) ** 5, 0.0, 3.0),  # a flat (quintuple) root
    (lambda x: 1e-8 * math.atan(x - 0.3), -5.0, 5.0),  # tiny values
    (lambda x: x**9, -1.0, 0.5),
    (lambda x: math.sin(50.0 * x) + 0.1, 0.1, 0.3),
]
_TOLERANCES = [(2e-12, RTOL), (1e-15, 1e-15), (1e-9, 1e-9), (1e-15, 1e-13)]


def _counted(f):
    calls = []

    def g(x):
        calls.append(x)
        return f(x)

    return g, calls


@pytest.mark.parametrize("xtol,rtol", _TOLERANCES)
@pytest.mark.parametrize("case", range(len(_FUNCTIONS)))
def test_same_root_and_same_evaluations_as_scipy(case, xtol, rtol):
    f, a, b = _FUNCTIONS[case]
    g1, calls1 = _counted(f)
    g2, calls2 = _counted(f)
    try:
        ref = scipy_brentq(g1, a, b, xtol=xtol, rtol=rtol)
    except RuntimeError:  # no convergence in 100 iterations (the flat root): the same here
        with pytest.raises(RootError):
            brentq(g2, a, b, xtol=xtol, rtol=rtol)
        assert calls2 == calls1
        return
    ours = brentq(g2, a, b, xtol=xtol, rtol=rtol)
    assert ours == ref  # bit for bit
    assert calls2 == calls1  # the same points, in the same order
    assert abs(f(ours)) <= abs(f(a)) and abs(f(ours)) <= abs(f(b))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=2, max_size=6))
def test_random_polynomials_agree_with_scipy(coefficients):
    c = np.array(coefficients)

    def f(x):
        return float(np.polyval(c, x))

    a, b = -3.0, 3.0
    assert _outcome(brentq, f, a, b) == _outcome(scipy_brentq, f, a, b)


def _outcome(solver, f, a, b):
    """("root", x), or the kind of failure: same-sign bracket or no convergence."""
    try:
        return ("root", solver(f, a, b))
    except ValueError:
        return ("sign",)
    except RuntimeError:  # RootError is a RuntimeError, as SciPy's failure
        return ("no convergence",)


def test_endpoint_roots_are_returned_at_once():
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0
    assert brentq(lambda x: x - 1.0, 0.0, 1.0) == 1.0


def test_bad_input_and_non_convergence_say_what():
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: math.nan if x > 0.5 else x - 0.7, 0.0, 1.0)
    with pytest.raises(ValueError, match="xtol"):
        brentq(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match="rtol"):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-17)
    with pytest.raises(RootError, match="no convergence in 3"):
        brentq(lambda x: math.cos(x) - x, 0.0, 1.0, maxiter=3)
    with pytest.raises(RuntimeError):  # scipy fails there too
        scipy_brentq(lambda x: math.cos(x) - x, 0.0, 1.0, maxiter=3)


def test_the_shooting_command_path_does_not_import_scipy_optimize():
    """Building the ROM and its frequency scan no longer need scipy.optimize (0.25 s)."""
    code = ("import sys\nfrom beamgyro.cli.common import load_rom, operating_point\n"
            "rom = load_rom(None, operating_point(drive_dc=9.0))\n"
            "from beamgyro.shooting.response import frequency_response\n"
            "r = frequency_response(rom, vac=0.3, sigma_hz=(-60.0, 40.0))\n"
            "print(r.success, 'scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "False"]
