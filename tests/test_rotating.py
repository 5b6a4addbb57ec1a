"""Verification of :mod:`beamgyro.rotating` (rotating-frame modes, FM rate sensing, tuning).

Independent references: our own numpy eigen-analysis of the first-order form of the
linearisation (from ``rom.linear_matrices``), closed forms of the 2-DOF gyroscope derived
below, invariants (Ω → −Ω), the exact DC-loaded eigenproblem of
:func:`beamgyro.natural_frequencies`, and unit conversions recomputed here from the device.

Linearised single-mode model (undamped), s = (q, p) e^{iω̂t̂}:

    det(K(Ω̂) − ω̂² M + i ω̂ Ω̂ G) = 0,  K(Ω̂) = diag(k_q − Ω̂² N_q, k_p − Ω̂² N_p),
    G = [[0, G_qp], [G_pq, 0]],  G_qp G_pq = −g²  (G_qp = r g, G_pq = −g/r)

    ⇒ m_q m_p ω̂⁴ − (m_q k_p(Ω̂) + m_p k_q(Ω̂) + g² Ω̂²) ω̂² + k_q(Ω̂) k_p(Ω̂) = 0.

For equal m, k, N (symmetric device) it factorises, (m ω̂² − k + Ω̂²N)² = g²Ω̂²ω̂², so
ω̂ = ±gΩ̂/(2m) + √((gΩ̂/2m)² + (k − Ω̂²N)/m) and the split is exactly gΩ̂/m. With
ω̂ = 2πκ f and Ω̂ = κ Ω[rad/s] = κ π Ω[°/s]/180 the split is  g Ω[°/s] / (360 m)  Hz.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamgyro import Device, DeviceError, natural_frequencies, static_deflection
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.rotating import (
    characteristic_polynomial,
    instability_band,
    modal_frequencies,
    rate_from_split,
    scale_factor,
    split_from_rate,
    tune_drive_dc,
    tune_sense_dc,
)

# ---------------------------------------------------------------------------------------------
# devices
# ---------------------------------------------------------------------------------------------
THESIS = Device.thesis()  # matched: V_w = 10.731 V, V_v = 3 V
MISMATCHED = THESIS.with_operation(drive_dc=3.0, sense_dc=3.0)
# square beam, body with width = thickness (J_ηη = J_ζζ), equal gaps and equal DC voltages
SYMMETRIC = THESIS.model_copy(update={
    "body": THESIS.body.model_dump() | {"width": 30e-6, "thickness": 30e-6}}).with_operation(
    drive_dc=5.0, sense_dc=5.0, rotation_rate=0.0)
TIP = THESIS.model_copy(update={"body": THESIS.body.model_dump() | {"model": "tip-point-mass"}})


def _kappa(dev: Device) -> float:
    """κ = √(m L⁴ / EI_w) [s], from the SI fields."""
    b = dev.beam
    m = dev.material.density * b.width * b.thickness
    ei = dev.material.youngs_modulus * b.width * b.thickness**3 / 12
    return math.sqrt(m * b.length**4 / ei)


def _rate_hat(dev: Device, deg_s: float) -> float:
    return _kappa(dev) * deg_s * math.pi / 180


def _hz(dev: Device, omega_hat: float) -> float:
    return omega_hat / (2 * math.pi * _kappa(dev))


_ROMS: dict[str, ReducedOrderModel] = {}


def _rom(name: str) -> ReducedOrderModel:
    if name not in _ROMS:
        dev = {"thesis": THESIS, "mismatched": MISMATCHED, "symmetric": SYMMETRIC,
               "tip": TIP, "tip-dc": TIP.with_operation(drive_dc=8.0, sense_dc=3.0)}[name]
        _ROMS[name] = ReducedOrderModel.from_device(dev)
    return _ROMS[name]


def _first_order_eigs(rom: ReducedOrderModel, rate_hat: float) -> np.ndarray:
    """Our own eigenvalues of ẋ = A x, x = (s, ṡ), from the undamped linear matrices."""
    m, g, k = rom.linear_matrices(rate_hat)
    n = m.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -rate_hat * np.linalg.solve(m, g)]])
    return np.linalg.eigvals(a)


def _modal(rom: ReducedOrderModel):
    """(m_q, m_p, G_qp, G_pq, K0 diagonal, N diagonal) from the ROM's linear matrices."""
    m, g, k0 = rom.linear_matrices(0.0)
    _, _, k1 = rom.linear_matrices(1.0)
    n = k0 - k1  # K(Ω̂) = K0 − Ω̂² N
    return m[0, 0], m[1, 1], g[0, 1], g[1, 0], np.diag(k0).copy(), np.diag(n).copy()


