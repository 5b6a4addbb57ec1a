"""
Dynamic pull-in
===============

A sudden DC step pulls the drive axis into the electrode at a lower voltage than a slow ramp
(static pull-in; thesis §5.6.2): the ratio is close to the parallel-plate energy bound
√(27/32) ≈ 0.919. The
time history below the threshold shows the bounded free oscillation.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.dynamics import dynamic_pull_in, simulate
from beamgyro.rom.build import rom_at

rom = rom_at(Device.thesis())
for damped in (False, True):
    res = dynamic_pull_in(rom, "drive", damped=damped)
    print(f"damped={damped}: dynamic {res.voltage_v:.3f} V, static {res.static_pull_in_v:.3f} V, "
          f"ratio {res.ratio:.4f}")

sim = simulate(rom, 1.2, -135.0, initial=[0.27, 0.0648, 0.0008, 0.0], cycles=200)
print(f"outcome: {sim.outcome}")
plots.time_history(sim, title="V_AC = 1.2 V, σ = −135 Hz")
plt.show()
