"""
Multi-mode Galerkin convergence
===============================

The reduced-order model with N = 1 to 5 assumed modes per axis against the exact solution:
static pull-in and the DC-loaded frequencies converge monotonically from above (Ritz bounds).
One mode per axis is already within 1e-4 for the thesis device; a bare cantilever needs more.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.statics.convergence import galerkin_convergence

conv = galerkin_convergence(Device.thesis(), n_max=5)
print(conv.to_dict().keys())
plots.galerkin_convergence(conv)
plt.show()