def _quartic_frequencies_hz(dev, mq, mp, gg, kq, kp, nq, np_, rate_hat):
    """Positive roots of m_q m_p ω⁴ − (m_q k_p + m_p k_q + g²Ω²) ω² + k_q k_p = 0 [Hz]."""
    kq, kp = kq - rate_hat**2 * nq, kp - rate_hat**2 * np_
    h4, h2, c = mq * mp, mq * kp + mp * kq + gg * rate_hat**2, kq * kp
    # ω₂² − ω₁² = √(h2² − 4 h4 c)/h4 with the discriminant written cancellation-free:
    disc = (mq * kp - mp * kq) ** 2 + gg * rate_hat**2 * (2 * (mq * kp + mp * kq)
                                                           + gg * rate_hat**2)
    root = math.sqrt(disc)
    w2_hi = (h2 + root) / (2 * h4)
    w2_lo = c / (h4 * w2_hi)  # product of the roots: no cancellation
    return _hz(dev, math.sqrt(w2_lo)), _hz(dev, math.sqrt(w2_hi))


# ---------------------------------------------------------------------------------------------
# gyroscopic invariants
# ---------------------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(["thesis", "mismatched", "tip-dc"]),
       rate=st.floats(0.0, 2e7))
def test_modal_frequencies_depend_on_rate_squared(name, rate):
    rom = _rom(name)
    plus, minus = modal_frequencies(rom, rate), modal_frequencies(rom, -rate)
    assert plus.stable == minus.stable
    assert minus.lower_hz == pytest.approx(plus.lower_hz, rel=1e-11, abs=1e-9)
    assert minus.upper_hz == pytest.approx(plus.upper_hz, rel=1e-11)
    # our own eigenvalues: λ(−Ω) = conj(λ(Ω)) up to ordering (real coefficients, Ω → −Ω is
    # the transpose of the skew G), so |Im| and |Re| spectra coincide
    rh = _rate_hat(rom.device, rate)
    lp, lm = _first_order_eigs(rom, rh), _first_order_eigs(rom, -rh)
    scale = np.max(np.abs(lp))
    assert np.allclose(np.sort(np.abs(lp.imag)), np.sort(np.abs(lm.imag)), atol=1e-11 * scale)
    assert np.allclose(np.sort(np.abs(lp.real)), np.sort(np.abs(lm.real)), atol=1e-11 * scale)


