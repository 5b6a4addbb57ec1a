"""IEEE-1431-style datasheet of the simulated gyroscope, measured as a test engineer would.

Procedure (each figure keeps its conditions in :attr:`Datasheet.conditions`):

1. **Input range** — the smallest of: the rotation-rate stability limit Ω_c of the structure
   (:func:`beamgyro.validity.rotation_limit`); for ``am`` the rate at which the sense motion
   reaches the linearity limit ``sense_linear_limit`` (gap fraction) of the parallel-plate
   pick-off; for ``rebalance`` the rate at which the feedback voltage reaches its limit; and
   the ``rate_cap_deg_s`` of the test.
2. **Scale factor and its nonlinearity** — constant-rate runs at ``sf_points`` rates over
   ± the input range (carrier-resolved model by default), the settled output averaged; a
   least-squares straight line gives the scale factor (raw output per °/s: AM sense/drive
   ratio, rebalance feedback volts, FM split Hz) and the nonlinearity = largest residual over
   the full-scale output, in ppm.
3. **Bias and quadrature** — the settled output of a zero-rate run (same fidelity).
4. **Bandwidth** — sine-rate runs (envelope model) at log-spaced frequencies; the output
   amplitude by a least-squares sine fit over whole periods, normalised by the lowest
   frequency's; the −3 dB frequency interpolated in log f.
5. **Noise** — a zero-rate record (envelope model) with the thermal force at T and the
   electronics noise (white density and 1/f corner at the pick-off); its overlapping Allan
   deviation (:func:`beamgyro.noise.allan.allan_analysis`) gives the angle random walk (with
   its confidence interval) and the bias instability min σ(τ)/0.664 over the τ with at least
   ten averages (IEEE 952; an upper bound flagged ``bias_instability_resolved = false`` when
   σ(τ) still falls at the longest of them).

Each figure has its analytic prediction beside it (:func:`predictions`): the linear 2-DOF
closed forms of :mod:`beamgyro.gyro.plant` and the linear noise theory of
:func:`beamgyro.noise.linear.linear_mtn`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..device import DeviceError, check_number
from ..numerics.roots import brentq
from .loops import LoopOptions
from .plant import GyroPlant, gyro_plant
from .simulate import DEFAULT_DRIVE_AMPLITUDE, GyroOptions, simulate_gyro

__all__ = ["Datasheet", "DatasheetOptions", "datasheet", "predictions"]


@dataclass(frozen=True)
class DatasheetOptions:
    """Test conditions of :func:`datasheet` (module doc).

    Attributes
    ----------
    readout : ``"am"``, ``"rebalance"`` or ``"fm"`` (:mod:`beamgyro.gyro.readout`).
    drive_amplitude : AGC set-point of the drive's dynamic amplitude [gaps].
    loops : loop settings (:class:`~beamgyro.gyro.loops.LoopOptions`).
    sf_fidelity : ``"full"`` or ``"envelope"``: model of the scale-factor and bias runs.
    sf_points : number of constant-rate runs of the scale-factor test (3 to 41), over
        ± the input range (FM: 0 to the input range).
    sf_duration_s : length of each scale-factor run [s] (its last quarter averaged).
    rate_cap_deg_s : largest rate of the test [°/s] (an input-range limit).
    sense_linear_limit : AM: sense motion [gap fraction] at which the pick-off stops being
        linear (an input-range limit).
    bw_amplitude_fraction : amplitude of the bandwidth test's sine rate, a fraction of the
        input range.
    bw_points : number of log-spaced frequencies of the bandwidth test (3 to 41), from a
        tenth to about 20 sense half-bandwidths.
    noise_duration_s : length of the zero-rate noise record [s] (envelope model).
    temperature_k : temperature of the thermal force of the noise record [K].
    readout_noise_v_per_sqrt_hz, readout_noise_corner_hz : electronics noise at the sense
        pick-off: white density [V/√Hz] and 1/f corner [Hz].
    pickoff_gain_v_per_gap : pick-off gain [V per gap fraction] (None: the sense DC voltage).
    seed : random seed of the noise record.
    """

    readout: str = "am"
    drive_amplitude: float = DEFAULT_DRIVE_AMPLITUDE
    loops: LoopOptions = field(default_factory=LoopOptions)
    sf_fidelity: str = "full"
    sf_points: int = 9
    sf_duration_s: float = 0.25
    rate_cap_deg_s: float = 1000.0
    sense_linear_limit: float = 0.05
    bw_amplitude_fraction: float = 0.1
    bw_points: int = 9
    noise_duration_s: float = 600.0
    temperature_k: float = 298.15
    readout_noise_v_per_sqrt_hz: float = 0.0
    readout_noise_corner_hz: float = 0.0
    pickoff_gain_v_per_gap: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if self.readout not in ("am", "rebalance", "fm"):
            raise DeviceError(f"readout = {self.readout!r}: must be one of am, rebalance, fm")
        if self.sf_fidelity not in ("full", "envelope"):
            raise DeviceError(f"sf_fidelity = {self.sf_fidelity!r}: must be full or envelope")
        check_number("drive_amplitude", self.drive_amplitude, positive=True, high=0.9)
        if not isinstance(self.sf_points, int) or not 3 <= self.sf_points <= 41:
            raise DeviceError(f"sf_points = {self.sf_points!r}: must be an integer in [3, 41]")
        if not isinstance(self.bw_points, int) or not 3 <= self.bw_points <= 41:
            raise DeviceError(f"bw_points = {self.bw_points!r}: must be an integer in [3, 41]")
        check_number("sf_duration_s", self.sf_duration_s, positive=True, high=60.0)
        check_number("rate_cap_deg_s", self.rate_cap_deg_s, positive=True, high=1e6)
        check_number("sense_linear_limit", self.sense_linear_limit, positive=True, high=0.5)
        check_number("bw_amplitude_fraction", self.bw_amplitude_fraction, positive=True,
                     high=1.0)
        check_number("noise_duration_s", self.noise_duration_s, positive=True, high=1e5)


@dataclass(frozen=True, eq=False)
class Datasheet:
    """The datasheet figures (``figures``), their conditions and analytic predictions.

    Attributes
    ----------
    figures : the measured figures: ``scale_factor`` (raw output per °/s, in
        ``scale_factor_units``), ``scale_factor_calibrated`` (calibrated output per °/s),
        ``scale_factor_nonlinearity_ppm``, ``input_range_deg_s`` and
        ``input_range_limited_by``, ``bias_deg_s``, ``quadrature_deg_s``, ``bandwidth_hz``
        (NaN when the gain does not fall below −3 dB over the test frequencies),
        ``arw_deg_per_sqrt_h`` and its confidence interval ``arw_ci_deg_per_sqrt_h``,
        ``bias_instability_deg_per_h`` and ``bias_instability_resolved``, ``readout``,
        ``drive_amplitude``.
    conditions : the conditions of each test (fidelity, rates, frequencies, durations, noise
        settings, loop settings).
    predictions : the analytic prediction of each figure (:func:`predictions`).
    sf_rates_deg_s, sf_outputs : rates of the scale-factor runs [°/s] and the settled rate
        estimate of each [°/s].
    bw_frequencies_hz, bw_gain : frequencies of the bandwidth runs [Hz] and the output
        amplitude of each normalised by the lowest frequency's.
    allan_tau_s, allan_adev_deg_s : averaging times [s] and overlapping Allan deviation
        [°/s] of the noise record.
    success : False when a run did not succeed.
    message : "ok" or the runs that failed and why.
    wall_s : wall time of the measurement [s].
    """

    figures: dict[str, Any]
    conditions: dict[str, Any]
    predictions: dict[str, Any]
    sf_rates_deg_s: np.ndarray
    sf_outputs: np.ndarray
    bw_frequencies_hz: np.ndarray
    bw_gain: np.ndarray
    allan_tau_s: np.ndarray
    allan_adev_deg_s: np.ndarray
    success: bool
    message: str
    wall_s: float

    def to_dict(self) -> dict:
        """JSON: the figures at the top level, then conditions and predictions."""
        from ..results import jsonable

        return jsonable(self.figures | {
            "conditions": self.conditions, "predictions": self.predictions,
            "scale_factor_test": {"rate_deg_s": self.sf_rates_deg_s,
                                  "output": self.sf_outputs},
            "bandwidth_test": {"frequency_hz": self.bw_frequencies_hz, "gain": self.bw_gain},
            "allan": {"tau_s": self.allan_tau_s, "adev_deg_s": self.allan_adev_deg_s},
            "success": self.success, "message": self.message, "wall_s": self.wall_s})

    def to_xarray(self):  # -> xarray.Dataset
        """The test curves as a labelled dataset, the figures as attributes."""
        from ..results import dataset, netcdf_attrs, var

        ds = dataset({
            "sf_output": var("sf_rate", self.sf_outputs, "1", "raw output of the SF test"),
            "bw_gain": var("bw_frequency", self.bw_gain, "1", "normalised rate gain"),
            "adev_deg_s": var("tau", self.allan_adev_deg_s, "deg/s", "Allan deviation")},
            coords={"sf_rate": var("sf_rate", self.sf_rates_deg_s, "deg/s", "input rate"),
                    "bw_frequency": var("bw_frequency", self.bw_frequencies_hz, "Hz",
                                        "rate frequency"),
                    "tau": var("tau", self.allan_tau_s, "s", "averaging time")})
        flat = {k: v for k, v in self.figures.items() if not isinstance(v, dict | list)}
        ds.attrs.update(netcdf_attrs(flat | {"title": "gyroscope datasheet (IEEE 1431)"}))
        return ds


def _raw_scale(plant: GyroPlant, readout: str, amplitude: float, rom: Any) -> tuple[float, str]:
    """Nominal raw output per calibrated °/s and its unit."""
    w = plant.backbone_omega(amplitude)
    ref = plant.sense_ratio_per_deg_s(w)
    if readout == "am":
        return abs(ref), "sense/drive amplitude ratio per deg/s"
    if readout == "rebalance":
        return abs(ref) * amplitude / abs(plant.sense_gain(w)), "V (feedback) per deg/s"
    from ..rotating import scale_factor

    return scale_factor(rom).scale_factor_hz_per_deg_s, "Hz (split) per deg/s"


def input_range(plant: GyroPlant, options: DatasheetOptions, rom: Any
                ) -> tuple[float, str]:
    """(input range [deg/s], what limits it) (module doc, step 1)."""
    from ..validity import check_rate, rotation_limit

    try:  # a few static solves show the cap below the limit (no scan for Ω_c)
        check_rate(rom.device, options.rate_cap_deg_s)
        limit = math.inf
    except DeviceError:
        limit = rotation_limit(rom.device).rate_deg_s
    limits = {"rotation-rate instability": limit, "test rate cap": options.rate_cap_deg_s}
    w = plant.backbone_omega(options.drive_amplitude)
    ref = abs(plant.sense_ratio_per_deg_s(w))
    if options.readout == "am":
        limits["sense linearity (pick-off)"] = options.sense_linear_limit / (
            ref * options.drive_amplitude)
    elif options.readout == "rebalance":
        from .loops import design_loops

        umax = design_loops(plant, options.loops, options.drive_amplitude).sense_vac_max_v
        limits["feedback saturation"] = umax * abs(plant.sense_gain(w)) / (
            ref * options.drive_amplitude)
    name = min(limits, key=lambda k: limits[k])
    return float(limits[name]), name


def _sine_gain(run: Any, amp: float, freq: float, settle_s: float) -> tuple[float, float]:
    """(gain, phase [rad]) of the rate output of a sine-rate run: least-squares sine fit over
    the whole periods after ``settle_s``."""
    t = run.time_s
    y = run.channel("rate_deg_s")
    period = 1.0 / freq
    t_end = float(t[-1])
    n_per = max(1, int((t_end - settle_s) / period))
    sel = t >= t_end - n_per * period
    arg = 2 * math.pi * freq * t[sel]
    a = np.column_stack([np.sin(arg), np.cos(arg), np.ones(int(sel.sum()))])
    coef, *_ = np.linalg.lstsq(a, y[sel], rcond=None)
    return float(math.hypot(coef[0], coef[1]) / amp), float(math.atan2(coef[1], coef[0]))


def predictions(rom: Any, options: DatasheetOptions, plant: GyroPlant | None = None
                ) -> dict[str, Any]:
    """Analytic predictions of the datasheet figures (linear 2-DOF model, linear noise).

    Parameters
    ----------
    rom : ReducedOrderModel
        The gyroscope's model at its operating point.
    options : DatasheetOptions
        The test conditions.
    plant : GyroPlant, optional
        The plant of ``rom`` (default: :func:`~beamgyro.gyro.plant.gyro_plant`).

    Returns
    -------
    dict
        ``scale_factor`` (raw output per °/s) and ``scale_factor_units``,
        ``scale_factor_nonlinearity_ppm`` (0), ``input_range_deg_s`` and
        ``input_range_limited_by``, ``bias_deg_s`` and ``quadrature_deg_s`` (0: an ideal
        device), ``bandwidth_hz`` (−3 dB of the linear model with the readout's filters),
        ``arw_deg_per_sqrt_h`` (thermal and electronics parts combined) with
        ``arw_thermal_deg_per_sqrt_h`` (:func:`beamgyro.noise.linear.linear_mtn` scaled to the
        drive amplitude) and ``arw_electronics_deg_per_sqrt_h`` (NaN for FM),
        ``bias_instability_deg_per_h`` (of the 1/f electronics noise; NaN for FM),
        ``drive_frequency_hz`` (backbone frequency at the set-point) and ``notes``.
    """
    from ..noise.linear import linear_mtn

    plant = plant or gyro_plant(rom)
    a = options.drive_amplitude
    w = plant.backbone_omega(a)
    ref = plant.sense_ratio_per_deg_s(w)
    raw, unit = _raw_scale(plant, options.readout, a, plant.rom)
    lin = linear_mtn(plant.rom)
    arw_th = lin.arw_deg_per_sqrt_h * lin.drive_amplitude / a if lin.success else math.nan
    gain = (options.pickoff_gain_v_per_gap if options.pickoff_gain_v_per_gap is not None
            else plant.rom.sense_dc)
    s_n = (options.readout_noise_v_per_sqrt_hz / gain) ** 2
    if options.readout == "fm":
        arw_e = math.nan
        bi = math.nan
    else:
        rho_e = math.sqrt(2.0 * s_n) / (abs(ref) * a)  # deg/s/√Hz
        arw_e = 60.0 * rho_e / math.sqrt(2.0)
        h = 2.0 * s_n * options.readout_noise_corner_hz / (abs(ref) * a) ** 2
        # one-sided rate PSD h/f: σ floor √(2 ln2 h) = 0.664 B (IEEE 952) -> B = √(π h)
        bi = math.sqrt(math.pi * h) * 3600.0 if h > 0 else 0.0
    bw = _bandwidth_closed_form(plant, options)
    rng, lim = input_range(plant, options, rom)
    return {"scale_factor": raw, "scale_factor_units": unit,
            "scale_factor_nonlinearity_ppm": 0.0, "input_range_deg_s": rng,
            "input_range_limited_by": lim, "bias_deg_s": 0.0, "quadrature_deg_s": 0.0,
            "bandwidth_hz": bw, "arw_deg_per_sqrt_h": math.hypot(arw_th, arw_e)
            if math.isfinite(arw_e) else arw_th,
            "arw_thermal_deg_per_sqrt_h": arw_th, "arw_electronics_deg_per_sqrt_h": arw_e,
            "bias_instability_deg_per_h": bi,
            "drive_frequency_hz": float(plant.hz(w)),
            "notes": "linear 2-DOF closed forms at the backbone frequency (plant.py); ARW from "
                     "noise.linear.linear_mtn scaled to the drive amplitude; an ideal device "
                     "has no bias or quadrature; the bandwidth of AM is the linear sense "
                     "envelope response with the output filter, of rebalance the closed loop"}


def _bandwidth_closed_form(plant: GyroPlant, options: DatasheetOptions) -> float:
    """−3 dB rate bandwidth [Hz] of the linear 2-DOF model with the readout's filters."""
    a = options.drive_amplitude
    w = plant.backbone_omega(a)
    fh = plant.sense_half_bandwidth_hz
    flp = options.loops.lowpass * fh

    def gain(f: float) -> float:
        wm = 2 * math.pi * f * plant.kappa  # nondimensional modulation frequency
        lp = 1.0 / abs(1 + 1j * f / flp) if flp > 0 else 1.0
        if options.readout == "rebalance":
            # closed loop T = CP̃/(1 + CP̃) of the PI C = ω_c/p + ω_c/s on the sense envelope
            # P̃ = p/(s + p), p = 1/τ_s − iΔ (Δ = ω_p − ω: the drive's backbone detuning);
            # in-phase output of a real rate: (T(iω_m) + conj T(−iω_m))/2
            wr = options.loops.rebalance_bandwidth / plant.tau_sense
            pole = 1.0 / plant.tau_sense - 1j * (plant.omega_sense - w)

            kp = wr / pole  # the designed zero on the detuned pole (gyro.loops)

            def t_of(sv: complex) -> complex:
                cp = (kp + wr / sv) * pole / (sv + pole)
                return cp / (1 + cp)

            return lp * abs(0.5 * (t_of(1j * wm) + np.conj(t_of(-1j * wm))))
        if options.readout == "fm":
            wr = options.loops.pll_bandwidth / plant.tau_drive
            return lp / abs(1 + 1j * wm / wr)
        # AM: in-phase output of a rate Ω cos(w_m t): sidebands at w ± w_m
        r0 = plant.sense_ratio_per_deg_s(w)
        rp = _ratio_at(plant, w, wm)
        rm = _ratio_at(plant, w, -wm)
        c = 0.5 * (rp / r0 + np.conj(rm / r0))
        return lp * abs(c)

    lo, hi = 1e-3 * fh, 1e3 * fh
    try:
        return float(brentq(lambda f: gain(f) - 1 / math.sqrt(2), lo, hi, xtol=1e-9 * fh))
    except ValueError:
        return math.nan


def _ratio_at(plant: GyroPlant, w: float, wm: float) -> complex:
    """Sense response at w + wm to the Coriolis force of the drive motion at w, per z_d."""
    d, s = slice(0, plant.n_drive), slice(plant.n_drive, plant.mass.shape[0])
    xq = plant.drive_shape(w)
    fc = -1j * w * plant.deg * (plant.gyroscopic[s, d] @ xq)
    zs = plant.chi @ (plant.sense_receptance(w + wm) @ fc)
    return complex(zs / (plant.gamma @ xq))


def datasheet(rom: Any, options: DatasheetOptions | None = None, *,
              progress: Callable[[str], object] | None = None) -> Datasheet:
    """Measure the datasheet of the gyroscope ``rom`` (module doc).

    Parameters
    ----------
    rom : ReducedOrderModel
        The gyroscope's model at its operating point.
    options : DatasheetOptions, optional
        The test conditions (default :class:`DatasheetOptions`).
    progress : callable, optional
        ``progress(text)`` before each simulated run (which test, which rate or frequency).

    Returns
    -------
    Datasheet
        The measured figures, their conditions and analytic predictions, and the test
        curves (scale factor, bandwidth, Allan deviation).
    """
    from ..noise.allan import allan_analysis

    options = options or DatasheetOptions()
    t_start = time.perf_counter()
    from ..operating import memo

    plant = memo(gyro_plant, rom)
    say = progress or (lambda s: None)
    a = options.drive_amplitude
    raw, unit = _raw_scale(plant, options.readout, a, plant.rom)
    rng, lim = input_range(plant, options, rom)
    base = GyroOptions(readout=options.readout, drive_amplitude=a, loops=options.loops,
                       fidelity=options.sf_fidelity, duration_s=options.sf_duration_s,
                       average_s=0.25 * options.sf_duration_s, record_rate_hz=2000.0)
    # 2-3. scale factor, nonlinearity, bias, quadrature
    rates = np.linspace(-rng, rng, options.sf_points)
    if options.readout == "fm":
        rates = np.linspace(0.0, rng, options.sf_points)
    outs, quads, ok, msgs = [], [], True, []
    for r in rates:
        say(f"scale factor: {r:.4g} deg/s")
        run = simulate_gyro(rom, replace(base, rate=repr(float(r))), plant=plant)
        ok &= run.success
        if not run.success:
            msgs.append(f"SF run at {r:g} deg/s: {run.message}")
        outs.append(run.figures["rate_estimate_deg_s"])
        quads.append(run.figures["quadrature_deg_s"])
    outs_a = np.asarray(outs, float)
    zero = int(np.argmin(np.abs(rates)))
    fit = np.polyfit(rates, outs_a, 1)
    resid = outs_a - np.polyval(fit, rates)
    span = abs(fit[0]) * float(np.max(np.abs(rates)))
    nl_ppm = float(np.max(np.abs(resid)) / span * 1e6) if span > 0 else math.nan
    bias = float(outs_a[zero]) if rates[zero] == 0 else float(fit[1])
    quad = float(quads[zero])
    # 4. bandwidth (envelope)
    fh = plant.sense_half_bandwidth_hz
    freqs = fh * np.logspace(-1.0, 1.3, options.bw_points)
    amp_r = options.bw_amplitude_fraction * rng
    def sine_gain(f: float) -> float:
        say(f"bandwidth: {f:.4g} Hz")
        settle = 0.2 + 8.0 * plant.tau_sense * plant.kappa
        dur = settle + max(6.0 / f, 8.0 * plant.tau_sense * plant.kappa)
        run = simulate_gyro(rom, replace(base, fidelity="envelope", duration_s=dur,
                                         rate=f"sine:{amp_r!r}:{float(f)!r}",
                                         record_rate_hz=max(200.0, 40.0 * f)), plant=plant)
        return _sine_gain(run, amp_r, f, settle)[0]

    gains = [sine_gain(f) for f in freqs]
    g = np.asarray(gains) / gains[0]
    bw = math.nan
    below = np.flatnonzero(g < 1 / math.sqrt(2))
    if below.size and below[0] > 0:  # refine the bracket: bisection in log f
        lo, hi = float(freqs[below[0] - 1]), float(freqs[below[0]])
        for _ in range(5):
            mid = math.sqrt(lo * hi)
            if sine_gain(mid) / gains[0] < 1 / math.sqrt(2):
                hi = mid
            else:
                lo = mid
        bw = math.sqrt(lo * hi)
    # 5. noise (envelope)
    say("noise record")
    nrun = simulate_gyro(rom, replace(
        base, fidelity="envelope", duration_s=options.noise_duration_s, rate="0",
        record_rate_hz=min(200.0, 20.0 * fh), temperature_k=options.temperature_k,
        readout_noise_v_per_sqrt_hz=options.readout_noise_v_per_sqrt_hz,
        readout_noise_corner_hz=options.readout_noise_corner_hz,
        pickoff_gain_v_per_gap=options.pickoff_gain_v_per_gap, seed=options.seed),
        plant=plant)
    t = nrun.time_s
    settle = 0.2 + 20 * plant.tau_sense * plant.kappa
    sel = t > settle
    y = nrun.channel("rate_deg_s")[sel]
    fs = 1.0 / float(np.median(np.diff(t)))
    tau_c = plant.tau_sense * plant.kappa * (1 + 1 / max(options.loops.lowpass, 1e-12)) \
        if options.loops.lowpass > 0 else plant.tau_sense * plant.kappa
    if options.readout == "rebalance":
        tau_c = plant.tau_sense * plant.kappa / options.loops.rebalance_bandwidth + (
            plant.tau_sense * plant.kappa / options.loops.lowpass if options.loops.lowpass
            else 0.0)
    al = allan_analysis(y, fs, tau_c)
    ad = np.asarray(al.adev_deg_s)
    # the minimum over τ with at least ten averages (longer τ scatter low)
    usable = np.flatnonzero(np.asarray(al.tau_s) <= (t[-1] - settle) / 10.0)
    if usable.size:
        i_min = int(usable[np.argmin(ad[usable])])
        bi = float(ad[i_min] / 0.664 * 3600.0)
        resolved = bool(i_min < usable[-1])
    else:
        bi, resolved = math.nan, False
    figs = {
        "scale_factor": float(fit[0]) * raw, "scale_factor_units": unit,
        "scale_factor_calibrated": float(fit[0]),
        "scale_factor_nonlinearity_ppm": nl_ppm, "input_range_deg_s": rng,
        "input_range_limited_by": lim, "bias_deg_s": bias, "quadrature_deg_s": quad,
        "bandwidth_hz": bw, "arw_deg_per_sqrt_h": al.arw_deg_per_sqrt_h,
        "arw_ci_deg_per_sqrt_h": list(al.ci),
        "bias_instability_deg_per_h": bi, "bias_instability_resolved": resolved,
        "readout": options.readout, "drive_amplitude": a}
    cond = {
        "drive_amplitude_setpoint": a, "readout": options.readout,
        "scale_factor": {"fidelity": options.sf_fidelity, "rates_deg_s": rates.tolist(),
                         "run_s": options.sf_duration_s,
                         "averaged_s": 0.25 * options.sf_duration_s, "fit": "least squares"},
        "bias": {"rate_deg_s": 0.0, "fidelity": options.sf_fidelity,
                 "run_s": options.sf_duration_s},
        "bandwidth": {"fidelity": "envelope", "amplitude_deg_s": amp_r,
                      "frequencies_hz": freqs.tolist(), "criterion": "-3 dB of the lowest"},
        "noise": {"fidelity": "envelope", "duration_s": options.noise_duration_s,
                  "temperature_k": options.temperature_k,
                  "readout_noise_v_per_sqrt_hz": options.readout_noise_v_per_sqrt_hz,
                  "readout_noise_corner_hz": options.readout_noise_corner_hz,
                  "pickoff_gain_v_per_gap": options.pickoff_gain_v_per_gap
                  if options.pickoff_gain_v_per_gap is not None else rom.sense_dc,
                  "seed": options.seed, "sample_rate_hz": fs, "tau_arw_s": al.tau_arw_s,
                  "ci_level": al.ci_level, "allan_message": al.message},
        "loops": options.loops.__dict__ if hasattr(options.loops, "__dict__") else {}}
    ok &= nrun.success
    if not nrun.success:
        msgs.append(f"noise run: {nrun.message}")
    pred = predictions(rom, options, plant)
    return Datasheet(figs, cond, pred, rates, outs_a, freqs, g, np.asarray(al.tau_s), ad,
                     bool(ok), "; ".join(msgs) or "ok", time.perf_counter() - t_start)
