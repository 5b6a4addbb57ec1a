"""
Periodic orbits and Floquet multipliers
=======================================

Every periodic orbit at one forcing point (σ = −140 Hz, V_AC = 1.2 V, inside the bistable band
of the frequency response): shooting finds each orbit and its Floquet multipliers (thesis
chapter 5). Orbits with a multiplier outside the unit circle are unstable (the middle branch).
"""

import matplotlib.pyplot as plt

from beamgyro import plots, shooting
from beamgyro.device import Device
from beamgyro.rom.build import rom_at

rom = rom_at(Device.thesis())
res = shooting.periodic_orbits(rom, -140.0, 1.2)
for orb in res.orbits:
    largest = max(abs(m) for m in orb.multipliers)
    print(f"drive max {orb.drive_max:.3f} gap, stable {orb.stable}, |μ|max = {largest:.3f}")
plots.orbit_portraits({"σ = −140 Hz, V_AC = 1.2 V": res.orbits})
plots.floquet_diagram(res.orbits)
plt.show()
