"""Structured mesh of the cantilever and its end body as one solid, generated in code.

Geometry (the conventions of :mod:`beamgyro.device`): the beam occupies
x ∈ [0, L], y ∈ [−a/2, a/2] (width a along y, the sense axis), z ∈ [−b/2, b/2] (thickness b along
z, the drive axis), clamped on the face x = 0. The end body is the box x ∈ [L, L + L_M],
y ∈ [−a_M/2, a_M/2], z ∈ [−b_M/2, b_M/2], centred on the beam axis, so its centroid lies L_M/2
beyond the beam tip (the eccentricity e of the 1D model). Beam and body share their nodes
on the joint face x = L: one solid of one material.

The mesh is a tensor grid of hexahedra whose planes contain every edge of the solid and of the
electrode patches (:func:`electrode_patch`), with the cells outside the solid removed. Each
interval between two planes is divided into ``n₀ · 2^level`` cells with n₀ = ⌈length / h₀⌉,
h₀ = ``aspect`` · min(a, b) (or L / ``beam_elements``; along the beam at most L / 8), so each
level halves every cell edge exactly (the nested meshes of the refinement study,
:mod:`beamgyro.fem.refine`). Tetrahedral meshes split every hexahedron into tetrahedra
(skfem ``MeshHex.to_meshtet``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from beamgyro.device import Device, DeviceError, check_number
from beamgyro.structure.groups import Axis, check_axis

__all__ = [
    "ElementType",
    "ElectrodePatch",
    "MeshOptions",
    "SolidGeometry",
    "SolidMesh",
    "build_mesh",
    "electrode_patch",
]

ElementType = Literal["hex2", "tet2"]
ELEMENT_TYPES: tuple[str, ...] = ("hex2", "tet2")
#: finest refinement level accepted (level 3 of the thesis device is ~0.3 M DOF)
MAX_LEVEL = 4
#: fewest cells along the beam at level 0 of the default size rule
MIN_BEAM_CELLS = 8
#: most cells of one mesh (memory of the assembly: ~60 kB per quadratic hexahedron)
MAX_CELLS = 40_000


@dataclass(frozen=True)
class MeshOptions:
    """Mesh resolution.

    Attributes
    ----------
    level : refinement level ≥ 0; each level halves every cell edge.
    element : "hex2" (27-node triquadratic hexahedra, skfem ``ElementHex2``) or "tet2"
        (10-node quadratic tetrahedra, ``ElementTetP2``).
    aspect : largest cell edge at level 0 in units of the beam's smaller cross dimension
        (and at most L / :data:`MIN_BEAM_CELLS`).
    beam_elements : when given, level-0 cell size L / beam_elements instead of the aspect rule.
    body : mesh the end body (False: the bare beam, e.g. for analytic beam checks).
    """

    level: int = 1
    element: ElementType = "hex2"
    aspect: float = 4.0
    beam_elements: int | None = None
    body: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.level, bool) or not isinstance(self.level, int) or not (
                0 <= self.level <= MAX_LEVEL):
            raise DeviceError(f"level = {self.level!r}: must be an integer in [0, {MAX_LEVEL}]")
        if self.element not in ELEMENT_TYPES:
            raise DeviceError(f"element = {self.element!r}: must be one of "
                              f"{', '.join(map(repr, ELEMENT_TYPES))}")
        check_number("aspect", self.aspect, low=0.5, high=50.0)
        if self.beam_elements is not None and (
                isinstance(self.beam_elements, bool) or not isinstance(self.beam_elements, int)
                or not 1 <= self.beam_elements <= 2000):
            raise DeviceError(f"elements = {self.beam_elements!r}: must be an integer in "
                              "[1, 2000]")

    def at_level(self, level: int) -> MeshOptions:
        """The same options at another refinement level."""
        return MeshOptions(level, self.element, self.aspect, self.beam_elements, self.body)


@dataclass(frozen=True)
class SolidGeometry:
    """Boxes of the solid [m]: beam (L, a, b) and, when present, body (L_M, a_M, b_M).

    Attributes
    ----------
    length, width, thickness : float
        Beam length L, width a (along y) and thickness b (along z) [m].
    body_length, body_width, body_thickness : float
        Body length L_M, width a_M and thickness b_M [m]; 0 when there is no body.
    body_density_factor : float
        Body density / material density, so the body box has the device's body mass (1 when
        there is no body).
    """

    length: float
    width: float
    thickness: float
    body_length: float = 0.0
    body_width: float = 0.0
    body_thickness: float = 0.0
    body_density_factor: float = 1.0

    @property
    def has_body(self) -> bool:
        """True when an end body is meshed."""
        return self.body_length > 0.0

    @property
    def body_centre(self) -> np.ndarray:
        """Body centroid (beam tip when there is no body) [m]."""
        return np.array([self.length + 0.5 * self.body_length, 0.0, 0.0])

    @classmethod
    def from_device(cls, device: Device, body: bool = True) -> SolidGeometry:
        """The solid of ``device``: body as a box of the beam's material (density scaled so
        the mass equals ``body.mass`` when that is given).

        Raises
        ------
        DeviceError
            for the point-mass body models, which have no solid to mesh.
        """
        b = device.beam
        if not body or device.body is None:
            return cls(b.length, b.width, b.thickness)
        d = device.body
        if d.model != "rigid-body":
            raise DeviceError(f"body.model = {d.model!r}: the finite-element model meshes the "
                              "body as a solid box; use model = 'rigid-body'")
        volume_mass = device.material.density * d.length * d.width * d.thickness
        return cls(b.length, b.width, b.thickness, d.length, d.width, d.thickness,
                   device.body_mass / volume_mass)


@dataclass(frozen=True)
class ElectrodePatch:
    """Electrode area on the solid's face normal to the axis [m].

    ``component`` is the displacement component (1 = y, sense; 2 = z, drive), ``face`` the
    coordinate of the face (+ side, towards the electrode), ``x_range`` / ``cross_range`` the
    patch extent along x and along the face's other direction. ``area_scale`` =
    (electrode area) / (patch area) > 1 when the electrode is larger than the face it is
    clipped to (the pressure is scaled so the force at uniform gap is that of the full
    electrode).

    Attributes
    ----------
    axis : {"drive", "sense"}
        The electrode's axis.
    component : int
        Displacement component normal to the face: 1 (y, sense) or 2 (z, drive).
    face : float
        Coordinate of the face along that component (+ side, towards the electrode) [m].
    x_range : tuple of float
        (start, end) of the patch along x [m].
    cross_range : tuple of float
        (start, end) of the patch across, along the face's other direction [m].
    area_scale : float
        Electrode area / patch area (1 unless the patch is clipped to the face).
    """

    axis: Axis
    component: int
    face: float
    x_range: tuple[float, float]
    cross_range: tuple[float, float]
    area_scale: float

    @property
    def area(self) -> float:
        """Patch area [m²]."""
        return ((self.x_range[1] - self.x_range[0])
                * (self.cross_range[1] - self.cross_range[0]))


def electrode_patch(geometry: SolidGeometry, device: Device, axis: str) -> ElectrodePatch:
    """Where the electrode of ``axis`` acts on the solid.

    The 1D model puts the force ε A V² / (2 (g − w_c)²), A the axis' electrode area
    (``electrodes.drive_area`` / ``sense_area``: its length × width,
    :meth:`beamgyro.device.Electrodes.dimension`), at the body's centre of mass
    (:mod:`beamgyro.rom.reduced`). The consistent surface load is a patch of that size centred
    on the centroid's projection on the body face facing the electrode: the +z face (drive)
    or the +y face (sense), the axis' electrode length along x and its width across. A patch
    larger than the face is clipped to it. Without a body the patch is the last electrode
    length of the beam face (the 1D force acts at the tip).

    Parameters
    ----------
    geometry : SolidGeometry
        The solid (:meth:`SolidGeometry.from_device`).
    device : Device
        Gives the axis' electrode length and width [m].
    axis : {"drive", "sense"}
        The electrode's axis.

    Returns
    -------
    ElectrodePatch
        The patch on the +z (drive) or +y (sense) face.
    """
    axis = check_axis(axis)
    g, el = geometry, device.electrodes
    length, width = el.dimension(axis, "length"), el.dimension(axis, "width")
    comp = 2 if axis == "drive" else 1
    if g.has_body:
        x0, x1 = g.length, g.length + g.body_length
        cross = g.body_width if axis == "drive" else g.body_thickness
        face = 0.5 * (g.body_thickness if axis == "drive" else g.body_width)
        xc = 0.5 * (x0 + x1)
        xr = (max(x0, xc - 0.5 * length), min(x1, xc + 0.5 * length))
    else:
        cross = g.width if axis == "drive" else g.thickness
        face = 0.5 * (g.thickness if axis == "drive" else g.width)
        xr = (max(0.0, g.length - length), g.length)
    half = 0.5 * min(width, cross)
    patch = ElectrodePatch(axis, comp, face, xr, (-half, half), 1.0)
    return ElectrodePatch(axis, comp, face, xr, (-half, half), el.axis_area(axis) / patch.area)


@dataclass(frozen=True)
class SolidMesh:
    """A mesh of the solid and what the analyses need to know about it.

    Attributes
    ----------
    mesh : the skfem mesh (``MeshHex`` or ``MeshTet``) [m].
    geometry : the boxes meshed.
    options : the resolution.
    body_cells : boolean mask of the cells in the end body.
    divisions : cells per interval along x, y, z (level included).
    """

    mesh: object = field(repr=False)
    geometry: SolidGeometry
    options: MeshOptions
    body_cells: np.ndarray = field(repr=False)
    divisions: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]

    @property
    def cells(self) -> int:
        """Number of cells."""
        return int(self.mesh.t.shape[1])


def _planes(values: list[float]) -> np.ndarray:
    v = np.unique(np.round(np.asarray(values, dtype=float), 15))
    keep = np.concatenate([[True], np.diff(v) > 1e-12 * max(1e-30, float(np.ptp(v)))])
    return v[keep]


def _grid(planes: np.ndarray, h0: float, level: int, beam: tuple[float, float] | None = None
          ) -> tuple[np.ndarray, tuple[int, ...]]:
    """Grid through ``planes``: cells of size <= h0 (<= beam[1] below x = beam[0])."""
    pts, counts = [planes[:1]], []
    for lo, hi in zip(planes[:-1], planes[1:], strict=True):
        h = beam[1] if beam is not None and hi <= beam[0] * (1 + 1e-12) else h0
        n = max(1, math.ceil((hi - lo) / h * (1 - 1e-9))) * 2**level
        counts.append(n)
        pts.append(np.linspace(lo, hi, n + 1)[1:])
    return np.concatenate(pts), tuple(counts)


def build_mesh(device: Device, options: MeshOptions | None = None) -> SolidMesh:
    """Mesh the beam (and body) of ``device`` as one solid (see the module doc).

    Parameters
    ----------
    device : Device
        The device (beam, body and electrode dimensions [m]).
    options : MeshOptions or None, optional
        The resolution (None: the default :class:`MeshOptions`).

    Returns
    -------
    SolidMesh
        The hexahedral (or, for ``element = "tet2"``, tetrahedral) mesh and its body cells.

    Raises
    ------
    DeviceError
        for a point-mass body model or a mesh beyond :data:`MAX_CELLS` cells.
    """
    from skfem import MeshHex

    options = options or MeshOptions()
    g = SolidGeometry.from_device(device, body=options.body)
    L, a, b = g.length, g.width, g.thickness
    xs, ys, zs = [0.0, L], [-a / 2, a / 2], [-b / 2, b / 2]
    if g.has_body:
        xs += [L + g.body_length]
        ys += [-g.body_width / 2, g.body_width / 2]
        zs += [-g.body_thickness / 2, g.body_thickness / 2]
    for axis in ("drive", "sense"):
        p = electrode_patch(g, device, axis)
        xs += list(p.x_range)
        (ys if axis == "drive" else zs).extend(p.cross_range)
    if g.has_body:
        xs.append(float(g.body_centre[0]))
    h0 = L / options.beam_elements if options.beam_elements else options.aspect * min(a, b)
    h_beam = h0 if options.beam_elements else min(h0, L / MIN_BEAM_CELLS)
    px, py, pz = _planes(xs), _planes(ys), _planes(zs)
    lv = options.level
    (gx, nx), (gy, ny), (gz, nz) = (_grid(p, h0, lv, (L, h_beam) if i == 0 else None)
                                    for i, p in enumerate((px, py, pz)))
    total = (len(gx) - 1) * (len(gy) - 1) * (len(gz) - 1)
    if total > 50 * MAX_CELLS:
        raise DeviceError(f"level = {lv}: the mesh would have more than {MAX_CELLS} cells; "
                          "choose a lower level or fewer elements")
    quiet = logging.getLogger("skfem")
    level_before = quiet.level
    quiet.setLevel(logging.ERROR)  # skfem warns when it copies arrays to C order
    try:
        full = MeshHex.init_tensor(gx, gy, gz)
    finally:
        quiet.setLevel(level_before)
    c = full.p[:, full.t].mean(axis=1)
    tol = 1e-9 * L
    in_beam = (c[0] < L) & (np.abs(c[1]) < a / 2 + tol) & (np.abs(c[2]) < b / 2 + tol)
    in_body = np.zeros_like(in_beam)
    if g.has_body:
        in_body = ((c[0] > L) & (np.abs(c[1]) < g.body_width / 2 + tol)
                   & (np.abs(c[2]) < g.body_thickness / 2 + tol))
    keep = in_beam | in_body
    if int(keep.sum()) > MAX_CELLS:
        raise DeviceError(f"level = {lv}: the mesh would have {int(keep.sum())} cells (at most "
                          f"{MAX_CELLS}); choose a lower level or fewer elements")
    t = full.t[:, keep]
    used = np.unique(t)
    remap = np.full(full.p.shape[1], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    mesh = MeshHex(np.ascontiguousarray(full.p[:, used]), np.ascontiguousarray(remap[t]))
    body_cells = in_body[keep]
    if options.element == "tet2":
        mesh = mesh.to_meshtet()
        ct = mesh.p[:, mesh.t].mean(axis=1)
        body_cells = ct[0] > L
    return SolidMesh(mesh, g, options, np.asarray(body_cells, dtype=bool), (nx, ny, nz))