@pytest.mark.parametrize("rate", [0.0, 18.0, 3600.0])
def test_modal_frequencies_match_own_eigenvalues_and_inertial_shift(rate):
    rom = _rom("thesis")
    res = modal_frequencies(rom, rate)
    lam = _first_order_eigs(rom, _rate_hat(rom.device, rate))
    own = np.sort(lam.imag[lam.imag > 0])
    assert own.size == 2
    assert res.lower_hz == pytest.approx(_hz(rom.device, own[0]), rel=1e-12)
    assert res.upper_hz == pytest.approx(_hz(rom.device, own[-1]), rel=1e-12)
    assert res.stable and res.split_hz == pytest.approx(res.upper_hz - res.lower_hz)
    # eqs. 3.62-3.63: the inertial observer sees λ ± Ω (Ω in Hz = (°/s)/360)
    f_rate = rate / 360.0
    expected = sorted(abs(f + sgn * f_rate) for f in (res.lower_hz, res.upper_hz)
                      for sgn in (-1, 1))
    assert res.inertial_hz == pytest.approx(expected, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# symmetric device: exactly linear split
# ---------------------------------------------------------------------------------------------
def test_symmetric_device_is_symmetric():
    mq, mp, gqp, gpq, k0, n = _modal(_rom("symmetric"))
    assert mq == pytest.approx(mp, rel=1e-13)
    assert k0[0] == pytest.approx(k0[1], rel=1e-13) and n[0] == pytest.approx(n[1], rel=1e-13)
    assert gqp == pytest.approx(-gpq, rel=1e-13)  # equal gaps: skew


@pytest.mark.parametrize("rate", [0.1, 1.0, 10.0, 180.0, 1e4, 1e6])
def test_symmetric_split_is_linear_in_rate(rate):
    rom = _rom("symmetric")
    mq, mp, gqp, gpq, _, _ = _modal(rom)
    s1, s2 = split_from_rate(rom, rate), split_from_rate(rom, 2 * rate)
    assert s2 / s1 == pytest.approx(2.0, rel=1e-6)
    # split = g Ω̂ / m  ->  g Ω[°/s] / (360 m) Hz (module docstring); written via κ explicitly
    g = math.sqrt(-gqp * gpq)
    analytic = _hz(rom.device, g * _rate_hat(rom.device, rate) / math.sqrt(mq * mp))
    assert analytic == pytest.approx(g * rate / (360 * math.sqrt(mq * mp)), rel=1e-13)
    assert s1 == pytest.approx(analytic, rel=1e-6)
    assert split_from_rate(rom, 0.0) < 1e-9


# ---------------------------------------------------------------------------------------------
# point-mass limit vs the analytic 2-DOF gyroscope
# ---------------------------------------------------------------------------------------------
def _electrostatic_k(dev: Device, axis: str, volts: float, rom: ReducedOrderModel) -> float:
    """k_e = 2 β V² γ² / (1 − w_c)³ with w_c from the single-mode statics (own β)."""
    el, b = dev.electrodes, dev.beam
    ei = dev.material.youngs_modulus * b.width * b.thickness**3 / 12
    gap = el.drive_gap if axis == "drive" else el.sense_gap
    beta = el.permittivity * el.length * el.width * b.length**3 / (2 * ei * gap**3)
    shape = rom.drive_shapes[0] if axis == "drive" else rom.sense_shapes[0]
    fac = float(shape(1.0))  # tip mass: γ = ψ(1)
    wc = static_deflection(dev, axis, volts, dev.operation.rotation_rate_deg_s,
                           method="single-mode").center_deflection
    return 2 * beta * volts**2 * fac**2 / (1 - wc) ** 3


@settings(max_examples=25, deadline=None)
@given(rate=st.floats(0.0, 3e6))
def test_tip_point_mass_matches_two_dof_gyroscope_symmetric(rate):
    rom = _rom("tip")
    dev = rom.device.with_operation(drive_dc=0.0, sense_dc=0.0)
    rom = rom.with_operation(drive_dc=0.0, sense_dc=0.0)
    m, gqp, k, n = rom.mass[0, 0], rom.gyroscopic[0, 1], rom.stiffness[0, 0], (
        rom.stiffness - rom.rate_stiffness((1.0, 0.0, 0.0)))[0, 0]
    assert rom.mass[1, 1] == pytest.approx(m, rel=1e-13)
    rh = _rate_hat(dev, rate)
    half = gqp * rh / (2 * m)
    root = math.sqrt(half**2 + (k - rh**2 * n) / m)
    res = modal_frequencies(rom, rate)
    assert res.lower_hz == pytest.approx(_hz(dev, root - half), rel=1e-10)
    assert res.upper_hz == pytest.approx(_hz(dev, root + half), rel=1e-10)
    if rate > 1e6:  # the centrifugal N term is resolved (the test would see it missing)
        assert abs(_hz(dev, math.sqrt(half**2 + k / m) - half) / res.lower_hz - 1) > 1e-3


@settings(max_examples=25, deadline=None)
@given(rate=st.floats(0.0, 3e6))
def test_tip_point_mass_matches_two_dof_quartic_with_dc(rate):
    rom = _rom("tip-dc")
    dev = rom.device
    mq, mp, gqp, gpq = rom.mass[0, 0], rom.mass[1, 1], rom.gyroscopic[0, 1], rom.gyroscopic[1, 0]
    n = np.diag(rom.stiffness - rom.rate_stiffness((1.0, 0.0, 0.0)))
    kq = rom.stiffness[0, 0] - _electrostatic_k(dev, "drive", dev.operation.drive_dc, rom)
    kp = rom.stiffness[1, 1] - _electrostatic_k(dev, "sense", dev.operation.sense_dc, rom)
    lo, hi = _quartic_frequencies_hz(dev, mq, mp, -gqp * gpq, kq, kp, n[0], n[1],
                                     _rate_hat(dev, rate))
    res = modal_frequencies(rom, rate)
    assert res.lower_hz == pytest.approx(lo, rel=1e-10)
    assert res.upper_hz == pytest.approx(hi, rel=1e-10)


# ---------------------------------------------------------------------------------------------
# characteristic polynomial (eq. 3.54) vs the quadratic eigenvalue problem
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["thesis", "mismatched", "tip-dc"])
@pytest.mark.parametrize("rate", [0.0, 180.0, 36000.0, 3e6])
def test_characteristic_polynomial_roots_equal_qep_frequencies(name, rate):
    rom = _rom(name)
    cp = characteristic_polynomial(rom)
    rh = _rate_hat(rom.device, rate)
    w1sq, w2sq = cp.roots_squared(rh)
    res = modal_frequencies(rom, rate)
    assert _hz(rom.device, math.sqrt(w1sq.real)) == pytest.approx(res.lower_hz, rel=1e-9)
    assert _hz(rom.device, math.sqrt(w2sq.real)) == pytest.approx(res.upper_hz, rel=1e-9)
    # the roots annihilate our own determinant det(K − ω²M + iωΩ̂G)
    m, g, k = rom.linear_matrices(rh)
    for wsq in (w1sq, w2sq):
        w = math.sqrt(wsq.real)
        d = np.linalg.det(k - w**2 * m + 1j * w * rh * g)
        assert abs(d) < 1e-9 * abs(np.prod(np.diag(k)))
    # coefficients: h4 = det M, c(Ω̂) = det K(Ω̂)
    assert cp.h4 == pytest.approx(np.linalg.det(m), rel=1e-12)
    c = cp.c0 + cp.c2 * rh**2 + cp.c4 * rh**4
    assert c == pytest.approx(np.linalg.det(k), rel=1e-9, abs=1e-12 * abs(cp.c0))


