"""DC tuning: the DC voltage of one axis that matches its frequency to the other's (thesis 3.3).

Electrostatic softening lowers an axis' DC-loaded natural frequency as its DC voltage rises, so
the drive frequency can be brought down onto the sense frequency (or the sense onto the drive)
by the DC voltage alone; the exact DC-loaded first frequencies
(:func:`beamgyro.modes.natural_frequencies`) are matched by a bracketed root find below the
static pull-in of the tuned axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .device import Device, DeviceError
from .modes import natural_frequencies
from .numerics.roots import brentq
from .statics import pull_in

__all__ = ["TuningResult", "tune_drive_dc", "tune_sense_dc"]


@dataclass(frozen=True)
class TuningResult:
    """DC voltages that match the effective drive and sense frequencies.

    Attributes
    ----------
    drive_dc_v, sense_dc_v : float
        The DC voltages [V].
    frequency_hz : float
        The matched natural frequency [Hz].
    """

    drive_dc_v: float
    sense_dc_v: float
    frequency_hz: float

    def to_dict(self) -> dict:
        """The ``beamgyro tune --json`` shape."""
        return {"drive_dc_v": self.drive_dc_v, "sense_dc_v": self.sense_dc_v,
                "frequency_hz": self.frequency_hz}

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the matched voltages and frequency (0-d variables)."""
        from .results import dataset, var

        return dataset({
            "drive_dc_v": var((), self.drive_dc_v, "V", "drive DC voltage"),
            "sense_dc_v": var((), self.sense_dc_v, "V", "sense DC voltage"),
            "frequency_hz": var((), self.frequency_hz, "Hz", "matched natural frequency")})


def _tune(device: Device, fixed_axis: str, fixed_dc: float) -> TuningResult:
    tuned_axis = "drive" if fixed_axis == "sense" else "sense"
    vp_fixed = pull_in(device, fixed_axis).voltage_v
    if not (math.isfinite(fixed_dc) and 0 <= fixed_dc < vp_fixed):
        raise DeviceError(
            f"{fixed_axis}_dc = {fixed_dc!r}: must be in [0, {vp_fixed:.6g}) V (static pull-in)"
        )
    target = natural_frequencies(device, fixed_axis, 1, fixed_dc).frequencies_hz[0]

    def f(v: float) -> float:
        return natural_frequencies(device, tuned_axis, 1, v).frequencies_hz[0] - target

    vp = pull_in(device, tuned_axis).voltage_v * (1 - 1e-9)
    if f(0.0) < 0:
        raise DeviceError(
            f"{fixed_axis}_dc = {fixed_dc:g} V: the {tuned_axis} axis is already softer "
            f"({f(0.0) + target:.6g} Hz < {target:.6g} Hz at 0 V); DC tuning can only lower it"
        )
    v = brentq(f, 0.0, vp, xtol=1e-12, rtol=1e-12)
    dd, sd = (v, fixed_dc) if tuned_axis == "drive" else (fixed_dc, v)
    return TuningResult(float(dd), float(sd), float(target))


def tune_drive_dc(device: Device, sense_dc: float) -> TuningResult:
    """Drive DC voltage whose exact DC-loaded drive frequency equals the sense frequency.

    The thesis' matched operating points, e.g. 10.731 V for a sense DC of 3 V.

    Parameters
    ----------
    device : Device
        The device.
    sense_dc : float
        Sense DC voltage [V].

    Returns
    -------
    TuningResult
        Both DC voltages [V] and the matched frequency [Hz].

    Raises
    ------
    DeviceError
        When ``sense_dc`` is outside [0, V_P) or the drive axis is already softer than the
        sense axis at 0 V (DC tuning can only lower a frequency).
    """
    return _tune(device, "sense", float(sense_dc))


def tune_sense_dc(device: Device, drive_dc: float) -> TuningResult:
    """Sense DC voltage matching the sense frequency to the drive frequency at ``drive_dc``.

    Parameters
    ----------
    device : Device
        The device.
    drive_dc : float
        Drive DC voltage [V].

    Returns
    -------
    TuningResult
        Both DC voltages [V] and the matched frequency [Hz].
    """
    return _tune(device, "drive", float(drive_dc))
