"""Tests for :mod:`beamgyro.rom.derive` (symbolic reduced-order model).

Every reference expression below is built independently of the module under test: either
from the textbook energies written directly here, from an exact rigid-body kinematics
computation with :mod:`sympy.physics.vector`, or from the corrected thesis equations.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics.vector import ReferenceFrame, dynamicsymbols

from beamgyro.rom.coefficients import numeric_coefficients
from beamgyro.rom.derive import (
    AXES,
    OMEGA_PAIRS,
    derive_equations,
    electrostatic_force_vector,
    gyroscopic_matrix,
    modal_quantities,
    rate_accel_matrix,
    rate_force_vector,
    stiffness_matrix,
)

TIME = sp.Symbol("t", real=True)
X = sp.Symbol("x", real=True)


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def d11():
    return derive_equations(1, 1)


@pytest.fixture(scope="module")
def d22():
    return derive_equations(2, 2)


def _poly_shape(expr: sp.Expr):
    """Mode-shape callable ``shape(x, derivative=0)`` from a sympy polynomial in X."""
    funcs = [sp.lambdify(X, sp.diff(expr, X, k), "numpy") for k in range(4)]

    def shape(x: np.ndarray, derivative: int = 0) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(np.asarray(funcs[derivative](x), dtype=float), x.shape).copy()

    return shape


def _exact_quantities(psi: sp.Expr, phi: sp.Expr) -> dict[str, sp.Expr]:
    """Exact single-mode modal quantities of polynomial shapes (independent of the module)."""

    def integ(f):
        return sp.integrate(sp.expand(f), (X, 0, 1))

    def dd(f, k=1):
        return sp.diff(f, X, k)

    return {
        "Gamma_1_1": integ(psi**2),
        "Gammap_1_1": integ(dd(psi) ** 2),
        "Gammapp_1_1": integ(dd(psi, 2) ** 2),
        "Lambda_1_1": integ(phi**2),
        "Lambdap_1_1": integ(dd(phi) ** 2),
        "Lambdapp_1_1": integ(dd(phi, 2) ** 2),
        "Pi_1_1": integ(psi * phi),
        "Pip_1_1": integ(dd(psi) * dd(phi)),
        "Xpsi_1": integ(X * psi),
        "Xphi_1": integ(X * phi),
        "Dpsi_1": integ(dd(psi)),
        "Dphi_1": integ(dd(phi)),
        "psi1_1": psi.subs(X, 1),
        "dpsi1_1": dd(psi).subs(X, 1),
        "phi1_1": phi.subs(X, 1),
        "dphi1_1": dd(phi).subs(X, 1),
    }


def _time_functions(d):
    """Substitution of the derived state symbols by functions of time (single mode)."""
    s = d.symbols
    q, p = sp.Function("q")(TIME), sp.Function("p")(TIME)
    om = [sp.Function(f"Om{k}")(TIME) for k in AXES]
    sub = {
        s["q_1"]: q,
        s["p_1"]: p,
        s["q_1_dot"]: q.diff(TIME),
        s["p_1_dot"]: p.diff(TIME),
        s["q_1_ddot"]: q.diff(TIME, 2),
        s["p_1_ddot"]: p.diff(TIME, 2),
    }
    for k, o in zip(AXES, om, strict=True):
        sub[s[f"Omega_{k}"]] = o
        sub[s[f"Omega_{k}_dot"]] = o.diff(TIME)
    return sub, q, p, om


def _lagrange_rows(lagr, dissip, coords, scales, time=TIME):
    """Euler-Lagrange expressions d/dt dL/du - dL/ds + dD/du, row-scaled."""
    rows = []
    for c, sc in zip(coords, scales, strict=True):
        u = c.diff(time)
        el = sp.diff(sp.diff(lagr, u), time) - sp.diff(lagr, c) + sp.diff(dissip, u)
        rows.append(sp.expand(el * sc))
    return rows


def _assert_rows_equal(a, b):
    for x, y in zip(a, b, strict=True):
        assert sp.simplify(sp.expand(x - y)) == 0


def _omega_x_only(d, sub):
    """Derived residual (as functions of time) for Omega = (Omega_x(t), 0, 0)."""
    s = d.symbols
    zero = {s["Omega_y"]: 0, s["Omega_z"]: 0, s["Omega_y_dot"]: 0, s["Omega_z_dot"]: 0}
    return [sp.expand(e) for e in d.residual.subs(zero).subs(sub)]


# ---------------------------------------------------------------------------------------------
# structure of the result
# ---------------------------------------------------------------------------------------------
def test_single_mode_derivation_is_fast():
    start = time.perf_counter()
    derive_equations.__wrapped__(1, 1)
    assert time.perf_counter() - start < 5.0


@pytest.mark.parametrize("n", [(1, 1), (2, 2)])
def test_residual_equals_structured_pieces(n, d11, d22):
    d = d11 if n == (1, 1) else d22
    diff = (d.reconstruct() - d.residual).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    assert diff == sp.zeros(*diff.shape)
    # the extracted pieces are free of the state (linear structure)
    state = set(d.coordinates + d.velocities + d.accelerations + d.voltages)
    for mat in [d.mass, d.damping, d.stiffness, d.rate_stiffness, d.rate_force]:
        assert not (mat.free_symbols & state)
    assert not (d.stiffness.free_symbols & set(d.omega + d.omega_dot))


def test_electrostatic_force_is_exact_gamma_form(d22):
    s = d22.symbols
    q = sp.Matrix(d22.q)
    p = sp.Matrix(d22.p)
    gam = sp.Matrix([s[f"psi1_{i}"] + s["e_hat"] * s[f"dpsi1_{i}"] for i in (1, 2)])
    chi = sp.Matrix([s[f"phi1_{j}"] + s["e_hat"] * s[f"dphi1_{j}"] for j in (1, 2)])
    fq = s["beta_w"] * s["V_w"] ** 2 * gam / (1 - (gam.T * q)[0]) ** 2
    fp = s["beta_v"] * s["V_v"] ** 2 * chi / (1 - (chi.T * p)[0]) ** 2
    expected = sp.Matrix.vstack(fq, fp)
    diff = (d22.electrostatic_force - expected).applyfunc(sp.simplify)
    assert diff == sp.zeros(4, 1)


def test_gyroscopic_skew_mass_stiffness_symmetric(d22):
    d = d22
    unscale = sp.diag(*[1 / f for f in d.row_scale])  # diag(1, 1, r^2, r^2)

    def z(mat):
        return mat.applyfunc(lambda e: sp.simplify(sp.expand(e)))

    zero = sp.zeros(4, 4)
    for mat in (d.mass, d.stiffness, d.rate_stiffness, d.damping):
        u = unscale * mat
        assert z(u - u.T) == zero
    for k in AXES:
        g = unscale * d.gyroscopic[k]
        assert z(g + g.T) == zero
        # Omega_dot terms: R = A, G = A - A^T for L1 = Omega_k * s^T A u  (so skew(R) = G/2)
        rr = unscale * d.rate_accel_stiffness[k]
        assert z(rr - rr.T - g) == zero
    assert z(unscale * d.gyroscopic["x"]) != zero
    gx = d.gyroscopic["x"]
    assert z(gx + gx.T) != zero  # the row-scaled form is not skew when r != 1
    # without axial displacement Omega_y, Omega_z give no Coriolis coupling
    assert z(d.gyroscopic["y"]) == zero and z(d.gyroscopic["z"]) == zero


# ---------------------------------------------------------------------------------------------
# independent derivations
# ---------------------------------------------------------------------------------------------
def test_general_omega_matches_exact_rigid_body_kinematics(d11):
    """Full check (all three rate components, time dependent) against sympy.physics.vector.

    The section frame is built with an exact 3-2-1 body rotation, its angular velocity and
    the CM velocity are computed by sympy.physics.vector, expanded to second order, the beam
    energy is integrated exactly for polynomial shapes and Lagrange's equations are formed.
    """
    t = dynamicsymbols._t
    s = d11.symbols
    al, de, mh, eh = s["alpha"], s["delta"], s["M_hat"], s["e_hat"]
    jx, je, jz, r, gh = s["J_xi"], s["J_eta"], s["J_zeta"], s["r"], s["g_hat"]
    eps = sp.Symbol("eps", positive=True)
    oxyz = dynamicsymbols("Ox Oy Oz")
    q, p = dynamicsymbols("q p")
    a, b = dynamicsymbols("a b")
    fw, fv, fw1, fv1 = dynamicsymbols("W V W1 V1")
    psi = X**2
    phi = X**2 - X**3 / 3

    n_frame = ReferenceFrame("N")
    b_frame = ReferenceFrame("B")
    b_frame.set_ang_vel(n_frame, oxyz[0] * b_frame.x + oxyz[1] * b_frame.y + oxyz[2] * b_frame.z)
    s_frame = b_frame.orientnew("S", "Body", [a, b, 0], "ZYX")
    om = s_frame.ang_vel_in(n_frame)
    om_sec = [om.dot(s_frame.x), om.dot(s_frame.y), om.dot(s_frame.z)]

    def order2(e):
        e = e.subs({a.diff(t): eps * fv1.diff(t), b.diff(t): -eps * fw1.diff(t)})
        e = e.subs({a: eps * fv1, b: -eps * fw1})
        return sp.series(e, eps, 0, 3).removeO()

    def trunc(e):
        e = sp.expand(e)
        return sp.Add(*[tt for tt in sp.Add.make_args(e) if sp.degree(tt, eps) <= 2])

    om2 = [order2(c) for c in om_sec]
    xs = sp.Symbol("xs")
    rc = xs * b_frame.x + eps * fv * b_frame.y + eps * fw * b_frame.z
    vc = rc.dt(n_frame)
    vcb = [vc.dot(b_frame.x), vc.dot(b_frame.y), vc.dot(b_frame.z)]
    t_beam = trunc(
        sum(c**2 for c in vcb) / 2
        + (al * (1 + de**2) * om2[0] ** 2 + al * om2[1] ** 2 + al * de**2 * om2[2] ** 2) / 2
    )
    rcm = b_frame.x + eps * fv * b_frame.y + eps * fw * b_frame.z + eh * s_frame.x
    vcm = rcm.dt(n_frame)
    vcmb = [order2(vcm.dot(b_frame.x)), order2(vcm.dot(b_frame.y)), order2(vcm.dot(b_frame.z))]
    t_body = trunc(
        mh * sum(c**2 for c in vcmb) / 2
        + (jx * om2[0] ** 2 + je * om2[1] ** 2 + jz * om2[2] ** 2) / 2
    )
    rates = {
        fw1.diff(t): q.diff(t) * sp.diff(psi, X),
        fv1.diff(t): r * p.diff(t) * sp.diff(phi, X),
        fw.diff(t): q.diff(t) * psi,
        fv.diff(t): r * p.diff(t) * phi,
    }
    values = {fw1: q * sp.diff(psi, X), fv1: r * p * sp.diff(phi, X), fw: q * psi, fv: r * p * phi}
    tb = sp.integrate(sp.expand(t_beam.subs(rates).subs(values).subs(xs, X)), (X, 0, 1))
    tm = t_body.subs({k: v.subs(X, 1) for k, v in rates.items()})
    tm = tm.subs({k: v.subs(X, 1) for k, v in values.items()})
    kin = sp.expand((tb + tm) / eps**2)
    kin = sp.Add(*[tt for tt in sp.Add.make_args(kin) if tt.as_powers_dict().get(eps, 0) != -2])
    kin = kin.subs(eps, gh)
    gpp = sp.integrate(sp.diff(psi, X, 2) ** 2, (X, 0, 1))
    lpp = sp.integrate(sp.diff(phi, X, 2) ** 2, (X, 0, 1))
    lagr = kin - (q**2 * gpp + de**2 * r**2 * p**2 * lpp) / 2
    ref = _lagrange_rows(lagr, sp.S.Zero, [q, p], [1, 1 / r**2], time=t)

    sub = {s[k]: v for k, v in _exact_quantities(psi, phi).items()}
    sub.update({s["q_1"]: q, s["p_1"]: p, s["q_1_dot"]: q.diff(t), s["p_1_dot"]: p.diff(t)})
    sub.update({s["q_1_ddot"]: q.diff(t, 2), s["p_1_ddot"]: p.diff(t, 2)})
    for k, o in zip(AXES, oxyz, strict=True):
        sub[s[f"Omega_{k}"]] = o
        sub[s[f"Omega_{k}_dot"]] = o.diff(t)
    sub.update({s["V_w"]: 0, s["V_v"]: 0, s["c_q_1"]: 0, s["c_p_1"]: 0})
    got = [sp.expand(e) for e in d11.residual.subs(sub)]
    for x, y in zip(got, ref, strict=True):
        assert sp.expand(x - y) == 0


def _modal_beam_lagrangian(s, q, p, om):
    """Beam (Rayleigh, Omega_x only) + potentials, written directly in modal form."""
    g, gp, gpp = s["Gamma_1_1"], s["Gammap_1_1"], s["Gammapp_1_1"]
    lam, lamp, lampp = s["Lambda_1_1"], s["Lambdap_1_1"], s["Lambdapp_1_1"]
    pi, pip = s["Pi_1_1"], s["Pip_1_1"]
    al, de, r = s["alpha"], s["delta"], s["r"]
    # field density -> modal form: w = q Psi, v = r p Phi, products -> integrals
    psi0, psi1, phi0, phi1 = sp.symbols("Psi0 Psi1 Phi0 Phi1")
    w, w1, v, v1 = q * psi0, q * psi1, r * p * phi0, r * p * phi1
    wd, w1d, vd, v1d = (f.diff(TIME) for f in (w, w1, v, v1))
    om_xi = om * (1 - (v1**2 + w1**2) / 2) + v1d * w1
    om_eta = -om * v1 - w1d
    om_zeta = -om * w1 + v1d
    dens = ((vd - om * w) ** 2 + (wd + om * v) ** 2) / 2 + (
        al * (1 + de**2) * om_xi**2 + al * om_eta**2 + al * de**2 * om_zeta**2
    ) / 2
    dens = sp.expand(dens)
    table = {psi0**2: g, psi1**2: gp, phi0**2: lam, phi1**2: lamp, psi0 * phi0: pi}
    table[psi1 * phi1] = pip
    placeholders = (psi0, psi1, phi0, phi1)
    out = sp.S.Zero
    for term in sp.Add.make_args(dens):
        rest, key = term.as_independent(*placeholders, as_Add=False)
        degree = sp.total_degree(key, *placeholders)
        if degree == 0 or degree > 2:
            continue  # constant, or beyond second order
        out += rest * table[key]
    pot = (gpp * q**2 + de**2 * r**2 * lampp * p**2) / 2
    return out, pot


def _point_mass_kinetic(s, q, p, om, e_hat):
    """½ M |r_dot + Omega x r|^2 of a point mass at the CM (written directly)."""
    gam = s["psi1_1"] + e_hat * s["dpsi1_1"]
    chi = s["phi1_1"] + e_hat * s["dphi1_1"]
    xpos = sp.Symbol("X_cm")  # axial position: irrelevant for Omega_x
    pos = sp.Matrix([xpos, s["r"] * chi * p, gam * q])
    vel = pos.diff(TIME) + sp.Matrix([om, 0, 0]).cross(pos)
    return s["M_hat"] * vel.dot(vel) / 2, gam, chi


def _electro_and_damping(s, q, p, gam, chi):
    r = s["r"]
    coen = s["beta_w"] * s["V_w"] ** 2 / (1 - gam * q) + r**2 * s["beta_v"] * s["V_v"] ** 2 / (
        1 - chi * p
    )
    dis = (s["c_q_1"] * q.diff(TIME) ** 2 + r**2 * s["c_p_1"] * p.diff(TIME) ** 2) / 2
    return coen, dis


@pytest.mark.parametrize("eccentric", [True, False])
def test_point_mass_reductions(d11, eccentric):
    """Ĵ = 0: beam-eccentric point mass (2.78-2.79); also ê = 0: beam-tip mass (2.80-2.81)."""
    s = d11.symbols
    sub, q, p, om = _time_functions(d11)
    omx = om[0]
    e_hat = s["e_hat"] if eccentric else sp.S.Zero
    sub.update({s["J_xi"]: 0, s["J_eta"]: 0, s["J_zeta"]: 0})
    if not eccentric:
        sub[s["e_hat"]] = 0
    got = _omega_x_only(d11, sub)

    t_beam, pot = _modal_beam_lagrangian(s, q, p, omx)
    t_pm, gam, chi = _point_mass_kinetic(s, q, p, omx, e_hat)
    coen, dis = _electro_and_damping(s, q, p, gam, chi)
    r = s["r"]
    ref = _lagrange_rows(t_beam + t_pm - pot + coen, dis, [q, p], [1, 1 / r**2])
    _assert_rows_equal(got, ref)

    # corrected thesis forms (2.78-2.79 / 2.80-2.81) divided by Delta, general gap ratio r
    al, de, mh = s["alpha"], s["delta"], s["M_hat"]
    g, gp, gpp = s["Gamma_1_1"], s["Gammap_1_1"], s["Gammapp_1_1"]
    lam, lamp, lampp = s["Lambda_1_1"], s["Lambdap_1_1"], s["Lambdapp_1_1"]
    pi, pip = s["Pi_1_1"], s["Pip_1_1"]
    qd, qdd, pd, pdd = q.diff(TIME), q.diff(TIME, 2), p.diff(TIME), p.diff(TIME, 2)
    omd = omx.diff(TIME)
    eq_q = (
        (g + al * gp + mh * gam**2) * qdd
        + s["c_q_1"] * qd
        + r * omx * (2 * pi + 2 * mh * chi * gam) * pd
        + r * omd * (pi + al * pip + mh * chi * gam) * p
        + (gpp - omx**2 * (g - al * gp + mh * gam**2)) * q
        - s["beta_w"] * gam * s["V_w"] ** 2 / (1 - gam * q) ** 2
    )
    eq_p = (
        (lam + al * de**2 * lamp + mh * chi**2) * pdd
        + s["c_p_1"] * pd
        - omx * (2 * pi + 2 * mh * gam * chi) * qd / r
        - omd * (pi - al * pip + mh * chi * gam) * q / r
        + (de**2 * lampp - omx**2 * (lam - al * de**2 * lamp + mh * chi**2)) * p
        - s["beta_v"] * chi * s["V_v"] ** 2 / (1 - chi * p) ** 2
    )
    _assert_rows_equal(got, [eq_q, eq_p])


def test_matches_corrected_thesis_2_75_2_76(d11):
    """Full rigid body, Omega_x only, N = 1: corrected eqs. 2.75-2.76 (÷Δ, with gap ratio r)."""
    s = d11.symbols
    sub, q, p, om = _time_functions(d11)
    omx = om[0]
    got = _omega_x_only(d11, sub)
    al, de, mh, eh, r = s["alpha"], s["delta"], s["M_hat"], s["e_hat"], s["r"]
    jx, je, jz = s["J_xi"], s["J_eta"], s["J_zeta"]
    g, gp, gpp = s["Gamma_1_1"], s["Gammap_1_1"], s["Gammapp_1_1"]
    lam, lamp, lampp = s["Lambda_1_1"], s["Lambdap_1_1"], s["Lambdapp_1_1"]
    pi, pip = s["Pi_1_1"], s["Pip_1_1"]
    ps1, dps1, ph1, dph1 = s["psi1_1"], s["dpsi1_1"], s["phi1_1"], s["dphi1_1"]
    gam, chi = ps1 + eh * dps1, ph1 + eh * dph1
    qd, qdd, pd, pdd = q.diff(TIME), q.diff(TIME, 2), p.diff(TIME), p.diff(TIME, 2)
    omd = omx.diff(TIME)
    gyro = 2 * pi - (jx - je - jz) * dph1 * dps1 + 2 * mh * chi * gam
    eq_q = (
        (g + al * gp + je * dps1**2 + mh * gam**2) * qdd
        + s["c_q_1"] * qd
        + r * omx * gyro * pd
        + r * omd * (pi + al * pip + je * dps1 * dph1 + mh * chi * gam) * p
        + (gpp - omx**2 * (g - al * gp + mh * gam**2 - jx * dps1**2 + jz * dps1**2)) * q
        - s["beta_w"] * gam * s["V_w"] ** 2 / (1 - q * ps1 - eh * q * dps1) ** 2
    )
    eq_p = (
        (lam + al * de**2 * lamp + jz * dph1**2 + mh * chi**2) * pdd
        + s["c_p_1"] * pd
        - omx * (2 * pi + (je + jz - jx) * dph1 * dps1 + 2 * mh * gam * chi) * qd / r
        - omd * (pi - al * pip + (jz - jx) * dps1 * dph1 + mh * chi * gam) * q / r
        + (de**2 * lampp - omx**2 * (lam - al * de**2 * lamp + mh * chi**2 - jx * dph1**2
                                      + je * dph1**2)) * p
        - s["beta_v"] * chi * s["V_v"] ** 2 / (1 - p * ph1 - eh * p * dph1) ** 2
    )
    _assert_rows_equal(got, [eq_q, eq_p])


def test_characteristic_polynomial_even_in_omega_and_matches_3_54(d11):
    s = d11.symbols
    lam_ = sp.Symbol("lambda")
    om = sp.Symbol("Om", real=True)
    zero = {s["Omega_y"]: 0, s["Omega_z"]: 0}
    zero.update({o: 0 for o in d11.omega_dot})
    stiff = d11.stiffness + d11.rate_stiffness.subs(zero).subs(s["Omega_x"], om)
    mat = d11.mass * lam_**2 + om * d11.gyroscopic["x"] * lam_ + stiff
    poly = sp.expand(mat.det())
    assert sp.expand(poly - poly.subs(om, -om)) == 0
    assert sp.expand(poly.coeff(om, 1)) == 0 and sp.expand(poly.coeff(om, 3)) == 0
    assert sp.expand(poly.coeff(om, 2)) != 0

    # corrected eqs. 3.54-3.58 (thesis normalisation: both rows times Δ, r = 1)
    al, de, mh, eh = s["alpha"], s["delta"], s["M_hat"], s["e_hat"]
    jx, je, jz = s["J_xi"], s["J_eta"], s["J_zeta"]
    gam = s["psi1_1"] + eh * s["dpsi1_1"]
    chi = s["phi1_1"] + eh * s["dphi1_1"]
    dps, dph = s["dpsi1_1"], s["dphi1_1"]
    m1 = al * s["Gammap_1_1"] + s["Gamma_1_1"] + mh * gam**2 + je * dps**2
    m2 = al * de**2 * s["Lambdap_1_1"] + mh * chi**2 + jz * dph**2 + s["Lambda_1_1"]
    s1 = -al * s["Gammap_1_1"] + s["Gamma_1_1"] + mh * gam**2 + dps**2 * (jz - jx)
    s2 = -al * de**2 * s["Lambdap_1_1"] + mh * chi**2 + dph**2 * (je - jx) + s["Lambda_1_1"]
    gg = 2 * mh * gam * chi + dps * dph * (jz + je - jx) + 2 * s["Pi_1_1"]
    gpp, lpp = s["Gammapp_1_1"], s["Lambdapp_1_1"]
    h4 = de**2 * m1 * m2
    h2 = de**2 * gpp * m2 + de**4 * lpp * m1 + de**2 * om**2 * (-s1 * m2 - m1 * s2 + gg**2)
    c4 = de**2 * s1 * s2
    c2 = -de**2 * gpp * s2 - de**4 * lpp * s1  # the print lists only the first term
    c0 = de**4 * gpp * lpp
    thesis = h4 * lam_**4 + h2 * lam_**2 + c4 * om**4 + c2 * om**2 + c0
    assert sp.expand(de**2 * poly.subs(s["r"], 1) - thesis) == 0


def test_linearised_electrostatic_stiffness_3_48(d11):
    s = d11.symbols
    qs = sp.Symbol("q_s")
    gam = s["psi1_1"] + s["e_hat"] * s["dpsi1_1"]
    f = d11.electrostatic_force[0]
    k_el = sp.diff(f, s["q_1"]).subs(s["q_1"], qs)
    expected = 2 * s["beta_w"] * gam**2 * s["V_w"] ** 2 / (1 - qs * gam) ** 3
    assert sp.simplify(k_el - expected) == 0
    # the denominator of printed 3.45, (1 - (psi(1) - e psi'(1)) q_s), is not the derived one
    gam_print = s["psi1_1"] - s["e_hat"] * s["dpsi1_1"]
    wrong = s["beta_w"] * gam * s["V_w"] ** 2 / (1 - gam_print * qs) ** 2
    assert sp.simplify(f.subs(s["q_1"], qs) - wrong) != 0


# ---------------------------------------------------------------------------------------------
# numerics
# ---------------------------------------------------------------------------------------------
def test_modal_quantities_closed_forms():
    psi_exprs = [X**2, X**3]
    phi_exprs = [X**2 - X**3 / 3]
    e_hat = 0.3
    qn = modal_quantities([_poly_shape(e) for e in psi_exprs],
                          [_poly_shape(e) for e in phi_exprs], e_hat, n_quad=40)
    psi1, psi2, phi1 = psi_exprs[0], psi_exprs[1], phi_exprs[0]
    exact = {f"{k}": v for k, v in _exact_quantities(psi1, phi1).items()}

    def integ(f):
        return sp.integrate(sp.expand(f), (X, 0, 1))

    exact.update({
        "Gamma_1_2": integ(psi1 * psi2),
        "Gamma_2_2": integ(psi2**2),
        "Gammap_1_2": integ(sp.diff(psi1, X) * sp.diff(psi2, X)),
        "Gammapp_1_2": integ(sp.diff(psi1, X, 2) * sp.diff(psi2, X, 2)),
        "Pi_2_1": integ(psi2 * phi1),
        "Pip_2_1": integ(sp.diff(psi2, X) * sp.diff(phi1, X)),
        "Xpsi_2": integ(X * psi2),
        "Dpsi_2": integ(sp.diff(psi2, X)),
        "psi1_2": 1,
        "dpsi1_2": 3,
        "gamma_1": 1 + e_hat * 2,
        "chi_1": sp.Rational(2, 3) + e_hat * 1,
    })
    assert exact["Gamma_1_1"] == sp.Rational(1, 5)
    assert exact["Gammapp_1_1"] == 4
    for key, val in exact.items():
        assert qn[key] == pytest.approx(float(val), rel=1e-12, abs=1e-14), key
    assert "Gamma_2_1" not in qn  # symmetric integrals are stored once (i <= j)
    assert set(derive_equations(1, 1).quantity_names) <= set(qn)


def _random_params(rng, d):
    par = {
        "alpha": rng.uniform(0.001, 0.05),
        "delta": rng.uniform(0.8, 1.3),
        "M_hat": rng.uniform(0.5, 3.0),
        "e_hat": rng.uniform(0.05, 0.4),
        "J_xi": rng.uniform(0.01, 0.1),
        "J_eta": rng.uniform(0.01, 0.1),
        "J_zeta": rng.uniform(0.01, 0.1),
        "r": rng.uniform(0.7, 1.4),
        "g_hat": 0.05,
        "beta_w": rng.uniform(0.0, 0.1),
        "beta_v": rng.uniform(0.0, 0.1),
    }
    for name in d.parameter_names:
        if name.startswith("c_"):
            par[name] = rng.uniform(0.0, 0.05)
    return par


def _shapes22():
    return ([_poly_shape(X**2), _poly_shape(X**3)],
            [_poly_shape(X**2 - X**3 / 3), _poly_shape(X**3 - X**2 / 2)])


def test_numeric_coefficients_match_symbolic(d22):
    rng = np.random.default_rng(1)
    par = _random_params(rng, d22)
    drive, sense = _shapes22()
    qn = modal_quantities(drive, sense, par["e_hat"])
    c = numeric_coefficients(d22, qn, par)
    s = d22.symbols
    omega = rng.normal(size=3)
    omega_dot = rng.normal(size=3)
    state = rng.normal(scale=0.05, size=12)
    vw, vv = 3.0, 2.0
    values = {s[k]: v for k, v in {**qn, **par}.items() if k in s}
    for sym, val in zip(d22.omega, omega, strict=True):
        values[sym] = val
    for sym, val in zip(d22.omega_dot, omega_dot, strict=True):
        values[sym] = val
    syms = d22.coordinates + d22.velocities + d22.accelerations
    values.update(dict(zip(syms, state, strict=True)))
    values.update({s["V_w"]: vw, s["V_v"]: vv})
    args = sorted(d22.residual.free_symbols, key=str)
    ref_fn = sp.lambdify(args, d22.residual, "numpy")
    ref = np.array(ref_fn(*[values[a] for a in args]), dtype=float).reshape(-1)
    sv, uv, av = state[:4], state[4:8], state[8:]
    num = (
        c["mass"] @ av
        + (c["damping"] + gyroscopic_matrix(c, omega)) @ uv
        + (stiffness_matrix(c, omega) + rate_accel_matrix(c, omega_dot)) @ sv
        - rate_force_vector(c, omega, omega_dot)
        - electrostatic_force_vector(c, sv, vw, vv)
    )
    np.testing.assert_allclose(num, ref, rtol=1e-10, atol=1e-10)
    assert set(c["rate_stiffness_terms"]) == set(OMEGA_PAIRS)
    assert c["gamma_drive"] == pytest.approx([qn["gamma_1"], qn["gamma_2"]])
    # without g_hat only the ĝ-scaled rate forces are available
    par_no_g = {k: v for k, v in par.items() if k != "g_hat"}
    c2 = numeric_coefficients(d22, qn, par_no_g)
    assert "rate_force_terms" not in c2
    for k, v in c["rate_force_terms"].items():
        np.testing.assert_allclose(v * par["g_hat"], c2["rate_force_terms_scaled"][k])
    with pytest.raises(KeyError):
        numeric_coefficients(d22, qn, {k: v for k, v in par.items() if k != "delta"})
    with pytest.raises(ValueError):
        numeric_coefficients(d22, {**qn, "e_hat": par["e_hat"] + 0.1}, par)


def test_jacobi_integral_conserved(d22):
    """Undamped, unforced, constant Omega: T2 - T0 + U is a first integral."""
    rng = np.random.default_rng(7)
    par = _random_params(rng, d22)
    par.update({k: 0.0 for k in par if k.startswith("c_")})
    drive, sense = _shapes22()
    qn = modal_quantities(drive, sense, par["e_hat"])
    c = numeric_coefficients(d22, qn, par)
    omega = np.array([0.35, -0.2, 0.25])
    s = d22.symbols
    m = c["mass"]
    g = gyroscopic_matrix(c, omega)
    k = stiffness_matrix(c, omega)
    f = rate_force_vector(c, omega, np.zeros(3))

    def rhs(_t, y):
        sv, uv = y[:4], y[4:]
        return np.concatenate([uv, np.linalg.solve(m, f - g @ uv - k @ sv)])

    values = {s[kk]: v for kk, v in {**qn, **par}.items() if kk in s}
    values.update(dict(zip(d22.omega, omega, strict=True)))
    jac = d22.kinetic_parts["T2"] - d22.kinetic_parts["T0"] + d22.potential
    state = d22.coordinates + d22.velocities
    consts = sorted(jac.free_symbols - set(state), key=str)
    h_fn = sp.lambdify(consts + list(state), jac, "numpy")
    const_vals = [values[c] for c in consts]

    def h(*y):
        return h_fn(*const_vals, *y)
    y0 = np.concatenate([rng.normal(scale=0.1, size=4), rng.normal(scale=0.1, size=4)])
    sol = solve_ivp(rhs, (0.0, 30.0), y0, method="DOP853", rtol=1e-10, atol=1e-12,
                    t_eval=np.linspace(0.0, 30.0, 400))
    assert sol.success
    hv = np.array([h(*sol.y[:, i]) for i in range(sol.y.shape[1])])
    scale = np.max(np.abs(hv)) + 1e-12
    assert np.max(np.abs(hv - hv[0])) / scale < 1e-7
    # the motion is non-trivial (the check would be vacuous otherwise)
    assert np.ptp(sol.y[0]) > 1e-2
    # the check is sensitive: a small symmetric (non-gyroscopic) velocity term breaks it
    g_bad = g + 1e-3 * np.eye(4)

    def rhs_bad(_t, y):
        sv, uv = y[:4], y[4:]
        return np.concatenate([uv, np.linalg.solve(m, f - g_bad @ uv - k @ sv)])

    bad = solve_ivp(rhs_bad, (0.0, 30.0), y0, method="DOP853", rtol=1e-10, atol=1e-12,
                    t_eval=np.linspace(0.0, 30.0, 400))
    hb = np.array([h(*bad.y[:, i]) for i in range(bad.y.shape[1])])
    assert np.max(np.abs(hb - hb[0])) / scale > 1e-5


def test_generated_code_cache_matches_derivation_and_recovers(tmp_path, monkeypatch):
    """The cached generated coefficient code gives the derivation's numbers; a corrupt cache
    file is regenerated instead of failing."""
    import numpy as np

    from beamgyro._core import codecache
    from beamgyro.rom import coefficients
    from beamgyro.rom import derive as d

    monkeypatch.setenv("BEAMGYRO_CACHE_DIR", str(tmp_path))
    # the shipped entries would answer first: this test is about the user cache
    monkeypatch.setattr(codecache, "SEED_DIRECTORY", tmp_path / "no-seeds")
    rng = np.random.default_rng(4)
    derived = d.derive_equations(1, 1)
    _, arg_names = d._numeric_function(derived)
    values = {n: float(rng.uniform(0.1, 2.0)) for n in arg_names}
    direct = d._numeric_function(derived)[0](values)
    for attempt in ("generate", "load", "corrupt"):
        coefficients.numeric_evaluator.cache_clear()
        if attempt == "corrupt":
            for f in tmp_path.glob("rom_coefficients_*.json"):
                f.write_text("this is not python")
        evaluate, names = coefficients.numeric_evaluator(1, 1)
        assert names == arg_names
        got = evaluate(values)
        for key, val in direct.items():
            np.testing.assert_allclose(got[key], val, rtol=1e-14, atol=1e-300)
        assert list(tmp_path.glob("rom_coefficients_1x1_*.json")), attempt
    coefficients.numeric_evaluator.cache_clear()
