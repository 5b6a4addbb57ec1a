"""Method of multiple scales for the ROM near primary resonance (thesis chapter 4).

* :mod:`~beamgyro.perturbation.mms` — a general sympy multiple-scales engine (weakly nonlinear
  oscillators, inertial and parametric terms, 1:1 internal resonance, second order).
* :mod:`~beamgyro.perturbation.modulation` — the ROM about its static equilibrium, the derived
  slow flow (polar, Cartesian, Jacobian), steady states, τ (eq. 4.52).
* :mod:`~beamgyro.perturbation.response` — frequency- and force-response with all branches,
  stability and folds (one continuation engine: :mod:`beamgyro.continuation`).
* :mod:`~beamgyro.perturbation.onset` — onset of multi-valuedness (the cusp, section 4.6).

Decision on OSCILATE
--------------------
The issue asked to try the symbolic multiple-scales package OSCILATE (PyPI ``oscilate`` 1.0.7)
first. We did, on this system (wheel unpacked, imported without its declared IPython/ipykernel
requirements): it reproduces the textbook Duffing backbone, treats the inertial terms u ü and
u² ü correctly (its result equals the one obtained by eliminating ü by hand) and accepts
parametric forcing. We nevertheless do not use it at run time, because

1. it takes 12–19 s to derive the two-oscillator gyroscope system (the whole derivation here
   takes about 3 s, and a CLI call is always a first call),
2. it prints progress messages on stdout unconditionally, which corrupts ``--json`` output,
3. it declares IPython and ipykernel as hard dependencies (a Jupyter stack for a CLI library)
   and its polar reconstruction of the second-order solution (needed for eqs. 4.39–4.40)
   reported "All solution orders were not rewritten in polar form" in our trials.

Our engine (:mod:`~beamgyro.perturbation.mms`) is about 250 lines of sympy; OSCILATE serves as
an independent cross-check in ``tests/test_perturbation.py`` (skipped when not importable).
"""

from __future__ import annotations

from beamgyro.perturbation.derivation import RomSlowFlowDerivation, derive_rom_slow_flow
from beamgyro.perturbation.modulation import SlowFlow, SteadyState, slow_flow
from beamgyro.perturbation.nonlinearity import (
    NonlinearityCurve,
    effective_nonlinearity,
    effective_nonlinearity_curve,
    printed_effective_nonlinearity,
)
from beamgyro.perturbation.onset import (
    MultivaluednessOnset,
    multivaluedness_onset,
    onset_of_multivaluedness,
)
from beamgyro.perturbation.response import (
    PerturbationOptions,
    default_sigma_range,
    default_vac_max,
    force_response,
    frequency_response,
)

__all__ = [
    "MultipleScalesProblem",
    "MultipleScalesResult",
    "MultivaluednessOnset",
    "NonlinearityCurve",
    "PerturbationOptions",
    "RomSlowFlowDerivation",
    "SlowFlow",
    "SteadyState",
    "default_sigma_range",
    "default_vac_max",
    "derive_multiple_scales",
    "derive_rom_slow_flow",
    "effective_nonlinearity",
    "effective_nonlinearity_curve",
    "force_response",
    "frequency_response",
    "multivaluedness_onset",
    "onset_of_multivaluedness",
    "printed_effective_nonlinearity",
    "slow_flow",
]

_MMS_NAMES = ("MultipleScalesProblem", "MultipleScalesResult", "derive_multiple_scales")


def __getattr__(name: str):
    """The sympy engine (:mod:`.mms`) is imported on first use, not with the package."""
    if name in _MMS_NAMES:
        from beamgyro.perturbation import mms

        return getattr(mms, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
