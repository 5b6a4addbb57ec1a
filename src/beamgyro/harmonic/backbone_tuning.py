"""DC tuning at an operating amplitude: the sense frequency matched to the drive backbone.

The linear tuning (:mod:`beamgyro.statics.tuning`) matches the linear (vanishing-amplitude) drive
and
sense frequencies. A drive mode oscillating at the dynamic amplitude A (max − min)/2 of w_c, in
gaps) runs at its backbone frequency f_bb(V_w, A) (:func:`beamgyro.harmonic.backbone.
backbone_shift`: electrostatic softening lowers it), so the sense mode, driven by the Coriolis
force at that frequency, is off resonance by f_s − f_bb and the rate signal leaves the
demodulation phase by atan((f_s² − f_bb²)/(f_bb f_s/Q_S))
(:func:`beamgyro.statics.tuning.sense_phase_error_deg`).

Which DC is tuned is as in ``beamgyro tune``: with a sense DC given, the drive DC V_w is found
such that

    f_drive(V_w) + Δf_bb(V_w, A) = f_sense(V_v),

f the exact DC-loaded linear frequencies (:func:`beamgyro.structure.modes.natural_frequencies`) and
Δf_bb the backbone shift of the ROM at V_w (backbone frequency minus the ROM's own linear
frequency; at A = 0 it is 0 and the result is the linear tuning exactly). The backbone
depends on V_w, so this is one coupled scalar condition, solved by Brent's method
(:mod:`beamgyro.numerics.roots`) on [0, linear tuning voltage]: the backbone of the ROM's
conservative drive axis (linear structure, exact electrostatic force) lies below its linear
frequency, so the amplitude-aware drive DC is below the linear one. With a drive DC
given, the sense DC is found whose exact linear frequency equals the drive backbone
frequency at that drive DC (no coupling).
"""

from __future__ import annotations

from dataclasses import replace

from beamgyro.device import Device, DeviceError, check_number
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.harmonic.backbone import backbone_shift
from beamgyro.numerics.roots import brentq
from beamgyro.rom.build import rom_at
from beamgyro.statics.tuning import (
    MAX_PULL_IN_FRACTION,
    TuningResult,
    sense_phase_error_deg,
    tune_drive_dc,
    tune_sense_dc,
    tune_to,
)

__all__ = ["drive_backbone_hz", "tune_drive_dc_at_amplitude", "tune_sense_dc_at_amplitude"]

def drive_backbone_hz(device: Device, drive_dc: float, sense_dc: float, amplitude: float,
                      harmonics: int = 24) -> float:
    """Drive backbone frequency at ``amplitude`` on the exact linear frequency [Hz].

    ``f_drive(V_w) + Δf_bb(V_w, A)``: the exact DC-loaded drive frequency plus the backbone
    shift of the ROM at the operating point (module doc).

    Parameters
    ----------
    device : Device
        The device.
    drive_dc, sense_dc : float
        DC voltages [V].
    amplitude : float
        Drive dynamic amplitude (max − min)/2 of w_c [gap fraction].
    harmonics : int, optional
        H of the harmonic balance.

    Returns
    -------
    float
        The drive backbone frequency [Hz].
    """
    from beamgyro.structure.modes import natural_frequencies

    f_lin = float(natural_frequencies(device, "drive", 1, drive_dc).frequencies_hz[0])
    if amplitude == 0.0:
        return f_lin
    rom = rom_at(device, OperatingPoint(drive_dc=drive_dc, sense_dc=sense_dc))
    return f_lin + backbone_shift(rom, amplitude, "drive", harmonics=harmonics)[1]


def _amplitude(value: float) -> float:
    return check_number("amplitude", value, nonnegative=True, high=0.99)


