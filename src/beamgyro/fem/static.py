"""Electrostatic equilibrium and pull-in of the 3D solid.

Load: the parallel-plate pressure of the electrode of one axis (thesis eq. 2.52 per unit area,
the law of the 1D model's one electrostatic force in :mod:`beamgyro.rom.reduced`)

    p = ε V² / (2 (g − w)²)

on the electrode patch of the body face facing it (:func:`beamgyro.fem.mesh.electrode_patch`:
electrodes.length × width centred on the body's centroid, so its resultant at a uniform gap is
the 1D force at the centre of mass). ``gap="local"`` (default) takes w = the local normal
displacement of the face at each quadrature point (the body's rotation makes the gap vary along
the patch); ``gap="lumped"`` takes the patch-mean displacement for the whole patch, the 1D
model's lumped relation. The pressure acts along the axis (small rotations).

Equilibrium at V: Newton on K u − F(u) = 0 with the consistent Jacobian K − ∂F/∂u, the load
V² stepped from 0 (each step starts from the previous equilibrium). Pull-in: displacement
control on the patch-mean displacement s (the unknowns u and λ = V², the bordered system
[K − λ ∂F̂/∂u, −F̂; cᵀ, 0]), λ(s) rises to the static pull-in (the turning point of V(w), where
K − λ ∂F̂/∂u becomes singular) and falls beyond it; the maximum is bracketed on a grid of s and
located by successive parabolic interpolation (λ is smooth and flat there).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device, DeviceError, check_number
from beamgyro.fem.elasticity import ElasticSystem, MaterialOptions, assemble, vector_dofs
from beamgyro.fem.mesh import ElectrodePatch, MeshOptions, build_mesh, electrode_patch
from beamgyro.structure.groups import Axis, check_axis

__all__ = ["Electrode", "FemStaticOptions", "FemStaticResult", "fem_pull_in", "fem_static"]

GapModel = Literal["local", "lumped"]


@dataclass(frozen=True)
class FemStaticOptions:
    """Settings of the FE static analysis.

    Attributes
    ----------
    mesh, material : the solid.
    gap : "local" or "lumped" (module doc).
    tolerance : Newton stops when the update is below tolerance × gap.
    max_iterations : Newton iterations per load step.
    load_steps : V² is raised to its target in this many equal steps.
    pull_in : also locate the static pull-in by displacement control.
    """

    mesh: MeshOptions = MeshOptions()
    material: MaterialOptions = MaterialOptions()
    gap: GapModel = "local"
    tolerance: float = 1e-9
    max_iterations: int = 30
    load_steps: int = 4
    pull_in: bool = True

    def __post_init__(self) -> None:
        if self.gap not in ("local", "lumped"):
            raise DeviceError(f"gap = {self.gap!r}: must be 'local' or 'lumped'")
        check_number("tolerance", self.tolerance, low=1e-14, high=1e-3)


class Electrode:
    """The electrode load on the patch facets (quadrature on the element faces).

    Parameters
    ----------
    system : ElasticSystem
        The assembled solid the load acts on.
    patch : ElectrodePatch
        Where the electrode acts (:func:`beamgyro.fem.mesh.electrode_patch`).
    gap : float
        Electrode gap g at zero displacement [m].
    permittivity : float
        Permittivity ε of the gap [F/m].
    model : {"local", "lumped"}, optional
        Gap model (module doc): local normal displacement or the patch mean.
    """

    def __init__(self, system: ElasticSystem, patch: ElectrodePatch, gap: float,
                 permittivity: float, model: GapModel = "local") -> None:
        from skfem import FacetBasis

        mesh = system.mesh.mesh
        tol = 1e-9 * system.mesh.geometry.length
        comp, (x0, x1), (c0, c1) = patch.component, patch.x_range, patch.cross_range
        other = 1 if comp == 2 else 2

        def on_patch(x: np.ndarray) -> np.ndarray:
            return ((np.abs(x[comp] - patch.face) < tol) & (x[0] > x0 - tol) & (x[0] < x1 + tol)
                    & (x[other] > c0 - tol) & (x[other] < c1 + tol))

        facets = mesh.facets_satisfying(on_patch, boundaries_only=True)
        if facets.size == 0:  # pragma: no cover - the patch edges are mesh planes
            raise ValueError("no mesh facets on the electrode patch")
        sb = system.scalar_basis
        fb = FacetBasis(mesh, sb.elem, facets=facets, intorder=4)
        self.phi = np.stack([np.asarray(fb.basis[i][0]) for i in range(fb.Nbfun)], axis=-1)
        self.dx = fb.dx  # (facet, q)
        self.dofs = vector_dofs(fb.element_dofs.T, comp)  # (facet, i)
        self.area = float(self.dx.sum())
        self.n = system.stiffness.shape[0]
        self.gap, self.model, self.patch = gap, model, patch
        self.coef = 0.5 * permittivity * patch.area_scale
        b = np.zeros(self.n)
        np.add.at(b, self.dofs, np.einsum("fq,fqi->fi", self.dx, self.phi))
        self.weights = b  # ∫ φ_i dA over the patch (component dofs)
        self.mean = b / self.area  # c: patch-mean displacement = c · u

    def displacement(self, u: np.ndarray) -> np.ndarray:
        """Normal displacement w [m] at the patch quadrature points (facet, q)."""
        return np.einsum("fqi,fi->fq", self.phi, u[self.dofs])

    def mean_displacement(self, u: np.ndarray) -> float:
        """Patch-mean displacement [m]."""
        return float(self.mean @ u)

    def _w(self, u: np.ndarray) -> np.ndarray:
        if self.model == "lumped":
            return np.full_like(self.dx, self.mean_displacement(u))
        return self.displacement(u)

    def unit_force(self, u: np.ndarray) -> np.ndarray:
        """F̂(u) = F / V² [N/V²] (full DOF vector)."""
        w = self._w(u)
        p = self.coef / (self.gap - w) ** 2
        out = np.zeros(self.n)
        np.add.at(out, self.dofs, np.einsum("fq,fqi->fi", self.dx * p, self.phi))
        return out

    def unit_jacobian(self, u: np.ndarray):
        """∂F̂/∂u [N/(m V²)] (sparse, full DOFs)."""
        from scipy.sparse import coo_matrix, csr_matrix

        w = self._w(u)
        dp = 2.0 * self.coef / (self.gap - w) ** 3
        if self.model == "lumped":
            nz = np.flatnonzero(self.weights)
            rows = np.repeat(nz, nz.size)
            cols = np.tile(nz, nz.size)
            vals = float(dp.flat[0]) * np.outer(self.weights[nz], self.mean[nz]).ravel()
            return csr_matrix((vals, (rows, cols)), shape=(self.n, self.n))
        loc = np.einsum("fq,fqi,fqj->fij", self.dx * dp, self.phi, self.phi)
        k = self.dofs.shape[1]
        rows = np.repeat(self.dofs, k, axis=1).ravel()
        cols = np.tile(self.dofs, (1, k)).ravel()
        return coo_matrix((loc.ravel(), (rows, cols)), shape=(self.n, self.n)).tocsr()

    def contact(self, u: np.ndarray) -> bool:
        """True when the face reaches the electrode somewhere."""
        return bool(np.max(self._w(u)) >= self.gap * (1.0 - 1e-9))


@dataclass(frozen=True, eq=False, repr=False)
class FemStaticResult(Result):
    """FE static equilibrium of one axis at a DC voltage, and its static pull-in.

    Attributes
    ----------
    axis, dc_voltage_v, gap_model : inputs.
    center_deflection : body-centroid displacement along the axis (gap fraction).
    electrode_deflection : patch-mean displacement (gap fraction).
    max_electrode_deflection : largest displacement on the patch (gap fraction).
    iterations : Newton iterations in all load steps.
    pull_in_v : static pull-in voltage [V] (NaN when not computed).
    pull_in_deflection : patch-mean displacement at pull-in (gap fraction).
    exact_1d_center_deflection, exact_1d_pull_in_v : the 1D exact model (beamgyro.statics).
    dofs, cells, element, level : the mesh.
    outcome : "ok", or "contact" when no equilibrium exists at this voltage (beyond pull-in).
    seconds : wall time of this analysis [s].
    success : False beyond static pull-in (outcome "contact").
    message : "ok" or why there is no equilibrium.
    displacement : full DOF vector of the equilibrium [m] (None for "contact").
    """

    axis: Axis
    dc_voltage_v: float
    gap_model: str
    center_deflection: float
    electrode_deflection: float
    max_electrode_deflection: float
    iterations: int
    pull_in_v: float
    pull_in_deflection: float
    exact_1d_center_deflection: float
    exact_1d_pull_in_v: float
    dofs: int
    cells: int
    element: str
    level: int
    outcome: str = "ok"
    seconds: float = 0.0
    success: bool = True
    message: str = "ok"
    displacement: np.ndarray = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """JSON shape of ``beamgyro fem static --json``."""
        return {k: getattr(self, k) for k in (
            "axis", "dc_voltage_v", "gap_model", "center_deflection", "electrode_deflection",
            "max_electrode_deflection", "iterations", "pull_in_v", "pull_in_deflection",
            "exact_1d_center_deflection", "exact_1d_pull_in_v", "dofs", "cells", "element",
            "level", "outcome", "seconds", "success", "message")}

    def to_xarray(self):  # -> xarray.Dataset
        """Scalar dataset of the result (gap fractions dimensionless, voltages in V)."""
        from beamgyro._core.serialize import scalar_dataset

        d = self.to_dict()
        units = {k: "1" for k in d if "deflection" in k} | {
            "dc_voltage_v": "V", "pull_in_v": "V", "exact_1d_pull_in_v": "V", "seconds": "s"}
        values = {k: v for k, v in d.items() if k in units}
        attrs = {k: v for k, v in d.items() if k not in units}
        return scalar_dataset(values, units, attrs=attrs)


class _Problem:
    """K, the electrode and the reduced (free-DOF) algebra of one axis."""

    def __init__(self, device: Device, axis: Axis, options: FemStaticOptions) -> None:
        self.solid = build_mesh(device, options.mesh)
        self.system = assemble(device, self.solid, options.material)
        el = device.electrodes
        self.gap = el.drive_gap if axis == "drive" else el.sense_gap
        patch = electrode_patch(self.solid.geometry, device, axis)
        self.electrode = Electrode(self.system, patch, self.gap, el.permittivity, options.gap)
        self.free = self.system.free
        self.k = self.system.stiffness[self.free][:, self.free].tocsc()
        self.options = options
        self.comp = patch.component
        self.iterations = 0

    def full(self, ur: np.ndarray) -> np.ndarray:
        return self.system.expand(ur)

    def solve_voltage(self, volts: float, ur: np.ndarray | None = None) -> np.ndarray | None:
        """Equilibrium at ``volts`` by load-stepped Newton; None when there is none."""
        from scipy.sparse.linalg import spsolve

        f = self.free
        ur = np.zeros(f.size) if ur is None else ur.copy()
        steps = max(1, self.options.load_steps)
        for lam in volts**2 * np.arange(1, steps + 1) / steps:
            for _ in range(self.options.max_iterations):
                u = self.full(ur)
                r = self.k @ ur - lam * self.electrode.unit_force(u)[f]
                jac = self.k - lam * self.electrode.unit_jacobian(u)[f][:, f]
                du = spsolve(jac.tocsc(), -r)
                self.iterations += 1
                ur = ur + du
                if not np.all(np.isfinite(ur)) or self.electrode.contact(self.full(ur)):
                    return None
                if np.max(np.abs(du)) < self.options.tolerance * self.gap:
                    break
            else:
                return None
        # a converged point beyond the turning point is unstable: not the stable equilibrium
        return ur

    def solve_displacement(self, s: float, ur: np.ndarray, lam: float
                           ) -> tuple[np.ndarray, float] | None:
        """(u, λ = V²) with patch-mean displacement ``s`` [m] (bordered Newton)."""
        from scipy.sparse import bmat, csc_matrix
        from scipy.sparse.linalg import spsolve

        f = self.free
        c = self.electrode.mean[f]
        for _ in range(self.options.max_iterations):
            u = self.full(ur)
            fh = self.electrode.unit_force(u)[f]
            r = np.concatenate([self.k @ ur - lam * fh, [c @ ur - s]])
            a = self.k - lam * self.electrode.unit_jacobian(u)[f][:, f]
            big = bmat([[a, csc_matrix(-fh[:, None])], [csc_matrix(c[None, :]), None]],
                       format="csc")
            step = spsolve(big, -r)
            self.iterations += 1
            ur, lam = ur + step[:-1], lam + step[-1]
            if not np.all(np.isfinite(ur)) or self.electrode.contact(self.full(ur)):
                return None
            if np.max(np.abs(step[:-1])) < self.options.tolerance * self.gap:
                return ur, lam
        return None

    def pull_in(self) -> tuple[float, float]:
        """(V_PI [V], patch-mean deflection at pull-in [m]) by displacement control."""
        g = self.gap
        ur, lam = np.zeros(self.free.size), 0.0
        grid, lams, states = [0.0], [0.0], [(ur, lam)]
        for s in g * np.arange(0.05, 0.951, 0.05):
            guess = states[-1]
            if len(states) >= 2:  # secant predictor along the curve
                (u1, l1), (u0, l0) = states[-1], states[-2]
                guess = (2 * u1 - u0, 2 * l1 - l0)
            sol = self.solve_displacement(s, *guess)
            if sol is None:
                break
            grid.append(s)
            lams.append(sol[1])
            states.append(sol)
            if len(lams) >= 3 and lams[-1] < lams[-2]:
                break
        k = int(np.argmax(lams))
        if k == 0 or k == len(lams) - 1:
            return float("nan"), float("nan")
        # the turning point: vertex of the parabola through the three best points, repeated
        pts = {grid[i]: (lams[i], states[i]) for i in (k - 1, k, k + 1)}
        for _ in range(4):
            best = sorted(pts, key=lambda x: pts[x][0])[-3:]
            xs = np.array(sorted(best))
            ys = np.array([pts[x][0] for x in xs])
            a2, a1, _ = np.polyfit(xs / g, ys, 2)
            if not a2 < 0:
                break
            s_new = float(np.clip(-a1 / (2 * a2) * g, xs[0], xs[-1]))
            near = min(pts, key=lambda x: abs(x - s_new))
            if abs(near - s_new) < 1e-4 * g:
                break
            sol = self.solve_displacement(s_new, *pts[near][1])
            if sol is None:
                break
            pts[s_new] = (sol[1], sol)
        s_max = max(pts, key=lambda x: pts[x][0])
        return math.sqrt(max(pts[s_max][0], 0.0)), float(s_max)


def _point_value(system: ElasticSystem, u: np.ndarray, point: np.ndarray, comp: int) -> float:
    probe = system.scalar_basis.probes(point.reshape(3, 1))
    return float((probe @ u.reshape(-1, 3)[:, comp])[0])


def fem_static(device: Device, axis: str = "drive", dc_voltage: float = 0.0,
               options: FemStaticOptions | None = None,
               progress: Callable[[str], None] | None = None) -> FemStaticResult:
    """FE static equilibrium of ``axis`` at ``dc_voltage`` [V] and (optionally) pull-in.

    Parameters
    ----------
    device : Device
        Geometry, material, electrodes (gap, permittivity).
    axis : {"drive", "sense"}, optional
        The axis whose electrode is loaded.
    dc_voltage : float, optional
        DC voltage V on that electrode [V], ≥ 0.
    options : FemStaticOptions or None, optional
        Mesh, material, gap model, Newton settings, pull-in (None: the default
        :class:`FemStaticOptions`).
    progress : callable or None, optional
        Called with a short status text.

    Returns
    -------
    FemStaticResult
        outcome "contact", ``success`` False beyond static pull-in (no equilibrium).
    """
    from beamgyro.statics import pull_in, static_deflection

    axis = check_axis(axis)
    volts = check_number("dc", dc_voltage, nonnegative=True, high=1e4)
    options = options or FemStaticOptions()
    t0 = time.perf_counter()
    if progress:
        progress(f"mesh level {options.mesh.level}")
    prob = _Problem(device, axis, options)
    g = prob.gap
    if progress:
        progress(f"equilibrium at {volts:g} V ({prob.system.dofs} DOF)")
    ur = prob.solve_voltage(volts)
    v_pi, s_pi = (float("nan"), float("nan"))
    if options.pull_in:
        if progress:
            progress("pull-in by displacement control")
        v_pi, s_pi = prob.pull_in()
    ref_dev = device if options.mesh.body else device.model_copy(update={"body": None})
    exact = static_deflection(ref_dev, axis, volts)
    exact_vpi = pull_in(ref_dev, axis).voltage_v
    common = dict(pull_in_v=v_pi, pull_in_deflection=s_pi / g,
                  exact_1d_center_deflection=exact.center_deflection,
                  exact_1d_pull_in_v=exact_vpi, dofs=prob.system.dofs,
                  cells=prob.solid.cells, element=options.mesh.element,
                  level=options.mesh.level, iterations=prob.iterations)
    if ur is None or (math.isfinite(v_pi) and volts > v_pi):
        where = f" (FE static pull-in {v_pi:.6g} V)" if math.isfinite(v_pi) else ""
        return FemStaticResult(
            axis, volts, options.gap, float("nan"), float("nan"), float("nan"),
            outcome="contact", seconds=time.perf_counter() - t0, success=False,
            message=f"dc_voltage = {volts:g} V is beyond static pull-in{where}: no "
                    "equilibrium", **common)
    u = prob.full(ur)
    el = prob.electrode
    centre = _point_value(prob.system, u, prob.solid.geometry.body_centre, prob.comp)
    return FemStaticResult(
        axis, volts, options.gap, centre / g, el.mean_displacement(u) / g,
        float(np.max(el.displacement(u))) / g, seconds=time.perf_counter() - t0,
        displacement=u, **common)


def fem_pull_in(device: Device, axis: str = "drive", options: FemStaticOptions | None = None
                ) -> tuple[float, float]:
    """Static pull-in of the FE solid by displacement control.

    Parameters
    ----------
    device : Device
        Geometry, material, electrodes (gap, permittivity).
    axis : {"drive", "sense"}, optional
        The axis whose electrode is loaded.
    options : FemStaticOptions or None, optional
        Mesh, material and gap model (None: the default :class:`FemStaticOptions`).

    Returns
    -------
    voltage : float
        Static pull-in voltage [V] (NaN when the maximum of V(w) is not bracketed).
    deflection : float
        Patch-mean deflection at pull-in [gap fraction] (NaN likewise).
    """
    axis = check_axis(axis)
    prob = _Problem(device, axis, options or FemStaticOptions())
    v, s = prob.pull_in()
    return v, s / prob.gap
