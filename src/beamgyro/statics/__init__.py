"""Statics of the gyroscope: static deflection, pull-in, contact limit, N-mode Galerkin, DC tuning.

* :mod:`.deflection` — static deflection (exact / single-mode / galerkin), pull-in, contact
  limit, static curves (the public statics API, re-exported here);
* :mod:`.galerkin` — the N-mode Galerkin model: compliance, pull-in, DC-loaded frequencies;
* :mod:`.convergence` — its convergence to the exact solution (docs/multimode.md);
* :mod:`.tuning` — the DC voltage that matches one axis' frequency to the other's.
"""

from beamgyro.statics.deflection import *  # noqa: F403 - the package's public API
from beamgyro.statics.deflection import __all__ as __all__
