"""Tests of the exact eigenproblem (modes.py) against independent references.

References: textbook clamped-free roots, the classic tip-mass frequency equation, and a
Rayleigh-Ritz solution written here from the kinetic and potential *energies* (thesis eqs. 2.39,
2.43, 2.51, 2.52), which does not use the boundary conditions at all.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import chebyshev as C
from numpy.polynomial import legendre as Leg
from scipy import integrate
from scipy.linalg import eigh
from scipy.optimize import brentq

from beamgyro.device import Device, DeviceError
from beamgyro.structure.groups import nondimensionalize
from beamgyro.structure.modes import ModeShape, axis_eigenproblem, natural_frequencies

# ----------------------------------------------------------------------------------------
# hand-computed groups of the reference device (SI -> nondimensional)
# ----------------------------------------------------------------------------------------
L, A_W, B_T = 400e-6, 10e-6, 10e-6
LX, LY, LZ = 80e-6, 150e-6, 10e-6
RHO, E169, EPS = 2330.0, 169e9, 8.85e-12
AREA, GAP = 80e-6 * 10e-6, 2e-6
M_LEN = RHO * A_W * B_T
EI = E169 * A_W * B_T**3 / 12.0
MASS = RHO * LX * LY * LZ
KAPPA = math.sqrt(12.0 * RHO * L**4 / (E169 * B_T**2))
HAND = {
    "alpha": B_T**2 / (12 * L**2),
    "mass": MASS / (M_LEN * L),
    "ecc": 0.5 * LX / L,
    "j_eta": MASS * (LX**2 + LZ**2) / 12 / (M_LEN * L**3),
    "j_zeta": MASS * (LX**2 + LY**2) / 12 / (M_LEN * L**3),
    "beta": EPS * AREA * L**3 / (2 * EI * GAP**3),
}


def hand_axis(axis: str) -> dict:
    """(s, j_B, Ĵ, M̂, ê) of the thesis device, Δ = 1."""
    return {
        "s": 1.0,
        "jb": HAND["alpha"],
        "jm": HAND["j_eta"] if axis == "drive" else HAND["j_zeta"],
        "mass": HAND["mass"],
        "ecc": HAND["ecc"],
    }


def hand_electrostatic_stiffness(voltage: float, s: float = 1.0) -> float:
    """k̂ = 2βV²/(1-u)³ at the stable root of u(1-u)² = C β V², C = (1+3ê+3ê²)/(3s)."""
    e = HAND["ecc"]
    comp = (1 + 3 * e + 3 * e * e) / (3 * s)
    load = comp * HAND["beta"] * voltage**2
    u = brentq(lambda x: x * (1 - x) ** 2 - load, 0.0, 1.0 / 3.0, xtol=1e-16, rtol=1e-15)
    return 2 * HAND["beta"] * voltage**2 / (1 - u) ** 3


def hand_pull_in() -> float:
    e = HAND["ecc"]
    k = 3 * EI / (L**3 * (1 + 3 * e + 3 * e * e))
    return math.sqrt(8 * k * GAP**3 / (27 * EPS * AREA))


# ----------------------------------------------------------------------------------------
# Rayleigh-Ritz from the energies
# ----------------------------------------------------------------------------------------
def _ritz_basis(n: int, x: np.ndarray) -> list[np.ndarray]:
    """ψ_k = x² P_k(2x-1) (shifted Legendre; span = x²..x^(n+1)) and derivatives 0..2."""
    rows = [np.empty((n, x.size)) for _ in range(3)]
    for k in range(n):
        p = Leg.Legendre.basis(k, domain=[0.0, 1.0])
        p0, p1, p2 = p(x), p.deriv(1)(x), p.deriv(2)(x)
        rows[0][k] = x**2 * p0
        rows[1][k] = 2 * x * p0 + x**2 * p1
        rows[2][k] = 2 * p0 + 4 * x * p1 + x**2 * p2
    return rows


def ritz_frequencies(s, jb, jm, mass, ecc, k_e=0.0, n=12) -> np.ndarray:
    """ω̂ from T = ½∫(ẇ² + j_B ẇ'²) + ½M̂ ẇ_c² + ½Ĵ ẇ'(1)², V = ½ s∫w''² − ½ k̂ w_c²."""
    xg, wg = Leg.leggauss(40)
    xg, wg = 0.5 * (xg + 1), 0.5 * wg
    b0, b1, b2 = _ritz_basis(n, xg)
    e0, e1, _ = _ritz_basis(n, np.array([1.0]))
    psi1, dpsi1 = e0[:, 0], e1[:, 0]
    pc = psi1 + ecc * dpsi1
    mm = (b0 * wg) @ b0.T + jb * (b1 * wg) @ b1.T + mass * np.outer(pc, pc) \
        + jm * np.outer(dpsi1, dpsi1)
    kk = s * (b2 * wg) @ b2.T - k_e * np.outer(pc, pc)
    lam = eigh(kk, mm, eigvals_only=True)
    return np.sqrt(lam)


def _ritz_from_groups(groups, ax, k_e=0.0, n=12):
    return ritz_frequencies(ax.stiffness, ax.rotary_inertia, ax.body_inertia,
                            groups.mass_ratio, groups.eccentricity, k_e, n)


# ----------------------------------------------------------------------------------------
# devices
# ----------------------------------------------------------------------------------------
def _data() -> dict:
    return Device.thesis().model_dump()


def bare_beam() -> Device:
    data = _data()
    data.pop("body")
    return Device(**data)


def point_mass_device(model: str, mass_ratio: float, body_length: float = 80e-6) -> Device:
    data = _data()
    data["body"]["model"] = model
    data["body"]["length"] = body_length
    data["body"]["mass"] = mass_ratio * M_LEN * L
    return Device(**data)


def euler_bernoulli(dev: Device):
    """Groups with the section rotary inertia removed (α → 0)."""
    return dataclasses.replace(nondimensionalize(dev), alpha=0.0)


# ----------------------------------------------------------------------------------------
# analytic limits
# ----------------------------------------------------------------------------------------
CLAMPED_FREE_ROOTS = (1.87510407, 4.69409113, 7.85475744)


def test_bare_clamped_free_beam():
    g = euler_bernoulli(bare_beam())
    assert (g.mass_ratio, g.eccentricity, g.j_eta, g.j_zeta) == (0.0, 0.0, 0.0, 0.0)
    for axis in ("drive", "sense"):
        omegas, _ = axis_eigenproblem(g, g.axis(axis), 0.0, count=3)
        lam = np.sqrt(omegas)
        assert lam[0] == pytest.approx(CLAMPED_FREE_ROOTS[0], abs=1e-7)
        assert lam[1] == pytest.approx(CLAMPED_FREE_ROOTS[1], abs=1e-7)
        assert lam[2] == pytest.approx(CLAMPED_FREE_ROOTS[2], abs=1e-7)
    # cross-check the table values: 1 + cos λ cosh λ = 0
    for lam in CLAMPED_FREE_ROOTS:
        assert abs(1 + math.cos(lam) * math.cosh(lam)) < 1e-6 * math.cosh(lam)


def test_bare_beam_frequency_in_hz():
    """f₁ = λ₁² / (2π κ) with κ² = 12 ρ L⁴/(E b²) (Euler-Bernoulli; α lowers it slightly)."""
    dev = bare_beam()
    res = natural_frequencies(dev, "drive", count=2, dc_voltage=0.0)
    f_eb = CLAMPED_FREE_ROOTS[0] ** 2 / (2 * math.pi * KAPPA)
    assert res.success
    assert res.frequencies_hz[0] < f_eb
    assert res.frequencies_hz[0] == pytest.approx(f_eb, rel=1e-3)


def tip_mass_equation(lam: float, mhat: float) -> float:
    """Classic clamped-free beam with a tip point mass, scaled by 1/cosh λ."""
    c, ch, s, sh = math.cos(lam), math.cosh(lam), math.sin(lam), math.sinh(lam)
    return (1 + c * ch + mhat * lam * (c * sh - s * ch)) / ch


def tip_mass_root(mhat: float) -> float:
    return brentq(lambda z: tip_mass_equation(z, mhat), 0.3, CLAMPED_FREE_ROOTS[0],
                  xtol=1e-15, rtol=1e-15)


def test_tip_point_mass_unit_ratio():
    dev = point_mass_device("tip-point-mass", 1.0)
    g = euler_bernoulli(dev)
    assert g.mass_ratio == pytest.approx(1.0, rel=1e-12)
    assert g.eccentricity == 0.0 and g.j_eta == 0.0
    omegas, _ = axis_eigenproblem(g, g.axis("drive"), 0.0, count=1)
    assert round(omegas[0], 4) == pytest.approx(1.5573, abs=1e-12)
    assert omegas[0] == pytest.approx(tip_mass_root(1.0) ** 2, rel=1e-9)


@pytest.mark.parametrize("mhat", [0.1, 0.5, 2.0, 5.0, 20.0])
def test_tip_point_mass_frequency_equation(mhat):
    g = euler_bernoulli(point_mass_device("tip-point-mass", mhat))
    for axis in ("drive", "sense"):
        omegas, _ = axis_eigenproblem(g, g.axis(axis), 0.0, count=1)
        assert omegas[0] == pytest.approx(tip_mass_root(mhat) ** 2, rel=1e-9)


# ----------------------------------------------------------------------------------------
# Rayleigh-Ritz from the energies (validates the natural boundary conditions)
# ----------------------------------------------------------------------------------------
def test_ritz_reproduces_textbook_values():
    """Sanity check of the test's own Ritz solver."""
    lam = np.sqrt(ritz_frequencies(1.0, 0.0, 0.0, 0.0, 0.0))
    assert lam[0] == pytest.approx(CLAMPED_FREE_ROOTS[0], abs=1e-8)
    assert lam[1] == pytest.approx(CLAMPED_FREE_ROOTS[1], abs=1e-7)
    tip = ritz_frequencies(1.0, 0.0, 0.0, 1.0, 0.0)
    assert tip[0] == pytest.approx(tip_mass_root(1.0) ** 2, rel=1e-10)


@pytest.mark.parametrize("axis", ["drive", "sense"])
@pytest.mark.parametrize("voltage", [0.0, 3.0, 10.731, 35.0])
def test_exact_modes_match_energy_ritz(axis, voltage):
    dev = Device.thesis()
    p = hand_axis(axis)
    k_e = hand_electrostatic_stiffness(voltage) if voltage else 0.0
    ritz = ritz_frequencies(p["s"], p["jb"], p["jm"], p["mass"], p["ecc"], k_e)
    res = natural_frequencies(dev, axis, count=3, dc_voltage=voltage)
    assert res.success
    assert res.electrostatic_stiffness == pytest.approx(k_e, rel=1e-9, abs=1e-15)
    assert res.omega_hat[0] == pytest.approx(ritz[0], rel=1e-6)
    assert res.omega_hat[1] == pytest.approx(ritz[1], rel=1e-5)
    assert res.omega_hat[2] == pytest.approx(ritz[2], rel=1e-4)
    # Ritz is an upper bound (minimax), so the exact values may not exceed it
    assert np.all(res.omega_hat[:3] <= ritz[:3] * (1 + 1e-12))
    # Hz through the hand-computed time scale
    assert res.frequencies_hz[0] == pytest.approx(ritz[0] / (2 * math.pi * KAPPA), rel=1e-6)


@settings(max_examples=20, deadline=None)
@given(
    mass=st.floats(0.0, 10.0),
    ecc=st.floats(0.0, 0.5),
    jm=st.floats(0.0, 0.1),
    jb=st.floats(0.0, 1e-3),
    s=st.floats(0.5, 2.0),
    kfrac=st.floats(0.0, 0.9),
)
def test_axis_eigenproblem_matches_ritz_random_parameters(mass, ecc, jm, jb, s, kfrac):
    g0 = nondimensionalize(Device.thesis())
    g = dataclasses.replace(g0, mass_ratio=mass, eccentricity=ecc)
    ax = dataclasses.replace(g.axis("drive"), stiffness=s, rotary_inertia=jb, body_inertia=jm)
    # electrostatic stiffness as a fraction of the static centre stiffness 3s/(1+3ê+3ê²)
    k_e = kfrac * 3 * s / (1 + 3 * ecc + 3 * ecc**2)
    omegas, _ = axis_eigenproblem(g, ax, k_e, count=2)
    ritz = ritz_frequencies(s, jb, jm, mass, ecc, k_e)
    assert omegas[0] == pytest.approx(ritz[0], rel=1e-6)
    assert omegas[1] == pytest.approx(ritz[1], rel=1e-5)


# ----------------------------------------------------------------------------------------
# mode shapes
# ----------------------------------------------------------------------------------------
def _shapes(axis="drive", voltage=0.0, count=3):
    res = natural_frequencies(Device.thesis(), axis, count=count, dc_voltage=voltage)
    return res, hand_axis(axis)


@pytest.mark.parametrize("axis,voltage", [("drive", 0.0), ("sense", 0.0), ("drive", 10.731)])
def test_mode_shapes_satisfy_field_equation_and_clamp(axis, voltage):
    res, p = _shapes(axis, voltage)
    x = np.linspace(0.02, 0.98, 49)
    for omega, shape in zip(res.omega_hat, res.mode_shapes, strict=True):
        assert isinstance(shape, ModeShape)
        w2 = omega**2
        d = [shape(x, k) for k in range(5)]
        resid = p["s"] * d[4] + p["jb"] * w2 * d[2] - w2 * d[0]
        scale = p["s"] * np.max(np.abs(d[4])) + w2 * np.max(np.abs(d[0]))
        assert np.max(np.abs(resid)) < 1e-9 * scale
        assert abs(shape(0.0)) < 1e-12 * np.max(np.abs(d[0]))
        assert abs(shape(0.0, 1)) < 1e-12 * np.max(np.abs(d[1]))


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_mode_shape_derivatives_match_chebyshev_interpolant(axis):
    """Derivatives from a Chebyshev interpolant of ψ values only (independent of derivative=)."""
    res, p = _shapes(axis)
    deg = 26
    nodes = 0.5 * (1 - np.cos(np.pi * (np.arange(deg + 1) + 0.5) / (deg + 1)))
    x = np.linspace(0.1, 0.9, 17)
    for omega, shape in zip(res.omega_hat, res.mode_shapes, strict=True):
        coef = C.chebfit(2 * nodes - 1, shape(nodes), deg)
        for k in range(1, 5):
            ck = C.chebder(coef, k) * 2.0**k  # d/dx = 2 d/dt for t = 2x - 1
            cheb = C.chebval(2 * x - 1, ck)
            exact = shape(x, k)
            assert np.max(np.abs(cheb - exact)) < 1e-5 * np.max(np.abs(exact)), (omega, k)
        # field equation from the interpolant alone
        w2 = omega**2
        d4 = C.chebval(2 * x - 1, C.chebder(coef, 4) * 16.0)
        d2 = C.chebval(2 * x - 1, C.chebder(coef, 2) * 4.0)
        resid = p["s"] * d4 + p["jb"] * w2 * d2 - w2 * shape(x)
        assert np.max(np.abs(resid)) < 1e-4 * w2 * np.max(np.abs(shape(x)))


@pytest.mark.parametrize("axis,voltage", [("drive", 0.0), ("sense", 3.0)])
def test_mode_shapes_normalised_and_signed(axis, voltage):
    res, p = _shapes(axis, voltage)
    for shape in res.mode_shapes:
        norm, _ = integrate.quad(lambda z, f=shape: float(f(z)) ** 2, 0.0, 1.0,
                                 epsabs=1e-13, epsrel=1e-12, limit=200)
        assert norm == pytest.approx(1.0, rel=1e-9)
        c = float(shape(1.0)) + p["ecc"] * float(shape(1.0, 1))
        assert shape.center_value == pytest.approx(c, rel=1e-12)
        assert shape.center_value > 0
        # scalar and array calls agree
        assert float(shape(0.3)) == pytest.approx(float(shape(np.array([0.3]))[0]), rel=1e-14)


def _energy_products(f, g, p, k_e):
    """Mass and stiffness bilinear forms of the energies for two shapes."""
    xq, wq = Leg.leggauss(64)  # own rule (the library uses 240 points)
    xq, wq = 0.5 * (xq + 1), 0.5 * wq

    def quad(k):
        return float(np.sum(wq * f(xq, k) * g(xq, k)))

    fc = float(f(1.0)) + p["ecc"] * float(f(1.0, 1))
    gc = float(g(1.0)) + p["ecc"] * float(g(1.0, 1))
    mass = (quad(0) + p["jb"] * quad(1) + p["mass"] * fc * gc
            + p["jm"] * float(f(1.0, 1)) * float(g(1.0, 1)))
    stiff = p["s"] * quad(2) - k_e * fc * gc
    return mass, stiff


@pytest.mark.parametrize("axis,voltage", [("drive", 0.0), ("sense", 10.731)])
def test_mode_shapes_rayleigh_quotient_and_orthogonality(axis, voltage):
    """Exact eigenfunctions make the energy Rayleigh quotient stationary at ω̂² and are
    orthogonal in the kinetic-energy inner product (only true with the right natural BCs)."""
    res, p = _shapes(axis, voltage)
    k_e = res.electrostatic_stiffness
    shapes = res.mode_shapes
    for i, f in enumerate(shapes):
        m_ii, k_ii = _energy_products(f, f, p, k_e)
        assert k_ii / m_ii == pytest.approx(res.omega_hat[i] ** 2, rel=1e-8)
        for g in shapes[i + 1:]:
            m_ij, k_ij = _energy_products(f, g, p, k_e)
            assert abs(m_ij) < 1e-8 * m_ii
            assert abs(k_ij) < 1e-8 * k_ii


# ----------------------------------------------------------------------------------------
# directions
# ----------------------------------------------------------------------------------------
def test_body_rotary_inertia_lowers_first_frequency():
    g = nondimensionalize(Device.thesis())
    prev = math.inf
    for j in (0.0, 0.005, 0.01, 0.05, 0.2):
        gj = dataclasses.replace(g, j_eta=j)
        omega = axis_eigenproblem(gj, gj.axis("drive"), 0.0, count=1)[0][0]
        assert omega < prev
        prev = omega
    # end to end: the rigid body has lower frequencies than the eccentric point mass
    data = _data()
    data["body"]["model"] = "eccentric-point-mass"
    point = Device(**data)
    for axis in ("drive", "sense"):
        rigid = natural_frequencies(Device.thesis(), axis, 1).frequencies_hz[0]
        assert rigid < natural_frequencies(point, axis, 1).frequencies_hz[0]


def test_eccentricity_lowers_first_frequency_of_point_mass():
    prev = math.inf
    for length in (1e-9, 20e-6, 80e-6, 160e-6, 400e-6):  # ê = length / (2L)
        dev = point_mass_device("eccentric-point-mass", 3.0, body_length=length)
        assert nondimensionalize(dev).eccentricity == pytest.approx(length / (2 * L))
        f = natural_frequencies(dev, "drive", 1).frequencies_hz[0]
        assert f < prev
        prev = f


def test_section_rotary_inertia_lowers_frequencies():
    dev = Device.thesis()
    g = nondimensionalize(dev)
    with_alpha = axis_eigenproblem(g, g.axis("drive"), 0.0, 3)[0]
    no_alpha = axis_eigenproblem(dataclasses.replace(g, alpha=0.0),
                                 dataclasses.replace(g, alpha=0.0).axis("drive"), 0.0, 3)[0]
    assert np.all(with_alpha < no_alpha)


# ----------------------------------------------------------------------------------------
# DC loading
# ----------------------------------------------------------------------------------------
@settings(max_examples=20, deadline=None)
@given(
    axis=st.sampled_from(["drive", "sense"]),
    r1=st.floats(0.0, 0.998),
    dr=st.floats(1e-3, 0.5),
)
def test_dc_loaded_frequency_decreases_with_voltage(axis, r1, dr):
    vp = hand_pull_in()
    r2 = min(r1 + dr, 0.999)
    dev = Device.thesis()
    f1 = natural_frequencies(dev, axis, count=1, dc_voltage=r1 * vp)
    f2 = natural_frequencies(dev, axis, count=1, dc_voltage=r2 * vp)
    assert f1.success and f2.success
    assert f2.frequencies_hz[0] < f1.frequencies_hz[0]
    assert f2.static_center_deflection > f1.static_center_deflection


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_dc_frequency_vanishes_at_pull_in(axis):
    dev = Device.thesis()
    vp = hand_pull_in()
    f0 = natural_frequencies(dev, axis, 1, 0.0).frequencies_hz[0]
    near = natural_frequencies(dev, axis, 1, vp * (1 - 1e-6))
    assert near.success
    assert 0 < near.frequencies_hz[0] < 0.05 * f0
    beyond = natural_frequencies(dev, axis, 1, vp * 1.001)
    assert beyond.success is False
    assert beyond.frequencies_hz.size == 0
    assert "pull-in" in beyond.message


@pytest.mark.parametrize("axis", ["drive", "sense"])
def test_no_stable_modes_reported_at_pull_in(axis):
    """Docstring: success is False at or beyond static pull-in. At V = V_P the first frequency
    is zero; reporting the second mode as the first one is wrong."""
    dev = Device.thesis()
    f0 = natural_frequencies(dev, axis, 1, 0.0).frequencies_hz[0]
    vp = hand_pull_in()
    res = natural_frequencies(dev, axis, 1, vp)
    assert (not res.success) or res.frequencies_hz[0] < 0.05 * f0, res.frequencies_hz


def test_operating_dc_voltage_default():
    dev = Device.thesis()
    res = natural_frequencies(dev, "drive", 1, dc_voltage=None)
    assert res.dc_voltage_v == pytest.approx(10.731)
    assert res.electrostatic_stiffness == pytest.approx(hand_electrostatic_stiffness(10.731),
                                                        rel=1e-9)
    res = natural_frequencies(dev, "sense", 1, dc_voltage=None)
    assert res.dc_voltage_v == pytest.approx(3.0)


def test_bad_arguments_raise_device_error():
    dev = Device.thesis()
    with pytest.raises(ValueError, match="axis") as exc:  # an enum in the CLI: code error
        natural_frequencies(dev, "lateral")
    assert not isinstance(exc.value, DeviceError)
    with pytest.raises(DeviceError, match="dc_voltage"):
        natural_frequencies(dev, "drive", dc_voltage=-1.0)
    with pytest.raises(DeviceError, match="dc_voltage"):
        natural_frequencies(dev, "drive", dc_voltage=float("nan"))
    with pytest.raises(DeviceError, match="count"):
        natural_frequencies(dev, "drive", count=0)


def test_result_to_dict():
    res = natural_frequencies(Device.thesis(), "drive", 2, 0.0)
    d = res.to_dict()
    assert d["axis"] == "drive" and d["success"] is True
    assert d["frequencies_hz"] == [float(f) for f in res.frequencies_hz]
    assert json.loads(json.dumps(d)) == d


def test_frequency_vs_dc_tracking_equals_the_full_scan():
    """Fig. 3.2 tracks the first root from the previous voltage; the full determinant scan of
    ``axis_eigenproblem`` at each voltage must give the same frequencies."""
    from beamgyro.structure.equilibrium import equilibrium_deflections, static_structure
    from beamgyro.structure.groups import nondimensionalize
    from beamgyro.structure.modes import axis_eigenproblem, electrostatic_stiffness, frequency_vs_dc

    dev = Device.thesis()
    for axis in ("drive", "sense"):
        curve = frequency_vs_dc(dev, axis, points=25)
        g = nondimensionalize(dev)
        ax = g.axis(axis)
        st = static_structure(g, ax, 0.0)
        ref = []
        for v in curve.voltage_v:
            wc, _ = equilibrium_deflections(st.compliance * ax.beta, float(v))
            om, _ = axis_eigenproblem(g, ax, electrostatic_stiffness(ax.beta, float(v), wc), 1)
            ref.append(g.hz_from_nondim(om[0]))
        # the last point sits 1e-9 below pull-in, where the root is ill-conditioned
        np.testing.assert_allclose(curve.frequency_hz[:-1], ref[:-1], rtol=1e-12)
        np.testing.assert_allclose(curve.frequency_hz[-1], ref[-1], rtol=1e-8)
        assert np.all(np.diff(curve.frequency_hz) < 0)
