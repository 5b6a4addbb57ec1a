r"""Symbolic derivation of the reduced-order model (ROM) of the beam - rigid body gyroscope.

This module derives, from first principles and with :mod:`sympy`, the nondimensional
assumed-mode equations of motion of a cantilever beam carrying an eccentric rigid end body
on a base that rotates with an arbitrary (time dependent) angular velocity
:math:`\boldsymbol\Omega = (\Omega_x, \Omega_y, \Omega_z)`.  The printed thesis equations are
*not* transcribed; they are compared with the derived ones in ``docs/errata_rom.md``.

Physical model and conventions
------------------------------
* Beam along :math:`x` (length :math:`L`), clamped at :math:`x=0`, uniform rectangular section
  of width :math:`a` (along :math:`y`) and thickness :math:`b` (along :math:`z`),
  :math:`\Delta=a/b`, mass per length :math:`m=\rho a b`.  Drive: bending :math:`w(x,t)` in
  :math:`z`; sense: bending :math:`v(x,t)` in :math:`y`.  No axial displacement, no torsion.
  Euler-Bernoulli stiffness (:math:`EI_w=Eab^3/12`, :math:`EI_v=\Delta^2 EI_w`) and Rayleigh
  rotary inertia of the sections (:math:`J_{B\eta\eta}=mb^2/12`, :math:`J_{B\zeta\zeta}=ma^2/12`,
  :math:`J_{B\xi\xi}=J_{B\eta\eta}+J_{B\zeta\zeta}`).
* Section orientation: body-fixed 3-2-1 (Z-Y-X) Euler angles relative to the base frame,
  :math:`\psi_E = v'` about :math:`z`, then :math:`\theta_E=-w'` about :math:`y'`, twist
  :math:`\phi_E=0` (thesis eqs. 2.10-2.23, 2.29-2.34 with :math:`u=\varphi=0`).  Because
  :math:`\arctan v' = v' + O(3)` and :math:`\arcsin(w'/|t|) = w' + O(3)` this parametrisation is
  exact to second order, which is all the second-order energy needs.  The section angular
  velocity is :math:`\boldsymbol\omega=\boldsymbol\Omega+\dot\psi_E\mathbf e_z
  +\dot\theta_E\mathbf e_{y'}`, resolved on the section axes :math:`(\xi,\eta,\zeta)`.
  (The choice "twist angle = 0" fixes a second-order twist convention; an alternative
  convention changes only total time derivatives :math:`\Omega_k\,\mathrm d(v'w')/\mathrm dt`,
  i.e. the :math:`\dot\Omega` coupling terms, never the gyroscopic matrices.)
* Beam kinetic energy (thesis eq. 2.38-2.39, general :math:`\boldsymbol\Omega`):
  :math:`T_B=\tfrac12\int_0^L\big(m|\mathbf V_c|^2+\boldsymbol\omega\cdot\mathbf J_B
  \boldsymbol\omega\big)\,\mathrm dx` with the centroid velocity
  :math:`\mathbf V_c=(\mathrm d/\mathrm dt)_{rel}\mathbf r_c+\boldsymbol\Omega\times\mathbf r_c`,
  :math:`\mathbf r_c=x\mathbf e_x+v\mathbf e_y+w\mathbf e_z` (the cross term of translation
  and rotation vanishes because the section axes are central).
* End body (thesis eq. 2.42-2.43): CM at :math:`\mathbf r_{cm}=\mathbf r_c(L)+e\,\mathbf
  e_\xi(L)`, :math:`T_M=\tfrac12M|\mathbf V_{cm}|^2+\tfrac12\boldsymbol\omega(L)\cdot\mathbf J_M
  \boldsymbol\omega(L)` with principal central inertias :math:`J_{\xi\xi},J_{\eta\eta},
  J_{\zeta\zeta}` on the tip-section axes.
* Every kinetic-energy term is kept to second order in the displacements (including the
  zeroth/first order terms that multiply :math:`\Omega_y,\Omega_z` and give constant
  centrifugal / Euler generalized forces); constants are dropped.
* Elastic energy (thesis eq. 2.51, sign corrected): :math:`U=\tfrac12\int(EI_w w''^2+
  EI_v v''^2)\,\mathrm dx`.
* Electrostatic co-energy (thesis eq. 2.52, kept exact): :math:`W^*=\tfrac12\epsilon A_w
  V_w^2/(g_w-w_c)+\tfrac12\epsilon A_v V_v^2/(g_v-v_c)` with :math:`w_c=w(L)+e\,w'(L)`,
  :math:`v_c=v(L)+e\,v'(L)`; the Lagrangian is :math:`T-U+W^*`.
* Damping: diagonal Rayleigh function in the modal coordinates.

Nondimensionalisation and discretisation
----------------------------------------
:math:`\hat x=x/L`, :math:`\hat t=t/\kappa`, :math:`\kappa^2=12\rho L^4/(Eb^2)=mL^4/EI_w`,
:math:`\hat\Omega=\kappa\Omega`, :math:`\alpha=b^2/(12L^2)`, :math:`\hat M=M/(mL)`,
:math:`\hat e=e/L`, :math:`\hat J=J/(mL^3)`, :math:`r=g_v/g_w`, :math:`\hat g=g_w/L`.
Assumed modes :math:`w=g_w\sum_i q_i\psi_i(\hat x)`, :math:`v=g_v\sum_j p_j\varphi_j(\hat x)`.
All energies are divided by :math:`E_0=EI_w g_w^2/L^3`; the :math:`q_i` equations are the
Lagrange equations of this nondimensional Lagrangian and the :math:`p_j` equations are further
divided by :math:`r^2` (i.e. the dimensional equations divided by :math:`EI_wg_v^2/L^3`).
Second-order terms are then free of :math:`\hat g`; terms linear in the displacements carry
:math:`1/\hat g` (they are the Ω-induced constant forces).  With :math:`\gamma_i=\psi_i(1)+\hat e
\psi_i'(1)` and :math:`\chi_j=\varphi_j(1)+\hat e\varphi_j'(1)` the electrostatic generalized
forces are exactly :math:`\beta_wV_w^2\gamma_i/(1-\sum_k\gamma_kq_k)^2` and
:math:`\beta_vV_v^2\chi_j/(1-\sum_k\chi_kp_k)^2`, :math:`\beta_w=\epsilon A_wL^3/(2EI_wg_w^3)`,
:math:`\beta_v=\epsilon A_vL^3/(2EI_wg_v^3)`.

Equation form (``residual = 0``)::

    M a + (C + sum_k Omega_k G_k) u + (K + K_Omega(Omega) + sum_k Omegadot_k R_k) s
        - f_rate(Omega, Omegadot) - f_el(s, V_w, V_v) = 0

with ``s = (q_1..q_Nd, p_1..p_Ns)``, ``u = ds/dt``, ``a = d2s/dt2``.  Correspondence with the
thesis: the mass, gyroscopic, :math:`\hat\Omega^2` and :math:`\dot{\hat\Omega}` coefficients of
the single-mode, :math:`\Omega_x`-only case are the (corrected) eqs. 2.75-2.76 divided by
:math:`\Delta`; the coefficients :math:`\gamma_{1,1..5}`, :math:`\gamma_{2,1..5}` of eq. 4.3
are the mass, gyroscopic, centrifugal and tip factors; eqs. 2.78-2.81 are the limits
:math:`\hat J=0` (and :math:`\hat e=0`).

Modal integrals (symbol names = keys of :func:`modal_quantities`, 1-based indices)
-------------------------------------------------------------------------------------
``Gamma_i_j``, ``Gammap_i_j``, ``Gammapp_i_j`` = ∫ψ_iψ_j, ∫ψ_i'ψ_j', ∫ψ_i''ψ_j'' (i <= j);
``Lambda_i_j``, ``Lambdap_i_j``, ``Lambdapp_i_j`` = the same for φ; ``Pi_i_j``, ``Pip_i_j`` =
∫ψ_iφ_j, ∫ψ_i'φ_j'; ``Xpsi_i``, ``Xphi_j`` = ∫x̂ψ_i, ∫x̂φ_j; ``Dpsi_i``, ``Dphi_j`` = ∫ψ_i',
∫φ_j' (= tip values for clamped shapes); tip values ``psi1_i``, ``dpsi1_i``, ``phi1_j``,
``dphi1_j`` = ψ_i(1), ψ_i'(1), φ_j(1), φ_j'(1).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from beamgyro.rom.kinematics import (
    _chain_dt,
    _cos2,
    _kinetic_density,
    _linear_name,
    _quadratic_name,
    _section_frame,
    _sin2,
)
from beamgyro.rom.names import _TIP_NAMES, AXES, OMEGA_PAIRS
from beamgyro.rom.numeric import (
    _make_evaluator,
    electrostatic_force_vector,
    gyroscopic_matrix,
    modal_quantities,
    rate_accel_matrix,
    rate_force_vector,
    stiffness_matrix,
)

__all__ = [
    "AXES",
    "OMEGA_PAIRS",
    "PARAMETER_NAMES",
    "DerivedEquations",
    "derive_equations",
    "modal_quantities",
    "stiffness_matrix",
    "gyroscopic_matrix",
    "rate_accel_matrix",
    "rate_force_vector",
    "electrostatic_force_vector",
]

PARAMETER_NAMES: tuple[str, ...] = (
    "alpha",
    "delta",
    "M_hat",
    "e_hat",
    "J_xi",
    "J_eta",
    "J_zeta",
    "r",
    "g_hat",
    "beta_w",
    "beta_v",
)
"""Nondimensional system parameters (damping symbols ``c_q_i``/``c_p_j`` come in addition)."""



# --------------------------------------------------------------------------------------------
# Result container
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DerivedEquations:
    """Symbolic reduced-order equations of motion and the pieces extracted from them.

    Attributes
    ----------
    n_drive, n_sense : int
        Number of drive (``q``) and sense (``p``) modes.
    symbols : dict[str, sympy.Symbol]
        Every symbol used, by name (parameters, modal quantities, coordinates, rates, voltages,
        damping coefficients).
    coordinates, velocities, accelerations : tuple of sympy.Symbol
        ``(q_1..q_Nd, p_1..p_Ns)`` and their first/second nondimensional time derivatives.
    omega, omega_dot : tuple of sympy.Symbol
        ``(Omega_x, Omega_y, Omega_z)`` = Ω̂ components and their derivatives dΩ̂/dt̂.
    voltages : tuple of sympy.Symbol
        ``(V_w, V_v)``.
    residual : sympy.ImmutableMatrix
        Full equations of motion, ``residual = 0`` (q rows divided by ``EI_w g_w^2/L^3``, p rows
        by ``EI_w g_v^2/L^3``).
    mass, damping, stiffness : sympy.ImmutableMatrix
        Coefficients of the accelerations, of the velocities at Ω̂ = 0, and of the coordinates
        at Ω̂ = Ω̂̇ = 0 (elastic, Ω-free).
    gyroscopic : dict[str, sympy.ImmutableMatrix]
        ``{"x","y","z"}`` -> matrix ``G_k`` multiplying ``Omega_k * velocities``.
    rate_stiffness : sympy.ImmutableMatrix
        Coordinate coefficients quadratic in the Ω̂ components (centrifugal terms).
    rate_accel_stiffness : dict[str, sympy.ImmutableMatrix]
        ``{"x","y","z"}`` -> matrix ``R_k`` multiplying ``Omega_dot_k * coordinates``.
    rate_force : sympy.ImmutableMatrix
        Coordinate-independent generalized forces (right-hand side) from Ω̂ and Ω̂̇; ∝ 1/ĝ.
    electrostatic_force : sympy.ImmutableMatrix
        Exact electrostatic generalized forces (right-hand side).
    kinetic : sympy.Expr
        Nondimensional kinetic energy T̂ = T/E_0 (second order, constants dropped).
    kinetic_parts : dict[str, sympy.Expr]
        ``"T2"``, ``"T1"``, ``"T0"``: parts of degree 2, 1, 0 in the velocities.
    potential : sympy.Expr
        Nondimensional elastic strain energy Û = U/E_0.
    coenergy : sympy.Expr
        Nondimensional electrostatic co-energy Ŵ* (exact).
    dissipation : sympy.Expr
        Nondimensional Rayleigh dissipation function D̂.
    lagrangian : sympy.Expr
        T̂ - Û + Ŵ*.
    row_scale : tuple of sympy.Expr
        Factor applied to each raw Lagrange equation (1 for q rows, 1/r**2 for p rows).  The
        "unscaled" matrices (e.g. ``diag(row_scale)**-1 * G``) are the symmetric/skew ones.
    gamma, chi : tuple of sympy.Expr
        ``psi1_i + e_hat*dpsi1_i`` and ``phi1_j + e_hat*dphi1_j``.
    quantity_names : tuple of str
        Names of the modal quantities the equations need (keys of :func:`modal_quantities`).
    parameter_names : tuple of str
        Names of the parameters the equations need (incl. damping symbols).
    """

    n_drive: int
    n_sense: int
    symbols: dict[str, sp.Symbol]
    coordinates: tuple[sp.Symbol, ...]
    velocities: tuple[sp.Symbol, ...]
    accelerations: tuple[sp.Symbol, ...]
    omega: tuple[sp.Symbol, ...]
    omega_dot: tuple[sp.Symbol, ...]
    voltages: tuple[sp.Symbol, ...]
    residual: sp.ImmutableMatrix
    mass: sp.ImmutableMatrix
    damping: sp.ImmutableMatrix
    gyroscopic: dict[str, sp.ImmutableMatrix]
    stiffness: sp.ImmutableMatrix
    rate_stiffness: sp.ImmutableMatrix
    rate_accel_stiffness: dict[str, sp.ImmutableMatrix]
    rate_force: sp.ImmutableMatrix
    electrostatic_force: sp.ImmutableMatrix
    kinetic: sp.Expr
    kinetic_parts: dict[str, sp.Expr]
    potential: sp.Expr
    coenergy: sp.Expr
    dissipation: sp.Expr
    lagrangian: sp.Expr
    row_scale: tuple[sp.Expr, ...]
    gamma: tuple[sp.Expr, ...]
    chi: tuple[sp.Expr, ...]
    quantity_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def q(self) -> tuple[sp.Symbol, ...]:
        """Drive modal coordinates."""
        return self.coordinates[: self.n_drive]

    @property
    def p(self) -> tuple[sp.Symbol, ...]:
        """Sense modal coordinates."""
        return self.coordinates[self.n_drive :]

    def reconstruct(self) -> sp.ImmutableMatrix:
        """Rebuild the residual from the structured pieces (for verification)."""
        a = sp.Matrix(self.accelerations)
        u = sp.Matrix(self.velocities)
        s = sp.Matrix(self.coordinates)
        gyro = sp.zeros(*self.mass.shape)
        racc = sp.zeros(*self.mass.shape)
        for k, om, omd in zip(AXES, self.omega, self.omega_dot, strict=True):
            gyro += om * self.gyroscopic[k]
            racc += omd * self.rate_accel_stiffness[k]
        out = (
            self.mass * a
            + (self.damping + gyro) * u
            + (self.stiffness + self.rate_stiffness + racc) * s
            - self.rate_force
            - self.electrostatic_force
        )
        return sp.ImmutableMatrix(out)


# --------------------------------------------------------------------------------------------
# Derivation
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def derive_equations(n_drive: int = 1, n_sense: int = 1) -> DerivedEquations:
    """Derive the nondimensional assumed-mode equations of motion.

    Parameters
    ----------
    n_drive, n_sense : int
        Number of drive (w, ``q_i``) and sense (v, ``p_j``) assumed modes.

    Returns
    -------
    DerivedEquations
        Equations, structured coefficient matrices and the energies they came from.
        The result is cached (same object for the same arguments).
    """
    if n_drive < 1 or n_sense < 1:
        raise ValueError("n_drive and n_sense must be >= 1")
    syms: dict[str, sp.Symbol] = {}

    def sym(name: str) -> sp.Symbol:
        if name not in syms:
            syms[name] = sp.Symbol(name, real=True)
        return syms[name]

    alpha, delta, m_hat, e_hat = sym("alpha"), sym("delta"), sym("M_hat"), sym("e_hat")
    j_xi, j_eta, j_zeta = sym("J_xi"), sym("J_eta"), sym("J_zeta")
    r, g_hat, beta_w, beta_v = sym("r"), sym("g_hat"), sym("beta_w"), sym("beta_v")
    v_w, v_v = sym("V_w"), sym("V_v")
    omega = tuple(sym(f"Omega_{k}") for k in AXES)
    omega_dot = tuple(sym(f"Omega_{k}_dot") for k in AXES)

    q = tuple(sym(f"q_{i}") for i in range(1, n_drive + 1))
    p = tuple(sym(f"p_{j}") for j in range(1, n_sense + 1))
    qd = tuple(sym(f"q_{i}_dot") for i in range(1, n_drive + 1))
    pd = tuple(sym(f"p_{j}_dot") for j in range(1, n_sense + 1))
    qdd = tuple(sym(f"q_{i}_ddot") for i in range(1, n_drive + 1))
    pdd = tuple(sym(f"p_{j}_ddot") for j in range(1, n_sense + 1))
    c_q = tuple(sym(f"c_q_{i}") for i in range(1, n_drive + 1))
    c_p = tuple(sym(f"c_p_{j}") for j in range(1, n_sense + 1))

    # ---- local field symbols (nondimensional, displacement / (g_hat L)) -------------------
    eps = sp.Symbol("epsilon", positive=True)  # bookkeeping for displacement order (= g_hat)
    xs = sp.Symbol("xhat", real=True)
    fw, fv, fw1, fv1 = sp.symbols("W V W1 V1", real=True)
    fwd, fvd, fw1d, fv1d = sp.symbols("Wd Vd W1d V1d", real=True)
    rates = [(fw, fwd), (fv, fvd), (fw1, fw1d), (fv1, fv1d)]

    # Section kinematics: psi_E = v', theta_E = -w', twist 0 (3-2-1).
    psi_e, theta_e = eps * fv1, -eps * fw1
    psi_e_dot, theta_e_dot = eps * fv1d, -eps * fw1d
    tmat = _section_frame(psi_e, theta_e)
    e_y1 = sp.Matrix([-_sin2(psi_e), _cos2(psi_e), 0])  # e_y' in base components
    om_base = sp.Matrix(omega) + psi_e_dot * sp.Matrix([0, 0, 1]) + theta_e_dot * e_y1
    om_sec = list(tmat * om_base)  # (omega_xi, omega_eta, omega_zeta)

    # Beam: centroid at (x, v, w); lengths in units of L, time in kappa, mass in m L.
    beam_pos = [xs, eps * fv, eps * fw]
    beam_vel = [0, eps * fvd, eps * fwd]
    beam_inertia = [alpha * (1 + delta**2), alpha, alpha * delta**2]
    beam_density = _kinetic_density(eps, omega, beam_pos, beam_vel, om_sec, 1, beam_inertia)

    # End body: CM at tip + e * e_xi (tip values, x = 1).
    e_xi = tmat.row(0).T
    body_pos = [1 + e_hat * e_xi[0], eps * fv + e_hat * e_xi[1], eps * fw + e_hat * e_xi[2]]
    body_vel = [_chain_dt(c, rates) for c in body_pos]
    body_density = _kinetic_density(
        eps, omega, body_pos, body_vel, om_sec, m_hat, [j_xi, j_eta, j_zeta]
    )

    # ---- modal substitution ------------------------------------------------------------
    # field symbol -> (family, derivative, coordinates, factor)
    fields = {
        fw: ("psi", 0, q, 1),
        fw1: ("psi", 1, q, 1),
        fwd: ("psi", 0, qd, 1),
        fw1d: ("psi", 1, qd, 1),
        fv: ("phi", 0, p, r),
        fv1: ("phi", 1, p, r),
        fvd: ("phi", 0, pd, r),
        fv1d: ("phi", 1, pd, r),
    }
    field_list = list(fields)

    def beam_integral(density: sp.Expr) -> sp.Expr:
        poly = sp.Poly(density, *field_list, xs)
        out = sp.S.Zero
        for monom, coeff in poly.terms():
            powers, xpow = monom[:-1], monom[-1]
            factors: list[sp.Symbol] = []
            for fsym, pw in zip(field_list, powers, strict=True):
                factors.extend([fsym] * pw)
            if not factors:
                out += coeff * sp.Rational(1, xpow + 1)
            elif len(factors) == 1:
                fam, der, coords, fac = fields[factors[0]]
                for i, c in enumerate(coords, start=1):
                    out += coeff * fac * c * sym(_linear_name(xpow, (fam, der), i))
            elif len(factors) == 2:
                if xpow:
                    raise NotImplementedError("x-weighted quadratic modal integral")
                fa, fb = fields[factors[0]], fields[factors[1]]
                for i, ca in enumerate(fa[2], start=1):
                    for j, cb in enumerate(fb[2], start=1):
                        name = _quadratic_name(fa[:2], i, fb[:2], j)
                        out += coeff * fa[3] * fb[3] * ca * cb * sym(name)
            else:  # pragma: no cover - excluded by the truncation
                raise AssertionError("term of order > 2 survived the truncation")
        return out

    def tip_sum(fsym: sp.Symbol) -> sp.Expr:
        fam, der, coords, fac = fields[fsym]
        return fac * sp.Add(*[c * sym(f"{_TIP_NAMES[(fam, der)]}_{i}")
                              for i, c in enumerate(coords, start=1)])

    t_beam = beam_integral(beam_density)
    t_body = body_density.subs({f: tip_sum(f) for f in field_list}, simultaneous=True)
    t_scaled = sp.expand((t_beam + t_body) / eps**2)
    # drop the constant (eps^-2) part, keep 1/eps -> 1/g_hat and the eps-free part
    kin_terms = []
    for term in sp.Add.make_args(t_scaled):
        if term.as_powers_dict().get(eps, 0) == -2:
            continue
        kin_terms.append(term)
    kinetic = sp.expand(sp.Add(*kin_terms).subs(eps, g_hat))
    if eps in kinetic.free_symbols or xs in kinetic.free_symbols:  # pragma: no cover
        raise AssertionError("bookkeeping symbol left in the kinetic energy")

    # ---- potential, co-energy, dissipation -------------------------------------------------
    def qform(family: str, coords: Sequence[sp.Symbol]) -> sp.Expr:
        return sp.Add(*[
            ci * cj * sym(_quadratic_name((family, 2), i, (family, 2), j))
            for i, ci in enumerate(coords, start=1)
            for j, cj in enumerate(coords, start=1)
        ])

    potential = sp.expand(qform("psi", q) / 2 + delta**2 * r**2 * qform("phi", p) / 2)
    gamma = tuple(sym(f"psi1_{i}") + e_hat * sym(f"dpsi1_{i}") for i in range(1, n_drive + 1))
    chi = tuple(sym(f"phi1_{j}") + e_hat * sym(f"dphi1_{j}") for j in range(1, n_sense + 1))
    w_c = sp.Add(*[g * c for g, c in zip(gamma, q, strict=True)])
    v_c = sp.Add(*[g * c for g, c in zip(chi, p, strict=True)])
    coenergy = beta_w * v_w**2 / (1 - w_c) + r**2 * beta_v * v_v**2 / (1 - v_c)
    dissipation = (
        sp.Add(*[c * u**2 for c, u in zip(c_q, qd, strict=True)]) / 2
        + r**2 * sp.Add(*[c * u**2 for c, u in zip(c_p, pd, strict=True)]) / 2
    )
    lagrangian = kinetic - potential + coenergy

    # ---- Lagrange's equations ---------------------------------------------------------------
    coords = q + p
    vels = qd + pd
    accs = qdd + pdd
    row_scale = tuple([sp.S.One] * n_drive + [1 / r**2] * n_sense)
    # Polynomial arithmetic in the state/rate generators keeps the differentiation cheap.
    gens = coords + vels + accs + omega + omega_dot
    t_poly = sp.Poly(kinetic, *gens)
    u_poly = sp.Poly(potential, *gens)
    d_poly = sp.Poly(dissipation, *gens)
    dt_pairs = list(zip(coords, vels, strict=True)) + list(zip(vels, accs, strict=True))
    dt_pairs += list(zip(omega, omega_dot, strict=True))
    rate_polys = {var: sp.Poly(rate, *gens) for var, rate in dt_pairs}
    struct_rows: list[sp.Poly] = []
    el_rows: list[sp.Expr] = []
    for s, u, scale in zip(coords, vels, row_scale, strict=True):
        dt_du = t_poly.diff(u)
        ddt = sum((dt_du.diff(var) * rate_polys[var] for var, _ in dt_pairs),
                  sp.Poly(0, *gens))
        struct_rows.append(ddt - t_poly.diff(s) + u_poly.diff(s) + d_poly.diff(u))
        el_rows.append(sp.factor(sp.diff(coenergy, s) * scale))

    def as_matrix(polys: Sequence[Sequence[sp.Poly]]) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix([
            [sp.expand(pl.as_expr() * sc) for pl in row]
            for row, sc in zip(polys, row_scale, strict=True)
        ])

    residual = sp.ImmutableMatrix([
        sp.expand(pl.as_expr() * sc) - fe
        for pl, sc, fe in zip(struct_rows, row_scale, el_rows, strict=True)
    ])

    # ---- structured pieces by differentiation of the (structural) residual rows ----------------
    def expr_at_zero(pl: sp.Poly, variables: Sequence[sp.Symbol]) -> sp.Poly:
        return sp.Poly(pl.as_expr().subs({v: 0 for v in variables}), *gens)

    rates_all = omega + omega_dot
    mass = as_matrix([[row.diff(a) for a in accs] for row in struct_rows])
    jac_u = [[row.diff(u) for u in vels] for row in struct_rows]
    damping = as_matrix([[expr_at_zero(e, rates_all) for e in row] for row in jac_u])
    gyroscopic = {
        k: as_matrix([[e.diff(o) for e in row] for row in jac_u])
        for k, o in zip(AXES, omega, strict=True)
    }
    jac_s = [[row.diff(c) for c in coords] for row in struct_rows]
    stiffness = as_matrix([[expr_at_zero(e, rates_all) for e in row] for row in jac_s])
    rate_stiffness = as_matrix([
        [expr_at_zero(e, omega_dot) - expr_at_zero(e, rates_all) for e in row] for row in jac_s
    ])
    rate_accel = {
        k: as_matrix([[e.diff(o) for e in row] for row in jac_s])
        for k, o in zip(AXES, omega_dot, strict=True)
    }
    rate_force = as_matrix([[-expr_at_zero(row, coords + vels + accs)] for row in struct_rows])
    electrostatic = sp.ImmutableMatrix(el_rows)

    deg_u = sp.Poly(kinetic, *vels)
    parts = {"T2": sp.S.Zero, "T1": sp.S.Zero, "T0": sp.S.Zero}
    for monom, coeff in deg_u.terms():
        key = {2: "T2", 1: "T1", 0: "T0"}[sum(monom)]
        parts[key] += coeff * sp.Mul(*[v**k for v, k in zip(vels, monom, strict=True)])

    state_like = set(coords + vels + accs + omega + omega_dot + (v_w, v_v))
    used = set(residual.free_symbols) | set(kinetic.free_symbols) | set(potential.free_symbols)
    quantity_names = tuple(sorted(
        s.name for s in used - state_like
        if s.name not in PARAMETER_NAMES and not s.name.startswith("c_")
    ))
    parameter_names = tuple(PARAMETER_NAMES) + tuple(c.name for c in c_q + c_p)

    return DerivedEquations(
        n_drive=n_drive,
        n_sense=n_sense,
        symbols=dict(syms),
        coordinates=coords,
        velocities=vels,
        accelerations=accs,
        omega=omega,
        omega_dot=omega_dot,
        voltages=(v_w, v_v),
        residual=residual,
        mass=mass,
        damping=damping,
        gyroscopic=gyroscopic,
        stiffness=stiffness,
        rate_stiffness=rate_stiffness,
        rate_accel_stiffness=rate_accel,
        rate_force=rate_force,
        electrostatic_force=electrostatic,
        kinetic=kinetic,
        kinetic_parts={k: sp.expand(v) for k, v in parts.items()},
        potential=potential,
        coenergy=coenergy,
        dissipation=dissipation,
        lagrangian=lagrangian,
        row_scale=row_scale,
        gamma=gamma,
        chi=chi,
        quantity_names=quantity_names,
        parameter_names=parameter_names,
    )


# --------------------------------------------------------------------------------------------
# Numeric coefficients
# --------------------------------------------------------------------------------------------
def _omega_pair_coefficient(expr: sp.Expr, omega: Sequence[sp.Symbol], pair: str) -> sp.Expr:
    ia, ib = AXES.index(pair[0]), AXES.index(pair[1])
    oa, ob = omega[ia], omega[ib]
    if ia == ib:
        return sp.diff(expr, oa, 2) / 2
    return sp.diff(expr, oa, ob)


def _numeric_function(derived: DerivedEquations) -> tuple[Callable[..., Any], list[str]]:
    """Lambdify (once per derived object) every coefficient needed by numeric_coefficients."""
    cached = derived._cache.get("numeric")
    if cached is not None:
        return cached
    om, omd = derived.omega, derived.omega_dot
    zero_om = {o: 0 for o in om + omd}
    g_hat = derived.symbols["g_hat"]
    exprs: dict[str, Any] = {
        "mass": derived.mass,
        "damping": derived.damping,
        "stiffness": derived.stiffness,
    }
    for k in AXES:
        exprs[f"gyroscopic_{k}"] = derived.gyroscopic[k]
        exprs[f"rate_accel_{k}"] = derived.rate_accel_stiffness[k]
    for pair in OMEGA_PAIRS:
        exprs[f"rate_stiffness_{pair}"] = derived.rate_stiffness.applyfunc(
            lambda e, pr=pair: _omega_pair_coefficient(e, om, pr)
        )
    f_scaled = derived.rate_force.applyfunc(lambda e: sp.expand(e * g_hat))
    if g_hat in f_scaled.free_symbols:  # pragma: no cover - structural property
        raise AssertionError("rate force is not proportional to 1/g_hat")
    for pair in OMEGA_PAIRS:
        exprs[f"rate_force_{pair}"] = f_scaled.applyfunc(
            lambda e, pr=pair: _omega_pair_coefficient(e, om, pr).subs(zero_om)
        )
    for k, o in zip(AXES, omd, strict=True):
        exprs[f"rate_force_{k}_dot"] = f_scaled.applyfunc(lambda e, oo=o: sp.diff(e, oo))
    exprs["gamma_drive"] = sp.ImmutableMatrix(derived.gamma)
    exprs["gamma_sense"] = sp.ImmutableMatrix(derived.chi)
    exprs["row_scale"] = sp.ImmutableMatrix(derived.row_scale)
    names = list(exprs)
    arg_names = sorted(
        {s.name for e in exprs.values() for s in e.free_symbols}
        | {"beta_w", "beta_v", "r"}
    )
    args = [derived.symbols[n] for n in arg_names]
    func = sp.lambdify(args, [exprs[n] for n in names], modules="numpy")
    derived._cache["numeric_raw"] = (func, names, arg_names)
    evaluate = _make_evaluator(func, names, arg_names)
    derived._cache["numeric"] = (evaluate, arg_names)
    return evaluate, arg_names


