"""Linear elasticity of the solid: material tensors, stiffness and mass, clamped root.

Weak form (small strain, linear elastic, no body force): find u with u = 0 on x = 0 such that

    ∫ σ(u) : ε(v) dV = ∫ t · v dA,    σ = C : ε,   ε(u) = (∇u + ∇uᵀ)/2,

and for free vibration K φ = ω² M φ with M from ∫ ρ u · v dV. Displacements are in m.

Materials
---------
``"isotropic"``: C from the device's Young's modulus E and a Poisson ratio ν (the device has
none; default :data:`DEFAULT_POISSON` = 0.22, a common isotropic value for (poly)silicon); the
Lamé parameters come from skfem's ``lame_parameters``.
``"silicon-110"``: single-crystal silicon (C11 = 165.7, C12 = 63.9, C44 = 79.6 GPa; cubic) with
the beam along ⟨110⟩ on a (001) wafer: the cubic tensor rotated 45° about z, so x ∥ [110],
y ∥ [1̄10], z ∥ [001]. Its Young's modulus along the beam is E⟨110⟩ = 1/S'₁₁ ≈ 169.1 GPa
(:func:`axial_youngs_modulus`): the E the 1D model should use for bending about either axis.

Assembly
--------
Two paths that give the same matrices (tested): ``"vectorized"`` (default) evaluates the scalar
quadratic basis once with skfem and contracts C with the gradients by batched matrix products
(one pass over all cells); ``"skfem"`` is skfem's own ``asm(linear_elasticity(λ, μ), ...)``
and a vector mass form, which loops over the 81 × 81 pairs of local basis functions in Python
(the plain reference; isotropic only). The body's cells can be stiffened by a factor (an
approximately rigid body, to quantify the 1D model's rigid-body assumption).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from beamgyro.device import Device, DeviceError, check_number
from beamgyro.fem.mesh import SolidMesh

__all__ = [
    "DEFAULT_POISSON",
    "SILICON_CUBIC_GPA",
    "ElasticSystem",
    "MaterialOptions",
    "assemble",
    "axial_youngs_modulus",
    "stiffness_tensor",
    "vector_dofs",
]

MaterialName = Literal["isotropic", "silicon-110"]
MATERIALS: tuple[str, ...] = ("isotropic", "silicon-110")
#: Poisson ratio of the isotropic material when none is given
DEFAULT_POISSON = 0.22
#: cubic stiffness constants of single-crystal silicon (C11, C12, C44) [GPa]
SILICON_CUBIC_GPA = (165.7, 63.9, 79.6)
#: quadrature order: exact for the mass of quadratic elements on affine cells (3 Gauss points
#: per direction on hexahedra)
INTORDER = 4
#: cells per block of the vectorized assembly (bounds its temporary memory)
_CHUNK = 256


@dataclass(frozen=True)
class MaterialOptions:
    """Material of the FE solid.

    Attributes
    ----------
    material : "isotropic" (device E, ``poisson_ratio``) or "silicon-110" (cubic silicon, beam
        along ⟨110⟩; the device's E is not used).
    poisson_ratio : ν of the isotropic material.
    body_stiffness_factor : the body's cells get factor × C (1: the same material; 1e3: an
        almost rigid body, the 1D model's assumption).
    """

    material: MaterialName = "isotropic"
    poisson_ratio: float = DEFAULT_POISSON
    body_stiffness_factor: float = 1.0

    def __post_init__(self) -> None:
        if self.material not in MATERIALS:
            raise DeviceError(f"material = {self.material!r}: must be one of "
                              f"{', '.join(map(repr, MATERIALS))}")
        check_number("poisson", self.poisson_ratio, low=-0.99, high=0.49)
        check_number("body_stiffness_factor", self.body_stiffness_factor, low=1e-3, high=1e6)


def _cubic(c11: float, c12: float, c44: float) -> np.ndarray:
    """Fourth-order tensor C_ijkl of a cubic crystal in its cube axes."""
    c = np.zeros((3, 3, 3, 3))
    for i in range(3):
        for j in range(3):
            c[i, i, j, j] = c12
        c[i, i, i, i] = c11
    for i in range(3):
        for j in range(3):
            if i != j:
                c[i, j, i, j] = c[i, j, j, i] = c44
    return c


def _isotropic(youngs: float, nu: float) -> np.ndarray:
    from skfem.models.elasticity import lame_parameters

    lam, mu = lame_parameters(youngs, nu)
    d = np.eye(3)
    return (lam * np.einsum("ij,kl->ijkl", d, d)
            + mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)))


def _rotated(c: np.ndarray, angle: float) -> np.ndarray:
    """C in axes rotated by ``angle`` about z: C'_ijkl = R_ia R_jb R_kc R_ld C_abcd."""
    co, si = math.cos(angle), math.sin(angle)
    r = np.array([[co, si, 0.0], [-si, co, 0.0], [0.0, 0.0, 1.0]])  # rows: new axes
    return np.einsum("ia,jb,kc,ld,abcd->ijkl", r, r, r, r, c)


def stiffness_tensor(device: Device, options: MaterialOptions) -> np.ndarray:
    """C_ijkl [Pa] in the device frame (x along the beam).

    Parameters
    ----------
    device : Device
        Gives the Young's modulus E of the isotropic material (unused for silicon-110).
    options : MaterialOptions
        The material (isotropic with ``poisson_ratio``, or silicon-110).

    Returns
    -------
    numpy.ndarray
        The fourth-order stiffness tensor, shape (3, 3, 3, 3) [Pa] (without the body's
        ``body_stiffness_factor``).
    """
    if options.material == "isotropic":
        return _isotropic(device.material.youngs_modulus, options.poisson_ratio)
    c11, c12, c44 = (1e9 * v for v in SILICON_CUBIC_GPA)
    return _rotated(_cubic(c11, c12, c44), math.pi / 4)


def _voigt(c: np.ndarray) -> np.ndarray:
    pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    return np.array([[c[i, j, k, m] for k, m in pairs] for i, j in pairs])


def axial_youngs_modulus(c: np.ndarray, direction: int = 0) -> float:
    """Young's modulus [Pa] along a frame axis: 1 / S_dddd of the compliance.

    The compliance S is the inverse of C in Voigt form (engineering shear strains).

    Parameters
    ----------
    c : numpy.ndarray
        Stiffness tensor C_ijkl, shape (3, 3, 3, 3) [Pa] (:func:`stiffness_tensor`).
    direction : int, optional
        The frame axis d: 0 = x (along the beam), 1 = y, 2 = z.

    Returns
    -------
    float
        Young's modulus along axis ``direction`` [Pa].
    """
    s = np.linalg.inv(_voigt(c))
    return float(1.0 / s[direction, direction])


@dataclass(frozen=True)
class ElasticSystem:
    """Assembled stiffness and mass of the solid and its clamped (free) DOF set.

    Attributes
    ----------
    stiffness, mass : global sparse matrices (CSR) [N/m], [kg], all DOFs.
    free : indices of the DOFs not clamped at x = 0.
    scalar_basis : skfem scalar ``Basis`` of the element; the vector DOF of scalar DOF s and
        component c is 3 s + c (:func:`vector_dofs`, skfem's ``ElementVector`` numbering).
    mesh : the :class:`SolidMesh`.
    tensor : C_ijkl [Pa] of the beam's material.
    element : the element type of the mesh, "hex2" or "tet2".
    """

    stiffness: object = field(repr=False)
    mass: object = field(repr=False)
    free: np.ndarray = field(repr=False)
    scalar_basis: object = field(repr=False)
    mesh: SolidMesh = field(repr=False)
    tensor: np.ndarray = field(repr=False)
    element: str = "hex2"

    @property
    def dofs(self) -> int:
        """Number of unknowns (free DOFs)."""
        return int(self.free.size)

    def reduced(self) -> tuple[object, object]:
        """(K, M) restricted to the free DOFs (CSC, for factorisation)."""
        f = self.free
        return (self.stiffness[f][:, f].tocsc(), self.mass[f][:, f].tocsc())

    def expand(self, reduced: np.ndarray) -> np.ndarray:
        """Full DOF vector(s) from values on the free DOFs (clamped DOFs 0)."""
        reduced = np.asarray(reduced)
        out = np.zeros((self.stiffness.shape[0],) + reduced.shape[1:])
        out[self.free] = reduced
        return out


def _elements(element: str):
    from skfem import ElementHex2, ElementTetP2

    return ElementHex2() if element == "hex2" else ElementTetP2()


def _sparse(values: np.ndarray, dofs: np.ndarray, n: int):
    """Sum local matrices ``values`` (cells, k, k) at ``dofs`` (k, cells) into a CSR matrix."""
    from scipy.sparse import coo_matrix

    k = dofs.shape[0]
    d = np.ascontiguousarray(dofs.T, dtype=np.int32)  # (cells, k)
    rows = np.repeat(d, k, axis=1).ravel()
    cols = np.tile(d, (1, k)).ravel()
    return coo_matrix((values.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def vector_dofs(scalar_dofs: np.ndarray, component: int | None = None) -> np.ndarray:
    """Vector DOF numbers of ``scalar_dofs``: one component, or all three (interleaved).

    The numbering is skfem's ``ElementVector`` one: 3 × scalar DOF + component.

    Parameters
    ----------
    scalar_dofs : numpy.ndarray
        Scalar DOF numbers (any shape).
    component : int or None, optional
        Displacement component (0 = x, 1 = y, 2 = z); None gives all three.

    Returns
    -------
    numpy.ndarray
        int64 vector DOF numbers: the shape of ``scalar_dofs`` for one component; for all
        three, the last axis three times longer (x, y, z of each scalar DOF in turn).
    """
    s = np.asarray(scalar_dofs, dtype=np.int64)
    if component is not None:
        return 3 * s + component
    return (3 * s[..., None] + np.arange(3)).reshape(*s.shape[:-1], -1) if s.ndim else 3 * s


def _vectorized(sb, c: np.ndarray, density: np.ndarray, stiff_factor: np.ndarray,
                n: int) -> tuple[object, object]:
    grads = np.stack([sb.basis[i][0].grad for i in range(sb.Nbfun)])  # (i, c, cell, q)
    from scipy.sparse import identity, kron

    vals = np.stack([np.asarray(sb.basis[i][0]) for i in range(sb.Nbfun)])  # (i, cell, q)
    dx = sb.dx  # (cell, q): quadrature weight x |det J|
    nb, ncell, nq = vals.shape
    g = np.transpose(grads, (2, 3, 0, 1))  # (cell, q, i, c)
    kloc = np.empty((ncell, nb, 3, nb, 3))
    for lo in range(0, ncell, _CHUNK):
        sl = slice(lo, min(ncell, lo + _CHUNK))
        gs = g[sl]
        m = gs.shape[0]
        # H[cell, q, i, a, b, d] = dx sum_c G[i, c] C[a, c, b, d]
        h = np.einsum("eqic,acbd->eqiabd", gs * dx[sl, :, None, None], c, optimize=True)
        rhs = gs.transpose(0, 1, 3, 2).reshape(m, nq * 3, nb)  # (cell, (q, d), j)
        for b in range(3):
            lhs = h[:, :, :, :, b, :].transpose(0, 2, 3, 1, 4).reshape(m, nb * 3, nq * 3)
            kloc[sl, :, :, :, b] = (lhs @ rhs).reshape(m, nb, 3, nb)
    kloc *= stiff_factor[:, None, None, None, None]
    vq = np.transpose(vals, (1, 2, 0))  # (cell, q, i)
    mscal = np.einsum("eqi,eqj->eij", vq * (dx * density[:, None])[:, :, None], vq)
    dofs = (3 * sb.element_dofs[:, None, :] + np.arange(3)[None, :, None]).reshape(3 * nb, -1)
    mass = kron(_sparse(mscal, sb.element_dofs, sb.N), identity(3), format="csr")
    return _sparse(kloc.reshape(ncell, 3 * nb, 3 * nb), dofs, n), mass


def _with_skfem(vb, device: Device, options: MaterialOptions, density: np.ndarray,
                stiff_factor: np.ndarray) -> tuple[object, object]:
    from skfem import BilinearForm, asm
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    if options.material != "isotropic":
        raise ValueError("the skfem reference assembly is isotropic only")
    lam, mu = lame_parameters(device.material.youngs_modulus, options.poisson_ratio)
    k = asm(linear_elasticity(lam, mu), vb)
    if np.any(stiff_factor != 1.0):
        body = np.flatnonzero(stiff_factor != 1.0)
        sub = vb.with_elements(body) if hasattr(vb, "with_elements") else None
        k = k + (stiff_factor[body[0]] - 1.0) * asm(linear_elasticity(lam, mu), sub)

    @BilinearForm
    def mass(u, v, w):
        return w["rho"] * dot(u, v)

    rho = vb.zero_w() + density[:, None]
    return k.tocsr(), asm(mass, vb, rho=rho).tocsr()


def assemble(device: Device, solid: SolidMesh, options: MaterialOptions | None = None,
             assembly: Literal["vectorized", "skfem"] = "vectorized") -> ElasticSystem:
    """Stiffness K and mass M of ``solid`` (quadratic elements), clamped at x = 0.

    Parameters
    ----------
    device : Device
        Gives E (isotropic) and the density ρ [kg/m³].
    solid : SolidMesh
        The mesh (:func:`beamgyro.fem.mesh.build_mesh`).
    options : MaterialOptions or None, optional
        Material (None: the default :class:`MaterialOptions`).
    assembly : {"vectorized", "skfem"}, optional
        "vectorized" (default) or "skfem" (reference, isotropic only; see the module doc).

    Returns
    -------
    ElasticSystem
        K [N/m] and M [kg] on all DOFs and the free DOFs (those not on the face x = 0).
    """
    from skfem import Basis, ElementVector

    options = options or MaterialOptions()
    if assembly not in ("vectorized", "skfem"):
        raise ValueError(f"assembly = {assembly!r}: must be 'vectorized' or 'skfem'")
    elem = _elements(solid.options.element)
    sb = Basis(solid.mesh, elem, intorder=INTORDER)
    c = stiffness_tensor(device, options)
    body = solid.body_cells
    density = np.where(body, device.material.density * solid.geometry.body_density_factor,
                       device.material.density)
    stiff_factor = np.where(body, options.body_stiffness_factor, 1.0)
    n = 3 * sb.N
    if assembly == "vectorized":
        k, m = _vectorized(sb, c, density, stiff_factor, n)
    else:
        vb = Basis(solid.mesh, ElementVector(elem), intorder=INTORDER)
        k, m = _with_skfem(vb, device, options, density, stiff_factor)
    clamped = vector_dofs(sb.get_dofs(lambda x: x[0] <= 1e-12 * solid.geometry.length).all())
    free = np.setdiff1d(np.arange(n), clamped.ravel())
    return ElasticSystem(k, m, free, sb, solid, c, solid.options.element)
