"""
3D finite-element cross-check of the 1D model
=============================================

The beam and the end body as one 3D linear-elastic solid (``beamgyro fem modes``, docs/fem.md:
scikit-fem, 27-node hexahedra, shift-invert Lanczos): its first drive and sense bending
frequencies on nested meshes against the exact 1D Rayleigh beam - rigid body model. The
differences converge with an observed order of about 1.5 (the clamp and the beam-body joint
are stress singularities) to a Richardson value a few 1e-4 above the 1D model; the next
modes (torsion, which the 1D model has none of, and the higher bendings) are shown as side views.
This script uses a base mesh twice as coarse as ``beamgyro fem`` (``aspect=8``) so that three
levels fit in a few seconds; the fast mode runs two levels (assumed order 1.5).
"""

import matplotlib.pyplot as plt
import numpy as np

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.fem.mesh import MeshOptions
from beamgyro.fem.modal import ModalOptions
from beamgyro.fem.refine import refinement_study

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

device = Device.thesis()
options = ModalOptions(mesh=MeshOptions(aspect=8.0), count=6)
est, results = refinement_study(device, options, levels=pick((0, 1, 2), (0, 1)))
fine = results[-1]
f1d = {"drive": fine.exact_1d_drive_hz, "sense": fine.exact_1d_sense_hz}
for r in results:
    print(f"level {r.level}: {r.dofs} DOF, drive {r.drive_frequency_hz:.2f} Hz "
          f"({100 * r.relative_difference_1d('drive'):+.3f} % vs 1D), sense "
          f"{r.sense_frequency_hz:.2f} Hz ({100 * r.relative_difference_1d('sense'):+.3f} %), "
          f"{r.seconds:.2f} s")
for axis in ("drive", "sense"):
    ext = getattr(est, f"{axis}_extrapolated_hz")
    print(f"{axis}: Richardson {ext:.2f} ± {getattr(est, f'{axis}_error_hz'):.1f} Hz "
          f"(order {getattr(est, f'{axis}_order'):.2f}, "
          f"{'observed' if est.observed else 'assumed'}), 1D exact {f1d[axis]:.2f} Hz, "
          f"FE - 1D {100 * (ext / f1d[axis] - 1):+.3f} %")
print("modes:", ", ".join(f"{t} {f / 1e3:.1f} kHz"
                          for t, f in zip(fine.types, fine.frequencies_hz, strict=True)))

fig, ax = plt.subplots(figsize=(5.6, 3.8))
for i, axis in enumerate(("drive", "sense")):
    f = np.asarray(getattr(est, f"{axis}_hz"))
    ax.semilogx(est.dofs, 100 * (f / f1d[axis] - 1), "o-", color=f"C{i}", label=f"{axis} FE")
    ext = getattr(est, f"{axis}_extrapolated_hz")
    ax.axhline(100 * (ext / f1d[axis] - 1), color=f"C{i}", ls="--", lw=1,
               label=f"{axis} Richardson")
ax.axhline(0.0, color="0.3", lw=0.8, label="1D exact")
ax.set_xlabel("degrees of freedom")
ax.set_ylabel("first bending frequency, FE vs 1D [%]")
ax.set_title("mesh refinement of the first bending modes", fontsize=9)
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=7)
fig.tight_layout()

plots.fem_mode_shapes(fine, modes=4)
plt.show()
