"""Loop design of the gyroscope electronics: drive PLL, AGC, force-rebalance, output filter.

Near resonance the averaged plant seen by each loop is first order with the envelope time
constant τ = 2m/c of its mode (1/τ = the half-bandwidth ω/(2Q) in rad per unit time):

* PLL (frequency → phase error): P_φ(s) = τ/(1 + sτ) [rad per rad/t̂];
* AGC (V_AC → amplitude): P_A(s) = G_d/(1 + sτ_d), G_d = abs(w_c) per volt at resonance;
* rebalance (ũ → z_s, normalised by its static gain P₀): 1/(1 + sτ_s) at matched modes.

Each gets a PI controller K_p + K_i/s whose zero cancels the plant pole (K_i/K_p = 1/τ), so
the loop gain is ω_c/s with the crossover ω_c = (bandwidth fraction) × (half-bandwidth):
K_p = ω_c for the PLL, ω_c τ_d/G_d for the AGC, ω_c τ_s for the rebalance loop. The defaults
(:class:`LoopOptions`) are fractions of the drive / sense half-bandwidths f/(2Q).
:func:`design_loops` discretises the loops with the electronics' sample time (one drive cycle:
zero-order hold, one sample of computation delay) and reports their gain and phase margins;
:func:`loop_transfer` is the same loop as a python-control transfer function (the tests check
the margins with ``control.margin``; python-control is not imported on the run path, its
import alone costs about a second; it is the optional ``control`` extra,
``pip install 'beamgyro[control]'``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.extras import require_extra
from beamgyro._core.result import Result
from beamgyro.device import DeviceError, check_number

__all__ = ["LoopDesign", "LoopOptions", "design_loops", "loop_transfer"]


@dataclass(frozen=True)
class LoopOptions:
    """Loop-electronics settings (defaults derived from the device; all overridable).

    Attributes
    ----------
    pll_bandwidth : PLL crossover / drive half-bandwidth f_q/(2Q).
    agc_bandwidth : AGC crossover / drive half-bandwidth.
    rebalance_bandwidth : force-rebalance crossover / sense half-bandwidth f_p/(2Q).
    quadrature_nulling : the rebalance loop nulls the quadrature motion too.
    lowpass : output low-pass cutoff / sense half-bandwidth (0: no filter).
    vac_max_v : AGC output limit [V] (None: a fifth of the drive DC voltage).
    sense_vac_max_v : limit of the sense-electrode AC voltage [V] (None: the sense DC).
    gate : the PLL runs once the amplitude exceeds this fraction of the set-point.
    lock_phase_rad, lock_amplitude : lock detector tolerances (phase error [rad], relative
        amplitude error) that must hold to the end of the run.
    fm_offset : FM: the forward / backward whirl NCOs start this many drive half-bandwidths
        below / above the mean linear frequency.
    fm_modes : FM: ``"whirl"`` (the two whirl modes of a matched gyroscope) or ``"axes"``
        (the drive and the sense axis each at its own resonance: split operation, modes
        mismatched by much more than the Coriolis split).
    """

    pll_bandwidth: float = 0.5
    agc_bandwidth: float = 0.25
    rebalance_bandwidth: float = 2.0
    quadrature_nulling: bool = True
    lowpass: float = 4.0
    vac_max_v: float | None = None
    sense_vac_max_v: float | None = None
    gate: float = 0.02
    lock_phase_rad: float = 0.02
    lock_amplitude: float = 0.01
    fm_offset: float = 0.0
    fm_modes: str = "whirl"

    def __post_init__(self) -> None:
        for name in ("pll_bandwidth", "agc_bandwidth", "rebalance_bandwidth"):
            check_number(name, getattr(self, name), positive=True, high=50.0)
        check_number("lowpass", self.lowpass, nonnegative=True, high=1e4)
        for name in ("vac_max_v", "sense_vac_max_v"):
            if getattr(self, name) is not None:
                check_number(name, getattr(self, name), positive=True, high=1e4)
        check_number("gate", self.gate, nonnegative=True, high=1.0)
        check_number("lock_phase_rad", self.lock_phase_rad, positive=True, high=math.pi)
        check_number("lock_amplitude", self.lock_amplitude, positive=True, high=1.0)
        check_number("fm_offset", self.fm_offset, low=-1e3, high=1e3)
        if self.fm_modes not in ("whirl", "axes"):
            raise DeviceError(f"fm_modes = {self.fm_modes!r}: must be whirl or axes")
        if not isinstance(self.quadrature_nulling, bool):
            raise DeviceError(f"quadrature_nulling = {self.quadrature_nulling!r}: must be "
                              "true or false")


@dataclass(frozen=True, eq=False, repr=False)
class LoopDesign(Result):
    """PI gains (nondimensional time) and the margins of the discretised loops.

    Attributes
    ----------
    pll_kp, pll_ki, agc_kp, agc_ki, rebalance_kp, rebalance_ki : PI gains (the rebalance
        K_p's real part; K_i is real).
    pll_bandwidth_hz, agc_bandwidth_hz, rebalance_bandwidth_hz, lowpass_hz : crossovers [Hz].
    pll_phase_margin_deg, pll_gain_margin_db : phase [deg] and gain [dB] margins of the
        sampled PLL (inf where the loop gain does not cross 1 or the phase −180°).
    agc_phase_margin_deg, agc_gain_margin_db : the same of the AGC loop.
    rebalance_phase_margin_deg, rebalance_gain_margin_db : the same of the rebalance loop.
    sample_time_s : electronics sample time of the carrier-resolved model (one drive cycle
        at the set-point's backbone frequency) [s].
    vac_max_v, sense_vac_max_v : output limits [V].
    rebalance_kp_imag : imaginary part of the rebalance K_p = ω_c/a (a the detuned sense
        envelope pole, :meth:`GyroPlant.sense_pole`; 0 at matched modes).
    """

    pll_kp: float
    pll_ki: float
    agc_kp: float
    agc_ki: float
    rebalance_kp: float
    rebalance_ki: float
    pll_bandwidth_hz: float
    agc_bandwidth_hz: float
    rebalance_bandwidth_hz: float
    lowpass_hz: float
    pll_phase_margin_deg: float
    pll_gain_margin_db: float
    agc_phase_margin_deg: float
    agc_gain_margin_db: float
    rebalance_phase_margin_deg: float
    rebalance_gain_margin_db: float
    sample_time_s: float
    vac_max_v: float
    sense_vac_max_v: float
    rebalance_kp_imag: float = 0.0


def loop_transfer(kp: float, ki: float, gain: float, tau: float, dt: float) -> Any:
    """The sampled PI loop as a python-control transfer function.

    L(z) = (K_p + K_i Δt/(z − 1)) · P_zoh(z) · z⁻¹ of PI·gain/(1 + sτ): the plant
    discretised with a zero-order hold, one sample of computation delay.

    Parameters
    ----------
    kp : float
        Proportional gain K_p.
    ki : float
        Integral gain K_i (per unit nondimensional time).
    gain : float
        Static gain of the first-order plant.
    tau : float
        Plant time constant τ (nondimensional time).
    dt : float
        Sample time Δt (nondimensional time).

    Returns
    -------
    control.TransferFunction
        The discrete-time open-loop transfer function L(z), sample time ``dt``.

    Raises
    ------
    beamgyro._core.extras.MissingExtraError
        Without python-control (the optional ``control`` extra).
    """
    control = require_extra("control", "control", "loop_transfer (python-control)")

    plant = control.tf([gain], [tau, 1.0])
    pd = control.c2d(plant, dt, method="zoh")
    z = control.tf([1.0, 0.0], [1.0], dt)
    pi = kp + ki * dt * control.tf([1.0], [1.0, -1.0], dt)
    return pi * pd / z


def _margins(kp: complex, ki: float, gain: float, tau: complex, dt: float
             ) -> tuple[float, float]:
    """(phase margin [deg], gain margin [dB]) of :func:`loop_transfer`, evaluated in closed
    form on a dense grid up to Nyquist (P_zoh(z) = g(1 − a)/(z − a), a = e^{−Δt/τ}; the
    tests check it against python-control's ``margin``), crossings interpolated. A complex
    ``kp`` and ``tau`` (the detuned rebalance envelope, 1/τ = 1/τ_s − iΔ) give a loop whose
    response at −ω is not the conjugate of that at ω: the worse of both sides is returned."""
    pm, gm_db = math.inf, math.inf
    sides = (1.0,) if complex(kp).imag == 0 and complex(tau).imag == 0 else (1.0, -1.0)
    for side in sides:
        p, g = _margins_side(complex(kp), ki, gain, complex(tau), dt, side)
        pm, gm_db = min(pm, p), min(gm_db, g)
    return pm, gm_db


def _margins_side(kp: complex, ki: float, gain: float, tau: complex, dt: float,
                  side: float) -> tuple[float, float]:
    w = side * np.geomspace(1e-4 / abs(tau), math.pi / dt, 6000)
    z = np.exp(1j * w * dt)
    a = np.exp(-dt / tau)
    loop = (kp + ki * dt / (z - 1.0)) * gain * (1.0 - a) / (z - a) / z
    if side < 0:  # the mirror image: phase measured the same way round
        loop = np.conj(loop)
    mag = np.abs(loop)
    ph = np.unwrap(np.angle(loop))
    pm = gm_db = math.inf
    cross = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))
    if cross.size:
        i = int(cross[0])
        f = math.log(mag[i]) / (math.log(mag[i]) - math.log(mag[i + 1]))
        pm = 180.0 + math.degrees(ph[i] + f * (ph[i + 1] - ph[i]))
    turn = np.flatnonzero((ph[:-1] > -math.pi) & (ph[1:] <= -math.pi))
    if turn.size:
        i = int(turn[0])
        f = (-math.pi - ph[i]) / (ph[i + 1] - ph[i])
        gm_db = -20.0 * math.log10(mag[i] * (mag[i + 1] / mag[i]) ** f)
    return float(pm), float(gm_db)


@functools.lru_cache(maxsize=64)
def design_loops(plant: Any, options: LoopOptions, drive_amplitude: float) -> LoopDesign:
    """PI gains and margins of the drive PLL, AGC and rebalance loops of ``plant``.

    The gains follow the module doc (PI zero on the plant pole, crossover a fraction of the
    half-bandwidth); the sample time is one drive cycle at the backbone frequency of the
    set-point. Cached per plant object, options and set-point.

    Parameters
    ----------
    plant : GyroPlant
        The plant (:func:`~beamgyro.gyro.plant.gyro_plant`).
    options : LoopOptions
        Bandwidth fractions and output limits.
    drive_amplitude : float
        Drive set-point, the body-centre amplitude [gaps].

    Returns
    -------
    LoopDesign
        The PI gains, the crossovers [Hz], the margins of the sampled loops, the sample time
        [s] and the output limits [V] (defaults: a fifth of the drive DC voltage, the sense
        DC voltage).
    """
    tau_d, tau_s = plant.tau_drive, plant.tau_sense
    wh_d, wh_s = 1.0 / tau_d, 1.0 / tau_s
    w_pll = options.pll_bandwidth * wh_d
    w_agc = options.agc_bandwidth * wh_d
    w_reb = options.rebalance_bandwidth * wh_s
    omega = plant.backbone_omega(drive_amplitude)
    g_d = plant.drive_gain(plant.omega_drive)
    dt = 2.0 * math.pi / omega
    pll_kp, pll_ki = w_pll, w_pll / tau_d
    agc_kp, agc_ki = w_agc * tau_d / g_d, w_agc / g_d
    # rebalance: the PI's zero on the sense envelope's pole a = 1/τ_s − iΔ (complex when the
    # modes are mismatched): K_p = ω_c/a, K_i = ω_c gives the loop ω_c/s at any mismatch. A
    # real zero at 1/τ_s (K_p = ω_c τ_s) leaves at Δτ_s ≫ 1 a fast closed-loop pole near
    # −(1 + K_p)a, damped by only ~1/(Δτ_s), which the sampling delay destabilises.
    pole = plant.sense_pole(omega)
    reb_kpc, reb_ki = w_reb / pole, w_reb
    pm_p, gm_p = _margins(pll_kp, pll_ki, tau_d, tau_d, dt)
    pm_a, gm_a = _margins(agc_kp, agc_ki, g_d, tau_d, dt)
    pm_r, gm_r = _margins(reb_kpc, reb_ki, 1.0, 1.0 / pole, dt)
    hz = 1.0 / (2.0 * math.pi * plant.kappa)
    rom = plant.rom
    vmax = options.vac_max_v if options.vac_max_v is not None else 0.2 * rom.drive_dc
    smax = options.sense_vac_max_v if options.sense_vac_max_v is not None else max(
        rom.sense_dc, 1e-3)
    return LoopDesign(pll_kp, pll_ki, agc_kp, agc_ki, reb_kpc.real, reb_ki, w_pll * hz,
                      w_agc * hz, w_reb * hz, options.lowpass * wh_s * hz, pm_p, gm_p, pm_a,
                      gm_a, pm_r, gm_r, dt * plant.kappa, float(vmax), float(smax),
                      reb_kpc.imag)
