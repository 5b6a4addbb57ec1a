"""
Design sweep: mismatch, tuning voltage and pull-in margin
=========================================================

A grid over two fields of the device file (``beamgyro sweep``, docs/design_sweep.md): the beam
width (the sense stiffness) and the drive gap (the DC softening). Each design gets the cheap
metrics — closed forms and 1D root finds on the exact statics and eigenproblem, about 20 ms
each: the frequency mismatch at the operating DC, the drive DC that matches the modes
(blank where DC, which only softens, cannot reach the sense frequency) and the pull-in margin.
``scheduler="synchronous"`` evaluates the designs in this process; ``scheduler=None`` would
start a dask ``LocalCluster`` and an address would use an existing one.
"""

import matplotlib.pyplot as plt
import numpy as np

from beamgyro import plots
from beamgyro.design.fields import Vary
from beamgyro.design.sweep import sweep
from beamgyro.device import Device

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

n = pick(17, 7)
varies = [Vary("beam.width", 9.8e-6, 10.2e-6, n),             # thesis: 10 µm
          Vary("electrodes.drive_gap", 1.8e-6, 2.2e-6, n)]    # thesis: 2 µm
metrics = ["mismatch", "tuning_voltage", "pull_in_margin"]
ds = sweep(Device.thesis(), varies, metrics, scheduler="synchronous")
print(f"{ds.attrs['n_computed']} of {ds.attrs['n_designs']} designs evaluated")
for m in metrics:
    v = ds[m].values
    print(f"{m}: {np.nanmin(v):.4g} to {np.nanmax(v):.4g} {ds[m].attrs['units']}"
          f" ({int(np.isnan(v).sum())} NaN)")
reasons = [str(r) for r in ds["tuning_voltage_reason"].values.ravel() if r]
if reasons:
    print(f"tuning_voltage NaN, e.g. {reasons[0]}")
plots.sweep_map(ds, metrics)
plt.show()
