"""The one compiled core shared by every fast kernel.

- :mod:`~beamgyro.numerics.packed` — the one packed-model format (generated from one
  specification) and the compiled equations of motion (time and phase forms, variational
  equations, the compiled electrostatic force);
- :mod:`~beamgyro.numerics.tableau` — the DOP853 coefficients (Hairer-Nørsett-Wanner);
- :mod:`~beamgyro.numerics.integrate` — one Runge-Kutta step, an adaptive and a fixed-step driver;
- :mod:`~beamgyro.numerics.newton` — the one dense Newton solver (and its period-map form);
- :mod:`~beamgyro.numerics.orbit` — :class:`PeriodicOrbit`, the one periodic-orbit result;
- :mod:`~beamgyro.numerics.status` — the one table of status codes;
- :mod:`~beamgyro.numerics.roots` — Brent's bracketed scalar root (no SciPy import).

The analysis packages keep only what is theirs: the batched basin classifier
(:mod:`beamgyro.dynamics.compiled`) and the stochastic split-step
(:mod:`beamgyro.noise.split_step`).
Importing this package does not import numba; the compiled modules load on first use.
"""

from __future__ import annotations

__all__: list[str] = []
