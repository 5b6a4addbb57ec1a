"""Rate and quadrature separated in every noise path (issue 22, item 3).

A coupling stiffness ζ_k (``[imperfections] stiffness_coupling``) drives the sense axis in phase
with the drive *displacement* (quadrature); the Coriolis force is in phase with the drive
*velocity* (rate). Only the latter is signal: every ARW (linear analysis, slow flow, full ROM
about its periodic orbit, simulation) must be the rate channel's and independent of ζ_k.

Independent reference: the Brownian ARW of a 2-DOF (drive, sense) resonator, derived here from
the fluctuation-dissipation theorem in the ROM's modal coordinates (below); and the same
quantity computed at ζ_k = 0. Tolerance of the ζ_k independence: 1e-3, which bounds the real
O((ζ_k Q)²) = 1e-4 back-action of the quadrature motion on the drive (designer, ζ_k = 1e-5).
"""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import pytest
from conftest import DEVICE_DIR, other_device

from beamgyro.noise import (
    BOLTZMANN,
    LinearGyroscope,
    linear_mtn,
    nonlinear_mtn,
    periodic_orbit_noise,
    simulate_noise,
)
from beamgyro.rom.build import rom_at

ZETA_K = (1e-6, 1e-5)
DEVICES = ("designer", "lowq_rect")
T = 298.15


@cache
def _rom(name: str, zeta_k: float):
    dev = other_device(name)
    if zeta_k:
        dev = dev.model_copy(update={"imperfections": {"stiffness_coupling": zeta_k}})
    return rom_at(dev)


def _brownian_arw(rom, vac: float) -> float:
    """ARW [°/√h] of a 2-DOF resonator driven at its drive resonance, sense noise only.

    Sense: M_p p̈ + C_p ṗ + K_p p = −G_pq Ω q̇ + f_n, the thermal force with one-sided PSD
    4 θ_p C_pp κ per Hz (fluctuation-dissipation in the ROM's time unit κ, θ_p = k_B T/E₀,
    E₀ = EI_w g_v²/L³). Coriolis signal and noise pass the same sense filter, so the
    one-sided rate-noise density is ρ = √(2 · 4 θ_p C_pp κ)/(abs(G_pq) ω abs(X_q)) / κ and the
    ARW N = ρ/√2. Drive at resonance: abs(X_q) = f_q/(C_qq ω), f_q = 2 V_DC V_AC ∂f_el/∂V².
    For a point mass (G = 2m, C = m ω_s/Q) this is N = √(4 k_B T ω_s/(Q_s m))/(2 ω x_d).
    """
    r0 = rom.with_operation(check=False, rotation_rate=0.0)
    e0 = r0.groups.drive_stiffness_scale * r0.device.electrodes.sense_gap ** 2
    theta_p = BOLTZMANN * T / e0
    kappa = r0.groups.kappa
    omega = r0.groups.nondim_from_hz(r0.effective_frequencies_hz()[0])
    s0 = r0.static_equilibrium_cached
    f_q = abs(2.0 * r0.drive_dc * vac * float(r0.electrostatic_force(s0, 1.0, 0.0)[0]))
    x_q = f_q / (r0.damping[0, 0] * omega)
    n_rad = math.sqrt(4.0 * theta_p * r0.damping[1, 1] * kappa) / (
        abs(r0.gyroscopic[1, 0]) * omega * x_q * kappa)
    return 60.0 * math.degrees(n_rad)


# -----------------------------------------------------------------------------------------
# analytic paths: linear, slow flow, full ROM about its periodic orbit
# -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", DEVICES)
def test_every_analytic_arw_is_independent_of_the_quadrature(name):
    """At the operating V_AC each path's ARW with ζ_k = 1e-6, 1e-5 is its ζ_k = 0 value.

    The old slow flow counted the quadrature as rate: its ARW fell as 1/ζ_k (1.50 -> 0.448 ->
    0.047 °/√h on the designer device).
    """
    ref = _rom(name, 0.0)
    base = {"linear": linear_mtn(ref).arw_deg_per_sqrt_h,
            "slow flow": nonlinear_mtn(ref).arw_deg_per_sqrt_h,
            "periodic orbit": periodic_orbit_noise(ref).arw_deg_per_sqrt_h}
    for zk in ZETA_K:
        rom = _rom(name, zk)
        nl, orb = nonlinear_mtn(rom), periodic_orbit_noise(rom)
        assert nl.success and orb.success, (nl.message, orb.message)
        got = {"linear": linear_mtn(rom).arw_deg_per_sqrt_h,
               "slow flow": nl.arw_deg_per_sqrt_h, "periodic orbit": orb.arw_deg_per_sqrt_h}
        for path, value in got.items():
            assert value == pytest.approx(base[path], rel=1e-3), (path, zk)


