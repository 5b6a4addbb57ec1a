"""
Frequency response by each method
=================================

The drive axis' forced response near primary resonance by the method of multiple scales
(thesis chapter 4, the slow flow) and by shooting with Floquet stability (chapter 5). At
V_AC = 0.3 V the response is weakly softening and both agree; at larger drive the branch
bends further and develops two folds.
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
window = pick((-300.0, 200.0), (-150.0, 100.0))
results = {
    "perturbation": perturbation.frequency_response(rom, vac=0.3, sigma_hz=window),
    "shooting": shooting.frequency_response(rom, vac=0.3, sigma_hz=window),
}
for name, res in results.items():
    print(f"{name}: success {res.success}, {len(res.branches)} branch(es)")
plots.response_curves(results, device=device, title="V_AC = 0.3 V")
plt.show()
