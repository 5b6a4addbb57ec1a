"""
Force response and the jump to contact
======================================

At a fixed detuning σ = −245 Hz below the drive resonance, the response amplitude against the
AC voltage (thesis Fig. 5.5): the branch folds and, past the upper fold, the only bounded
orbit is lost — the dynamic pull-in that the global-dynamics examples explore.
"""

import matplotlib.pyplot as plt

from beamgyro import perturbation, plots, shooting
from beamgyro.device import Device
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

device = Device.thesis()
rom = rom_at(device)
vac_max = pick(5.0, 3.0)
res = shooting.force_response(rom, -245.0, vac_max=vac_max)
ref = perturbation.force_response(rom, -245.0, vac_max=vac_max)
for p in res.folds + res.special_points:
    print(f"{p.kind} at V_AC = {p.parameter:.3f} V")
plots.shooting_response({"σ = −245 Hz": res}, {"σ = −245 Hz": ref})
plt.show()
