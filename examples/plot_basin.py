"""
Basins of attraction and basin integrity
========================================

Initial conditions of the drive axis (w_c, ẇ_c) that settle on a bounded orbit versus those that
reach the electrode (thesis §5.6.1, Figs. 5.8–5.10). The separatrix of the undamped,
unforced drive axis bounds the safe basin; the basin-integrity measure is the safe area
relative to it.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.dynamics import basin, separatrix
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

rom = rom_at(Device.thesis())
sep = separatrix(rom)
res = basin(rom, 0.3, 500.0, grid=pick(80, 24), cycles=pick(100, 40))
print(f"safe fraction {res.safe_fraction:.3f}, basin integrity {res.basin_integrity[0]:.3f}")
plots.basin_of_attraction(res, sep, title="V_AC = 0.3 V, σ = 500 Hz")
plt.show()
