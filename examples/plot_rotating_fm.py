"""
Rotating-frame frequencies and FM rate sensing
==============================================

In the rotating frame the two modal frequencies split with the rotation rate Ω (thesis chapter 3):
the split is the FM read-out of the rate. :func:`~beamgyro.rotating.rate_from_split` inverts
the calibration; above the instability band (chapter 3) the structure buckles dynamically.
"""

import matplotlib.pyplot as plt
import numpy as np

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.rom.build import rom_at
from beamgyro.rotating import (
    frequency_sweep,
    instability_band,
    modal_frequencies,
    rate_from_split,
    scale_factor,
)

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

rom = rom_at(Device.thesis())            # the thesis operating point (DC-tuned near match)
f = modal_frequencies(rom, 180.0)
rate = rate_from_split(rom, f.split_hz)
print(f"at 180 deg/s: split {f.split_hz:.4f} Hz -> rate {rate:.2f} deg/s")
print(f"scale factor {scale_factor(rom).scale_factor_hz_per_deg_s * 1e3:.3f} mHz per deg/s")

rates = np.linspace(0.0, 2000.0, pick(200, 30))
sweeps = {"thesis device": {"DC-tuned": frequency_sweep(rom, rates)}}
plots.split_vs_rate(sweeps)

band = instability_band(rom)
wide = frequency_sweep(rom, np.linspace(0.0, 1.1 * band.upper_rate_deg_s, pick(400, 60)))
plots.instability_band_plot(wide, (band.lower_rate_deg_s, band.upper_rate_deg_s))
plt.show()
