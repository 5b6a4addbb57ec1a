"""The gyroscope in operation: loops, readouts, fidelities, datasheet figures (issue 11).

References are independent of the closed-loop code: the linear 2-DOF closed forms written
out here from the ROM matrices, the perturbation slow flow's backbone, the linear noise theory
(``noise.linear``), the FM calibration (``rotating``) and the carrier-resolved model itself
for the envelope model.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from beamgyro.device import Device, DeviceError
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.gyro.inputs import parse_rate
from beamgyro.gyro.loops import LoopOptions
from beamgyro.gyro.simulate import GyroOptions, simulate_gyro
from beamgyro.rom.build import rom_at

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def rom():
    return rom_at(Device.thesis())


@pytest.fixture(scope="module")
def am_small(rom):
    """Full-fidelity AM run at a small drive amplitude (negligible backbone detuning)."""
    return simulate_gyro(rom, GyroOptions(readout="am", rate="20", duration_s=0.25,
                                          drive_amplitude=0.02))


# -- rate inputs ------------------------------------------------------------------------------
def test_rate_specs_and_their_errors(tmp_path):
    assert parse_rate("10").evaluate([0.0, 5.0]).tolist() == [10.0, 10.0]
    st = parse_rate("step:0:100:0.05")
    assert st.evaluate([0.049, 0.05, 1.0]).tolist() == [0.0, 100.0, 100.0]
    s = parse_rate("sine:100:10")
    assert s.evaluate(0.025)[0] == pytest.approx(100.0)
    r = parse_rate("ramp:0:100:0.5")
    assert r.evaluate([0.25, 2.0]).tolist() == [50.0, 100.0]
    f = tmp_path / "rates.csv"
    f.write_text("t,rate\n0,0\n1,10\n2,0\n")
    fr = parse_rate(f"file:{f}")
    assert fr.evaluate([0.5, 1.5, 9.0]).tolist() == [5.0, 5.0, 0.0]
    for bad in ("", "step:0:1", "sine:1:x", "sine:1:-2", "warp:1", "nan", "ramp:0:1:0",
                f"file:{tmp_path / 'missing.csv'}", "1e9"):
        with pytest.raises(DeviceError) as exc:
            parse_rate(bad)
        assert str(exc.value).startswith("rate = ") and "\n" not in str(exc.value)


# -- drive loop -------------------------------------------------------------------------------
def test_loop_margins_are_comfortable_and_python_control_agrees(am_small):
    import warnings

    import control

    from beamgyro.gyro.loops import _margins, loop_transfer

    d = am_small.design
    tau = 1.0 / (2 * math.pi * am_small.plant_summary["drive_half_bandwidth_hz"]
                 * am_small.plant_summary["kappa_s"])
    dt = d.sample_time_s / am_small.plant_summary["kappa_s"]
    args = (d.pll_kp, d.pll_ki, tau, tau, dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _ = control.margin(loop_transfer(*args))
    ours_pm, ours_gm = _margins(*args)
    assert ours_pm == pytest.approx(pm, abs=0.05)
    assert ours_gm == pytest.approx(20 * math.log10(gm), abs=0.1)
    assert d.pll_phase_margin_deg > 60 and d.agc_phase_margin_deg > 60
    assert d.rebalance_phase_margin_deg > 45
    assert d.pll_bandwidth_hz == pytest.approx(
        0.5 * am_small.plant_summary["drive_half_bandwidth_hz"])


def test_drive_loop_locks_on_the_slow_flow_backbone_and_holds_the_setpoint(rom):
    from beamgyro.perturbation.modulation import SlowFlow
    from beamgyro.perturbation.nonlinearity import effective_nonlinearity

    amp = 0.15
    run = simulate_gyro(rom, GyroOptions(rate="0", duration_s=0.2, drive_amplitude=amp))
    f = run.figures
    assert f["locked"] and 0 < f["lock_time_s"] < 0.2
    assert f["drive_dynamic_amplitude"] == pytest.approx(amp, rel=2e-3)
    sf = SlowFlow(rom.with_operation(check=False, rotation_rate=0.0), 0.0)
    f0 = (sf.omega_ref + sf.values["delta_q"]) * sf._hz
    backbone = f0 * (1 + effective_nonlinearity(rom, "gap") * amp**2)
    shift = backbone - f0
    assert abs(shift) > 5.0  # a real backbone shift (softening)
    assert f["drive_frequency_hz"] - f0 == pytest.approx(shift, rel=0.05)


# -- AM scale factor, phase; rebalance --------------------------------------------------------
def test_am_scale_factor_matched_modes_is_coriolis_force_over_sense_damping(rom, am_small):
    # linear 2-DOF at resonance: p = Ω G_pq ω q / (iω c_p)  ->  |v_c/w_c| = χ |G_pq| Ω / (γ c_p)
    r0 = rom.with_operation(check=False, rotation_rate=0.0)
    g_pq = abs(r0.gyroscopic[1, 0])
    expected = float(r0.chi[0] / r0.gamma[0] * g_pq * rom.groups.kappa * DEG
                     / r0.damping[1, 1])
    f = am_small.figures
    assert f["locked"]
    assert f["sense_per_drive_per_deg_s"] == pytest.approx(expected, rel=3e-3)
    # sense lags the Coriolis force (in phase with the drive velocity) by 90°: in phase with
    # the drive displacement
    assert abs(f["sense_phase_deg"]) < 1.0
    assert f["rate_estimate_deg_s"] == pytest.approx(20.0, rel=3e-3)


def test_rebalance_and_am_give_the_same_rate(rom, am_small):
    run = simulate_gyro(rom, GyroOptions(readout="rebalance", rate="20", duration_s=0.25,
                                         drive_amplitude=0.02))
    assert run.figures["locked"]
    assert run.figures["rate_estimate_deg_s"] == pytest.approx(
        am_small.figures["rate_estimate_deg_s"], rel=3e-3)
    # the sense motion is nulled: far below the open-loop motion
    zs = np.hypot(run.channel("sense_re"), run.channel("sense_im"))[-20:].mean()
    assert zs < 1e-3 * am_small.figures["sense_per_drive_per_deg_s"] * 20 * 0.02
    # without quadrature nulling (envelope) the rate is the same
    env = simulate_gyro(rom, GyroOptions(readout="rebalance", rate="20", duration_s=0.3,
                                         fidelity="envelope", drive_amplitude=0.02,
                                         loops=LoopOptions(quadrature_nulling=False)))
    assert env.figures["rate_estimate_deg_s"] == pytest.approx(20.0, rel=1e-3)


def test_rebalance_works_on_mismatched_modes():
    """Force-to-rebalance at a 102 Hz mode split (Δτ_s ≈ 19): the PI's zero on the detuned
    sense pole keeps the loop stable (a real zero left a lightly damped fast pole that the
    sampling delay destabilised: contact); the rate equals the AM readout's and the sense
    motion is nulled, in both fidelities; the designed loop keeps its margins."""
    from beamgyro.gyro.loops import design_loops
    from beamgyro.gyro.plant import gyro_plant

    mis = rom_at(Device.thesis(), OperatingPoint(sense_dc=8.0, quality_factor=2000.0))
    pl = gyro_plant(mis)
    w = pl.backbone_omega(0.1)
    assert abs(pl.omega_sense - w) * pl.tau_sense > 10  # far from matched
    d = design_loops(pl, LoopOptions(), 0.1)
    assert d.rebalance_kp_imag != 0.0 and d.rebalance_phase_margin_deg > 45
    am = simulate_gyro(mis, GyroOptions(readout="am", rate="50", duration_s=0.6))
    full = simulate_gyro(mis, GyroOptions(readout="rebalance", rate="50", duration_s=0.6))
    assert full.success and full.figures["locked"], full.message
    assert full.figures["rate_estimate_deg_s"] == pytest.approx(
        am.figures["rate_estimate_deg_s"], rel=3e-3)
    zs = np.hypot(full.channel("sense_re"), full.channel("sense_im"))[-20:].mean()
    zs_open = np.hypot(am.channel("sense_re"), am.channel("sense_im"))[-20:].mean()
    assert zs < 1e-2 * zs_open
    env = simulate_gyro(mis, GyroOptions(readout="rebalance", rate="50", duration_s=2.0,
                                         fidelity="envelope"))
    assert env.success and env.figures["rate_estimate_deg_s"] == pytest.approx(50.0, rel=1e-3)


# -- imperfections: bias and quadrature -------------------------------------------------------
@pytest.mark.parametrize("field, zeta, channel, other", [
    ("damping_coupling", 1e-3, "rate_estimate_deg_s", "quadrature_deg_s"),
    ("stiffness_coupling", 2e-5, "quadrature_deg_s", "rate_estimate_deg_s")])
def test_bias_and_quadrature_from_couplings_are_linear_in_zeta_in_their_channels(
        field, zeta, channel, other):
    outs = []
    for z in (zeta, 2 * zeta):
        dev = Device.thesis().model_copy(update={"imperfections": {field: z}})
        rom = rom_at(dev)
        run = simulate_gyro(rom, GyroOptions(rate="0", duration_s=0.25, drive_amplitude=0.02))
        assert run.figures["locked"]
        # coupled linear 2-DOF: the sense row is forced by −(Ω̂ G_pq + C_pq) q̇ − K_pq q, so a
        # damping coupling reads as the rate C_pq/G_pq (in phase with the Coriolis force), a
        # stiffness coupling as the quadrature K_pq/(ω G_pq)
        nd = rom.n_drive
        g_pq = rom.gyroscopic[nd, 0]
        deg = rom.groups.kappa * DEG
        omega = 2 * math.pi * run.figures["drive_frequency_hz"] * rom.groups.kappa
        if field == "damping_coupling":
            closed = rom.coupling_damping[nd, 0] / g_pq / deg
        else:
            closed = rom.coupling_stiffness[nd, 0] / (omega * g_pq) / deg
        f = run.figures
        assert f[channel] == pytest.approx(closed, rel=1e-2)
        assert abs(f[other]) < 2e-2 * abs(closed)
        outs.append(f[channel])
    assert outs[1] == pytest.approx(2 * outs[0], rel=2e-3)  # linear in ζ


# -- envelope vs carrier-resolved -------------------------------------------------------------
def test_envelope_model_agrees_with_the_carrier_resolved_model(rom):
    opts = GyroOptions(readout="am", rate="step:0:50:0.15", duration_s=0.25,
                       drive_amplitude=0.1, record_rate_hz=5000.0)
    full = simulate_gyro(rom, opts)
    env = simulate_gyro(rom, GyroOptions(**{**opts.__dict__, "fidelity": "envelope"}))
    ff, fe = full.figures, env.figures
    assert ff["locked"] and fe["locked"]
    assert fe["lock_time_s"] == pytest.approx(ff["lock_time_s"], rel=0.05)
    assert fe["drive_frequency_hz"] == pytest.approx(ff["drive_frequency_hz"], abs=0.2)
    assert fe["vac_v"] == pytest.approx(ff["vac_v"], rel=0.02)
    assert fe["rate_estimate_deg_s"] == pytest.approx(ff["rate_estimate_deg_s"], rel=2e-3)
    # the step responses along the record
    t = full.time_s
    ye = np.interp(t, env.time_s, env.channel("rate_deg_s"))
    sel = t > 0.15
    # (the two sample the electronics differently: one drive cycle / one envelope step)
    assert np.max(np.abs(ye[sel] - full.channel("rate_deg_s")[sel])) < 0.04 * 50

    def rise(r):
        y, tt = r.channel("rate_deg_s"), r.time_s
        i = tt > 0.15
        return np.interp(45.0, y[i], tt[i]) - np.interp(5.0, y[i], tt[i])

    assert rise(env) == pytest.approx(rise(full), rel=0.05)
    assert env.wall_s < full.wall_s


def test_rebalance_gains_keep_the_drive_cycle_closed_loop_pole(rom):
    from beamgyro.gyro.envelope import rebalance_gains
    from beamgyro.gyro.plant import gyro_plant

    pl = gyro_plant(rom)
    tau = pl.tau_sense
    kp, ki = 2.0, 2.0 / tau  # ω_c = 2/τ_s: the default rebalance bandwidth
    t_c = 2 * math.pi / pl.omega_drive
    p_c = 1 - (kp + ki * t_c) * (1 - math.exp(-t_c / tau))
    # at the design's own sample time: the same loop gain, the zero moved by O((t_c/τ)²)
    kp1, ki1 = rebalance_gains(kp, ki, tau, t_c, t_c)
    assert kp1 + ki1 * t_c == pytest.approx(kp + ki * t_c, rel=1e-12)
    assert kp1 == pytest.approx(kp, rel=1e-4)
    for dt in (tau / 48, tau / 8, 2 * tau):
        kpd, kid = rebalance_gains(kp, ki, tau, t_c, dt)
        a = math.exp(-dt / tau)
        # the sampled loop's characteristic polynomial:
        # (z − 1)(z − a) + ((K_p + K_iΔt)z − K_p)(1 − a)
        g = (kpd + kid * dt) * (1 - a)
        poles = np.sort(np.roots([1.0, -(1 + a) + g, a - kpd * (1 - a)]).real)
        assert poles == pytest.approx(np.sort([a, p_c ** (dt / t_c)]), abs=1e-12)


def test_rebalance_envelope_agrees_with_the_carrier_resolved_loop_at_any_step(rom):
    from beamgyro.gyro.envelope import envelope_step_s
    from beamgyro.gyro.plant import gyro_plant

    opts = GyroOptions(readout="rebalance", rate="step:0:50:0.15", duration_s=0.25,
                       drive_amplitude=0.1, record_rate_hz=5000.0)
    full = simulate_gyro(rom, opts)
    pl = gyro_plant(rom)
    assert envelope_step_s(pl, opts) == pytest.approx(pl.tau_sense * pl.kappa / 8, rel=0.05)

    def rise(r):
        y, tt = r.channel("rate_deg_s"), r.time_s
        i = tt > 0.15
        return np.interp(45.0, y[i], tt[i]) - np.interp(5.0, y[i], tt[i])

    for dt in (None, pl.tau_sense * pl.kappa / 48):
        env = simulate_gyro(rom, GyroOptions(**{**opts.__dict__, "fidelity": "envelope",
                                                "envelope_dt_s": dt}))
        assert env.figures["locked"]
        assert env.figures["rate_estimate_deg_s"] == pytest.approx(
            full.figures["rate_estimate_deg_s"], rel=2e-3)
        assert rise(env) == pytest.approx(rise(full), rel=0.02)


# -- rate bandwidth ---------------------------------------------------------------------------
def _gain(rom, freq, amp=5.0, lowpass=0.0, settle=0.35):
    from beamgyro.gyro.characterize import _sine_gain

    run = simulate_gyro(rom, GyroOptions(
        rate=f"sine:{amp}:{freq}", fidelity="envelope", drive_amplitude=0.02,
        duration_s=settle + 6 / freq, loops=LoopOptions(lowpass=lowpass),
        record_rate_hz=max(400.0, 40 * freq)))
    return _sine_gain(run, amp, freq, settle)[0]


def test_rate_bandwidth_matched_is_the_sense_half_bandwidth(rom):
    from beamgyro.gyro.plant import gyro_plant

    fh = gyro_plant(rom).sense_half_bandwidth_hz
    # f_p/(2Q) with the thesis' damping c = m ω₀/Q: ω₀ the zero-DC sense frequency
    r0 = rom.with_operation(check=False, rotation_rate=0.0)
    assert fh == pytest.approx(r0.natural_omega[1] / (2 * math.pi * r0.groups.kappa)
                               / (2 * rom.device.operation.quality_factor_sense), rel=1e-12)
    g0 = _gain(rom, 0.05 * fh)
    assert g0 == pytest.approx(1.0, rel=5e-3)
    assert _gain(rom, fh) / g0 == pytest.approx(1 / math.sqrt(2), rel=0.02)


def test_rate_bandwidth_mismatched_follows_the_closed_form(rom):
    from beamgyro.gyro.characterize import DatasheetOptions
    from beamgyro.gyro.closed_forms import bandwidth_closed_form
    from beamgyro.gyro.plant import gyro_plant

    mis = rom_at(Device.thesis(), OperatingPoint(sense_dc=8.0, quality_factor=2000.0))
    pl = gyro_plant(mis)
    df = abs(pl.drive_frequency_hz - pl.sense_frequency_hz)
    assert df > 8 * pl.sense_half_bandwidth_hz
    bw = bandwidth_closed_form(pl, DatasheetOptions(drive_amplitude=0.02,
                                                    loops=LoopOptions(lowpass=0.0)))
    # Δ ≫ damping: the sidebands at ω ± ω_m see H ∝ 1/(Δ ∓ ω_m), the in-phase gain is
    # Δ²/|Δ² − ω_m²| (a peak at the split), −3 dB beyond it at ω_m = Δ √(1 + √2)
    assert bw == pytest.approx(df * math.sqrt(1 + math.sqrt(2)), rel=0.03)
    g0 = _gain(mis, 0.02 * df, settle=1.0)
    assert _gain(mis, bw, settle=1.0) / g0 == pytest.approx(1 / math.sqrt(2), rel=0.03)


# -- noise ------------------------------------------------------------------------------------
def test_arw_without_electronics_noise_equals_linear_noise_theory(rom):
    from beamgyro.gyro.plant import gyro_plant
    from beamgyro.noise.allan import allan_analysis
    from beamgyro.noise.linear import linear_mtn

    amp = 0.05
    run = simulate_gyro(rom, GyroOptions(fidelity="envelope", duration_s=300.0,
                                         drive_amplitude=amp, temperature_k=298.15, seed=0,
                                         record_rate_hz=200.0))
    pl = gyro_plant(rom)
    t = run.time_s
    fs = 1.0 / float(np.median(np.diff(t)))  # record rows are whole envelope steps
    al = allan_analysis(run.channel("rate_deg_s")[t > 0.5], fs,
                        1.25 * pl.tau_sense * pl.kappa)
    lin = linear_mtn(rom)  # `beamgyro noise` at the device's V_AC: ARW ∝ 1/drive amplitude
    expected = lin.arw_deg_per_sqrt_h * lin.drive_amplitude / amp
    lo, hi = al.ci
    assert lo <= expected <= hi


def test_electronics_flicker_gives_the_allan_floor_of_its_psd(rom):
    import allantools

    from beamgyro.gyro.plant import gyro_plant

    en, fc, amp = 2e-6, 50.0, 0.1
    run = simulate_gyro(rom, GyroOptions(fidelity="envelope", duration_s=200.0,
                                         drive_amplitude=amp, readout_noise_v_per_sqrt_hz=en,
                                         readout_noise_corner_hz=fc, record_rate_hz=200.0))
    pl = gyro_plant(rom)
    ref = abs(pl.sense_ratio_per_deg_s(pl.backbone_omega(amp)))
    # pick-off noise S_n = (e_n/g)², g = V_v; demodulated flicker PSD 2 S_n f_c/f per channel,
    # in rate units over the scale factor: h/f, Allan floor √(2 ln 2 h) (flicker FM)
    h = 2 * (en / rom.sense_dc) ** 2 * fc / (ref * amp) ** 2
    t = run.time_s
    fs = 1.0 / float(np.median(np.diff(t)))
    _, ad, _, _ = allantools.oadev(run.channel("rate_deg_s")[t > 1], rate=fs,
                                   data_type="freq", taus=[1.0, 4.0])
    assert ad == pytest.approx(math.sqrt(2 * math.log(2) * h), rel=0.1)


def test_seeded_envelope_noise_does_not_depend_on_the_chunk_sizes(rom, monkeypatch):
    """A seed fixes the realisation: the same record whatever the compiled chunks' sizes.

    The chunk size follows the wall clock (``interrupt.next_chunk``); the thermal, white and
    each flicker component's stream are drawn in order, so the record is the same (before
    issue 22 the sources shared one stream interleaved per chunk).
    """
    import beamgyro.gyro.envelope as envelope

    opts = GyroOptions(fidelity="envelope", duration_s=0.5, drive_amplitude=0.1,
                       temperature_k=300.0, readout_noise_v_per_sqrt_hz=1e-6,
                       readout_noise_corner_hz=20.0, seed=7, envelope_dt_s=2e-5)
    first = simulate_gyro(rom, opts)
    assert opts.duration_s / opts.envelope_dt_s > 4 * 4096  # several chunks either way
    sizes = iter([257, 5000, 300, 1 << 14] * 1000)
    monkeypatch.setattr(envelope, "next_chunk", lambda *a, **k: next(sizes))
    again = simulate_gyro(rom, opts)
    assert first.record.shape == again.record.shape
    # the same realisation: the compiled steps' arithmetic differs by chunk in the last bits
    # (growing to 1e-6 of a channel's spread here); another realisation differs by O(1) of it
    spread = first.record.std(axis=0) + 1e-300
    assert np.max(np.abs(first.record - again.record) / spread) < 1e-4
    other = simulate_gyro(rom, GyroOptions(**{**opts.__dict__, "seed": 8}))
    assert not np.array_equal(first.record, other.record)


# -- FM ---------------------------------------------------------------------------------------
def test_fm_readout_matches_the_fm_calibration(rom):
    from beamgyro.rotating import split_from_rate

    hq = rom_at(Device.thesis(), OperatingPoint(quality_factor=1e4))
    for rate in (300.0, -300.0):
        run = simulate_gyro(hq, GyroOptions(readout="fm", rate=repr(rate), duration_s=5.0,
                                            fidelity="envelope", drive_amplitude=0.003,
                                            record_rate_hz=100.0))
        f = run.figures
        assert f["locked"]
        assert abs(f["split_hz"]) == pytest.approx(split_from_rate(hq, rate), rel=5e-3)
        assert f["rate_estimate_deg_s"] == pytest.approx(rate, rel=5e-3)


@pytest.mark.parametrize("fidelity", ["full", "envelope"])
def test_an_interrupt_keeps_the_partial_record(rom, fidelity):
    calls = []

    def progress(done, total):
        calls.append(done)
        raise KeyboardInterrupt

    run = simulate_gyro(rom, GyroOptions(fidelity=fidelity, duration_s=5.0, rate="10"),
                        progress=progress)
    assert run.outcome == "interrupted" and not run.success
    assert run.message.startswith("interrupted")
    assert calls and run.record.shape[0] > 0 and 0 < run.simulated_s < 5.0


def test_fm_split_operation_on_the_axes_matches_the_fm_calibration():
    from beamgyro.rotating import split_from_rate

    # mismatch ≈ 102 Hz ≫ the Coriolis split: the split grows as (kΩ)²/(2Δ), |Ω| is read
    mis = rom_at(Device.thesis(), OperatingPoint(sense_dc=8.0, quality_factor=2000.0))
    run = simulate_gyro(mis, GyroOptions(readout="fm", rate="2000", duration_s=0.6,
                                         drive_amplitude=0.003, record_rate_hz=200.0,
                                         loops=LoopOptions(fm_modes="axes")))
    f = run.figures
    change = split_from_rate(mis, 2000.0) - split_from_rate(mis, 0.0)
    assert abs(f["split_hz"]) == pytest.approx(split_from_rate(mis, 2000.0), abs=0.02 * change)
    assert f["rate_estimate_deg_s"] == pytest.approx(2000.0, rel=0.02)


# -- CLI --------------------------------------------------------------------------------------
def test_cli_gyro_json_and_errors(tmp_path):
    from typer.testing import CliRunner

    from beamgyro.cli import app

    save = tmp_path / "run.nc"
    r = CliRunner().invoke(app, ["gyro", "--readout", "rebalance", "--rate", "10",
                                 "--duration", "0.3", "--fidelity", "envelope", "--json",
                                 "--save", str(save)])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    for key in ("rate_estimate_deg_s", "quadrature_deg_s", "drive_dynamic_amplitude",
                "drive_frequency_hz", "locked", "lock_time_s", "sense_per_drive_per_deg_s"):
        assert key in data
    assert data["rate_estimate_deg_s"] == pytest.approx(10.0, rel=1e-3)
    import xarray as xr

    with xr.open_dataset(save) as ds:
        assert ds["rate_deg_s"].attrs["units"] == "deg/s" and ds.sizes["time"] > 100
    for args, word in ((["--rate", "sine:1"], "rate"), (["--duration", "-1"], "--duration"),
                       (["--drive-amplitude", "2"], "--drive-amplitude"),
                       (["--temperature", "300"], "--temperature")):
        r = CliRunner().invoke(app, ["gyro", "--json", *args])
        assert r.exit_code == 2 and word in r.output and r.stdout.strip() == "" or \
            r.exit_code == 2 and word in r.output