@pytest.mark.parametrize("name", DEVICES)
def test_every_analytic_arw_tends_to_the_brownian_2dof_closed_form(name):
    """At V_AC / 5 (drive nonlinearity ≤ 2e-4 in the ARW) every path, with and without
    quadrature, is the Brownian ARW of the 2-DOF resonator written out above."""
    vac = _rom(name, 0.0).drive_ac / 5.0
    for zk in (0.0, *ZETA_K):
        rom = _rom(name, zk)
        ref = _brownian_arw(rom, vac)
        assert linear_mtn(rom, vac_v=vac).arw_deg_per_sqrt_h == pytest.approx(ref, rel=1e-6)
        assert nonlinear_mtn(rom, vac_v=vac).arw_deg_per_sqrt_h == pytest.approx(ref, rel=2e-3)
        assert periodic_orbit_noise(rom, vac_v=vac).arw_deg_per_sqrt_h == pytest.approx(
            ref, rel=2e-3)


def test_the_quadrature_is_orthogonal_to_the_rate_channel():
    """In the linearised ROM the sense motion at zero rate (ζ_k quadrature, driven by the
    drive displacement) is 90° from the Coriolis response (driven by the drive velocity): the
    rate channel rejects it, and it is not small (tens of °/s equivalent)."""
    rom = _rom("designer", 1e-5)
    lg = LinearGyroscope.from_rom(rom)
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0])
    nd = lg.n_drive
    xq = lg.drive_response(om)
    quad = complex(lg.readout @ (lg.sense_transfer(om) @ (-lg.stiffness[nd:, :nd] @ xq)))
    rate = lg.signal_per_rate(om)          # per unit Ω̂
    cos = (quad * rate.conjugate()).real / (abs(quad) * abs(rate))
    assert abs(cos) < 1e-6
    quad_deg_s = abs(quad) / abs(rate) / rom.groups.kappa / math.radians(1.0)
    assert quad_deg_s > 10.0


# -----------------------------------------------------------------------------------------
# simulation: the rate-channel calibration and the verdict
# -----------------------------------------------------------------------------------------
def test_simulated_scale_factor_and_arw_reject_the_quadrature():
    """Full ROM with ζ_k = 1e-5: the calibrated scale factor is the rate channel's (the old
    one-run calibration was 3.3x too high: 9.1e-5 vs 2.73e-5 gap per °/s) and the simulated
    ARW's interval holds the analytic value (old: 0.39-0.51 °/√h against 1.49)."""
    sim = simulate_noise(_rom("designer", 1e-5), duration_s=10.0, seed=3, model="nonlinear")
    assert sim.success, sim.message
    assert not sim.analytic_disagrees
    assert sim.scale_factor_gap_per_deg_s == pytest.approx(
        sim.scale_factor_analytic_gap_per_deg_s, rel=1e-3)
    assert sim.analytic_within_ci
    ref = periodic_orbit_noise(_rom("designer", 0.0)).arw_deg_per_sqrt_h
    lo, hi = sim.allan.ci
    assert lo <= ref <= hi


def test_linear_simulation_demodulates_at_the_coriolis_phase():
    """Exact linear propagator, mismatched device (the sense filter turns the phase): the
    calibrated demodulation phase is that of the Coriolis response, not of the quadrature;
    I = Re V, Q = −Im V for v = Re(V e^{iθ})."""
    rom = _rom("lowq_rect", 1e-5)
    sim = simulate_noise(rom, duration_s=3.0, seed=5, model="linear")
    assert sim.success, sim.message
    lg = LinearGyroscope.from_rom(rom)
    v = lg.signal_per_rate(rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0]))
    diff = math.remainder(sim.demodulation_phase_rad + math.atan2(v.imag, v.real), 2 * math.pi)
    assert abs(diff) < 1e-3
    assert sim.scale_factor_gap_per_deg_s == pytest.approx(
        sim.scale_factor_linear_gap_per_deg_s, rel=1e-3)
    assert sim.analytic_within_ci and not sim.analytic_disagrees


