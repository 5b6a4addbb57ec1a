"""Tests of the nondimensional groups (model.py) against hand computations in SI."""

from __future__ import annotations

import copy
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamgyro.device import Device, DeviceError
from beamgyro.structure.groups import (
    check_axis,
    deg_s_from_rad_s,
    nondimensionalize,
    rad_s_from_deg_s,
)

# Reference device by hand (SI): Table 3.1 + text, the reading that reproduces the tables.
L, A_W, B_T = 400e-6, 10e-6, 10e-6  # beam length, width a (y), thickness b (z)
LX, LY, LZ = 80e-6, 150e-6, 10e-6  # body
RHO, E169, EPS = 2330.0, 169e9, 8.85e-12
H_EL, L_EL, GAP = 10e-6, 80e-6, 2e-6


def hand_groups(L=L, a=A_W, b=B_T, lx=LX, ly=LY, lz=LZ, rho=RHO, E=E169, eps=EPS,
                h=H_EL, le=L_EL, gw=GAP, gv=GAP):
    m = rho * a * b  # mass per length
    ei = E * a * b**3 / 12.0
    mass = rho * lx * ly * lz
    mL = m * L
    return {
        "kappa": math.sqrt(12.0 * rho * L**4 / (E * b**2)),
        "alpha": b**2 / (12.0 * L**2),
        "delta": a / b,
        "mass_ratio": mass / mL,
        "eccentricity": 0.5 * lx / L,
        "j_xi": mass * (ly**2 + lz**2) / 12.0 / (mL * L**2),
        "j_eta": mass * (lx**2 + lz**2) / 12.0 / (mL * L**2),
        "j_zeta": mass * (lx**2 + ly**2) / 12.0 / (mL * L**2),
        "beta_drive": eps * le * h * L**3 / (2.0 * ei * gw**3),
        "beta_sense": eps * le * h * L**3 / (2.0 * ei * gv**3),
        "gap_ratio": gv / gw,
        "beam_mass": mL,
        "drive_stiffness_scale": ei / L**3,
    }


def test_thesis_groups_simple_values():
    g = nondimensionalize(Device.thesis())
    # body 80 x 150 x 10 um = 3 x beam 400 x 10 x 10 um (same density)
    assert g.mass_ratio == pytest.approx(3.0, rel=1e-12)
    assert g.eccentricity == pytest.approx(0.1, rel=1e-12)
    assert g.delta == pytest.approx(1.0, rel=1e-12)
    assert g.alpha == pytest.approx(10.0**2 / (12.0 * 400.0**2), rel=1e-12)
    assert g.gap_ratio == pytest.approx(1.0, rel=1e-12)
    # box inertias, in um: M̂ (lx² + lz²) / (12 L²) etc.
    assert g.j_eta == pytest.approx(3.0 * (80.0**2 + 10.0**2) / (12.0 * 400.0**2), rel=1e-12)
    assert g.j_zeta == pytest.approx(3.0 * (80.0**2 + 150.0**2) / (12.0 * 400.0**2), rel=1e-12)
    assert g.j_xi == pytest.approx(3.0 * (150.0**2 + 10.0**2) / (12.0 * 400.0**2), rel=1e-12)


@pytest.mark.parametrize("printed", [False, True], ids=["thesis", "as-printed"])
def test_thesis_groups_against_si_hand_computation(printed):
    if printed:
        dev = Device.thesis_as_printed()
        ref = hand_groups(E=160e9, eps=8.854e-12, le=40e-6)
    else:
        dev = Device.thesis()
        ref = hand_groups()
    g = nondimensionalize(dev)
    for key, val in ref.items():
        assert getattr(g, key) == pytest.approx(val, rel=1e-12), key
    # numbers worked out on paper: κ² = 12·2330·(4e-4)⁴ / (169e9·1e-10)
    if not printed:
        assert g.kappa**2 == pytest.approx(12 * 2330 * 2.56e-14 / 16.9, rel=1e-12)
        # β = ε A L³ / (2 EI g³), EI = 169e9 · 1e-5 · 1e-15 / 12
        ei = 169e9 * 1e-20 / 12
        assert g.beta_drive == pytest.approx(8.85e-12 * 8e-10 * 6.4e-11 / (2 * ei * 8e-18),
                                             rel=1e-12)


def test_beta_equals_nu_e_over_delta_for_thesis_electrode():
    """With A = e h and a = Δ b, β_w = ν ê / Δ with ν = 6 ε h L⁴ / (E b⁴ g³) (eq. 2.66)."""
    dev = Device.thesis_as_printed()
    g = nondimensionalize(dev)
    nu = 6 * 8.854e-12 * H_EL * L**4 / (160e9 * B_T**4 * GAP**3)
    assert g.beta_drive == pytest.approx(nu * g.eccentricity / g.delta, rel=1e-12)


def _custom_device(a=14e-6, b=10e-6, gw=2e-6, gv=3e-6) -> Device:
    data = Device.thesis().model_dump()
    data["beam"]["width"] = a
    data["beam"]["thickness"] = b
    data["electrodes"]["drive_gap"] = gw
    data["electrodes"]["sense_gap"] = gv
    return Device(**data)


