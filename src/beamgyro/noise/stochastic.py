"""Stochastic simulation of the noisy gyroscope: demodulation, calibration, Allan analysis.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from beamgyro._core.interrupts import check, compiled, deferred
from beamgyro._core.result import Result
from beamgyro.device import DeviceError, check_number
from beamgyro.noise.allan import AllanResult, allan_analysis, readout_factor
from beamgyro.noise.labels import to_dataset
from beamgyro.noise.linear import (
    _DEG,
    BOLTZMANN,
    DEFAULT_TEMPERATURE_K,
    TEMPERATURE_RANGE_K,
    LinearGyroscope,
    LinearNoiseResult,
    SimModel,
    _excitation,
    _jsonable,
    _rom_at_rate,
    linear_mtn,
    thermal_energy,
)
from beamgyro.noise.nonlinear import OrbitNoiseResult, periodic_orbit_noise
from beamgyro.noise.propagator import _Stepper, _stepper


@dataclass(frozen=True, eq=False, repr=False)
class NoiseSimulationResult(Result):
    """Stochastic simulation of the noisy sensor (see :func:`simulate_noise`).

    Attributes
    ----------
    model : "linear" (exact propagator of the linearised ROM) or "nonlinear" (full ROM).
    duration_s, seed, steps_per_period, sample_rate_hz : record length [s], RNG seed, time
        steps per forcing period, rate output rate [Hz] (block averages over whole periods).
    excitation_hz, vac_v, temperature_k : operating point.
    time_s, rate_deg_s : rate output record (zero input rate, thermal noise only).
    sense_power : mean v_c² per block [gap²] (equipartition checks).
    scale_factor_gap_per_deg_s : rate-channel scale factor abs(d(sense amplitude)/dΩ) per °/s
        from the noise-free calibration (symmetric difference of runs at ±Ω_cal: the
        quadrature and any bias cancel).
    scale_factor_analytic_gap_per_deg_s : the same from the analysis of the model simulated
        (``analytic_model``).
    demodulation_phase_rad : phase of the rate channel (the Coriolis response, d(I, Q)/dΩ)
        relative to cos Ω_e t; the rate is the projection of (I, Q) on it.
    drive_amplitude, drive_amplitude_analytic : simulated / analytic (model simulated) first
        harmonic abs(w_c) [gap].
    allan : AllanResult (ARW with its confidence interval).
    arw_analytic_deg_per_sqrt_h : analytic ARW of the model simulated (physical convention),
        the value to compare the simulated ARW with: ``model="linear"``: the linear analysis
        (linearisation about the static equilibrium); ``model="nonlinear"``: the full ROM
        linearised about its periodic orbit (:func:`periodic_orbit_noise`).
    arw_expected_deg_per_sqrt_h : the linear analytic ARW rescaled to the simulated drive
        amplitude (the noise-equivalent rate is ∝ 1/drive amplitude), a cross-check.
    rate_noise_density_analytic : ρ [°/s/√Hz] of the model simulated.
    analytic_model : which analysis ``*_analytic*`` is ("linear" or "periodic orbit").
    arw_linear_deg_per_sqrt_h, arw_nonlinear_deg_per_sqrt_h : both analytic ARWs (linear
        analysis; full ROM about its periodic orbit, NaN where no orbit).
    scale_factor_linear_gap_per_deg_s, scale_factor_nonlinear_gap_per_deg_s : both analytic
        scale factors [gap per °/s] (same two analyses).
    drive_amplitude_linear, drive_amplitude_nonlinear : both analytic drive amplitudes abs(w_c)
        [gap] (same two analyses).
    analytic_message : "ok" or why the periodic-orbit analysis has no value.
    arw_analytic_readout_deg_per_sqrt_h : the analytic ARW as the Allan read-out at τ* sees
        it (:func:`beamgyro.noise.allan.readout_factor` of the linear sense-noise PSD, times
        ``arw_analytic_deg_per_sqrt_h``): equal to it for a matched sensor, a few % above at
        short τ* on a mismatched one (the demodulated sense resonance); NaN without an Allan
        analysis. The value the simulated ARW is judged against.
    analytic_disagrees : True when the Allan analysis succeeded and
        ``arw_analytic_readout_deg_per_sqrt_h`` lies outside the simulated ARW's confidence
        interval (then ``success=False`` and the message says so).
    sense_time_constant_s : τ_c = 2 m_p/c_p.
    outcome : "ok", "contact" (pull-in during the run), "nonfinite" or "interrupted".
    success, message : True when the run completed (``outcome="ok"``), the Allan analysis
        succeeded and the analytic ARW of the model simulated lies inside the simulated ARW's
        confidence interval (False, with a message saying so, when it does not); the message
        joins the notes of the run ("ok" when there are none).
    wall_s, speed : wall-clock seconds and simulated seconds per wall-clock second (the
        periodic-orbit reference, ~0.1 s, is in ``wall_s`` but not in ``speed``).
    """

    model: str
    duration_s: float
    seed: int | None
    steps_per_period: int
    sample_rate_hz: float
    excitation_hz: float
    vac_v: float
    temperature_k: float
    time_s: np.ndarray
    rate_deg_s: np.ndarray
    sense_power: np.ndarray
    scale_factor_gap_per_deg_s: float
    scale_factor_analytic_gap_per_deg_s: float
    demodulation_phase_rad: float
    drive_amplitude: float
    drive_amplitude_analytic: float
    allan: AllanResult
    arw_analytic_deg_per_sqrt_h: float
    arw_expected_deg_per_sqrt_h: float
    rate_noise_density_analytic: float
    sense_time_constant_s: float
    outcome: str
    success: bool
    message: str
    wall_s: float
    speed: float
    analytic_model: str = "linear"
    arw_linear_deg_per_sqrt_h: float = math.nan
    arw_nonlinear_deg_per_sqrt_h: float = math.nan
    scale_factor_linear_gap_per_deg_s: float = math.nan
    scale_factor_nonlinear_gap_per_deg_s: float = math.nan
    drive_amplitude_linear: float = math.nan
    drive_amplitude_nonlinear: float = math.nan
    analytic_message: str = "ok"
    analytic_disagrees: bool = False
    arw_analytic_readout_deg_per_sqrt_h: float = math.nan

    @property
    def arw_deg_per_sqrt_h(self) -> float:
        """Simulated angle random walk [°/√h]."""
        return self.allan.arw_deg_per_sqrt_h

    @property
    def analytic_within_ci(self) -> bool:
        """The analytic ARW of the model simulated lies inside the simulated ARW's interval."""
        lo, hi = self.allan.ci
        return bool(lo <= self.arw_analytic_deg_per_sqrt_h <= hi)

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: the rate record along ``time`` [s], the Allan deviation along
        ``tau`` [s], the scalars with units (netCDF-safe attributes)."""
        import xarray as xr

        fields = {k: v for k, v in self.__dict__.items() if k != "allan"}
        fields |= {"simulated_arw_deg_per_sqrt_h": self.allan.arw_deg_per_sqrt_h,
                   "analytic_within_ci": self.analytic_within_ci}
        ds = to_dataset(fields, dims={"rate_deg_s": "time", "sense_power": "time"},
                        coords={"time": "time_s"},
                        title=f"stochastic noise simulation ({self.model} model)")
        al = self.allan.to_xarray()
        al = al.rename({k: f"allan_{k}" for k in al.data_vars})
        ds = xr.merge([ds, al], combine_attrs="override")
        ds.attrs["allan_message"] = self.allan.message
        return ds

    def to_dict(self, series: bool = False) -> dict:
        """JSON-ready dictionary (the rate record only with ``series=True``)."""
        out = {k: v for k, v in self.__dict__.items()
               if k not in ("time_s", "rate_deg_s", "sense_power", "allan")}
        out |= {"simulated_arw_deg_per_sqrt_h": self.allan.arw_deg_per_sqrt_h,
                "ci": list(self.allan.ci), "analytic_within_ci": self.analytic_within_ci,
                "allan": {"tau_s": self.allan.tau_s, "adev_deg_s": self.allan.adev_deg_s,
                          "adev_err_deg_s": self.allan.adev_err_deg_s,
                          "tau_arw_s": self.allan.tau_arw_s, "edf": self.allan.edf,
                          "ci_level": self.allan.ci_level, "message": self.allan.message}}
        if series:
            out |= {"time_s": self.time_s, "rate_deg_s": self.rate_deg_s}
        return _jsonable(out)


def _check_kernel_force(st: _Stepper, rom: Any, vac: float) -> None:
    """The compiled remainder must reproduce ``rom.electrostatic_force`` (the one place)."""
    from beamgyro.noise.split_step import electrostatic_remainder

    n = rom.n_dof
    y = 1e-3 * np.linspace(0.5, 1.5, n)
    out = np.zeros(n)
    cs = 0.3
    compiled(electrostatic_remainder, y, out, st.s0, st.ke, st.f0, st.fac, st.packed, cs)
    ref = (np.asarray(rom.electrostatic_force(st.s0 + y, rom.drive_dc + vac * cs, rom.sense_dc))
           - st.f0 - st.ke @ y - st.fac * cs)
    if not np.allclose(out, ref, rtol=1e-9, atol=1e-12 * float(np.max(np.abs(st.f0)) + 1e-30)):
        raise RuntimeError("compiled electrostatic force disagrees with "
                           "ReducedOrderModel.electrostatic_force")


class _Runner:
    """Chunked driver of the compiled kernel (progress, interruption, random numbers)."""

    def __init__(self, rom: Any, st: _Stepper, vac: float, n_per_period: int,
                 steps_per_block: int, nonlinear: bool, half_h: float) -> None:
        self.rom, self.st, self.vac = rom, st, vac
        self.n_per_period, self.spb = n_per_period, steps_per_block
        self.nonlinear, self.half_h = nonlinear, half_h
        k = np.arange(n_per_period)
        self.cos_tab = np.cos(2 * math.pi * k / n_per_period)
        self.sin_tab = np.sin(2 * math.pi * k / n_per_period)
        self.k = 0

    def run(self, x: np.ndarray, n_blocks: int, rng: np.random.Generator | None,
            progress: Callable[[int, int], object] | None = None, done0: int = 0,
            total: int = 0) -> tuple[np.ndarray, int, bool]:
        from beamgyro._core.compiling import first_call
        from beamgyro.noise.split_step import run_blocks
        from beamgyro.numerics import status as istatus

        d = x.size
        out = np.zeros((n_blocks, 5))
        chunk = max(1, (1 << 18) // self.spb)
        dummy = np.zeros((1, d))
        st = self.st
        done, status = 0, istatus.OK
        interrupted = False
        try:
            # SIGINT only recorded: run_blocks (in place) is called inside the deferred
            # context and the request is answered between chunks (beamgyro._core.interrupts)
            with deferred():
                while done < n_blocks:
                    check()
                    nb = min(chunk, n_blocks - done)
                    noise = dummy if rng is None else rng.standard_normal((nb * self.spb, d))
                    with first_call(run_blocks):  # a warm-up may be compiling it
                        status, got = run_blocks(
                            x, self.k, nb, self.spb, self.n_per_period, st.phi, st.zre,
                            st.zim, st.chol, noise, rng is not None, self.cos_tab,
                            self.sin_tab, self.nonlinear, st.packed, st.s0, st.ke, st.f0,
                            st.fac, self.half_h, out[done:])
                    self.k += got * self.spb
                    done += got
                    if status != istatus.OK:
                        break
                    if progress is not None:
                        progress(done0 + done, total)
                check()
        except KeyboardInterrupt:
            interrupted = True
        self.status = ("ok" if status == istatus.OK else
                       "contact" if istatus.is_contact(status) else "nonfinite")
        if interrupted:
            self.status = "interrupted"
        return out[:done], done, self.status == "ok"


def simulate_noise(rom: Any, *, duration_s: float = 10.0, seed: int | None = 0,
                   model: SimModel = "nonlinear", vac_v: float | None = None,
                   sigma_hz: float = 0.0, temperature_k: float = DEFAULT_TEMPERATURE_K,
                   boltzmann: float = BOLTZMANN, steps_per_period: int | None = None,
                   output_rate_hz: float = 1000.0, calibration_rate_deg_s: float = 10.0,
                   noise_axes: Literal["both", "sense"] = "both", white_factor: float = 20.0,
                   ci_level: float = 0.95, initial: Literal["stationary", "rest"] = "stationary",
                   progress: Callable[[int, int], object] | None = None
                   ) -> NoiseSimulationResult:
    """Simulate the noisy gyroscope at zero input rate and read the ARW off an Allan deviation.

    1. Thermal force on every axis with ⟨f_i f_j⟩ = 2 θ_i C_ij δ(t̂ − t̂') (two-sided PSD
       2 k_B T c, module doc), integrated by the exponential Strang splitting of
       :mod:`beamgyro.noise.split_step` (linear part exact in distribution for any step, the
       electrostatic remainder as half kicks). ``model="linear"`` drops the remainder (exact
       propagator of the linearised ROM); ``"nonlinear"`` is the full ROM (thesis eqs. 5.3-5.6).
    2. Drive V_w = V_DC + V_AC cos Ω_e t at f_q + σ; synchronous demodulation of v_c with
       cos/sin Ω_e t, boxcar low-pass over whole forcing periods (rate samples at about
       ``output_rate_hz``).
    3. Noise-free runs at ±``calibration_rate_deg_s`` give the rate channel: the scale factor
       and the phase of the Coriolis response, d(I, Q)/dΩ by their symmetric difference (the
       rate-independent sense motion, e.g. the quadrature of ``stiffness_coupling`` in phase
       with the drive displacement, cancels); the rate is the projection of (I, Q) on that
       direction, so quadrature is rejected.
    4. Allan deviation and ARW (:func:`allan_analysis`), compared with the analytic ARW of the
       model simulated: outside the interval the result has ``success=False`` and says so.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    duration_s : float, optional
        Simulated physical time of the rate record [s].
    seed : int, optional
        Seed of the ``numpy.random.Generator`` (reproducible); None for fresh entropy.
    model : {"linear", "nonlinear"}, optional
        "linear" (exact propagator of the linearised ROM) or "nonlinear" (full ROM).
    vac_v, sigma_hz : float, optional
        AC amplitude [V] (default the ROM's) and detuning from f_q [Hz].
    temperature_k, boltzmann : float, optional
        T [K], k_B [J/K].
    steps_per_period : int, optional
        Default 16 (linear; exact anyway) or 32 (nonlinear; Strang error ~3e-5 in the drive
        amplitude at V_AC = 0.43 V against shooting).
    output_rate_hz : float, optional
        Target rate of the output samples [Hz]; each sample averages a whole number of forcing
        periods (about f_e/``output_rate_hz``).
    calibration_rate_deg_s : float, optional
        Input rate [°/s] of the noise-free calibration run (scale factor and phase).
    noise_axes : {"both", "sense"}, optional
        Thermal force on "both" axes (default) or only the "sense" axis.
    white_factor : float, optional
        The ARW is read at τ* ≥ white_factor·τ_c (:func:`allan_analysis`).
    ci_level : float, optional
        Confidence level of the ARW interval (:func:`allan_analysis`).
    initial : {"stationary", "rest"}, optional
        "stationary" (default): start on the periodic steady state of the linearisation plus
        a sample of its stationary thermal distribution (no burn-in needed on the linear
        path); "rest": start at the static equilibrium at rest (the record then contains the
        transient; used by the equipartition test).
    progress : callable, optional
        ``progress(blocks_done, blocks_total)`` after every chunk. A SIGINT
        (:mod:`beamgyro._core.interrupts`, answered between chunks) or KeyboardInterrupt returns
        the partial record (``outcome="interrupted"``, message starting with "interrupted").

    Returns
    -------
    NoiseSimulationResult
        The rate record, its Allan analysis and the analytic values to compare with. Contact
        (pull-in) during the run is an outcome, not an exception.
    """
    t_wall = time.perf_counter()
    if model not in ("linear", "nonlinear"):
        raise ValueError(f"model = {model!r}: must be 'linear' or 'nonlinear'")
    if noise_axes not in ("both", "sense"):
        raise ValueError(f"noise_axes = {noise_axes!r}: must be 'both' or 'sense'")
    if initial not in ("stationary", "rest"):
        raise ValueError(f"initial = {initial!r}: must be 'stationary' or 'rest'")
    duration_s = check_number("duration_s", duration_s, positive=True)
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    temperature_k = check_number("temperature_k", temperature_k, low=TEMPERATURE_RANGE_K[0],
                                 high=TEMPERATURE_RANGE_K[1])
    cal_deg = check_number("calibration_rate_deg_s", calibration_rate_deg_s, positive=True)
    output_rate_hz = check_number("output_rate_hz", output_rate_hz, positive=True)
    nonlinear = model == "nonlinear"
    npp = (32 if nonlinear else 16) if steps_per_period is None else int(steps_per_period)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                             or seed < 0):
        raise DeviceError(f"seed = {seed!r}: must be None or an integer >= 0")
    if npp < 4:
        raise DeviceError(f"steps_per_period = {steps_per_period!r}: must be >= 4")
    r0 = _rom_at_rate(rom, 0.0)
    rc = (_rom_at_rate(rom, cal_deg * _DEG), _rom_at_rate(rom, -cal_deg * _DEG))
    fe, om = _excitation(r0, sigma_hz)
    kappa = r0.groups.kappa
    h = 2.0 * math.pi / (om * npp)
    periods_per_block = max(1, int(round(fe / output_rate_hz)))
    spb = periods_per_block * npp
    fs = fe / periods_per_block
    n_blocks = max(1, int(math.ceil(duration_s * fs)))
    theta = thermal_energy(r0, temperature_k, boltzmann)
    rows = np.ones(r0.n_dof)
    if noise_axes == "sense":
        rows[: r0.n_drive] = 0.0
    st_noise = _stepper(r0, om, h, vac, theta, rows)
    st_cal = tuple(_stepper(r, om, h, vac, theta, None) for r in rc)
    if nonlinear:
        _check_kernel_force(st_noise, r0, vac)
    lin = linear_mtn(r0, vac_v=vac, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     boltzmann=boltzmann)
    t_an = time.perf_counter()
    orb = periodic_orbit_noise(r0, vac_v=vac, sigma_hz=sigma_hz, temperature_k=temperature_k,
                               boltzmann=boltzmann)
    t_an = time.perf_counter() - t_an   # analytic reference: not part of ``speed``
    tau_c = lin.sense_time_constant_s
    tau_slow = max(2.0 * r0.mass[i, i] / r0.damping[i, i] for i in range(r0.n_dof)) * kappa
    burn = int(math.ceil(10.0 * tau_slow * fs)) if nonlinear else 0
    rng = np.random.default_rng(seed)
    messages: list[str] = []

    # calibration (noise free) of the rate channel: d(I, Q)/dΩ by the symmetric difference of
    # runs at ±Ω_cal. Its magnitude is the scale factor, its direction the demodulation phase
    # of the Coriolis response; the rate-independent sense motion (the quadrature of ζ_k, in
    # phase with the drive displacement, and any bias) cancels and is not counted as rate.
    n_cal = burn + max(4, int(math.ceil(2.0 * tau_c * fs)) if nonlinear else 4)
    iq_pm, wq_pm = [], []
    for r_c, st_c in zip(rc, st_cal, strict=True):
        cal = _Runner(r_c, st_c, vac, npp, spb, nonlinear, 0.5 * h)
        out_c, got_c, ok_c = cal.run(st_c.x_steady.copy(), n_cal, None)
        if not ok_c or got_c <= burn:
            return _failed_sim(model, duration_s, seed, npp, fs, fe, vac, temperature_k, lin,
                               cal.status, _ended("calibration run", cal.status), t_wall, orb)
        iq_pm.append(out_c[burn:, :2].mean(axis=0))
        wq_pm.append(out_c[burn:, 3:5].mean(axis=0))
    iq = (iq_pm[0] - iq_pm[1]) / (2.0 * cal_deg)
    wq = 0.5 * (wq_pm[0] + wq_pm[1])
    sf = float(np.hypot(*iq))
    phase = float(math.atan2(iq[1], iq[0]))

    # noise run at zero rate
    run = _Runner(r0, st_noise, vac, npp, spb, nonlinear, 0.5 * h)
    if initial == "rest":
        x = np.zeros(2 * r0.n_dof)
    else:
        x = st_noise.x_steady + st_noise.stationary_factor @ rng.standard_normal(2 * r0.n_dof)
    total = burn + n_blocks
    if burn:
        _, got_b, ok_b = run.run(x, burn, rng, progress, 0, total)
        if not ok_b:
            return _failed_sim(model, duration_s, seed, npp, fs, fe, vac, temperature_k, lin,
                               run.status, _ended("burn-in", run.status), t_wall, orb)
    out, got, _ = run.run(x, n_blocks, rng, progress, burn, total)
    outcome = run.status
    if outcome == "interrupted":  # the record so far is analysed and kept
        messages.append(f"interrupted after {got} of {n_blocks} blocks "
                        f"({got / fs:.4g} of {duration_s:.4g} s simulated)")
    elif outcome != "ok":
        messages.append(f"noise run ended early ({outcome}) after {got} of {n_blocks} blocks")
    t = (np.arange(got) + 1) / fs
    if sf > 0 and math.isfinite(sf):
        rate = (out[:, 0] * iq[0] + out[:, 1] * iq[1]) / (sf * sf)
        allan = allan_analysis(rate, fs, tau_c, white_factor=white_factor, ci_level=ci_level)
    else:
        rate = np.full(got, np.nan)
        empty = np.empty(0)
        allan = AllanResult(empty, empty, empty, math.nan, (math.nan, math.nan), ci_level,
                            math.nan, math.nan, False, "no Coriolis signal (V_AC = 0 or "
                            "V_DC = 0): no scale factor, no rate record")
    if not allan.success:
        messages.append(allan.message)
    sf_lin = abs(st_cal[0].signal - st_cal[1].signal) / (2.0 * cal_deg)  # per °/s
    a_sim = float(np.hypot(*wq))
    if nonlinear and orb.success and abs(a_sim / orb.drive_amplitude - 1.0) > 1e-2:
        messages.append(f"the simulated drive amplitude {a_sim:.5g} is not the analysed "
                        f"periodic orbit's {orb.drive_amplitude:.5g} (another branch?): "
                        "arw_analytic_deg_per_sqrt_h does not apply")
    if nonlinear:
        an = ("periodic orbit", orb.arw_deg_per_sqrt_h, orb.scale_factor_gap_per_deg_s,
              orb.drive_amplitude, orb.rate_noise_density_deg_s_per_sqrt_hz)
    else:
        an = ("linear", lin.arw_deg_per_sqrt_h, sf_lin, lin.drive_amplitude,
              lin.rate_noise_density_deg_s_per_sqrt_hz)
    readout = math.nan
    if allan.success and math.isfinite(an[1]):
        readout = an[1] * _readout_factor(r0, om, vac, temperature_k, boltzmann, allan, tau_c)
    disagreement = _analytic_disagreement(allan, an[1], readout, an[0])
    if disagreement:
        messages.append(disagreement)
    wall = time.perf_counter() - t_wall
    return NoiseSimulationResult(
        model=model, duration_s=got / fs, seed=seed, steps_per_period=npp, sample_rate_hz=fs,
        excitation_hz=fe, vac_v=vac, temperature_k=temperature_k, time_s=t, rate_deg_s=rate,
        sense_power=out[:, 2].copy(), scale_factor_gap_per_deg_s=sf,
        scale_factor_analytic_gap_per_deg_s=an[2], demodulation_phase_rad=phase,
        drive_amplitude=float(np.hypot(*wq)), drive_amplitude_analytic=an[3],
        allan=allan, arw_analytic_deg_per_sqrt_h=an[1],
        arw_expected_deg_per_sqrt_h=lin.arw_deg_per_sqrt_h * lin.drive_amplitude
        / float(np.hypot(*wq)) if np.hypot(*wq) > 0 else math.inf,
        rate_noise_density_analytic=an[4],
        sense_time_constant_s=tau_c, outcome=outcome,
        success=outcome == "ok" and allan.success and not disagreement,
        message="; ".join(messages) or "ok", wall_s=wall,
        speed=(got / fs) / max(wall - t_an, 1e-9),
        analytic_disagrees=disagreement is not None,
        arw_analytic_readout_deg_per_sqrt_h=readout,
        **_analytic_fields(an[0], lin, sf_lin, orb))


def _readout_factor(rom: Any, omega: float, vac: float, temperature_k: float,
                    boltzmann: float, allan: AllanResult, tau_c: float) -> float:
    """What the Allan read-out at τ* makes of the analytic white level (sense noise PSD of the
    linearisation; 1 for a matched sensor, > 1 where a mismatched sense resonance beats)."""
    lg = LinearGyroscope.from_rom(rom, vac, temperature_k, boltzmann)
    nd, tu = lg.n_drive, lg.time_unit_s
    f_s = math.sqrt(lg.stiffness[nd, nd] / lg.mass[nd, nd]) / (2.0 * math.pi * tu)
    f_d = omega / (2.0 * math.pi * tu)

    def psd(f: np.ndarray) -> np.ndarray:
        return lg.rate_noise_psd(omega, 2.0 * math.pi * tu * f)

    return readout_factor(psd, allan.tau_arw_s, tau_c, peak_hz=abs(f_s - f_d),
                          width_hz=lg.sense_bandwidth_hz())


def _analytic_disagreement(allan: AllanResult, arw_analytic: float, arw_readout: float,
                           analytic_model: str) -> str | None:
    """Why a simulated ARW disagrees with the analytic ARW of the model simulated, or None.

    The simulation and its analysis are two methods for one quantity: the analytic value (as
    the Allan read-out at τ* sees it, ``arw_readout``) outside the simulated ARW's confidence
    interval means one of them is wrong (or, with probability 1 − ``ci_level`` for an honest
    run, a statistical outlier: a longer record or another seed tells which). No verdict
    without an Allan analysis or an analytic value.

    Parameters
    ----------
    allan : AllanResult
        The Allan analysis of the simulated rate record (its ARW and interval).
    arw_analytic : float
        The analytic ARW [°/√h] of the model simulated (white level).
    arw_readout : float
        The same as the Allan read-out at τ* sees it [°/√h].
    analytic_model : str
        Name of that analysis ("linear" or "periodic orbit"), for the message.

    Returns
    -------
    str or None
        The message, or None when the analytic value lies inside the interval (or no
        comparison is possible).
    """
    lo, hi = allan.ci
    if not (allan.success and math.isfinite(arw_readout) and math.isfinite(lo)
            and math.isfinite(hi)) or lo <= arw_readout <= hi:
        return None
    seen = ("" if abs(arw_readout / arw_analytic - 1.0) < 1e-3 else
            f"; {arw_readout:.4g} °/√h as the read-out at τ* = {allan.tau_arw_s:.3g} s sees it")
    return (f"the simulated ARW {allan.arw_deg_per_sqrt_h:.4g} °/√h disagrees with the "
            f"analytic ARW {arw_analytic:.4g} °/√h ({analytic_model}{seen}): outside its "
            f"{100 * allan.ci_level:g} % interval [{lo:.4g}, {hi:.4g}]")


def _ended(stage: str, status: str) -> str:
    """Message of a run that stopped before the rate record (starts with "interrupted" when
    a SIGINT stopped it)."""
    if status == "interrupted":
        return f"interrupted during the {stage}: no rate record yet"
    return f"{stage} ended: {status}"


def _analytic_fields(model: str, lin: LinearNoiseResult, sf_lin: float,
                     orb: OrbitNoiseResult) -> dict[str, Any]:
    return {"analytic_model": model, "arw_linear_deg_per_sqrt_h": lin.arw_deg_per_sqrt_h,
            "arw_nonlinear_deg_per_sqrt_h": orb.arw_deg_per_sqrt_h,
            "scale_factor_linear_gap_per_deg_s": sf_lin,
            "scale_factor_nonlinear_gap_per_deg_s": orb.scale_factor_gap_per_deg_s,
            "drive_amplitude_linear": lin.drive_amplitude,
            "drive_amplitude_nonlinear": orb.drive_amplitude,
            "analytic_message": orb.message}


def _failed_sim(model: str, duration_s: float, seed: int | None, npp: int, fs: float, fe: float,
                vac: float, temperature_k: float, lin: LinearNoiseResult, outcome: str,
                message: str, t_wall: float, orb: OrbitNoiseResult) -> NoiseSimulationResult:
    empty = np.empty(0)
    allan = AllanResult(empty, empty, empty, math.nan, (math.nan, math.nan), 0.95, math.nan,
                        math.nan, False, message)
    wall = time.perf_counter() - t_wall
    nl = model == "nonlinear"
    return NoiseSimulationResult(model, 0.0, seed, npp, fs, fe, vac, temperature_k, empty, empty,
                                 empty, math.nan, math.nan, math.nan, math.nan,
                                 orb.drive_amplitude if nl else lin.drive_amplitude, allan,
                                 orb.arw_deg_per_sqrt_h if nl else lin.arw_deg_per_sqrt_h,
                                 math.nan,
                                 orb.rate_noise_density_deg_s_per_sqrt_hz if nl
                                 else lin.rate_noise_density_deg_s_per_sqrt_hz,
                                 lin.sense_time_constant_s, outcome, False, message, wall, 0.0,
                                 **_analytic_fields("periodic orbit" if nl else "linear", lin,
                                                    orb.scale_factor_linear_gap_per_deg_s,
                                                    orb))
