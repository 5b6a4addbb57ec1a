"""Natural frequencies and modes of the 3D solid; each mode classified by its displacement.

The generalized eigenproblem K φ = ω² M φ on the free DOFs is solved by
``scipy.sparse.linalg.eigsh`` in shift-invert mode about σ = 0 (the lowest modes; one sparse LU
of K). Modes are mass-normalised.

Classification
--------------
The displacement of each mode at the quadratic element's nodes is grouped into cross-sections
(nodes with the same x). Per section, the mean displacement (ū_x, ū_y, ū_z) and the best-fit
rotation about x, θ = Σ (y u_z − z u_y) / Σ (y² + z²), describe the rigid motion of the section;
the section rotations of bending (u_x = ū_x + y s_y + z s_z) complete it; the fractions of
Σ u·u in axial (ū_x), sense bending (ū_y and s_y), drive bending (ū_z and s_z), torsion (θ) and
in-section deformation (the rest) classify the mode:

* ``bending-drive`` / ``bending-sense``: the first mode dominated by ū_z / ū_y (the 1D model's
  first drive / sense mode); later ones are ``higher-bending-drive`` / ``higher-bending-sense``
  with ``order`` 2, 3, ...;
* ``torsion``, ``axial``; ``other`` when no fraction reaches one half (e.g. plate modes of the
  body).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device, DeviceError
from beamgyro.fem.elasticity import ElasticSystem, MaterialOptions, assemble
from beamgyro.fem.mesh import MeshOptions, build_mesh

__all__ = [
    "FRACTION_LABELS",
    "FemModesResult",
    "ModalOptions",
    "classify_modes",
    "fem_modes",
    "section_motion",
]

#: the displacement fractions of a mode, in the order of ``FemModesResult.fractions``
FRACTION_LABELS = ("axial", "sense", "drive", "torsion", "other")
#: most modes one analysis computes
MAX_MODES = 30


@dataclass(frozen=True)
class ModalOptions:
    """Settings of the FE modal analysis.

    Attributes
    ----------
    mesh : mesh resolution and element type.
    material : material of the solid.
    count : number of modes computed (lowest first), at least 2.
    assembly : "vectorized" (default) or "skfem" (reference assembly).
    """

    mesh: MeshOptions = MeshOptions()
    material: MaterialOptions = MaterialOptions()
    count: int = 8
    assembly: str = "vectorized"

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) or not (
                2 <= self.count <= MAX_MODES):
            raise DeviceError(f"count = {self.count!r}: must be an integer in [2, {MAX_MODES}]")

    def at_level(self, level: int) -> ModalOptions:
        """The same options on the mesh of another refinement level."""
        return ModalOptions(self.mesh.at_level(level), self.material, self.count, self.assembly)


def section_motion(system: ElasticSystem, shapes: np.ndarray) -> dict[str, np.ndarray]:
    """Rigid motion of each cross-section of ``shapes`` (full DOF vectors, columns).

    Parameters
    ----------
    system : ElasticSystem
        The assembled system the shapes belong to (its nodes and geometry).
    shapes : numpy.ndarray
        Full DOF vectors (skfem vector numbering), shape (DOFs,) or (DOFs, modes).

    Returns
    -------
    dict of str to numpy.ndarray
        ``x`` (section positions [m], sorted) and per mode and section ``ux``, ``uy``,
        ``uz`` (mean displacements) and ``theta`` (rotation about x [rad per unit shape]),
        ``slope_y``, ``slope_z`` (the bending section rotations: least-squares slopes of u_x
        in y and z), each of shape (modes, sections), and the per-mode fractions
        (``fractions``: modes × :data:`FRACTION_LABELS`).
    """
    shapes = np.atleast_2d(np.asarray(shapes).T).T if np.ndim(shapes) == 1 else shapes
    loc = system.scalar_basis.doflocs  # (3, scalar dofs)
    n = loc.shape[1]
    u = shapes.reshape(n, 3, -1)  # (node, component, mode)
    scale = system.mesh.geometry.length
    key = np.round(loc[0] / scale, 9)
    xs, inverse = np.unique(key, return_inverse=True)
    counts = np.bincount(inverse, minlength=xs.size).astype(float)
    y, z = loc[1], loc[2]
    y2 = np.bincount(inverse, weights=y**2, minlength=xs.size)
    z2 = np.bincount(inverse, weights=z**2, minlength=xs.size)
    r2 = y2 + z2
    nm = u.shape[2]
    out = {c: np.zeros((nm, xs.size)) for c in ("ux", "uy", "uz", "theta", "slope_y", "slope_z")}
    for j in range(nm):
        for name, comp in (("ux", 0), ("uy", 1), ("uz", 2)):
            out[name][j] = np.bincount(inverse, weights=u[:, comp, j], minlength=xs.size) / counts
        mom = np.bincount(inverse, weights=y * u[:, 2, j] - z * u[:, 1, j], minlength=xs.size)
        out["theta"][j] = np.where(r2 > 0, mom / np.where(r2 > 0, r2, 1.0), 0.0)
        # section rotations of bending: u_x = ū_x − y θ_z + z θ_y (plane sections)
        for name, coord, c2 in (("slope_y", y, y2), ("slope_z", z, z2)):
            m1 = np.bincount(inverse, weights=coord * u[:, 0, j], minlength=xs.size)
            out[name][j] = np.where(c2 > 0, m1 / np.where(c2 > 0, c2, 1.0), 0.0)
    total = np.einsum("ncm,ncm->m", u, u)
    fr = np.zeros((nm, len(FRACTION_LABELS)))
    fr[:, 0] = (counts * out["ux"] ** 2).sum(axis=1)
    fr[:, 1] = (counts * out["uy"] ** 2 + y2 * out["slope_y"] ** 2).sum(axis=1)
    fr[:, 2] = (counts * out["uz"] ** 2 + z2 * out["slope_z"] ** 2).sum(axis=1)
    fr[:, 3] = (r2 * out["theta"] ** 2).sum(axis=1)
    fr[:, :4] /= np.where(total > 0, total, 1.0)[:, None]
    fr[:, 4] = np.clip(1.0 - fr[:, :4].sum(axis=1), 0.0, 1.0)
    out["x"] = xs * scale
    out["fractions"] = fr
    return out


def classify_modes(fractions: np.ndarray) -> tuple[list[str], list[int]]:
    """Type and order (1, 2, ... within the type's family) of each mode, lowest first.

    The classification uses the mode's displacement fractions (see the module doc).

    Parameters
    ----------
    fractions : numpy.ndarray
        Displacement fractions, modes × :data:`FRACTION_LABELS` (one row per mode, lowest
        first), e.g. ``section_motion(...)["fractions"]``.

    Returns
    -------
    types : list of str
        ``bending-drive``, ``bending-sense``, ``higher-bending-drive``,
        ``higher-bending-sense``, ``torsion``, ``axial`` or ``other`` per mode.
    orders : list of int
        Order of each mode within its family (1 for the first, 2, 3, ...).
    """
    kinds, orders = [], []
    seen: dict[str, int] = {}
    for fr in np.atleast_2d(fractions):
        top = int(np.argmax(fr[:4]))
        base = FRACTION_LABELS[top] if fr[top] >= 0.5 else "other"
        seen[base] = seen.get(base, 0) + 1
        k = seen[base]
        if base in ("drive", "sense"):
            kinds.append(f"bending-{base}" if k == 1 else f"higher-bending-{base}")
        else:
            kinds.append(base)
        orders.append(k)
    return kinds, orders


@dataclass(frozen=True, eq=False, repr=False)
class FemModesResult(Result):
    """FE natural frequencies of the solid, classified (see the module doc).

    Attributes
    ----------
    drive_frequency_hz, sense_frequency_hz : first bending mode of each axis [Hz] (NaN when
        not among the modes computed).
    frequencies_hz : all modes computed, lowest first [Hz].
    types, orders : classification of each mode.
    fractions : modes × :data:`FRACTION_LABELS` displacement fractions.
    dofs, cells : unknowns and cells of the mesh.
    element : "hex2" or "tet2".
    level : mesh level.
    material : material name.
    poisson_ratio : ν (isotropic).
    body_stiffness_factor : see :class:`MaterialOptions`.
    axial_youngs_modulus_pa : E of the material along the beam [Pa].
    exact_1d_drive_hz, exact_1d_sense_hz : the 1D exact model's first frequencies
        (:func:`beamgyro.structure.modes.natural_frequencies`, unloaded) for comparison.
    refinement : :class:`~beamgyro.fem.refine.RefinementEstimate` or None.
    seconds : wall time of this analysis [s].
    success : False when the first bending mode of an axis is not among the modes computed.
    message : "ok" or what is missing.
    shapes : mass-normalised mode shapes (full DOF vectors, columns) [m/sqrt(kg)].
    system : the assembled :class:`ElasticSystem` (for plots).
    """

    drive_frequency_hz: float
    sense_frequency_hz: float
    frequencies_hz: np.ndarray
    types: tuple[str, ...]
    orders: tuple[int, ...]
    fractions: np.ndarray
    dofs: int
    cells: int
    element: str
    level: int
    material: str
    poisson_ratio: float
    body_stiffness_factor: float
    axial_youngs_modulus_pa: float
    exact_1d_drive_hz: float
    exact_1d_sense_hz: float
    refinement: Any = None
    seconds: float = 0.0
    success: bool = True
    message: str = "ok"
    shapes: np.ndarray = field(default=None, repr=False)
    system: ElasticSystem | None = field(default=None, repr=False)

    def frequency(self, axis: str) -> float:
        """First bending frequency [Hz] of ``axis``."""
        return self.drive_frequency_hz if axis == "drive" else self.sense_frequency_hz

    def relative_difference_1d(self, axis: str) -> float:
        """(f_FE − f_1D) / f_1D of the first bending mode of ``axis``."""
        ref = self.exact_1d_drive_hz if axis == "drive" else self.exact_1d_sense_hz
        return self.frequency(axis) / ref - 1.0

    def to_dict(self) -> dict:
        """JSON shape of ``beamgyro fem modes --json``."""
        first = {self.types.index(t) for t in ("bending-drive", "bending-sense")
                 if t in self.types}
        modes = [{"index": i + 1, "type": t, "order": o, "frequency_hz": float(f),
                  "fractions": dict(zip(FRACTION_LABELS, map(float, fr), strict=True))}
                 for i, (t, o, f, fr) in enumerate(zip(self.types, self.orders,
                                                       self.frequencies_hz, self.fractions,
                                                       strict=True)) if i not in first]
        return {
            "drive_frequency_hz": self.drive_frequency_hz,
            "sense_frequency_hz": self.sense_frequency_hz,
            "modes": modes,
            "dofs": self.dofs,
            "cells": self.cells,
            "element": self.element,
            "level": self.level,
            "material": self.material,
            "poisson_ratio": self.poisson_ratio,
            "body_stiffness_factor": self.body_stiffness_factor,
            "axial_youngs_modulus_pa": self.axial_youngs_modulus_pa,
            "exact_1d_drive_hz": self.exact_1d_drive_hz,
            "exact_1d_sense_hz": self.exact_1d_sense_hz,
            "relative_difference_drive": self.relative_difference_1d("drive"),
            "relative_difference_sense": self.relative_difference_1d("sense"),
            "refinement": None if self.refinement is None else self.refinement.to_dict(),
            "seconds": self.seconds,
            "success": self.success,
            "message": self.message,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: frequencies, types and fractions per ``mode``; the mean section
        displacements of each mode along ``x`` (mass-normalised shapes)."""
        from beamgyro._core.serialize import dataset, label, var

        n = len(self.frequencies_hz)
        data = {
            "frequencies_hz": var("mode", self.frequencies_hz, "Hz", "natural frequency"),
            "fractions": var(("mode", "part"), self.fractions, "1",
                             "fraction of the squared nodal displacement"),
            "drive_frequency_hz": var((), self.drive_frequency_hz, "Hz",
                                      "first drive (z) bending frequency"),
            "sense_frequency_hz": var((), self.sense_frequency_hz, "Hz",
                                      "first sense (y) bending frequency"),
            "exact_1d_drive_hz": var((), self.exact_1d_drive_hz, "Hz",
                                     "1D exact model, first drive frequency"),
            "exact_1d_sense_hz": var((), self.exact_1d_sense_hz, "Hz",
                                     "1D exact model, first sense frequency"),
        }
        coords = {"mode": var("mode", np.arange(1, n + 1), "1", "mode number"),
                  "type": label("mode", list(self.types), "mode type"),
                  "part": label("part", list(FRACTION_LABELS), "displacement part")}
        if self.shapes is not None and self.system is not None:
            sec = section_motion(self.system, self.shapes)
            coords["x"] = var("x", sec["x"], "m", "position along the beam axis")
            for c, unit, name in (("ux", "m/kg^0.5", "mean axial displacement"),
                                  ("uy", "m/kg^0.5", "mean y (sense) displacement"),
                                  ("uz", "m/kg^0.5", "mean z (drive) displacement"),
                                  ("theta", "rad/kg^0.5", "section rotation about x")):
                data[f"section_{c}"] = var(("mode", "x"), sec[c], unit, name)
        attrs = {k: v for k, v in self.to_dict().items()
                 if k not in ("modes", "refinement") and not isinstance(v, dict)}
        return dataset(data, coords=coords, attrs=attrs)


def solve_modes(system: ElasticSystem, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``count`` eigenpairs (ω² [rad²/s²], full mass-normalised shapes) of the system
    by shift-invert Lanczos about 0."""
    from scipy.sparse.linalg import eigsh

    k, m = system.reduced()
    count = min(count, system.dofs - 1)
    w2, vec = eigsh(k, k=count, M=m, sigma=0.0, which="LM")
    order = np.argsort(w2)
    return w2[order], system.expand(vec[:, order])


def _oriented(shapes: np.ndarray, system: ElasticSystem) -> np.ndarray:
    """Flip each shape so its largest tip displacement component is positive."""
    loc = system.scalar_basis.doflocs
    tip = np.flatnonzero(loc[0] >= loc[0].max() * (1 - 1e-9))
    out = shapes.copy()
    for j in range(shapes.shape[1]):
        u = shapes.reshape(-1, 3, shapes.shape[1])[tip, :, j]
        big = u.flat[np.argmax(np.abs(u))]
        if big < 0:
            out[:, j] *= -1.0
    return out


def fem_modes(device: Device, options: ModalOptions | None = None, *,
              refinement: Any = None,
              progress: Callable[[str], None] | None = None) -> FemModesResult:
    """FE modal analysis of the beam and body as one elastic solid, clamped at x = 0.

    Parameters
    ----------
    device : Device
        Geometry, E (isotropic material), density.
    options : ModalOptions or None, optional
        Mesh, material, number of modes (None: the default :class:`ModalOptions`).
    refinement : RefinementEstimate or None, optional
        A refinement estimate to attach to the result (see
        :func:`beamgyro.fem.refine.modes_with_estimate`).
    progress : callable or None, optional
        Called with a short status text.

    Returns
    -------
    FemModesResult
        ``success`` False when the first bending mode of an axis is not among the modes.
    """
    from beamgyro.fem.elasticity import axial_youngs_modulus
    from beamgyro.structure.modes import natural_frequencies

    options = options or ModalOptions()
    t0 = time.perf_counter()
    if progress:
        progress(f"mesh level {options.mesh.level}")
    solid = build_mesh(device, options.mesh)
    system = assemble(device, solid, options.material, options.assembly)
    if progress:
        progress(f"eigenproblem ({system.dofs} DOF)")
    w2, shapes = solve_modes(system, options.count)
    shapes = _oriented(shapes, system)
    freqs = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)
    fractions = section_motion(system, shapes)["fractions"]
    types, orders = classify_modes(fractions)
    first = {}
    for axis in ("drive", "sense"):
        t = f"bending-{axis}"
        first[axis] = float(freqs[types.index(t)]) if t in types else float("nan")
    missing = [a for a in ("drive", "sense") if not math.isfinite(first[a])]
    if options.mesh.body:
        ref = device
    else:
        ref = device.model_copy(update={"body": None})
    exact = {a: float(natural_frequencies(ref, a, 1, 0.0).frequencies_hz[0])
             for a in ("drive", "sense")}
    msg = "ok" if not missing else (
        f"the first {' and '.join(missing)} bending mode is not among the {len(freqs)} lowest "
        "modes; raise count")
    return FemModesResult(
        first["drive"], first["sense"], freqs, tuple(types), tuple(orders), fractions,
        system.dofs, solid.cells, solid.options.element, solid.options.level,
        options.material.material, options.material.poisson_ratio,
        options.material.body_stiffness_factor, axial_youngs_modulus(system.tensor),
        exact["drive"], exact["sense"], refinement, time.perf_counter() - t0,
        not missing, msg, shapes, system)
