"""
Fold loci, the cusp and the operating map
=========================================

Two-parameter continuation of the folds of the drive response in the (σ, V_AC) plane (the
minimally augmented system on the continuation engine). The two fold curves meet at the cusp:
below its V_AC the frequency response is single-valued (thesis §4.6: 0.43 V by multiple
scales). The operating map labels the plane single-valued, bistable or escaping to contact.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.bifurcation import fold_locus, operating_map
from beamgyro.device import Device
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

rom = rom_at(Device.thesis())
locus = fold_locus(rom, "perturbation")
for cusp in locus.cusps:
    print(f"cusp at σ = {cusp.p1:.2f} Hz, V_AC = {cusp.p2:.4f} V")
plots.fold_locus(locus)

opmap = operating_map(rom, grid=pick(41, 15), loci={"perturbation": locus})
print({k: round(v, 3) for k, v in opmap.region_fractions().items()})
plots.operating_map(opmap)
plt.show()
