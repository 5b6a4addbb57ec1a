"""Analytic predictions of the datasheet figures: the linear 2-DOF model and linear noise.

Each figure of :func:`beamgyro.gyro.characterize.datasheet` has its prediction here
(:func:`predictions`):

* **input range** — the same limits the test uses (:func:`input_range`);
* **scale factor, nonlinearity** — the readout's output at each test rate from the linear
  2-DOF steady state: AM the locked steady state with the Coriolis back-action of the sense on
  the drive (:meth:`~beamgyro.gyro.plant.GyroPlant.locked_steady_state`; it bends the output
  when the sense is detuned from the drive's backbone), rebalance the nulled sense (no
  back-action: the rate plus the zero-rate output), both through the readout's calibration;
  the same least-squares line as the test gives the scale factor and the nonlinearity; FM the
  FM calibration's slope (:func:`beamgyro.rotating.scale_factor`);
* **bias, quadrature and their phase** — the zero-rate output of the couplings of
  ``[imperfections]`` (:meth:`~beamgyro.gyro.plant.GyroPlant.zero_rate_output`: damping
  coupling and AC drive-force leak in phase with the Coriolis force, coupling stiffness in phase
  with the displacement), the same for AM and rebalance (the rebalance loop nulls the same
  z_s); without quadrature nulling the rebalance quadrature channel reads 0; FM: not predicted
  (NaN) with couplings, 0 without;
* **bandwidth** — the linear sense envelope response with the readout's filters
  (:func:`bandwidth_closed_form`);
* **noise** — :func:`beamgyro.noise.linear.linear_mtn` scaled to the drive amplitude plus the
  electronics noise over the scale factor.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro.device import DeviceError
from beamgyro.gyro.plant import GyroPlant, gyro_plant
from beamgyro.numerics.roots import brentq

__all__ = ["bandwidth_closed_form", "input_range", "predicted_outputs", "predictions",
           "raw_scale", "scale_factor_rates"]


def raw_scale(plant: GyroPlant, readout: str, amplitude: float) -> tuple[float, str]:
    """Nominal raw output per calibrated °/s and its unit.

    Parameters
    ----------
    plant : GyroPlant
        The plant.
    readout : {"am", "rebalance", "fm"}
        The readout.
    amplitude : float
        Drive set-point [gaps].

    Returns
    -------
    scale : float
        AM: abs(r̃) (sense/drive ratio per °/s); rebalance: feedback volts per °/s;
        FM: split Hz per °/s.
    unit : str
        Its unit.
    """
    w = plant.backbone_omega(amplitude)
    ref = plant.sense_ratio_per_deg_s(w)
    if readout == "am":
        return abs(ref), "sense/drive amplitude ratio per deg/s"
    if readout == "rebalance":
        return abs(ref) * amplitude / abs(plant.sense_gain(w)), "V (feedback) per deg/s"
    from beamgyro.rotating import scale_factor

    return scale_factor(plant.rom).scale_factor_hz_per_deg_s, "Hz (split) per deg/s"


def input_range(plant: GyroPlant, options: Any, rom: Any) -> tuple[float, str]:
    """(input range [°/s], what limits it) (characterize module doc, step 1).

    Parameters
    ----------
    plant : GyroPlant
        The plant.
    options : DatasheetOptions
        The test conditions (readout, set-point, rate cap, pick-off linearity, loops).
    rom : ReducedOrderModel
        The model (its device's rotation-rate limit).

    Returns
    -------
    range_deg_s : float
        The input range [°/s].
    limited_by : str
        The limit that sets it.
    """
    from beamgyro.structure.validity import check_rate, rotation_limit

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
        from beamgyro.gyro.loops import design_loops

        umax = design_loops(plant, options.loops, options.drive_amplitude).sense_vac_max_v
        limits["feedback saturation"] = umax * abs(plant.sense_gain(w)) / (
            ref * options.drive_amplitude)
    name = min(limits, key=lambda k: limits[k])
    return float(limits[name]), name


def scale_factor_rates(range_deg_s: float, options: Any) -> np.ndarray:
    """Rates of the scale-factor test [°/s]: ``sf_points`` over ± the range (FM: 0 to it).

    Parameters
    ----------
    range_deg_s : float
        The input range [°/s].
    options : DatasheetOptions
        The test conditions (``sf_points``, ``readout``).

    Returns
    -------
    ndarray
        The rates [°/s].
    """
    if options.readout == "fm":
        return np.linspace(0.0, range_deg_s, options.sf_points)
    return np.linspace(-range_deg_s, range_deg_s, options.sf_points)


def predicted_outputs(plant: GyroPlant, options: Any, rates: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The readout's settled rate and quadrature outputs at ``rates`` (linear 2-DOF, module doc).

    Parameters
    ----------
    plant : GyroPlant
        The plant.
    options : DatasheetOptions
        The test conditions (readout, set-point, quadrature nulling).
    rates : ndarray
        Input rates [°/s].

    Returns
    -------
    rate_out : ndarray
        The predicted rate output [°/s] (FM: NaN).
    quadrature_out : ndarray
        The predicted quadrature output [°/s] (FM: NaN).
    """
    rates = np.asarray(rates, float)
    a = options.drive_amplitude
    if options.readout == "fm":
        return np.full(rates.shape, math.nan), np.full(rates.shape, math.nan)
    w = plant.backbone_omega(a)
    ref = plant.sense_ratio_per_deg_s(w)
    if options.readout == "rebalance":  # the sense nulled: no back-action, linear in the rate
        z = plant.zero_rate_output(w, a)
        quad = z["quadrature_deg_s"] if options.loops.quadrature_nulling else 0.0
        return rates + z["bias_deg_s"], np.full(rates.shape, quad)
    est = np.array([plant.locked_steady_state(float(r), a)[0] / ref for r in rates])
    return est.real, -est.imag


def _fit(rates: np.ndarray, outs: np.ndarray) -> tuple[float, float, float]:
    """(slope, bias, nonlinearity [ppm]) of the least-squares line, as the test reads them."""
    fit = np.polyfit(rates, outs, 1)
    resid = outs - np.polyval(fit, rates)
    span = abs(fit[0]) * float(np.max(np.abs(rates)))
    nl = float(np.max(np.abs(resid)) / span * 1e6) if span > 0 else math.nan
    return float(fit[0]), float(fit[1]), nl


def predictions(rom: Any, options: Any, plant: GyroPlant | None = None) -> dict[str, Any]:
    """Analytic predictions of the datasheet figures (module doc).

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
        ``scale_factor`` (raw output per °/s, the least-squares slope of the predicted
        outputs at the test rates times the nominal raw scale) and ``scale_factor_units``,
        ``scale_factor_calibrated`` (that slope), ``scale_factor_nonlinearity_ppm``,
        ``input_range_deg_s`` and ``input_range_limited_by``, ``bias_deg_s``,
        ``quadrature_deg_s`` and ``zero_rate_phase_deg`` (the angle of bias − i·quadrature:
        0 or 180 a pure bias, ±90 a pure quadrature) with ``zero_rate_terms`` (the bias and
        quadrature of each coupling: ``damping``, ``stiffness``, ``force``),
        ``bandwidth_hz`` (−3 dB of the linear model with the readout's filters),
        ``arw_deg_per_sqrt_h`` (thermal and electronics parts combined) with
        ``arw_thermal_deg_per_sqrt_h`` (:func:`beamgyro.noise.linear.linear_mtn` scaled to the
        drive amplitude) and ``arw_electronics_deg_per_sqrt_h`` (NaN for FM),
        ``bias_instability_deg_per_h`` (of the 1/f electronics noise; NaN for FM),
        ``drive_frequency_hz`` (backbone frequency at the set-point) and ``notes``.
    """
    from beamgyro.noise.linear import linear_mtn

    plant = plant or gyro_plant(rom)
    a = options.drive_amplitude
    w = plant.backbone_omega(a)
    ref = plant.sense_ratio_per_deg_s(w)
    raw, unit = raw_scale(plant, options.readout, a)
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
    bw = bandwidth_closed_form(plant, options)
    rng, lim = input_range(plant, options, rom)
    zero = plant.zero_rate_output(w, a)
    perfect = all(v == 0.0 for v in rom.device.imperfections.model_dump().values())
    if options.readout == "fm":
        slope, nl = 1.0, 0.0
        bias, quad = (0.0 if perfect else math.nan), math.nan
        phase, terms = math.nan, {}
    else:
        rates = scale_factor_rates(rng, options)
        outs, _ = predicted_outputs(plant, options, rates)
        slope, _, nl = _fit(rates, outs)
        bias = zero["bias_deg_s"]
        qnull = options.readout == "am" or options.loops.quadrature_nulling
        quad = zero["quadrature_deg_s"] if qnull else 0.0
        phase, terms = zero["phase_deg"], zero["terms"]
    # numerical noise of a zero prediction (the perfect device, a linear output) reads 0
    bias = 0.0 if abs(bias) <= 1e-9 * rng else bias
    quad = 0.0 if abs(quad) <= 1e-9 * rng else quad
    nl = 0.0 if abs(nl) <= 1e-6 else nl
    return {"scale_factor": slope * raw, "scale_factor_units": unit,
            "scale_factor_calibrated": slope,
            "scale_factor_nonlinearity_ppm": nl, "input_range_deg_s": rng,
            "input_range_limited_by": lim, "bias_deg_s": bias, "quadrature_deg_s": quad,
            "zero_rate_phase_deg": phase, "zero_rate_terms": terms,
            "bandwidth_hz": bw, "arw_deg_per_sqrt_h": math.hypot(arw_th, arw_e)
            if math.isfinite(arw_e) else arw_th,
            "arw_thermal_deg_per_sqrt_h": arw_th, "arw_electronics_deg_per_sqrt_h": arw_e,
            "bias_instability_deg_per_h": bi,
            "drive_frequency_hz": float(plant.hz(w)),
            "notes": "linear 2-DOF model at the backbone frequency (plant.py): AM outputs from "
                     "the locked steady state with the sense back-action, rebalance from the "
                     "nulled sense; bias and quadrature from the couplings of [imperfections] "
                     "(damping coupling and force leak in phase with the Coriolis force, "
                     "coupling stiffness with the displacement); ARW from "
                     "noise.linear.linear_mtn scaled to the drive amplitude; the bandwidth of "
                     "AM is the linear sense envelope response with the output filter, of "
                     "rebalance the closed loop; FM: the FM calibration's slope, no bias "
                     "prediction with couplings"}


def bandwidth_closed_form(plant: GyroPlant, options: Any) -> float:
    """−3 dB rate bandwidth [Hz] of the linear 2-DOF model with the readout's filters.

    Parameters
    ----------
    plant : GyroPlant
        The plant.
    options : DatasheetOptions
        The test conditions (readout, set-point, loops).

    Returns
    -------
    float
        The −3 dB frequency of the in-phase rate gain [Hz] (NaN when not bracketed).
    """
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
            # ω_c: the closed-loop pole the sampled loop realises, p_c per drive cycle t_c
            # (gyro.envelope.rebalance_gains keeps it in both fidelities): the design's
            # crossover to O(ω_c t_c) at matched modes, twice it on a sense far from the drive
            wr = _realised_rebalance_crossover(plant, options, w)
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


def _realised_rebalance_crossover(plant: GyroPlant, options: Any, w: float) -> float:
    """−ln(p_c)/t_c: the closed-loop pole of the rebalance PI sampled every drive cycle t_c
    with the designed gains (nondimensional), p_c = abs(1 − (K_p + K_i t_c)(1 − e^{−a t_c}))
    (a the detuned sense pole); the designed crossover when p_c is not in (0, 1)."""
    import cmath

    from beamgyro.gyro.loops import design_loops

    d = design_loops(plant, options.loops, options.drive_amplitude)
    t_c = 2.0 * math.pi / w
    kp = complex(d.rebalance_kp, d.rebalance_kp_imag)
    p_c = abs(1.0 - (kp + d.rebalance_ki * t_c) * (1.0 - cmath.exp(-t_c * plant.sense_pole(w))))
    return -math.log(p_c) / t_c if 0.0 < p_c < 1.0 else d.rebalance_ki


def _ratio_at(plant: GyroPlant, w: float, wm: float) -> complex:
    """Sense response at w + wm to the Coriolis force of the drive motion at w, per z_d."""
    d, s = slice(0, plant.n_drive), slice(plant.n_drive, plant.mass.shape[0])
    xq = plant.drive_response(w)
    fc = -1j * w * plant.deg * (plant.gyroscopic[s, d] @ xq)
    zs = plant.chi @ (plant.sense_transfer(w + wm) @ fc)
    return complex(zs / (plant.gamma @ xq))