# ---------------------------------------------------------------------------------------------
# FM: rate from split
# ---------------------------------------------------------------------------------------------
def _split_slope(rom: ReducedOrderModel, rate: float) -> float:
    """d split / dΩ [Hz per °/s] from split² = s0² + (kΩ)²: k² Ω / split."""
    k = scale_factor(rom).scale_factor_hz_per_deg_s
    return k**2 * rate / split_from_rate(rom, rate)


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(["thesis", "mismatched", "symmetric"]), rate=st.floats(1.0, 3e4))
def test_rate_from_split_inverts_split_from_rate(name, rate):
    """Ω → split → Ω to 1e-7 relative, up to the conditioning of the inverse.

    The split is a difference of two ~20 kHz eigenfrequencies, so it is known to ~1e-14 of the
    frequency at best. For the mismatched device (202 Hz mismatch) at 1 °/s the split moves by
    only 7.5e-8 Hz, so the rate is then determined to ~1e-3 °/s at best; the bound below adds
    that floor, 1e-14 f / (d split/dΩ), to the required 1e-7 relative.
    """
    rom = _rom(name)
    split = split_from_rate(rom, rate)
    back = rate_from_split(rom, split)
    f_mean = modal_frequencies(rom, rate).upper_hz
    floor = 1e-14 * f_mean / _split_slope(rom, rate)
    assert abs(back - rate) <= 1e-7 * rate + floor
    # the well-conditioned direction: the recovered rate reproduces the split
    assert split_from_rate(rom, back) == pytest.approx(split, rel=1e-12, abs=1e-13 * f_mean)


