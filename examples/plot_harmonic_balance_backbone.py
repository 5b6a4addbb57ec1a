"""
Harmonic balance and the backbone curve
=======================================

The third response method: H harmonics per degree of freedom with the exact electrostatic
force evaluated by the alternating frequency/time method, stability by Hill's method. The
backbone — the undamped, unforced nonlinear normal mode of the drive axis, frequency against
amplitude — is the curve the resonance peaks lean along.
"""

import matplotlib.pyplot as plt

from beamgyro import harmonic, plots
from beamgyro.device import Device
from beamgyro.harmonic.backbone import backbone
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

device = Device.thesis()
rom = rom_at(device)
res = harmonic.frequency_response(rom, vac=1.2, sigma_hz=pick((-300.0, 200.0), (-250.0, 100.0)),
                                  harmonics=6)
print(f"harmonic balance: {res.message}")
bb = backbone(rom, "drive", points=pick(60, 20))
print(f"backbone from {bb.frequency_hz[0]:.1f} Hz down to {bb.frequency_hz[-1]:.1f} Hz "
      f"at amplitude {bb.dynamic_amplitude[-1]:.3f} gap")
plots.backbone_overlay(bb, res, device=device)
plt.show()
