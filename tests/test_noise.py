"""Tests of the mechanical-thermal noise analysis (thesis chapter 6) and its simulation.

Independent references: the textbook single-mass gyroscope formulas (Annovazzi-Lodi & Merlo,
eq. 1.2; Leland, eq. 1.3) written here in SI; a heavy tip point mass on the cantilever mapped
to the lumped gyroscope by hand (tip stiffness 3EI/L³, effective beam mass 33/140 mL,
parallel-plate force); the scalar Ornstein-Uhlenbeck process; equipartition ⟨x²⟩ = k_B T/k;
solve_ivp on ``ReducedOrderModel.rhs``; the ROM's own electrostatic force; and the printed
Tables 6.1/6.2 (external numbers) for the thesis convention.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from beamgyro.device import Device, DeviceError
from beamgyro.noise import (
    BOLTZMANN,
    LinearGyroscope,
    allan_analysis,
    linear_mtn,
    mtn_closed_form,
    nonlinear_mtn,
    ou_propagator,
    periodic_orbit_noise,
    simulate_noise,
    thermal_energy,
)
from beamgyro.rom.reduced import ReducedOrderModel

KB, T = BOLTZMANN, 298.15


@lru_cache(maxsize=1)
def thesis_rom() -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis())


def _lumped(m=2e-9, k=30.0, q=500.0, fe=1e-7, ky=None) -> LinearGyroscope:
    """Two-mass-spring gyroscope m ẍ + c ẋ + k x = F_e cos ωt, m ÿ + c ẏ + k_y y + 2mΩẋ = F_n."""
    c = math.sqrt(k * m) / q
    ky = k if ky is None else ky
    return LinearGyroscope(
        mass=np.diag([m, m]), damping=np.diag([c, c]), stiffness=np.diag([k, ky]),
        gyroscopic=np.array([[0.0, -2 * m], [2 * m, 0.0]]), drive_force=np.array([fe, 0.0]),
        n_drive=1, readout=np.array([1.0]), drive_readout=np.array([1.0]),
        thermal_energy=np.array([KB * T, KB * T]), time_unit_s=1.0)


# -----------------------------------------------------------------------------------------
# linear analysis: textbook limits
# -----------------------------------------------------------------------------------------
def test_lumped_gyroscope_matches_annovazzi_lodi_merlo_eq_1_2():
    m, k, q, fe, bw = 2e-9, 30.0, 500.0, 1e-7, 12.5
    g = _lumped(m, k, q, fe)
    c = math.sqrt(k * m) / q
    w = math.sqrt(k / m)
    ours = g.noise_equivalent_rate(w, bw)
    eq12 = c**1.5 * math.sqrt(4 * KB * T * bw) / (2 * m * fe)
    assert ours == pytest.approx(eq12, rel=1e-10)
    # off resonance the drive amplitude falls and MTN rises (eq. 6.16 with 6.13)
    assert g.noise_equivalent_rate(1.01 * w, bw) > 2 * ours


def test_lumped_rate_density_matches_leland_eq_1_3():
    """Leland's rms rate noise = density through the sense mode's envelope ENBW ω_y/(8 Q_y)."""
    m, k, q, fe = 2e-9, 30.0, 500.0, 1e-7
    g = _lumped(m, k, q, fe)
    w = math.sqrt(k / m)
    c = math.sqrt(k * m) / q
    amp = fe / (c * w)  # drive amplitude at resonance
    leland = w / (2 * amp * w * q) * math.sqrt(KB * T / m)
    rho = g.rate_noise_density(w)
    assert rho * math.sqrt(w / (8 * q)) == pytest.approx(leland, rel=1e-10)
    # MTNΩ in the RF bandwidth BW is the density over the output bandwidth BW/2
    assert g.noise_equivalent_rate(w, 20.0) == pytest.approx(rho * math.sqrt(10.0), rel=1e-12)


@pytest.mark.parametrize("ky_ratio", [0.98, 1.0, 1.03])
def test_noise_equivalent_rate_does_not_depend_on_sense_tuning(ky_ratio):
    """Noise and Coriolis force enter the same sense equation: the sense filter cancels."""
    ref = _lumped()
    g = _lumped(ky=30.0 * ky_ratio)
    w = ref.drive_frequency()
    assert g.noise_equivalent_rate(w, 5.0) == pytest.approx(ref.noise_equivalent_rate(w, 5.0),
                                                            rel=1e-10)


@lru_cache(maxsize=1)
def _tip_mass_rom() -> ReducedOrderModel:
    dev = Device.thesis()
    m_beam = 2330.0 * 400e-6 * 10e-6 * 10e-6
    body = dev.body.model_dump() | {"model": "tip-point-mass", "mass": 100 * m_beam}
    dev = dev.model_copy(update={"body": body}).with_operation(
        drive_dc=10.0, sense_dc=5.0, drive_ac=0.2, rotation_rate=0.0,
        quality_factor_drive=300, quality_factor_sense=300)
    return ReducedOrderModel.from_device(dev)


def test_rom_with_heavy_tip_mass_reduces_to_the_lumped_gyroscope():
    """Beam + heavy tip point mass ≡ lumped gyroscope: M = M_tip + 33/140 m L, k = 3EI/L³."""
    rom = _tip_mass_rom()
    L, a, b, E, rho = 400e-6, 10e-6, 10e-6, 169e9, 2330.0
    eps, area, gap = 8.85e-12, 80e-6 * 10e-6, 2e-6
    m_beam = rho * a * b * L
    m_eff = 100 * m_beam + 33.0 / 140.0 * m_beam
    k = 3 * E * (a * b**3 / 12) / L**3
    vdc, vac, q, bw = 10.0, 0.2, 300.0, 10.0
    ws = brentq(lambda w: k * w - eps * area * vdc**2 / (2 * (gap - w) ** 2), 0, gap / 3)
    fe = eps * area * vdc * vac / (gap - ws) ** 2          # first-harmonic force at the tip
    c = m_eff * math.sqrt(k / m_eff) / q                    # zero-DC damping (thesis §5.2)
    eq12 = math.sqrt(4 * KB * T * c * bw) * c / (2 * m_eff * fe)
    res = linear_mtn(rom, vac_v=vac, bandwidth_hz=bw, temperature_k=T)
    assert math.radians(res.mtn_deg_s) == pytest.approx(eq12, rel=2e-3)
    # the noise force at the point where it acts: 4 k_B T c_phys (eq. 1.1)
    assert res.noise_force_psd_n2_per_hz == pytest.approx(4 * KB * T * c, rel=2e-3)
    # drive amplitude at resonance F_e/(c ω) as a gap fraction (eq. 6.17)
    w_eff = math.sqrt((k - eps * area * vdc**2 / (gap - ws) ** 3) / m_eff)
    assert res.drive_amplitude == pytest.approx(fe / (c * w_eff) / gap, rel=2e-3)


# -----------------------------------------------------------------------------------------
# linear analysis: closed form, conventions, scaling
# -----------------------------------------------------------------------------------------
def test_closed_form_6_18_equals_the_general_formula_at_resonance_and_thesis_factor():
    rom = thesis_rom()
    res = linear_mtn(rom, vac_v=0.3)
    assert res.mtn_closed_form_deg_s == pytest.approx(res.mtn_deg_s, rel=1e-9)
    th = mtn_closed_form(rom, vac_v=0.3, convention="thesis")
    assert th == pytest.approx(res.mtn_thesis_deg_s, rel=1e-9)
    # thesis / physical = sense modal mass × body-centre factor (docs/errata_noise.md)
    assert res.thesis_factor == pytest.approx(rom.mass[1, 1] * rom.chi[0], rel=1e-9)
    assert res.drive_phase_rad == pytest.approx(math.pi / 2, abs=1e-6)  # at resonance


def test_scaling_with_vac_temperature_and_bandwidth():
    rom = thesis_rom()
    a = linear_mtn(rom, vac_v=0.2, temperature_k=300, bandwidth_hz=10)
    b = linear_mtn(rom, vac_v=0.4, temperature_k=1200, bandwidth_hz=40)
    assert b.mtn_deg_s == pytest.approx(a.mtn_deg_s * 0.5 * 2 * 2, rel=1e-9)
    assert b.rate_noise_density_deg_s_per_sqrt_hz == pytest.approx(
        a.rate_noise_density_deg_s_per_sqrt_hz, rel=1e-9)  # T×4 and V_AC×2 cancel
    assert a.arw_deg_per_sqrt_h == pytest.approx(
        60 * a.rate_noise_density_deg_s_per_sqrt_hz / math.sqrt(2), rel=1e-12)


THESIS_TABLES = [  # (Q, V_AC, V_w, V_v, printed linear MTNΩ) — Tables 6.1 and 6.2
    (400, 0.43, 10.731, 3.0, 14.349), (600, 0.23, 10.731, 3.0, 11.923),
    (800, 0.15, 10.731, 3.0, 10.284), (800, 0.11, 12.335, 7.0, 12.114),
]


@pytest.mark.parametrize("q,vac,vw,vv,printed", THESIS_TABLES)
def test_thesis_convention_reproduces_tables_6_1_and_6_2(q, vac, vw, vv, printed):
    rom = thesis_rom().with_operation(quality_factor_drive=q, quality_factor_sense=q,
                                      drive_dc=vw, sense_dc=vv)
    assert linear_mtn(rom, vac_v=vac).mtn_thesis_deg_s == pytest.approx(printed, rel=2e-4)


def test_bad_input_raises_device_error():
    rom = thesis_rom()
    with pytest.raises(DeviceError, match="temperature_k"):
        linear_mtn(rom, temperature_k=-1)
    with pytest.raises(DeviceError, match="bandwidth_hz"):
        linear_mtn(rom, bandwidth_hz=0)
    with pytest.raises(DeviceError, match="duration_s"):
        simulate_noise(rom, duration_s=0)
    with pytest.raises(ValueError, match="model") as exc:  # an enum in the CLI: code error
        simulate_noise(rom, model="euler")
    assert not isinstance(exc.value, DeviceError)


# -----------------------------------------------------------------------------------------
# stochastic integrator
# -----------------------------------------------------------------------------------------
def test_ou_propagator_is_exact_for_the_scalar_ou_process():
    tau, s2, h = 0.7, 3.0, 0.25                     # dx = −x/τ dt + √(2 s2/τ) dW
    phi, lfac = ou_propagator(np.array([[-1 / tau]]), np.array([[2 * s2 / tau]]), h)
    assert phi[0, 0] == pytest.approx(math.exp(-h / tau), rel=1e-13)
    assert lfac[0, 0] ** 2 == pytest.approx(s2 * (1 - math.exp(-2 * h / tau)), rel=1e-12)


def test_compiled_electrostatic_force_matches_the_rom():
    from beamgyro.noise.split_step import electrostatic_remainder
    from beamgyro.numerics.packed import pack

    rom = thesis_rom()
    s0 = rom.static_equilibrium_cached
    ke = rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    f0 = rom.electrostatic_force(s0, rom.drive_dc, rom.sense_dc)
    fac = 2 * rom.drive_dc * 0.5 * rom.electrostatic_force(s0, 1.0, 0.0)
    y = np.array([0.05, -0.02])
    out = np.zeros(2)
    cs = -0.4
    electrostatic_remainder(y, out, s0, ke, f0, fac, pack(rom, 1.0, drive_ac=0.5), cs)
    full = rom.electrostatic_force(s0 + y, rom.drive_dc + 0.5 * cs, rom.sense_dc)
    assert out == pytest.approx(full - f0 - ke @ y - fac * cs, rel=1e-12, abs=1e-16)


def test_deterministic_nonlinear_step_agrees_with_solve_ivp_on_rom_rhs():
    """Strang splitting (exact linear part + electrostatic kicks) vs DOP853 on rom.rhs."""
    from beamgyro import noise as nz
    from beamgyro.noise import linear as nz_linear
    from beamgyro.noise import propagator as nz_prop
    from beamgyro.noise import stochastic as nz_stoch

    rom = thesis_rom().with_operation(rotation_rate="200 deg/s", drive_ac=0.43)
    fe, om = nz_linear._excitation(rom, -20.0)
    npp, periods = 32, 6
    h = 2 * math.pi / (om * npp)
    st = nz_prop._stepper(rom, om, h, 0.43, nz.thermal_energy(rom), None)
    run = nz_stoch._Runner(rom, st, 0.43, npp, npp, True, 0.5 * h)
    x = np.array([0.05, 0.002, 0.03, -0.001])       # (y, ṡ): off the periodic orbit
    x0 = x.copy()
    run.run(x, periods, None)
    s0 = rom.static_equilibrium_cached
    ref = solve_ivp(lambda t, z: rom.rhs(t, z, om), (0, periods * npp * h),
                    np.concatenate([s0 + x0[:2], x0[2:]]), method="DOP853", rtol=1e-11,
                    atol=1e-14)
    end = ref.y[:, -1]
    end[:2] -= s0
    assert x == pytest.approx(end, rel=2e-4, abs=2e-4 * float(np.max(np.abs(end))))


def _batch_mean_ci(values: np.ndarray, batches: int = 40) -> tuple[float, float]:
    b = values[: values.size // batches * batches].reshape(batches, -1).mean(axis=1)
    return float(b.mean()), float(2.03 * b.std(ddof=1) / math.sqrt(batches))  # ~95 % (t, 39)


@pytest.mark.parametrize("q,duration", [(100.0, 2.0), (2000.0, 24.0)])
def test_equipartition_of_the_sense_mode(q, duration):
    """⟨v_c²⟩ = k_B T / k (k the body-centre stiffness of the sense mode), from rest."""
    rom = thesis_rom().with_operation(quality_factor_drive=q, quality_factor_sense=q,
                                      rotation_rate=0.0)
    sim = simulate_noise(rom, duration_s=duration, seed=11, model="linear", vac_v=0.0,
                         initial="rest", noise_axes="sense")
    tau_c = sim.sense_time_constant_s
    keep = sim.time_s > 10 * tau_c                    # drop the transient from rest
    mean, half = _batch_mean_ci(sim.sense_power[keep])
    g = rom.groups
    m_eff = g.beam_mass * rom.mass[1, 1] / rom.chi[0] ** 2
    w = 2 * math.pi * rom.effective_frequencies_hz()[1]
    expected = KB * T / (m_eff * w**2) / rom.device.electrodes.sense_gap**2
    assert abs(mean - expected) <= half
    assert half < 0.08 * expected                     # the check has teeth


def test_simulated_arw_agrees_with_the_linear_analysis_within_its_ci():
    rom = thesis_rom().with_operation(quality_factor_drive=100, quality_factor_sense=100)
    sim = simulate_noise(rom, duration_s=8.0, seed=3, model="linear", vac_v=0.3)
    assert sim.success, sim.message
    lo, hi = sim.allan.ci
    assert lo <= sim.arw_analytic_deg_per_sqrt_h <= hi
    assert hi / lo < 1.4                               # a meaningful interval
    # the simulated calibration reproduces the analytic scale factor and drive amplitude
    assert sim.scale_factor_gap_per_deg_s == pytest.approx(
        sim.scale_factor_analytic_gap_per_deg_s, rel=1e-8)
    # (1e-6: the calibration at 10 °/s includes the Coriolis back-action on the drive)
    assert sim.drive_amplitude == pytest.approx(sim.drive_amplitude_analytic, rel=1e-6)
    # reproducible with a seed, different with another
    again = simulate_noise(rom, duration_s=0.5, seed=3, model="linear", vac_v=0.3)
    assert np.array_equal(again.rate_deg_s, sim.rate_deg_s[: again.rate_deg_s.size])
    other = simulate_noise(rom, duration_s=0.5, seed=4, model="linear", vac_v=0.3)
    assert not np.allclose(other.rate_deg_s, again.rate_deg_s)


def test_nonlinear_simulation_tends_to_the_linear_one_at_small_vac():
    rom = thesis_rom().with_operation(quality_factor_drive=100, quality_factor_sense=100)
    a = simulate_noise(rom, duration_s=0.3, seed=5, model="linear", vac_v=0.01,
                       steps_per_period=16)
    b = simulate_noise(rom, duration_s=0.3, seed=5, model="nonlinear", vac_v=0.01,
                       steps_per_period=16)
    assert b.drive_amplitude == pytest.approx(a.drive_amplitude, rel=2e-3)
    assert b.scale_factor_gap_per_deg_s == pytest.approx(a.scale_factor_gap_per_deg_s, rel=5e-3)


def test_pull_in_during_simulation_is_an_outcome():
    rom = thesis_rom()
    sim = simulate_noise(rom, duration_s=0.05, seed=0, model="nonlinear", vac_v=8.0)
    assert sim.outcome == "contact"
    assert not sim.success


def test_allan_analysis_of_white_noise_recovers_its_level():
    rng = np.random.default_rng(1)
    fs, n_true = 1000.0, 0.02                          # σ(τ) = N/√τ for white rate noise
    y = rng.standard_normal(200_000) * n_true * math.sqrt(fs)
    res = allan_analysis(y, fs, 0.0, white_factor=1.0)
    lo, hi = res.ci
    assert lo / 60 <= n_true <= hi / 60
    assert res.tau_s[0] == pytest.approx(1 / fs)


def test_thermal_energy_matches_kbt_over_the_energy_scale():
    rom = thesis_rom()
    e0 = 169e9 * 10e-6 * (10e-6) ** 3 / 12 / (400e-6) ** 3 * (2e-6) ** 2
    assert thermal_energy(rom, 300.0) == pytest.approx(KB * 300 / e0, rel=1e-9)


# -----------------------------------------------------------------------------------------
# nonlinear analysis (needs beamgyro.perturbation)
# -----------------------------------------------------------------------------------------
def _perturbation_or_skip():
    """The slow-flow module the nonlinear analysis uses (it must be importable)."""
    from beamgyro.noise.nonlinear import _perturbation

    pert = _perturbation()
    assert pert is not None, "beamgyro.perturbation (slow flow) failed to import"
    return pert


def test_noise_force_enters_the_slow_flow_like_the_ac_force():
    """The drive forcing of the slow flow is f_q/(4 ω_q m_q): the rule used for the noise."""
    pert = _perturbation_or_skip()
    rom = thesis_rom().with_operation(rotation_rate=0.0)
    sf = pert.slow_flow(rom, 0.3)
    f1 = 2 * rom.drive_dc * 0.3 * rom.electrostatic_force(rom.static_equilibrium_cached,
                                                          1.0, 0.0)[0]
    assert abs(sf.normal_form()["force"][0]) == pytest.approx(
        f1 / (4 * sf.omega_ref * rom.mass[0, 0]), rel=1e-9)


def test_linear_and_nonlinear_mtn_converge_as_vac_goes_to_zero():
    _perturbation_or_skip()
    rom = thesis_rom()
    small = nonlinear_mtn(rom, vac_v=0.003)
    assert small.success, small.message
    assert small.ratio == pytest.approx(1.0, abs=2e-3)
    big = nonlinear_mtn(rom, vac_v=0.3)
    assert big.ratio > 1.0 + 10 * abs(small.ratio - 1.0)  # softening: nonlinear is larger


# -----------------------------------------------------------------------------------------
# CLI
# -----------------------------------------------------------------------------------------
def test_cli_noise_json():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    r = CliRunner().invoke(app, ["noise", "--json", "--no-nonlinear", "--vac", "0.3"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    for key in ("mtn_linear_deg_s", "mtn_nonlinear_deg_s", "rate_noise_density_deg_s_per_sqrt_hz",
                "arw_deg_per_sqrt_h", "vac_single_valued_max_v"):
        assert key in data
    assert data["mtn_linear_deg_s"] == pytest.approx(
        linear_mtn(thesis_rom(), vac_v=0.3).mtn_deg_s, rel=1e-12)
    r = CliRunner().invoke(app, ["noise", "--json", "--no-nonlinear", "--simulate",
                                 "--duration", "0.3", "--model", "linear"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert len(data["ci"]) == 2 and len(data["allan"]["tau_s"]) == len(
        data["allan"]["adev_deg_s"])
    r = CliRunner().invoke(app, ["noise", "--temperature", "-3", "--no-nonlinear"])
    assert r.exit_code == 2 and "temperature_k" in r.output


def test_cli_noise_json_carries_both_arws_and_the_simulation_says_which_to_compare():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    _perturbation_or_skip()
    r = CliRunner().invoke(app, ["noise", "--json", "--vac", "0.43", "--simulate",
                                 "--duration", "0.3", "--seed", "1"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    rom = thesis_rom()
    orb = periodic_orbit_noise(rom, vac_v=0.43)
    assert data["arw_deg_per_sqrt_h"] == pytest.approx(
        linear_mtn(rom, vac_v=0.43).arw_deg_per_sqrt_h, rel=1e-12)
    assert data["arw_nonlinear_deg_per_sqrt_h"] == pytest.approx(orb.arw_deg_per_sqrt_h,
                                                                 rel=1e-9)
    assert data["arw_nonlinear_slow_flow_deg_per_sqrt_h"] == pytest.approx(
        nonlinear_mtn(rom, vac_v=0.43).arw_deg_per_sqrt_h, rel=1e-9)
    sim = data["simulation"]
    assert sim["model"] == "nonlinear" and sim["analytic_model"] == "periodic orbit"
    assert sim["arw_analytic_deg_per_sqrt_h"] == data["arw_nonlinear_deg_per_sqrt_h"]
    assert sim["arw_linear_deg_per_sqrt_h"] == data["arw_deg_per_sqrt_h"]
    assert isinstance(sim["analytic_within_ci"], bool)


# -----------------------------------------------------------------------------------------
# which analytic ARW the simulation realises (issue 10, item 7; docs/errata_noise.md)
# -----------------------------------------------------------------------------------------
def _q100() -> ReducedOrderModel:
    return thesis_rom().with_operation(quality_factor_drive=100, quality_factor_sense=100)


def test_periodic_orbit_noise_equals_the_linear_analysis_as_vac_goes_to_zero():
    rom = thesis_rom()
    lin = linear_mtn(rom, vac_v=0.003)
    orb = periodic_orbit_noise(rom, vac_v=0.003)
    assert orb.success and orb.stable, orb.message
    assert orb.arw_deg_per_sqrt_h == pytest.approx(lin.arw_deg_per_sqrt_h, rel=1e-4)
    assert orb.mtn_deg_s == pytest.approx(lin.mtn_deg_s, rel=1e-4)
    assert orb.drive_amplitude == pytest.approx(lin.drive_amplitude, rel=1e-4)
    assert orb.scale_factor_gap_per_deg_s == pytest.approx(
        orb.scale_factor_linear_gap_per_deg_s, rel=1e-4)
    # and the slow flow's ARW too (linear = nonlinear analytic in the small-V_AC limit)
    _perturbation_or_skip()
    nl = nonlinear_mtn(rom, vac_v=0.003)
    assert nl.arw_deg_per_sqrt_h == pytest.approx(lin.arw_deg_per_sqrt_h, rel=2e-3)
    # at the tabulated V_AC they differ: orbit and slow flow both above the linear value
    big = periodic_orbit_noise(rom, vac_v=0.43)
    assert big.ratio > 1.25


def test_periodic_orbit_scale_factor_is_the_simulated_calibration_of_the_full_rom():
    """Shooting + DOP853 first harmonic vs the split-step calibration run at 10 °/s."""
    rom = thesis_rom()
    sim = simulate_noise(rom, duration_s=0.05, seed=0, model="nonlinear", vac_v=0.43)
    orb = periodic_orbit_noise(rom, vac_v=0.43)
    assert sim.analytic_model == "periodic orbit"
    assert sim.scale_factor_analytic_gap_per_deg_s == orb.scale_factor_gap_per_deg_s
    assert sim.scale_factor_gap_per_deg_s == pytest.approx(orb.scale_factor_gap_per_deg_s,
                                                           rel=2e-4)
    assert sim.drive_amplitude == pytest.approx(orb.drive_amplitude, rel=2e-4)
    # teeth: neither the linear nor the slow-flow drive amplitude is the full ROM's
    _perturbation_or_skip()
    nl = nonlinear_mtn(rom, vac_v=0.43)
    assert abs(nl.drive_amplitude / sim.drive_amplitude - 1) > 0.02
    assert abs(sim.drive_amplitude_linear / sim.drive_amplitude - 1) > 0.2
    # the scale factor is the first harmonic of the drive velocity (the sense is linear)
    assert orb.scale_factor_gap_per_deg_s / orb.scale_factor_linear_gap_per_deg_s == \
        pytest.approx(orb.drive_amplitude / orb.drive_amplitude_linear, rel=1e-6)


def test_nonlinear_simulation_arw_agrees_with_the_periodic_orbit_analysis_within_its_ci():
    """Full ROM at 1.27 × the linear ARW: the CI holds the orbit value, not the others."""
    rom = _q100()
    sim = simulate_noise(rom, duration_s=16.0, seed=7, model="nonlinear", vac_v=3.0,
                         steps_per_period=16)
    assert sim.success, sim.message
    lo, hi = sim.allan.ci
    assert hi / lo < 1.3
    assert sim.analytic_within_ci
    assert sim.arw_analytic_deg_per_sqrt_h == sim.arw_nonlinear_deg_per_sqrt_h
    assert not lo <= sim.arw_linear_deg_per_sqrt_h <= hi
    _perturbation_or_skip()
    slow = nonlinear_mtn(rom, vac_v=3.0).arw_deg_per_sqrt_h
    assert not lo <= slow <= hi


def test_linear_and_nonlinear_simulations_agree_with_both_analytic_values_at_small_vac():
    rom = _q100()
    for model in ("linear", "nonlinear"):
        sim = simulate_noise(rom, duration_s=8.0, seed=21, model=model, vac_v=0.3,
                             steps_per_period=16)
        assert sim.success, sim.message
        lo, hi = sim.allan.ci
        assert sim.analytic_model == ("linear" if model == "linear" else "periodic orbit")
        assert lo <= sim.arw_linear_deg_per_sqrt_h <= hi
        assert lo <= sim.arw_nonlinear_deg_per_sqrt_h <= hi
        assert sim.arw_nonlinear_deg_per_sqrt_h == pytest.approx(
            sim.arw_linear_deg_per_sqrt_h, rel=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("vac", [0.43, 0.15])
def test_thesis_point_simulations_agree_with_the_analytic_value_of_their_model(vac):
    """Q = 400 (Table 6.1), 40 s records of both models."""
    rom = thesis_rom()
    for model in ("linear", "nonlinear"):
        sim = simulate_noise(rom, duration_s=40.0, seed=1, model=model, vac_v=vac)
        assert sim.success, sim.message
        assert sim.analytic_within_ci, (model, sim.arw_deg_per_sqrt_h, sim.allan.ci,
                                        sim.arw_analytic_deg_per_sqrt_h)
        lo, hi = sim.allan.ci
        if vac == 0.43:   # the other model's value is outside the interval
            other = (sim.arw_nonlinear_deg_per_sqrt_h if model == "linear"
                     else sim.arw_linear_deg_per_sqrt_h)
            assert not lo <= other <= hi


# -----------------------------------------------------------------------------------------
# labelled results (xarray, netCDF round trip)
# -----------------------------------------------------------------------------------------
def _roundtrip(ds, tmp_path, name):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    path = tmp_path / f"{name}.nc"
    ds.to_netcdf(path, engine="netcdf4")
    with xr.open_dataset(path, engine="netcdf4") as back:
        back.load()
    for k, v in ds.data_vars.items():
        assert "units" in v.attrs, k
        assert back[k].attrs["units"] == v.attrs["units"]
        np.testing.assert_allclose(back[k].values, v.values, rtol=0, atol=0)
    for k, v in ds.attrs.items():
        assert isinstance(v, str | int | float), (k, v)
        assert back.attrs[k] == v
    return back


def test_noise_results_to_xarray_round_trip_through_netcdf(tmp_path):
    from beamgyro.noise import mtn_vs_vac, noise_summary

    rom = _q100()
    lin = linear_mtn(rom, vac_v=0.3)
    ds = _roundtrip(lin.to_xarray(), tmp_path, "linear")
    assert float(ds["mtn_deg_s"]) == lin.mtn_deg_s
    assert ds["mtn_deg_s"].attrs["units"] == "deg/s"
    assert ds["arw_deg_per_sqrt_h"].attrs["units"] == "deg/sqrt(h)"
    assert ds["bandwidth_hz"].attrs["units"] == "Hz"
    assert ds.attrs["success"] == 1 and ds.attrs["message"] == "ok"
    orb = periodic_orbit_noise(rom, vac_v=0.3)
    ds = _roundtrip(orb.to_xarray(), tmp_path, "orbit")
    assert float(ds["arw_deg_per_sqrt_h"]) == orb.arw_deg_per_sqrt_h
    assert ds["scale_factor_gap_per_deg_s"].attrs["units"] == "1/(deg/s)"
    _perturbation_or_skip()
    nl = nonlinear_mtn(rom, vac_v=0.3)
    ds = _roundtrip(nl.to_xarray(), tmp_path, "nonlinear")
    assert float(ds["ratio"]) == nl.ratio and ds["ratio"].attrs["units"] == "1"
    summ = noise_summary(rom, vac_v=0.3)
    assert summ.to_dict() == dict(summ)
    ds = _roundtrip(summ.to_xarray(), tmp_path, "summary")
    assert float(ds["arw_nonlinear_deg_per_sqrt_h"]) == summ["arw_nonlinear_deg_per_sqrt_h"]
    assert ds["vac_single_valued_max_v"].attrs["units"] == "V"
    curve = mtn_vs_vac(rom, [0.2, 0.3, 0.4])
    ds = _roundtrip(curve.to_xarray(), tmp_path, "curve")
    np.testing.assert_array_equal(ds["vac"].values, [0.2, 0.3, 0.4])
    assert ds["vac"].attrs["units"] == "V"
    np.testing.assert_array_equal(ds["nonlinear_deg_s"].values, curve.nonlinear_deg_s)
    sim = simulate_noise(rom, duration_s=0.3, seed=2, model="linear", vac_v=0.3)
    ds = _roundtrip(sim.to_xarray(), tmp_path, "simulation")
    np.testing.assert_array_equal(ds["rate_deg_s"].values, sim.rate_deg_s)
    np.testing.assert_array_equal(ds["time"].values, sim.time_s)
    assert ds["time"].attrs["units"] == "s" and ds["rate_deg_s"].attrs["units"] == "deg/s"
    assert ds["allan_adev_deg_s"].dims == ("tau",)
    assert float(ds["arw_analytic_deg_per_sqrt_h"]) == sim.arw_analytic_deg_per_sqrt_h
    assert ds.attrs["analytic_model"] == "linear"
    assert "seed" in ds and int(ds["seed"]) == 2
    ds = _roundtrip(sim.allan.to_xarray(), tmp_path, "allan")
    np.testing.assert_array_equal(ds["adev_deg_s"].values, sim.allan.adev_deg_s)
    assert float(ds["ci_low_deg_per_sqrt_h"]) == sim.allan.ci[0]
    # None is omitted, NaN survives as a float variable
    none_sim = simulate_noise(rom, duration_s=0.05, seed=None, model="linear", vac_v=0.3)
    ds = _roundtrip(none_sim.to_xarray(), tmp_path, "seedless")
    assert "seed" not in ds and "seed" not in ds.attrs