@pytest.mark.parametrize("split_hz", [0.0, 1e-5, 1e-4, 1e-3])
def test_rate_from_split_small_splits_on_symmetric_device(split_hz):
    """Matched device: split = kΩ exactly, so Ω = split/k also for tiny splits (and 0 → 0)."""
    rom = _rom("symmetric")
    mq, mp, gqp, gpq, _, _ = _modal(rom)
    k = math.sqrt(-gqp * gpq) / (360 * math.sqrt(mq * mp))
    assert rate_from_split(rom, split_hz) == pytest.approx(split_hz / k, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("rate", [0.01, 0.1])
def test_rate_from_split_small_rates_on_thesis_device(rate):
    rom = _rom("thesis")
    back = rate_from_split(rom, split_from_rate(rom, rate))
    floor = 1e-14 * modal_frequencies(rom, rate).upper_hz / _split_slope(rom, rate)
    assert abs(back - rate) <= 1e-7 * rate + floor


def test_split_below_mismatch_raises():
    rom = _rom("mismatched")
    mismatch = split_from_rate(rom, 0.0)
    # independent: the mismatch is the difference of the ROM's uncoupled frequencies
    fq, fp = rom.effective_frequencies_hz()
    assert mismatch == pytest.approx(abs(fq - fp), rel=1e-9)
    assert mismatch > 100.0
    for bad in (0.5 * mismatch, 0.0):
        with pytest.raises(DeviceError, match="split_hz"):
            rate_from_split(rom, bad)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(DeviceError, match="split_hz"):
            rate_from_split(rom, bad)


@pytest.mark.parametrize("name", ["mismatched", "thesis"])
def test_split_equal_to_mismatch_gives_zero_rate(name):
    """split(0) is a valid measurement (not below the mismatch): it must map to Ω ≈ 0.

    "≈": with split known to ~1e-14 f, a mismatch s0 resolves Ω only to
    √(2 s0 · 1e-14 f)/k, i.e. < 0.05 °/s for the 202 Hz mismatch.
    """
    rom = _rom(name)
    assert rate_from_split(rom, split_from_rate(rom, 0.0)) < 0.05


# ---------------------------------------------------------------------------------------------
# scale factor
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["thesis", "mismatched", "tip-dc"])
def test_scale_factor_law(name):
    rom = _rom(name)
    sf = scale_factor(rom)
    k = sf.scale_factor_hz_per_deg_s
    mismatch = split_from_rate(rom, 0.0)
    assert sf.mismatch_hz == pytest.approx(mismatch, rel=1e-12, abs=1e-12)
    for rate in (100.0, 300.0, 1000.0, 2000.0):
        split = split_from_rate(rom, rate)
        assert split**2 - mismatch**2 == pytest.approx((k * rate) ** 2, rel=1e-4)
    # our own small-rate expansion of s² = h2/h4 − 2√(c/h4) from the matrices:
    # k̂² = h22/h4 − c2/√(c0 h4), h22 = g² − (m_q N_p + m_p N_q), c2 = −(k_q N_p + k_p N_q)
    mq, mp, gqp, gpq, k0, n = _modal(rom)
    h4, c0 = mq * mp, k0[0] * k0[1]
    h22 = -gqp * gpq - (mq * n[1] + mp * n[0])
    c2 = -(k0[0] * n[1] + k0[1] * n[0])
    k_hat = math.sqrt(h22 / h4 - c2 / math.sqrt(c0 * h4))
    k_own = _hz(rom.device, k_hat * _rate_hat(rom.device, 1.0))
    assert k == pytest.approx(k_own, rel=1e-9)
    assert sf.split_at_1_deg_s_hz == pytest.approx(split_from_rate(rom, 1.0), rel=1e-12)


def test_scale_factor_of_symmetric_device_is_g_over_m():
    rom = _rom("symmetric")
    mq, mp, gqp, gpq, _, _ = _modal(rom)
    sf = scale_factor(rom)
    assert sf.scale_factor_hz_per_deg_s == pytest.approx(
        math.sqrt(-gqp * gpq) / (360 * math.sqrt(mq * mp)), rel=1e-9)
    assert sf.mismatch_hz < 1e-9


# ---------------------------------------------------------------------------------------------
# instability band (eqs. 3.60-3.61)
# ---------------------------------------------------------------------------------------------
def _max_real_scaled(rom, rate_deg_s):
    lam = _first_order_eigs(rom, _rate_hat(rom.device, rate_deg_s))
    return float(np.max(lam.real)) / float(np.max(np.abs(lam)))


