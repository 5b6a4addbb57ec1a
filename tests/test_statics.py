"""Tests of statics (static deflection, pull-in, contact limit) against independent references.

References: the tip-loaded cantilever with a rigid extension derived here with sympy (from the
boundary conditions *and* from the static potential), the lumped parallel-plate pull-in in SI,
and, with rotation, a Rayleigh-Ritz minimisation of the static potential in the rotating frame
(energies 2.39, 2.43, 2.51) plus a solve_bvp solution of the stationary field problem.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import legendre as Leg
from scipy.integrate import solve_bvp

from beamgyro.device import Device, DeviceError
from beamgyro.statics import (
    check_operating_point,
    contact_limit,
    pull_in,
    static_curve,
    static_deflection,
    structure_compliance,
)
from beamgyro.structure.equilibrium import static_structure
from beamgyro.structure.groups import nondimensionalize

# ----------------------------------------------------------------------------------------
# hand-computed SI data of the reference device
# ----------------------------------------------------------------------------------------
L, A_W, B_T = 400e-6, 10e-6, 10e-6
LX, LY, LZ = 80e-6, 150e-6, 10e-6
RHO, E169, EPS = 2330.0, 169e9, 8.85e-12
AREA, GAP = 80e-6 * 10e-6, 2e-6
ECC = 0.5 * LX / L  # ê = 0.1
KAPPA = math.sqrt(12.0 * RHO * L**4 / (E169 * B_T**2))


def ei_axis(axis: str, a: float = A_W, b: float = B_T, E: float = E169) -> float:
    """Bending stiffness of the axis: drive bends in z (E a b³/12), sense in y (E b a³/12)."""
    return E * a * b**3 / 12 if axis == "drive" else E * b * a**3 / 12


def beta_si(gap: float = GAP, a: float = A_W, b: float = B_T) -> float:
    """β = ε A L³/(2 EI_w g³) (both axes are scaled by the drive stiffness EI_w)."""
    return EPS * AREA * L**3 / (2 * ei_axis("drive", a, b) * gap**3)


def lumped_pull_in(axis: str = "drive", gap: float = GAP, a: float = A_W, e: float = ECC):
    """Rigid plate on a spring: V = sqrt(8 k g³/(27 ε A)), k = 3EI/(L³ (1+3ê+3ê²))."""
    k = 3 * ei_axis(axis, a) / (L**3 * (1 + 3 * e + 3 * e * e))
    return math.sqrt(8 * k * gap**3 / (27 * EPS * AREA))


def closed_compliance(e: float = ECC, s: float = 1.0) -> float:
    return (1 + 3 * e + 3 * e * e) / (3 * s)


def device(**changes) -> Device:
    data = Device.thesis().model_dump()
    for dotted, val in changes.items():
        sec, key = dotted.split("__")
        data[sec][key] = val
    return Device(**data)


# ----------------------------------------------------------------------------------------
# closed form at Ω = 0, derived here
# ----------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def cantilever_closed_form():
    """Cubic w = c3 x² + c4 x³ under a force F at distance ê beyond the tip.

    Returns sympy expressions (C, tip ratio, w(1)/F, w'(1)/F) and the shape per unit force.
    """
    x, e, s, F = sp.symbols("x e s F", positive=True)
    c3, c4 = sp.symbols("c3 c4")
    w = c3 * x**2 + c4 * x**3
    # (a) natural boundary conditions: s w''(1) = ê F (moment), s w'''(1) = -F (shear)
    sol_bc = sp.solve([s * w.diff(x, 2).subs(x, 1) - e * F, s * w.diff(x, 3).subs(x, 1) + F],
                      [c3, c4], dict=True)[0]
    # (b) stationary static potential Π = ½ s ∫ w''² − F w_c
    wc_expr = (w + e * w.diff(x)).subs(x, 1)
    pot = sp.Rational(1, 2) * s * sp.integrate(w.diff(x, 2) ** 2, (x, 0, 1)) - F * wc_expr
    sol_en = sp.solve([pot.diff(c3), pot.diff(c4)], [c3, c4], dict=True)[0]
    assert sp.simplify(sol_bc[c3] - sol_en[c3]) == 0
    assert sp.simplify(sol_bc[c4] - sol_en[c4]) == 0
    ws = w.subs(sol_bc)
    wc = sp.simplify((ws + e * ws.diff(x)).subs(x, 1))
    tip = sp.simplify((ws + 2 * e * ws.diff(x)).subs(x, 1))
    comp = sp.simplify(wc / F)
    ratio = sp.simplify(tip / wc)
    w1 = sp.simplify(ws.subs(x, 1) / F)
    dw1 = sp.simplify(ws.diff(x).subs(x, 1) / F)
    shape = sp.lambdify((x, e, s), sp.simplify(ws / F), "numpy")
    return (e, s), comp, ratio, w1, dw1, shape


def test_closed_form_derivation():
    (e, s), comp, ratio, w1, dw1, _ = cantilever_closed_form()
    assert sp.simplify(comp - (1 + 3 * e + 3 * e**2) / (3 * s)) == 0
    assert sp.simplify(ratio - (2 + 9 * e + 12 * e**2) / (2 * (1 + 3 * e + 3 * e**2))) == 0
    # classic tip force + moment ê F: w(1) = F/3 + êF/2, w'(1) = F/2 + êF
    assert sp.simplify(w1 - (sp.Rational(1, 3) + e / 2) / s) == 0
    assert sp.simplify(dw1 - (sp.Rational(1, 2) + e) / s) == 0


@pytest.mark.parametrize("a", [10e-6, 14e-6])
def test_compliance_closed_form_both_axes(a):
    (e, s), comp, *_ = cantilever_closed_form()
    dev = device(beam__width=a)
    delta = a / B_T
    for axis, stiff in (("drive", 1.0), ("sense", delta**2)):
        ref = float(comp.subs({e: ECC, s: stiff}))
        assert structure_compliance(dev, axis, 0.0, "exact") == pytest.approx(ref, rel=1e-12)
        st_ = static_structure(nondimensionalize(dev), nondimensionalize(dev).axis(axis))
        assert st_.compliance == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("ecc_len", [1e-9, 40e-6, 80e-6, 200e-6])
def test_static_shape_is_the_cubic(ecc_len):
    *_, shape = cantilever_closed_form()
    data = Device.thesis().model_dump()
    data["body"]["model"] = "eccentric-point-mass"
    data["body"]["length"] = ecc_len
    g = nondimensionalize(Device(**data))
    st_ = static_structure(g, g.axis("drive"))
    x = np.linspace(0.0, 1.0, 11)
    ref = shape(x, ecc_len / (2 * L), 1.0)
    assert np.allclose(st_.shape(x), ref, rtol=1e-10, atol=1e-13)
    w1 = (1 / 3 + g.eccentricity / 2)
    assert st_.beam_end_ratio == pytest.approx(w1 / closed_compliance(g.eccentricity), rel=1e-10)


@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("frac", [0.3, 0.8, 0.99])
def test_deflections_match_beam_theory(axis, frac):
    dev = Device.thesis()
    volts = frac * lumped_pull_in(axis)
    res = static_deflection(dev, axis, volts)
    assert res.stable and res.success
    u = res.center_deflection
    force = beta_si() * volts**2 / (1 - u) ** 2  # nondimensional force at the centre
    w1 = force * (1 / 3 + ECC / 2)
    dw1 = force * (1 / 2 + ECC)
    assert res.beam_end_deflection == pytest.approx(w1, rel=1e-9)
    assert res.tip_deflection == pytest.approx(w1 + 2 * ECC * dw1, rel=1e-9)
    assert u == pytest.approx(w1 + ECC * dw1, rel=1e-9)


# ----------------------------------------------------------------------------------------
# pull-in and the two branches
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("a", [10e-6, 14e-6])
@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_lumped_parallel_plate_pull_in(axis, a):
    dev = device(beam__width=a)
    p = pull_in(dev, axis, 0.0, method="exact")
    assert p.voltage_v == pytest.approx(lumped_pull_in(axis, a=a), rel=1e-10)
    assert p.center_deflection == pytest.approx(1 / 3, rel=1e-14)
    assert p.axis == axis and p.method == "exact"


def test_pull_in_voltage_by_hand():
    """k = 3·(169e9·1e-20/12)/((4e-4)³·1.33); V² = 8 k (2e-6)³ / (27 · 8.85e-12 · 8e-10)."""
    k = 3 * (169e9 * 1e-20 / 12) / (6.4e-11 * 1.33)
    v = math.sqrt(8 * k * 8e-18 / (27 * 8.85e-12 * 8e-10))
    assert pull_in(Device.thesis(), "drive").voltage_v == pytest.approx(v, rel=1e-10)


@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("frac", [0.05, 0.3, 0.6, 0.9, 0.999])
def test_force_balance_on_both_branches(axis, frac):
    dev = Device.thesis()
    comp, beta = closed_compliance(), beta_si()
    volts = frac * lumped_pull_in(axis)
    res = static_deflection(dev, axis, volts)
    stable, unstable = res.center_deflection, res.unstable_center_deflection
    for u in (stable, unstable):
        assert u / comp == pytest.approx(beta * volts**2 / (1 - u) ** 2, rel=1e-9)
    assert 0 < stable < 1 / 3 < unstable < 1
    # stability: the net stiffness 1/C − 2βV²/(1−u)³ is positive only on the stable branch
    assert 1 / comp - 2 * beta * volts**2 / (1 - stable) ** 3 > 0
    assert 1 / comp - 2 * beta * volts**2 / (1 - unstable) ** 3 < 0


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_branches_meet_at_pull_in(axis):
    dev = Device.thesis()
    vp = lumped_pull_in(axis)
    gaps = []
    for d in (1e-2, 1e-4, 1e-6, 1e-8):
        res = static_deflection(dev, axis, vp * (1 - d))
        assert res.stable
        assert res.center_deflection < 1 / 3 < res.unstable_center_deflection
        gaps.append(res.unstable_center_deflection - res.center_deflection)
        # local expansion: u± = 1/3 ± sqrt(8d/27)
        assert gaps[-1] == pytest.approx(2 * math.sqrt(8 * d / 27), rel=0.05)
    assert gaps == sorted(gaps, reverse=True)


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_static_curve(axis):
    dev = Device.thesis()
    curve = static_curve(dev, axis, points=60)
    vp = lumped_pull_in(axis)
    assert curve.pull_in_v == pytest.approx(vp, rel=1e-10)
    assert curve.voltage_v[0] == 0.0 and curve.voltage_v[-1] == pytest.approx(vp, rel=1e-12)
    assert np.all(np.diff(curve.voltage_v) > 0)
    assert curve.stable[0] == pytest.approx(0.0, abs=1e-15)
    assert curve.unstable[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(curve.stable) > 0)
    assert np.all(np.diff(curve.unstable) < 0)
    assert np.all(curve.stable[:-1] < 1 / 3) and np.all(curve.unstable[:-1] > 1 / 3)
    assert curve.stable[-1] == pytest.approx(1 / 3) and curve.unstable[-1] == pytest.approx(1 / 3)
    comp, beta = closed_compliance(), beta_si()
    v = curve.voltage_v[1:-1]
    for u in (curve.stable[1:-1], curve.unstable[1:-1]):
        assert np.allclose(u * (1 - u) ** 2, comp * beta * v**2, rtol=1e-9, atol=0)
    assert curve.contact.to_dict() == contact_limit(dev, axis).to_dict()  # results: by value


# ----------------------------------------------------------------------------------------
# exact vs single mode
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("rate", [0.0, 1e6])
def test_single_mode_agrees_with_exact(axis, rate):
    dev = Device.thesis()
    exact = pull_in(dev, axis, rate, "exact").voltage_v
    single = pull_in(dev, axis, rate, "single-mode").voltage_v
    assert single == pytest.approx(exact, rel=1e-3)
    # the exact compliance maximises (γ·q)²/(qᵀKq): one assumed mode is stiffer
    assert single >= exact * (1 - 1e-12)
    assert structure_compliance(dev, axis, rate, "single-mode") <= structure_compliance(
        dev, axis, rate, "exact") * (1 + 1e-12)
    volts = 0.8 * exact
    a = static_deflection(dev, axis, volts, rate, "exact")
    b = static_deflection(dev, axis, volts, rate, "single-mode")
    assert b.center_deflection == pytest.approx(a.center_deflection, rel=5e-3)
    assert b.unstable_center_deflection == pytest.approx(a.unstable_center_deflection, rel=5e-3)
    assert b.center_deflection <= a.center_deflection * (1 + 1e-12)


# ----------------------------------------------------------------------------------------
# with rotation: independent stationary solutions
# ----------------------------------------------------------------------------------------
def _axis_params(axis: str) -> dict:
    m_len = RHO * A_W * B_T
    mass = RHO * LX * LY * LZ
    jn = 1.0 / (m_len * L**3)
    j_xi = mass * (LY**2 + LZ**2) / 12 * jn
    j_eta = mass * (LX**2 + LZ**2) / 12 * jn
    j_zeta = mass * (LX**2 + LY**2) / 12 * jn
    return {
        "s": 1.0,
        "jb": B_T**2 / (12 * L**2) if axis == "drive" else A_W**2 / (12 * L**2),
        "mass": mass / (m_len * L),
        "ecc": ECC,
        # coefficient of ½Ω̂² w'(1)² in the rotating-frame potential (from eq. 2.43)
        "dj": (j_xi - j_zeta) if axis == "drive" else (j_xi - j_eta),
    }


def ritz_compliance(axis: str, rate_hat: float, n: int = 12) -> float:
    """Minimise Π = ½ s∫w''² − ½Ω̂²(∫w² − j_B∫w'² + M̂ w_c² − ΔĴ w'(1)²) − w_c over
    x²·P_k(2x−1); returns w_c (compliance per unit force)."""
    p = _axis_params(axis)
    xg, wg = Leg.leggauss(40)
    xg, wg = 0.5 * (xg + 1), 0.5 * wg

    def basis(x):
        rows = [np.empty((n, x.size)) for _ in range(3)]
        for k in range(n):
            q = Leg.Legendre.basis(k, domain=[0.0, 1.0])
            q0, q1, q2 = q(x), q.deriv(1)(x), q.deriv(2)(x)
            rows[0][k] = x**2 * q0
            rows[1][k] = 2 * x * q0 + x**2 * q1
            rows[2][k] = 2 * q0 + 4 * x * q1 + x**2 * q2
        return rows

    b0, b1, b2 = basis(xg)
    e0, e1, _ = basis(np.array([1.0]))
    d1 = e1[:, 0]
    c = e0[:, 0] + p["ecc"] * d1
    w2 = rate_hat**2
    k_eff = p["s"] * (b2 * wg) @ b2.T - w2 * (
        (b0 * wg) @ b0.T - p["jb"] * (b1 * wg) @ b1.T + p["mass"] * np.outer(c, c)
        - p["dj"] * np.outer(d1, d1)
    )
    return float(c @ np.linalg.solve(k_eff, c))


def bvp_compliance(axis: str, rate_hat: float) -> float:
    """solve_bvp of s w'''' − j_B Ω̂² w'' − Ω̂² w = 0 with the module-docstring end conditions."""
    p = _axis_params(axis)
    s, jb, mass, e, dj = p["s"], p["jb"], p["mass"], p["ecc"], p["dj"]
    w2 = rate_hat**2

    def rhs(x, y):
        return np.vstack([y[1], y[2], y[3], (jb * w2 * y[2] + w2 * y[0]) / s])

    def bc(ya, yb):
        wc = yb[0] + e * yb[1]
        return np.array([
            ya[0], ya[1],
            s * yb[2] - e * mass * w2 * wc + dj * w2 * yb[1] - e,
            s * yb[3] - jb * w2 * yb[1] + mass * w2 * wc + 1.0,
        ])

    x = np.linspace(0, 1, 41)
    y0 = np.vstack([x**2 / 2, x, np.ones_like(x), np.zeros_like(x)])
    sol = solve_bvp(rhs, bc, x, y0, tol=1e-10, max_nodes=20000)
    assert sol.success, sol.message
    return float(sol.sol(1.0)[0] + e * sol.sol(1.0)[1])


def test_ritz_compliance_at_rest_is_closed_form():
    """Sanity check of the test's own Ritz solver."""
    assert ritz_compliance("drive", 0.0) == pytest.approx(closed_compliance(), rel=1e-12)
    assert bvp_compliance("drive", 0.0) == pytest.approx(closed_compliance(), rel=1e-7)


@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("rate_deg_s", [1e5, 3e6, 6e6])
def test_compliance_with_rotation_two_methods(axis, rate_deg_s):
    dev = Device.thesis()
    rate_hat = KAPPA * math.radians(rate_deg_s)
    ref = ritz_compliance(axis, rate_hat)
    got = structure_compliance(dev, axis, rate_deg_s, "exact")
    assert got == pytest.approx(ref, rel=1e-8)
    assert got == pytest.approx(bvp_compliance(axis, rate_hat), rel=1e-6)
    if rate_deg_s >= 3e6:  # the effect is visible
        assert got > 1.15 * closed_compliance()
    vp = pull_in(dev, axis, rate_deg_s, "exact").voltage_v
    assert vp == pytest.approx(math.sqrt(4 / (27 * ref * beta_si())), rel=1e-8)


@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("method", ["exact", "single-mode"])
def test_pull_in_decreases_with_rate(axis, method):
    dev = Device.thesis()
    volts = [pull_in(dev, axis, r, method).voltage_v for r in (0.0, 1e4, 1e5, 1e6, 3e6, 5e6)]
    assert np.all(np.diff(volts) < 0)
    # symmetric in the sign of the rate
    assert pull_in(dev, axis, -3e6, method).voltage_v == pytest.approx(volts[4], rel=1e-12)


def test_pull_in_statically_unstable_rate_raises():
    with pytest.raises(DeviceError, match="rate_deg_s"):
        pull_in(Device.thesis(), "drive", 1e7)


# ----------------------------------------------------------------------------------------
# gap scaling
# ----------------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(axis=st.sampled_from(["drive", "sense"]), scale=st.floats(0.3, 3.0),
       rate=st.sampled_from([0.0, 1e6]))
def test_pull_in_scales_with_gap_to_the_three_halves(axis, scale, rate):
    key = "electrodes__drive_gap" if axis == "drive" else "electrodes__sense_gap"
    base = pull_in(Device.thesis(), axis, rate).voltage_v
    scaled = pull_in(device(**{key: GAP * scale}), axis, rate).voltage_v
    assert scaled / base == pytest.approx(scale**1.5, rel=1e-12)
    if scale > 1 + 1e-9:
        assert scaled > base
    elif scale < 1 - 1e-9:
        assert scaled < base
    # the other axis does not care
    other = "sense" if axis == "drive" else "drive"
    assert pull_in(device(**{key: GAP * scale}), other).voltage_v == pytest.approx(
        pull_in(Device.thesis(), other).voltage_v, rel=1e-14)


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_single_mode_pull_in_scales_with_gap(axis):
    key = "electrodes__drive_gap" if axis == "drive" else "electrodes__sense_gap"
    base = pull_in(Device.thesis(), axis, 0.0, "single-mode").voltage_v
    for scale in (0.5, 2.0):
        scaled = pull_in(device(**{key: GAP * scale}), axis, 0.0, "single-mode").voltage_v
        assert scaled / base == pytest.approx(scale**1.5, rel=1e-12)


# ----------------------------------------------------------------------------------------
# contact limit
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_contact_limit_closed_form(axis):
    (e, s), _, ratio, *_ = cantilever_closed_form()
    r = float(ratio.subs({e: ECC, s: 1.0}))
    e_ = ECC
    assert r == pytest.approx((2 + 9 * e_ + 12 * e_**2) / (2 * (1 + 3 * e_ + 3 * e_**2)),
                              rel=1e-14)
    dev = Device.thesis()
    g = nondimensionalize(dev)
    assert static_structure(g, g.axis(axis)).tip_ratio == pytest.approx(r, rel=1e-12)
    lim = contact_limit(dev, axis)
    u = 1 / r  # centre deflection when the far end of the body touches
    assert lim.center_deflection == pytest.approx(u, rel=1e-12)
    volts = math.sqrt(u * (1 - u) ** 2 / (closed_compliance() * beta_si()))
    assert lim.voltage_v == pytest.approx(volts, rel=1e-10)
    # the contact point lies beyond 1/3: it is reached on the unstable branch
    assert u > 1 / 3
    res = static_deflection(dev, axis, volts)
    assert res.unstable_center_deflection == pytest.approx(u, rel=1e-9)
    assert res.tip_deflection == pytest.approx(res.center_deflection * r, rel=1e-12)


def test_contact_limit_tip_point_mass_is_full_gap():
    data = Device.thesis().model_dump()
    data["body"]["model"] = "tip-point-mass"
    lim = contact_limit(Device(**data), "drive")
    assert lim.center_deflection == pytest.approx(1.0, rel=1e-12)
    assert lim.voltage_v == pytest.approx(0.0, abs=1e-6)


# ----------------------------------------------------------------------------------------
# beyond pull-in, bad arguments
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("method", ["exact", "single-mode"])
def test_beyond_pull_in_returns_nan(axis, method):
    dev = Device.thesis()
    res = static_deflection(dev, axis, 1.01 * lumped_pull_in(axis), method=method)
    assert res.stable is False
    for val in (res.center_deflection, res.unstable_center_deflection, res.tip_deflection,
                res.beam_end_deflection):
        assert math.isnan(val)
    assert "pull-in" in res.message
    d = res.to_dict()
    assert d["stable"] is False


def test_operating_point_default_and_check():
    dev = Device.thesis()
    res = static_deflection(dev, "drive")
    assert res.dc_voltage_v == pytest.approx(10.731)
    check_operating_point(dev)
    with pytest.raises(DeviceError, match="operation.drive_dc"):
        check_operating_point(dev.with_operation(drive_dc=45.0))
    with pytest.raises(DeviceError, match="operation.sense_dc"):
        check_operating_point(dev.with_operation(sense_dc=41.0))


def test_bad_method_and_axis_are_programming_errors():
    """method/axis are enums in the CLI: a bad one comes from code (ValueError, not
    DeviceError); bad numbers are user input (DeviceError)."""
    dev = Device.thesis()
    with pytest.raises(ValueError, match="method"):
        static_deflection(dev, "drive", 1.0, method="fem")
    with pytest.raises(ValueError, match="method"):
        pull_in(dev, "drive", method="Exact")
    with pytest.raises(ValueError, match="method"):
        structure_compliance(dev, "drive", method="")
    with pytest.raises(ValueError, match="method"):
        static_curve(dev, "drive", method="single_mode")
    for fn in (static_deflection, pull_in, structure_compliance, static_curve, contact_limit):
        with pytest.raises(ValueError, match="axis") as exc:
            fn(dev, "lateral")
        assert type(exc.value) is ValueError
    with pytest.raises(ValueError, match="method") as exc:
        pull_in(dev, "drive", method="fem")
    assert type(exc.value) is ValueError
    with pytest.raises(DeviceError, match="dc_voltage"):
        static_deflection(dev, "drive", -1.0)
    with pytest.raises(DeviceError, match="rate_deg_s"):
        static_deflection(dev, "drive", 1.0, rate_deg_s=float("nan"))


def test_single_mode_uses_unloaded_mode_not_the_operating_dc():
    """The single-mode compliance does not depend on the device's DC operating point."""
    dev = Device.thesis()
    a = structure_compliance(dev, "drive", 0.0, "single-mode")
    b = structure_compliance(dev.with_operation(drive_dc=30.0), "drive", 0.0, "single-mode")
    assert a == pytest.approx(b, rel=1e-13)