def tune_drive_dc_at_amplitude(device: Device, sense_dc: float, amplitude: float, *,
                               harmonics: int = 24,
                               max_pull_in_fraction: float = MAX_PULL_IN_FRACTION
                               ) -> TuningResult:
    """Drive DC whose drive backbone frequency at ``amplitude`` equals the sense frequency.

    Parameters
    ----------
    device : Device
        The device.
    sense_dc : float
        Sense DC voltage [V].
    amplitude : float
        Drive dynamic amplitude (max − min)/2 of w_c [gap fraction], in [0, 0.99].
    harmonics : int, optional
        H of the harmonic balance of the backbone.
    max_pull_in_fraction : float, optional
        Flag threshold of the tuned voltage (:data:`beamgyro.statics.tuning.MAX_PULL_IN_FRACTION`).

    Returns
    -------
    TuningResult
        The voltages, ``frequency_hz`` (the sense frequency = the drive backbone frequency),
        ``backbone_frequency_hz``, the linear tuning voltage and the sense phase error it
        would leave at ``amplitude``, the pull-in margin.

    Raises
    ------
    DeviceError
        For a bad amplitude or sense DC, or when no drive DC below pull-in reaches the
        sense frequency at this amplitude.
    """
    amp = _amplitude(amplitude)
    lin = tune_drive_dc(device, sense_dc, max_pull_in_fraction)
    target = lin.frequency_hz
    v_lin = lin.drive_dc_v

    def g(v: float) -> float:
        return drive_backbone_hz(device, v, lin.sense_dc_v, amp, harmonics) - target

    g_lin = g(v_lin) if amp > 0 else 0.0
    if g_lin == 0.0:
        v = v_lin
    elif g_lin < 0.0:  # softening (electrostatic): less DC
        if g(0.0) < 0.0:
            raise DeviceError(f"amplitude = {amp:g}: the drive backbone is below the sense "
                              f"frequency {target:.6g} Hz even at 0 V drive DC")
        v = brentq(g, 0.0, v_lin, xtol=1e-12, rtol=1e-12)
    else:  # the ROM's conservative drive axis only softens (electrostatic force)
        raise DeviceError(f"amplitude = {amp:g}: the drive backbone lies above the linear "
                          "frequency (a hardening backbone); not supported")
    f_bb_lin = g_lin + target
    q_s = device.operation.quality_factor_sense
    return replace(lin, drive_dc_v=float(v), amplitude=amp,
                   backbone_frequency_hz=float(g(v) + target) if amp > 0 else target,
                   linear_tuning_v=v_lin,
                   linear_phase_error_deg=sense_phase_error_deg(target, f_bb_lin, q_s))


def tune_sense_dc_at_amplitude(device: Device, drive_dc: float, amplitude: float, *,
                               harmonics: int = 24,
                               max_pull_in_fraction: float = MAX_PULL_IN_FRACTION
                               ) -> TuningResult:
    """Sense DC whose exact linear frequency equals the drive backbone at ``amplitude``.

    Parameters
    ----------
    device : Device
        The device.
    drive_dc : float
        Drive DC voltage [V].
    amplitude : float
        Drive dynamic amplitude (max − min)/2 of w_c [gap fraction], in [0, 0.99].
    harmonics : int, optional
        H of the harmonic balance of the backbone.
    max_pull_in_fraction : float, optional
        Flag threshold of the tuned voltage (:data:`beamgyro.statics.tuning.MAX_PULL_IN_FRACTION`).

    Returns
    -------
    TuningResult
        As :func:`tune_drive_dc_at_amplitude`, the sense DC tuned.
    """
    amp = _amplitude(amplitude)
    lin = tune_sense_dc(device, drive_dc, max_pull_in_fraction)
    # the sense DC does not enter the drive backbone except through the ROM's operating point
    f_bb = drive_backbone_hz(device, lin.drive_dc_v, lin.sense_dc_v, amp, harmonics)
    res = tune_to(device, "sense", f_bb, lin.drive_dc_v, lin.max_pull_in_fraction)
    q_s = device.operation.quality_factor_sense
    return replace(res, amplitude=amp, backbone_frequency_hz=f_bb,
                   linear_tuning_v=lin.sense_dc_v,
                   linear_phase_error_deg=sense_phase_error_deg(lin.frequency_hz, f_bb, q_s))

