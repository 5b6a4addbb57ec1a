"""Lock and settling of the closed-loop gyroscope: a time estimate from the device, the check
of a run, and runs extended until they are locked and settled (docs/gyro.md).

**Estimate** (:func:`settling_estimate`), from the plant and its designed loops
(:mod:`beamgyro.gyro.loops`; τ_d, τ_s the drive and sense envelope time constants 2m/c = 2Q/ω,
ω_pll, ω_agc, ω_reb the crossovers, ω_lp the output low-pass):

* *drive start-up*: from rest with V_AC at its limit V_max the envelope grows as
  A_∞(1 − e^{−t/τ_d}), A_∞ = G_d V_max (G_d = abs(w_c) per volt at resonance): the set-point A*
  is reached at t_rise = −τ_d ln(1 − A*/A_∞); for A* ≥ A_∞ the AGC cannot reach it
  (``reachable`` false, the estimate infinite);
* *AGC*: a closed loop ω_agc/s (the PI zero on the plant pole): the amplitude error decays as
  e^{−ω_agc t}, within the lock tolerance ε_A after t_agc = ln(1/ε_A)/ω_agc;
* *PLL*: the NCO starts at the linear frequency ω_q, the drive locks on the backbone ω_bb:
  the integrator slews the frequency by Δ = abs(ω_bb − ω_q) at about K_i rad of phase error
  (t_pull = Δτ_d/ω_pll, the pull-in of a detuning of many half-bandwidths), then the phase
  error φ₀ = atan(Δτ_d) decays as e^{−ω_pll t} to the tolerance ε_φ: t_pll = t_pull +
  ln(φ₀/ε_φ)/ω_pll (φ₀ at least ε_φ);
* lock time t_lock = t_rise + max(t_agc, t_pll);
* *output*: the slowest time constant T of the loops and of the readout (1/ω_agc, 1/ω_pll,
  τ_s, 1/ω_lp, for rebalance 1/ω_reb) sets the settling to a relative tolerance ε:
  t_settle = ln(1/ε) T after lock; the figures are read from an averaging window W = 2T (the
  change between two consecutive windows of length W reflects an exponential tail of
  constant T: 1 − e^{−2} = 86 % of the remaining error);
* run length t_lock + t_settle + 2W, its cap a fixed multiple (:data:`CAP_FACTOR`) of it, at
  most the fidelity's limit.

**Check** (:func:`check_settled`): a run is *locked* when the lock detector holds (PLL phase error
and AGC amplitude error within their tolerances, :class:`~beamgyro.gyro.loops.LoopOptions`)
from before the two last averaging windows to its end, and *settled* when the means of its rate
(and quadrature) output over the last two windows differ by less than a tolerance [°/s].
:func:`run_settled` starts from the estimate and doubles the duration until both hold or the
cap is reached; what did not lock or settle is named in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.gyro.loops import LoopOptions, design_loops

__all__ = ["CAP_FACTOR", "Settling", "SettlingEstimate", "automatic_duration", "check_settled",
           "lock_errors", "run_settled", "settling_estimate"]

#: the automatic duration cap: this many times the estimated run length.
CAP_FACTOR = 4.0


@dataclass(frozen=True, eq=False, repr=False)
class SettlingEstimate(Result):
    """The lock and settling time estimate of one readout on one device (module doc) [s].

    Attributes
    ----------
    rise_s : drive start-up to the set-point at V_AC = V_max (t_rise).
    agc_s : AGC settling to its lock tolerance (t_agc).
    pll_s : PLL pull-in and settling to its lock tolerance (t_pll).
    lock_s : estimated lock time t_rise + max(t_agc, t_pll).
    time_constant_s : the slowest time constant T of the loops and the readout.
    settle_s : output settling after lock, ln(1/ε) T.
    window_s : averaging window W = 2T.
    run_s : recommended run length t_lock + t_settle + 2W.
    cap_s : longest automatic run (:data:`CAP_FACTOR` × ``run_s``, at most the fidelity's
        limit).
    reachable : whether the AGC can reach the set-point at all (A* < G_d V_max).
    """

    rise_s: float
    agc_s: float
    pll_s: float
    lock_s: float
    time_constant_s: float
    settle_s: float
    window_s: float
    run_s: float
    cap_s: float
    reachable: bool


def settling_estimate(plant: Any, loops: LoopOptions, readout: str, drive_amplitude: float,
                      tolerance: float, fidelity: str = "full") -> SettlingEstimate:
    """Lock time, settling time and averaging window of a closed-loop run (module doc).

    Parameters
    ----------
    plant : GyroPlant
        The plant (:func:`~beamgyro.gyro.plant.gyro_plant`).
    loops : LoopOptions
        Loop bandwidths, output filter and lock tolerances.
    readout : {"am", "rebalance", "fm"}
        The sense readout (the rebalance loop adds its time constant).
    drive_amplitude : float
        AGC set-point A* [gaps].
    tolerance : float
        Relative settling tolerance ε of the output (0 < ε < 1).
    fidelity : {"full", "envelope"}, optional
        The model the runs use (its duration limit caps ``cap_s``).

    Returns
    -------
    SettlingEstimate
        The estimated times [s] (infinite when the set-point cannot be reached).
    """
    from beamgyro.gyro.simulate import DURATION_MAX_S

    design = design_loops(plant, loops, drive_amplitude)
    k = plant.kappa
    tau_d, tau_s = plant.tau_drive * k, plant.tau_sense * k
    w_pll = 2 * math.pi * design.pll_bandwidth_hz
    w_agc = 2 * math.pi * design.agc_bandwidth_hz
    a_inf = plant.drive_gain(plant.omega_drive) * design.vac_max_v
    reachable = drive_amplitude < a_inf
    rise = -tau_d * math.log1p(-drive_amplitude / a_inf) if reachable else math.inf
    agc = math.log(1.0 / loops.lock_amplitude) / w_agc
    detune = abs(plant.backbone_omega(drive_amplitude) - plant.omega_drive) * plant.tau_drive
    phi0 = max(math.atan(detune), loops.lock_phase_rad)
    pll = detune / w_pll + math.log(phi0 / loops.lock_phase_rad) / w_pll
    lock = rise + max(agc, pll)
    taus = [1.0 / w_agc, 1.0 / w_pll, tau_s]
    if loops.lowpass > 0:
        taus.append(1.0 / (2 * math.pi * design.lowpass_hz))
    if readout == "rebalance":
        taus.append(1.0 / (2 * math.pi * design.rebalance_bandwidth_hz))
    t_c = max(taus)
    settle = math.log(1.0 / tolerance) * t_c
    window = 2.0 * t_c
    run = lock + settle + 2.0 * window
    cap = min(CAP_FACTOR * run, DURATION_MAX_S[fidelity])
    return SettlingEstimate(rise, agc, pll, lock, t_c, settle, window, run, cap,
                            bool(reachable))


@dataclass(frozen=True, eq=False, repr=False)
class Settling(Result):
    """Lock and settling of one run (:func:`check_settled`).

    Attributes
    ----------
    locked : the lock detector holds from before the two averaging windows to the end.
    settled : the output changed by less than the tolerance between the two last windows.
    lock_time_s : since when the lock detector holds [s] (NaN when not locked at the end).
    change_deg_s : largest change of the rate / quadrature output between the two windows
        [°/s].
    tolerance_deg_s : the settling tolerance [°/s].
    window_s : length of each averaging window [s].
    duration_s : the run's duration [s].
    message : "ok" or what did not lock or settle (the loop or the output named).
    """

    locked: bool
    settled: bool
    lock_time_s: float
    change_deg_s: float
    tolerance_deg_s: float
    window_s: float
    duration_s: float
    message: str

    @property
    def ok(self) -> bool:
        """Locked and settled."""
        return self.locked and self.settled


def _window_mean(t: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    sel = (t > lo) & (t <= hi)
    return float(np.mean(y[sel])) if sel.any() else math.nan


def lock_errors(run: Any) -> tuple[float, float]:
    """The drive's lock-detector errors at the end of a run.

    Parameters
    ----------
    run : GyroRun
        The run.

    Returns
    -------
    phase_error_rad : float
        abs(PLL phase error) of the last record row [rad].
    amplitude_error : float
        abs(amplitude − set-point)/set-point of the last record row.
    """
    aset = run.options.drive_amplitude
    perr = abs(float(run.channel("phase_error_rad")[-1]))
    aerr = abs(float(run.channel("drive_amplitude")[-1]) - aset) / aset
    return perr, aerr


def check_settled(run: Any, window_s: float, tolerance_deg_s: float) -> Settling:
    """Whether a run is locked and its output settled (module doc).

    Parameters
    ----------
    run : GyroRun
        The run (:func:`~beamgyro.gyro.simulate.simulate_gyro`).
    window_s : float
        Length W of each of the two last averaging windows [s].
    tolerance_deg_s : float
        Largest change of the window means of the rate and quadrature outputs [°/s].

    Returns
    -------
    Settling
        Locked, settled, the lock time, the change between the windows and a message that
        names the loop (drive PLL, AGC, FM sense loop) that did not lock or the output that
        did not settle.
    """
    loops = run.options.loops
    t = run.time_s
    t_end = float(t[-1]) if t.size else 0.0
    start = t_end - 2.0 * window_s
    t_lock = float(run.figures.get("lock_time_s", math.nan))
    reasons = []
    if run.outcome != "ok":  # ended early; a run that merely did not lock is judged below
        reasons.append(run.message)
    aset = run.options.drive_amplitude
    locked = bool(run.figures.get("locked", False)) and t_lock <= start
    if t.size and not locked:
        perr, aerr = lock_errors(run)
        why = []
        if not perr < loops.lock_phase_rad:
            why.append(f"the drive PLL did not lock (phase error {perr:.3g} rad, tolerance "
                       f"{loops.lock_phase_rad:g} rad, at {t_end:.4g} s)")
        if not aerr < loops.lock_amplitude:
            why.append(f"the drive AGC did not lock (amplitude error {100 * aerr:.3g} %, "
                       f"tolerance {100 * loops.lock_amplitude:g} %, at {t_end:.4g} s)")
        if not why:
            why.append(f"the drive locked only at {t_lock:.4g} s, after the averaging "
                       f"windows began ({start:.4g} s)")
        reasons += why
    if run.options.readout == "fm" and t.size:
        sph = abs(float(run.channel("sense_phase_error_rad")[-1]))
        sam = abs(float(run.channel("sense_amplitude")[-1]) - aset) / aset
        if not (sph < loops.lock_phase_rad and sam < loops.lock_amplitude):
            locked = False
            reasons.append(f"the FM sense loop did not lock (phase error {sph:.3g} rad, "
                           f"amplitude error {100 * sam:.3g} %)")
    change = 0.0
    channels = ("rate_deg_s",) if run.options.readout == "fm" else (
        "rate_deg_s", "quadrature_deg_s")
    for name in channels:
        y = run.channel(name)
        m1 = _window_mean(t, y, start, t_end - window_s)
        m2 = _window_mean(t, y, t_end - window_s, t_end)
        d = abs(m2 - m1)
        change = max(change, d) if np.isfinite(d) else math.inf
    settled = change <= tolerance_deg_s
    if not settled:
        reasons.append(f"the {'rate' if run.options.readout == 'fm' else 'rate/quadrature'}"
                       f" output did not settle (changed by {change:.3g} deg/s between the "
                       f"last two {window_s:.3g} s windows, tolerance {tolerance_deg_s:.3g} "
                       "deg/s)")
    ok = locked and settled and run.outcome == "ok"
    return Settling(bool(locked and run.outcome == "ok"), bool(settled), t_lock, float(change),
                    float(tolerance_deg_s), float(window_s), t_end,
                    "ok" if ok else "; ".join(reasons))


def run_settled(rom: Any, options: Any, plant: Any, duration_s: float, cap_s: float,
                window_s: float, tolerance_deg_s: float, *, extend: bool = True
                ) -> tuple[Any, Settling]:
    """Run until locked and settled: ``duration_s``, doubled up to ``cap_s`` (module doc).

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point.
    options : GyroOptions
        The run's settings (its duration and averaging window are replaced).
    plant : GyroPlant
        The plant of ``rom``.
    duration_s : float
        First duration [s].
    cap_s : float
        Longest duration [s] (the last try runs exactly this long).
    window_s : float
        Averaging window W [s] (the figures are read from the last one).
    tolerance_deg_s : float
        Settling tolerance [°/s] (:func:`check_settled`).
    extend : bool, optional
        Double the duration while not locked or settled (False: one run of ``duration_s``,
        an explicit duration); a run that ends early (contact, non-finite, interrupted) is
        not repeated.

    Returns
    -------
    run : GyroRun
        The last run.
    settling : Settling
        Its lock and settling check.
    """
    from beamgyro.gyro.simulate import simulate_gyro

    dur = min(duration_s, cap_s) if extend else duration_s
    while True:
        run = simulate_gyro(rom, replace(options, duration_s=dur, average_s=window_s),
                            plant=plant)
        st = check_settled(run, window_s, tolerance_deg_s)
        if st.ok or not extend or dur >= cap_s or run.outcome != "ok":
            return run, st
        dur = min(2.0 * dur, cap_s)


#: relative settling tolerance of :func:`automatic_duration` (the ``gyro`` command's default run)
AUTO_TOLERANCE = 1e-3


def automatic_duration(plant: Any, options: Any) -> float:
    """Length [s] of a closed-loop run that locks, settles and shows its rate input settled.

    The estimated run length (:func:`settling_estimate`, relative tolerance
    :data:`AUTO_TOLERANCE`) or, when the rate input changes later (the time of a step, the
    end of a ramp, the last row of a file, a sine's ten periods after lock), that time plus
    the settling and two averaging windows; at most the fidelity's duration limit. The
    ``gyro`` command's default ``--duration`` (issue 22: a fixed 0.3 s ended before the
    drive of a Q = 1000 device had locked).

    Parameters
    ----------
    plant : GyroPlant
        The plant of the run.
    options : GyroOptions
        The run's settings (readout, rate input, set-point, loops, fidelity).

    Returns
    -------
    float
        The duration [s] (infinite when the AGC cannot reach its set-point).
    """
    from beamgyro.gyro.inputs import parse_rate
    from beamgyro.gyro.simulate import DURATION_MAX_S

    est = settling_estimate(plant, options.loops, options.readout, options.drive_amplitude,
                            AUTO_TOLERANCE, options.fidelity)
    if not est.reachable:
        return math.inf
    rate = options.rate if not isinstance(options.rate, str) else parse_rate(options.rate)
    event = 0.0
    if rate.kind == "step":
        event = rate.params[2]
    elif rate.kind == "ramp":
        event = rate.params[2]
    elif rate.kind == "file":
        event = float(rate.table_t[-1])
    elif rate.kind == "sine" and rate.params[1] > 0:
        event = est.lock_s + 10.0 / rate.params[1]
    tail = est.settle_s + 2.0 * est.window_s
    return float(min(max(est.run_s, event + tail), DURATION_MAX_S[options.fidelity]))
