"""Global dynamics of the reduced-order model: time histories, attractors, separatrices,
basins of attraction, jumps between orbits and dynamic pull-in (thesis section 5.6).

Conventions
-----------
* Model: :class:`beamgyro.rom.reduced.ReducedOrderModel` (eqs. 2.75-2.76 / 5.3-5.6, re-derived),
  state x = (s, ṡ), s = (q, p) modal coordinates, nondimensional time t̂ = t/κ.
* Forcing: V_w(t̂) = V_DC + V_AC cos(Ω̂_e t̂), Ω̂_e = ``groups.nondim_from_hz(f_q + σ)`` with
  f_q = ``rom.effective_frequencies_hz()[0]`` and σ in Hz (the thesis prints "kHz" where the
  magnitudes only make sense in Hz, docs/errata.md). Forcing period T = 2π/Ω̂_e (nondimensional);
  the Poincaré section is t̂ = kT (forcing phase 0).
* Initial conditions and phase portraits use body-centre coordinates
  (w_c, ẇ_c, v_c, v̇_c) = (γ q, γ q̇, χ p, χ ṗ): displacements are gap fractions, velocities
  are nondimensional (gap fractions per unit t̂, the thesis' units). With more than one mode
  per axis the body-centre values are put on the first mode of each axis.
* Pull-in (contact) is the body's far edge reaching the gap (:mod:`beamgyro.structure.contact`; at a
  body-centre deflection γ₁/e₁ < 1; ``contact="centre"``: the centre reaching it, the thesis'
  chapter-5 definition): an outcome, never an exception. A start at or beyond it is contact at
  t̂ = 0.
* ``damped=False`` zeroes the damping in a private copy of the model; ``vac=0`` removes the
  forcing.
* Distances between Poincaré points are measured in body-centre coordinates with velocities
  divided by Ω̂_e (so that all four components are gap fractions).

Two integrators: the compiled DOP853 of :mod:`beamgyro.dynamics.compiled` (numba, batched,
per-trajectory step control; the fast path) and :func:`scipy.integrate.solve_ivp` with the
model's own ``rhs`` (``method="DOP853"``; the reference path).

Attractors (periodic orbits) are taken from :mod:`beamgyro.shooting` when that module offers
them; otherwise they are found here: Poincaré points of long runs from seed states (and
Newton-refined fixed points of the Poincaré map started from the linear-response ellipse),
deduplicated and classified by their Floquet multipliers. See :func:`find_attractors`.
"""

from __future__ import annotations

from beamgyro.dynamics.attractors import PeriodicAttractor, find_attractors
from beamgyro.dynamics.basins import BasinResult, basin
from beamgyro.dynamics.options import (
    BasinOptions,
    DynamicPullInOptions,
    SimulationOptions,
    ThresholdOptions,
)
from beamgyro.dynamics.separatrices import SeparatrixResult, separatrix
from beamgyro.dynamics.simulation import SimulationResult, simulate
from beamgyro.dynamics.system import (
    FAILED,
    NOT_COMPUTED,
    PULL_IN,
    AxisOscillator,
    axis_oscillator,
    body_center,
    compiled_model,
    drive_plane_energy,
    forcing_frequency,
    forcing_model,
    reference_rhs,
    state_from_body_center,
    total_energy,
)
from beamgyro.dynamics.thresholds import (
    DynamicPullInResult,
    ThresholdResult,
    dynamic_pull_in,
    threshold_velocity,
)
from beamgyro.numerics.orbit import PeriodicOrbit

__all__ = [
    "FAILED",
    "NOT_COMPUTED",
    "PULL_IN",
    "AxisOscillator",
    "BasinOptions",
    "BasinResult",
    "DynamicPullInOptions",
    "DynamicPullInResult",
    "PeriodicAttractor",
    "PeriodicOrbit",
    "SeparatrixResult",
    "SimulationOptions",
    "SimulationResult",
    "ThresholdOptions",
    "ThresholdResult",
    "axis_oscillator",
    "basin",
    "body_center",
    "compiled_model",
    "drive_plane_energy",
    "dynamic_pull_in",
    "find_attractors",
    "forcing_frequency",
    "forcing_model",
    "reference_rhs",
    "separatrix",
    "simulate",
    "state_from_body_center",
    "threshold_velocity",
    "total_energy",
]

