"""
Modes, DC tuning and static pull-in
===================================

The exact natural frequencies of each axis about its DC equilibrium (thesis chapter 3) fall with the
DC voltage (electrostatic softening) and reach zero at static pull-in (chapter 3), where the static
deflection curve turns.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.statics import pull_in, static_curve
from beamgyro.structure.modes import frequency_vs_dc, natural_frequencies

try:
    from _fast import pick
except ImportError:  # run from elsewhere
    def pick(full, fast):
        return full

device = Device.thesis()
for axis in ("drive", "sense"):
    f = natural_frequencies(device, axis, count=2, dc_voltage=0.0)
    vp = pull_in(device, axis)
    print(f"{axis}: f1 = {f.frequencies_hz[0]:.1f} Hz, static pull-in {vp.voltage_v:.3f} V")

points = pick(60, 15)
curves = {axis: {"exact": frequency_vs_dc(device, axis, points=points)}
          for axis in ("drive", "sense")}
plots.frequency_vs_dc(curves)

statics = {axis: {"exact": static_curve(device, axis, points=pick(200, 40))}
           for axis in ("drive", "sense")}
plots.static_deflection(statics)
plt.show()