def test_axis_parameters_non_square_beam():
    a, b, gw, gv = 14e-6, 10e-6, 2e-6, 3e-6
    dev = _custom_device(a, b, gw, gv)
    g = nondimensionalize(dev)
    ref = hand_groups(a=a, b=b, gw=gw, gv=gv)
    for key, val in ref.items():
        assert getattr(g, key) == pytest.approx(val, rel=1e-12), key
    d = g.axis("drive")
    s = g.axis("sense")
    delta = a / b
    # bending stiffness E b a³/12 relative to E a b³/12
    assert d.stiffness == pytest.approx(1.0)
    assert s.stiffness == pytest.approx(delta**2, rel=1e-12)
    # section rotary inertias: J_Bηη/(m L²) = b²/(12L²), J_Bζζ/(m L²) = a²/(12L²)
    assert d.rotary_inertia == pytest.approx(b**2 / (12 * L**2), rel=1e-12)
    assert s.rotary_inertia == pytest.approx(a**2 / (12 * L**2), rel=1e-12)
    assert d.beam_spin_inertia == pytest.approx(b**2 / (12 * L**2), rel=1e-12)
    assert s.beam_spin_inertia == pytest.approx(a**2 / (12 * L**2), rel=1e-12)
    # body: drive rotates about η, sense about ζ
    assert d.body_inertia == pytest.approx(ref["j_eta"], rel=1e-12)
    assert s.body_inertia == pytest.approx(ref["j_zeta"], rel=1e-12)
    assert d.spin_inertia_difference == pytest.approx(ref["j_xi"] - ref["j_zeta"], rel=1e-12)
    assert s.spin_inertia_difference == pytest.approx(ref["j_xi"] - ref["j_eta"], rel=1e-12)
    # β of each axis uses its own gap; both per EI_w
    assert d.beta / s.beta == pytest.approx((gv / gw) ** 3, rel=1e-12)
    assert d.gap == gw and s.gap == gv
    op = dev.operation
    assert d.dc_voltage == op.drive_dc and s.dc_voltage == op.sense_dc
    assert d.ac_voltage == op.drive_ac and s.ac_voltage == 0.0
    assert d.quality_factor == op.quality_factor_drive
    assert s.quality_factor == op.quality_factor_sense


def test_point_mass_models_groups():
    data = Device.thesis().model_dump()
    data["body"]["model"] = "eccentric-point-mass"
    g = nondimensionalize(Device(**data))
    assert (g.j_xi, g.j_eta, g.j_zeta) == (0.0, 0.0, 0.0)
    assert g.eccentricity == pytest.approx(0.1, rel=1e-12)
    assert g.mass_ratio == pytest.approx(3.0, rel=1e-12)
    data["body"]["model"] = "tip-point-mass"
    data["body"]["mass"] = 2330.0 * 10e-6 * 10e-6 * 400e-6
    g = nondimensionalize(Device(**data))
    assert g.eccentricity == 0.0
    assert g.mass_ratio == pytest.approx(1.0, rel=1e-12)
    bare = copy.deepcopy(data)
    bare.pop("body")
    g = nondimensionalize(Device(**bare))
    assert g.mass_ratio == 0.0 and g.eccentricity == 0.0 and g.j_eta == 0.0


def test_bad_axis_is_a_programming_error():
    """The CLI offers only drive/sense, so a bad axis comes from code: ValueError, not
    DeviceError (which is for user input)."""
    g = nondimensionalize(Device.thesis())
    for bad in ("x", "Drive", "", "z"):
        for call in (g.axis, check_axis):
            with pytest.raises(ValueError, match="axis") as exc:
                call(bad)
            assert not isinstance(exc.value, DeviceError)


@settings(max_examples=30, deadline=None)
@given(f=st.floats(1e-3, 1e9), rate=st.floats(-1e7, 1e7))
def test_conversions_round_trip(f, rate):
    g = nondimensionalize(Device.thesis())
    kappa = math.sqrt(12.0 * RHO * L**4 / (E169 * B_T**2))
    w_hat = g.nondim_from_hz(f)
    assert w_hat == pytest.approx(2 * math.pi * f * kappa, rel=1e-12)
    assert g.hz_from_nondim(w_hat) == pytest.approx(f, rel=1e-12)
    r_hat = g.rate_hat_from_deg_s(rate)
    assert r_hat == pytest.approx(kappa * rate * math.pi / 180.0, rel=1e-12, abs=1e-300)
    assert g.rate_deg_s_from_hat(r_hat) == pytest.approx(rate, rel=1e-12, abs=1e-300)
    assert g.seconds_from_nondim(2.0) == pytest.approx(2.0 * kappa, rel=1e-12)
    assert rad_s_from_deg_s(rate) == pytest.approx(rate * math.pi / 180.0, rel=1e-14,
                                                   abs=1e-300)
    assert deg_s_from_rad_s(rad_s_from_deg_s(rate)) == pytest.approx(rate, rel=1e-14,
                                                                     abs=1e-300)
