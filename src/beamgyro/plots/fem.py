"""Figures of the finite-element cross-check: mode shapes of the 3D solid."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["fem_mode_shapes"]


def fem_mode_shapes(result, modes: int = 4) -> Figure:  # result: FemModesResult
    """Side views (x-z: drive, x-y: sense) of the lowest ``modes`` FE mode shapes.

    Each view shows the nodes of the undeformed solid (grey) and displaced by the scaled mode
    (colour).

    Parameters
    ----------
    result : FemModesResult
        A modal result with its ``shapes`` and ``system``
        (:func:`beamgyro.fem.modal.fem_modes`).
    modes : int, optional
        Number of modes shown (at most those computed).

    Returns
    -------
    matplotlib.figure.Figure
        One row per mode, the x-z and x-y views side by side (coordinates in µm).
    """
    system, shapes = result.system, result.shapes
    loc = system.scalar_basis.doflocs
    n = min(modes, shapes.shape[1])
    fig = plt.figure(figsize=(9.0, 2.0 * n + 0.6), layout="constrained")
    axes = fig.subplots(n, 2, squeeze=False)
    size = float(np.ptp(loc[0]))
    for j in range(n):
        u = shapes[:, j].reshape(-1, 3)
        scale = 0.15 * size / max(float(np.max(np.abs(u))), 1e-300)
        for col, (comp, name) in enumerate(((2, "z (drive)"), (1, "y (sense)"))):
            ax = axes[j, col]
            ax.plot(loc[0] * 1e6, loc[comp] * 1e6, ".", ms=1.5, color="0.75")
            ax.plot((loc[0] + scale * u[:, 0]) * 1e6, (loc[comp] + scale * u[:, comp]) * 1e6,
                    ".", ms=1.5, color=f"C{j}")
            ax.set_ylabel(f"{name} [µm]")
            ax.set_aspect("equal", adjustable="datalim")
            if col == 0:
                ax.set_title(f"mode {j + 1}: {result.types[j]}, "
                             f"{result.frequencies_hz[j]:.6g} Hz", fontsize=9, loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("x [µm]")
    return fig
