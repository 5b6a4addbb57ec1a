"""
Period doubling and branch switching
====================================

Far up the force response at σ = −245 Hz, just below contact, the T-periodic drive orbit
loses stability through a period doubling (a Floquet multiplier through −1, about 9.67 V). With
``switch=True`` shooting switches to the period-2T branch born there and continues it until it
too reaches contact; every branch carries its ``period_multiple``.
"""

import matplotlib.pyplot as plt

from beamgyro import plots, shooting
from beamgyro.device import Device
from beamgyro.rom.build import rom_at

rom = rom_at(Device.thesis())
res = shooting.force_response(rom, -245.0, vac_max=10.5, switch=True)
for p in res.special_points:
    if p.kind == "period-doubling":
        print(f"period doubling of the {p.period_multiple}T branch at V_AC = {p.parameter:.4f} V, "
              f"w_c max = {p.drive_amplitude:.4f}")
print("period multiples of the branches:", sorted({b.period_multiple for b in res.branches}))
plots.switched_branches(res, title="σ = −245 Hz")
plt.show()
