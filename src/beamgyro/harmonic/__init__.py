"""Periodic orbits by harmonic balance (HB) with the alternating frequency/time method.

The forced periodic orbit of the ROM (or of any :class:`SecondOrderSystem`) is written as H
harmonics of the forcing frequency per coordinate; the exact nonlinear (electrostatic) force is
evaluated at N ≥ 2H+1 phase samples and projected back (AFT), its Jacobian likewise from the
time-domain Jacobian. Orbits are continued in σ or V_AC with the one continuation engine
(:mod:`beamgyro.continuation`); stability is Hill's method (the Floquet exponents from the
eigenvalues of the Hill matrix, the physical 2n picked by the eigenvector criterion).
Responses are the shared :class:`beamgyro.rom.response.ResponseResult` (``method =
"harmonic-balance"``). Backbone curves (undamped, unforced nonlinear normal modes) are in
:mod:`beamgyro.harmonic.backbone`. Method notes: docs/harmonic_balance.md.

Modules: core.py (basis, AFT residual/Jacobian, Hill), generic.py (orbit / branch of any
system), rom.py (the ROM, options, responses), backbone.py (backbone curves).
"""

from __future__ import annotations

from beamgyro.harmonic.core import Basis, HarmonicProblem, SecondOrderSystem, hill_multipliers
from beamgyro.harmonic.generic import HarmonicBranch, continue_harmonic, harmonic_orbit
from beamgyro.harmonic.rom import (
    DEFAULT_HARMONICS,
    HarmonicOptions,
    force_response,
    frequency_response,
)

__all__ = [
    "DEFAULT_HARMONICS",
    "Basis",
    "HarmonicBranch",
    "HarmonicOptions",
    "HarmonicProblem",
    "SecondOrderSystem",
    "continue_harmonic",
    "force_response",
    "frequency_response",
    "harmonic_orbit",
    "hill_multipliers",
]