@pytest.mark.parametrize("name", ["thesis", "mismatched", "tip-dc"])
def test_instability_band(name):
    rom = _rom(name)
    band = instability_band(rom)
    lo, hi = band.lower_rate_deg_s, band.upper_rate_deg_s
    assert lo is not None and 0 < lo < hi
    # edges: c(Ω̂) = k_q(Ω̂) k_p(Ω̂) = 0 (diagonal K) -> Ω̂² = k_i/N_i, from the matrices
    _, _, _, _, k0, n = _modal(rom)
    edges = sorted(math.sqrt(k0[i] / n[i]) / _kappa(rom.device) * 180 / math.pi
                   for i in range(2))
    assert lo == pytest.approx(edges[0], rel=1e-6)
    assert hi == pytest.approx(edges[1], rel=1e-6)
    m, g, k = rom.linear_matrices(_rate_hat(rom.device, lo))
    assert abs(np.linalg.det(k)) < 1e-6 * abs(k0[0] * k0[1])
    # inside: a positive real eigenvalue (divergence); outside: none
    for frac in (0.02, 0.5, 0.98):
        rate = lo + frac * (hi - lo)
        lam = _first_order_eigs(rom, _rate_hat(rom.device, rate))
        real = lam[np.abs(lam.imag) <= 1e-12 * np.max(np.abs(lam))].real
        assert real.size and np.max(real) > 1e-6 * np.max(np.abs(lam)), rate
        assert not modal_frequencies(rom, rate).stable
    for rate in (180.0, 0.99 * lo, 1.01 * hi, 2 * hi):
        assert _max_real_scaled(rom, rate) < 1e-9, rate
        assert modal_frequencies(rom, rate).stable


def test_reported_band_of_symmetric_device_is_a_real_instability():
    """Equal axes: c(Ω̂) = (k − Ω̂²N)² ≥ 0, so there is no divergence band (eq. 3.60 never
    holds); gyroscopic coupling keeps the system stable through k = 0. A band, if reported,
    must contain a positive real eigenvalue."""
    rom = _rom("symmetric")
    band = instability_band(rom)
    if band.lower_rate_deg_s is None:
        assert band.upper_rate_deg_s is None
        return
    mid = 0.5 * (band.lower_rate_deg_s + band.upper_rate_deg_s)
    assert _max_real_scaled(rom, mid) > 1e-9, band


# ---------------------------------------------------------------------------------------------
# DC tuning
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sense_dc", [3.0, 12.0])
def test_tune_drive_dc_matches_exact_frequencies(sense_dc):
    res = tune_drive_dc(THESIS, sense_dc)
    assert res.sense_dc_v == sense_dc
    f_w = natural_frequencies(THESIS, "drive", 1, res.drive_dc_v).frequencies_hz[0]
    f_v = natural_frequencies(THESIS, "sense", 1, sense_dc).frequencies_hz[0]
    assert abs(f_w - f_v) < 1e-6
    assert res.frequency_hz == pytest.approx(f_v, abs=1e-6)
    if sense_dc == 3.0:  # thesis' matched operating point (§4.4.1): 10.731 V
        assert res.drive_dc_v == pytest.approx(10.731, abs=1e-3)
    # inverse problem
    back = tune_sense_dc(THESIS, res.drive_dc_v)
    assert back.sense_dc_v == pytest.approx(sense_dc, abs=1e-8)
    assert back.drive_dc_v == res.drive_dc_v


def test_tuning_infeasible_requests_raise():
    # the drive axis is the stiffer one (it needs the larger DC to match): the sense axis
    # cannot be raised to the unloaded drive frequency
    f_w0 = natural_frequencies(THESIS, "drive", 1, 0.0).frequencies_hz[0]
    f_v0 = natural_frequencies(THESIS, "sense", 1, 0.0).frequencies_hz[0]
    assert f_w0 > f_v0
    with pytest.raises(DeviceError, match="drive_dc"):
        tune_sense_dc(THESIS, 0.0)
    for bad in (-1.0, 41.0, float("nan")):  # static pull-in is 40.765 V
        with pytest.raises(DeviceError, match="sense_dc"):
            tune_drive_dc(THESIS, bad)
