"""Periodic orbits of the full reduced-order model: shooting, Floquet multipliers, continuation.

Thesis chapter 5 (and §1.5.2): a T-periodic orbit of the non-autonomous system ẋ = f(t, x) with
forcing period T = 2π/Ω̂_e is a fixed point of the period map, i.e. a zero of

    P(x₀) = Φ_T(x₀) − x₀                                             (thesis eq. 1.6)

solved by Newton with the Jacobian ∂P/∂x₀ = Φ(T) − I, where the state-transition matrix Φ solves
the variational equations Φ̇ = ∂f/∂x Φ, Φ(0) = I. Φ(T) is the monodromy matrix; its eigenvalues
are the Floquet multipliers μ (the orbit is asymptotically stable iff all ``|μ| < 1``). The
system is non-autonomous, so there is no trivial multiplier +1. Branches of orbits are continued
in the forcing frequency (frequency-response, parameter σ [Hz]) or in V_AC (force-response) with
the one continuation engine, :func:`beamgyro.continuation.continue_branch` (``stability_kind =
"discrete"``): a multiplier through +1 at a fold of the branch is a cyclic fold (jump point),
through −1 a period-doubling, a complex pair leaving the unit circle a Neimark-Sacker
bifurcation.

Two paths compute the period map and its derivatives:

``method="compiled"`` (default, fast)
    the compiled core :mod:`beamgyro.numerics` (packed model, ``phase_variational``,
    ``integrate_fixed``): the ROM's right-hand side, its variational equations and the
    parameter sensitivity in the forcing phase τ = Ω̂_e t̂ ∈ [0, 2π], fixed-step DOP853,
    numba-compiled (first call compiles, then cached on disk).
``method="scipy"`` (plain reference, used by the tests)
    :func:`scipy.integrate.solve_ivp` (DOP853) on ``rom.rhs`` / ``rom.jacobian`` plus the
    variational equations in physical (nondimensional) time t̂ ∈ [0, T]. The same machinery runs
    on any :class:`ForcedSystem` (generic right-hand side and Jacobian), see :func:`shoot` and
    :func:`continue_orbits`.

Conventions (as :mod:`beamgyro.rom.response`): σ [Hz] is measured from the effective drive frequency
f_q = ``rom.effective_frequencies_hz()[0]``, Ω̂_e = ``rom.groups.nondim_from_hz(f_q + σ)``;
the ROM state is x = (q, p, q̇, ṗ) (modal coordinates, nondimensional time); the orbit is given
from forcing phase 0 (V_w = V_DC + V_AC at t̂ = 0). Amplitudes are body-centre displacements
w_c = γ q, v_c = χ p as gap fractions: ``drive_max`` = max over the period (static part
included), dynamic amplitude = (max − min)/2. Contact (the body's far edge reaching the gap
during the period, :mod:`beamgyro.structure.contact` — ``contact_threshold`` = 1 of it, at a centre
deflection γ₁/e₁ < 1 — or Newton driven there) is an outcome of the result, never an
exception: a branch stops there with a message and a ``"contact"`` special point.
"""

from __future__ import annotations

from beamgyro.numerics.orbit import PeriodicOrbit
from beamgyro.shooting.flow import ShootingOptions
from beamgyro.shooting.generic import (
    ForcedSystem,
    OrbitBranch,
    PeriodicSolution,
    continue_orbits,
    floquet_multipliers,
    shoot,
)
from beamgyro.shooting.orbits import Orbit, OrbitsResult, linear_orbit, periodic_orbit
from beamgyro.shooting.response import force_response, frequency_response, periodic_orbits

__all__ = [
    "ForcedSystem",
    "Orbit",
    "OrbitBranch",
    "OrbitsResult",
    "PeriodicOrbit",
    "PeriodicSolution",
    "ShootingOptions",
    "continue_orbits",
    "floquet_multipliers",
    "force_response",
    "frequency_response",
    "linear_orbit",
    "periodic_orbit",
    "periodic_orbits",
    "shoot",
]