def test_the_read_out_factor_is_the_time_domain_allan_deviation_of_white_noise_plus_a_tone():
    """Second method: allantools' overlapping Allan deviation of a synthetic record (white
    noise of one-sided PSD S₀ plus a tone, the narrow line a mismatched sense resonance puts
    at the offset abs(f_s − f_d)) against the frequency-domain integral of readout_factor."""
    import allantools
    import numpy as np

    from beamgyro.noise.allan import readout_factor

    fs, n, s0, amp, f0, tau = 1000.0, 2_000_000, 1.0, 60.0, 37.3, 0.25
    rng = np.random.default_rng(0)
    t = np.arange(n) / fs
    y = rng.standard_normal(n) * math.sqrt(s0 * fs / 2) + amp * np.sin(2 * math.pi * f0 * t)
    _, ad, _, _ = allantools.oadev(y, rate=fs, data_type="freq", taus=[tau])
    measured = ad[0] * math.sqrt(tau) / math.sqrt(s0 / 2)
    width = 0.01                     # ≪ 1/τ: the line is a tone for the Allan filter
    power = amp**2 / 2

    def psd(f):
        return s0 + power * (2 / (math.pi * width)) / (1 + (2 * (f - f0) / width) ** 2)

    predicted = readout_factor(psd, tau, peak_hz=f0, width_hz=width)
    assert predicted > 1.3           # the tone matters here
    assert predicted == pytest.approx(measured, rel=2e-2)
    assert readout_factor(lambda f: np.full(np.shape(f), 2.0), tau) == pytest.approx(1.0,
                                                                                    rel=1e-3)


def _inflated_reference(monkeypatch, factor: float = 3.0) -> None:
    """Make the simulation's analytic reference deliberately wrong (× factor)."""
    import beamgyro.noise.stochastic as stochastic

    real = stochastic.periodic_orbit_noise

    def wrong(*args, **kwargs):
        res = real(*args, **kwargs)
        return dataclasses.replace(res, arw_deg_per_sqrt_h=factor * res.arw_deg_per_sqrt_h)

    monkeypatch.setattr(stochastic, "periodic_orbit_noise", wrong)


def test_a_simulation_that_disagrees_with_its_analytic_value_is_not_ok(monkeypatch):
    _inflated_reference(monkeypatch)
    sim = simulate_noise(_rom("designer", 0.0), duration_s=10.0, seed=3, model="nonlinear")
    assert sim.outcome == "ok" and sim.allan.success
    assert not sim.analytic_within_ci and sim.analytic_disagrees
    assert not sim.success and "disagrees with the analytic ARW" in sim.message


def test_cli_noise_simulate_exits_1_when_the_simulation_disagrees(monkeypatch):
    import json

    from typer.testing import CliRunner

    from beamgyro.cli import app

    args = ["noise", "--json", "--no-nonlinear", "--simulate", "--duration", "10",
            "--device", str(DEVICE_DIR / "designer.toml")]
    ok = CliRunner().invoke(app, args)
    assert ok.exit_code == 0, ok.output
    assert json.loads(ok.stdout)["simulation"]["analytic_disagrees"] is False
    _inflated_reference(monkeypatch)
    bad = CliRunner().invoke(app, args)
    assert bad.exit_code == 1, bad.output
    data = json.loads(bad.stdout)  # (stderr: the one "no valid result" line)
    assert data["success"] is False and data["simulation"]["analytic_disagrees"] is True
    assert "disagrees with the analytic ARW" in data["message"]


# -----------------------------------------------------------------------------------------
# report: the captions say what the numbers say
# -----------------------------------------------------------------------------------------
def test_report_captions_are_computed_from_the_numbers():
    import numpy as np

    from beamgyro.noise import MTNCurve
    from beamgyro.report.noise import arw_caption, curve_caption

    vac = np.array([0.1, 0.2])

    def curve(lin, nl):
        return MTNCurve(vac, np.array(lin), np.array(nl), np.array(lin), np.array(nl),
                        math.nan, "c", "ok")

    below = curve_caption([curve([1.0, 0.5], [0.1, 0.02])])
    assert "nonlinear below linear" in below and "0.04 to 0.1" in below
    above = curve_caption([curve([1.0, 0.5], [1.1, 0.6]), curve([2.0, 1.0], [2.0, 1.3])])
    assert "nonlinear above linear" in above and "1 to 1.3" in above
    assert "1.2 to 1.3." in above            # at the largest V_AC of each curve
    same = curve_caption([curve([1.0, 0.5], [1.0, 0.6]), curve([2.0, 1.0], [2.0, 1.2])])
    assert "each curve 1.2." in same
    assert "linear only" in curve_caption([curve([1.0, 0.5], [math.nan, math.nan])])
    text = arw_caption(1.0, 0.01, 1.05, 0.0095, 1.0)
    assert "5 % above the linear" in text and "4.76 % below the full ROM's" in text
