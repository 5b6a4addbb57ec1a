"""
Mechanical-thermal noise and the Allan deviation
================================================

The thermal-noise-limited rate resolution (MTNΩ, thesis chapter 6) from the linear closed form
and from a stochastic simulation of the ROM read out by synchronous demodulation: the Allan
deviation of the zero-rate record falls as τ^(-1/2) (angle random walk); its level scatters
about the closed form with a confidence interval that narrows as the record grows.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.noise import linear_mtn, simulate_noise
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

rom = rom_at(Device.thesis())
lin = linear_mtn(rom, vac_v=0.15)
print(f"MTNΩ {lin.mtn_deg_s:.3g} deg/s in {lin.bandwidth_hz:g} Hz, "
      f"ARW {lin.arw_deg_per_sqrt_h:.3g} deg/sqrt(h) (linear closed form)")

sim = simulate_noise(rom, duration_s=pick(2.0, 0.5), seed=1, vac_v=0.15)
lo, hi = sim.allan.ci
print(f"ARW simulated {sim.allan.arw_deg_per_sqrt_h:.3g} deg/sqrt(h) "
      f"({100 * sim.allan.ci_level:g} % CI {lo:.3g}-{hi:.3g}), "
      f"analytic {sim.arw_analytic_deg_per_sqrt_h:.3g} deg/sqrt(h)")
plots.allan_deviation(sim)
plt.show()
