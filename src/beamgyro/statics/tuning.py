"""DC tuning: the DC voltage of one axis that matches its frequency to the other's (thesis 3.3).

Electrostatic softening lowers an axis' DC-loaded natural frequency as its DC voltage rises, so
the drive frequency can be brought down onto the sense frequency (or the sense onto the drive)
by the DC voltage alone; the exact DC-loaded first frequencies
(:func:`beamgyro.structure.modes.natural_frequencies`) are matched by a bracketed root find below
the
static pull-in of the tuned axis.

Pull-in margin
--------------
Every tuning reports the static pull-in voltage of the tuned axis (``pull_in_v``, exact
statics at zero rate, :func:`beamgyro.statics.pull_in`) and the margin
``pull_in_margin = pull_in_v / tuned voltage``. A tuned voltage above
:data:`MAX_PULL_IN_FRACTION` (0.9) of the pull-in voltage, i.e. a margin below 1/0.9 = 1.11,
is flagged: a warning, ``success`` False (``beamgyro tune`` exits 1). At 0.9 V_P the
static deflection is already about 0.2 gap (a parallel plate pulls in at 1/3), the frequency
falls steeply with the voltage (f ∝ (1 − V/V_P)^{1/4} near V_P), so a small drift of the
supply or of the gap detunes the pair, and a dynamic amplitude of a few tenths of the gap
reaches dynamic pull-in well before the static one.

Tuning at an operating amplitude (the drive backbone instead of the linear drive frequency)
is :mod:`beamgyro.harmonic.backbone_tuning`; it returns the same :class:`TuningResult`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from beamgyro._core.result import Result
from beamgyro.device import Device, DeviceError
from beamgyro.numerics.roots import brentq
from beamgyro.statics import pull_in
from beamgyro.structure.groups import NondimensionalModel, groups_of
from beamgyro.structure.modes import natural_frequencies

__all__ = [
    "MAX_PULL_IN_FRACTION",
    "TuningResult",
    "check_fixed_dc",
    "sense_phase_error_deg",
    "tune_drive_dc",
    "tune_sense_dc",
    "tune_to",
]

#: a tuned voltage above this fraction of the tuned axis' static pull-in is flagged
MAX_PULL_IN_FRACTION = 0.9


@dataclass(frozen=True, eq=False, repr=False)
class TuningResult(Result):
    """DC voltages that match the effective drive and sense frequencies.

    Attributes
    ----------
    drive_dc_v, sense_dc_v : float
        The DC voltages [V].
    frequency_hz : float
        The matched frequency [Hz]: the sense frequency, equal to the drive frequency (the
        drive backbone frequency at ``amplitude`` when one is given).
    tuned_axis : {"drive", "sense"}
        The axis whose DC voltage was found.
    pull_in_v : float
        Static pull-in voltage of the tuned axis [V] (exact statics, zero rate; NaN when not
        computed).
    max_pull_in_fraction : float
        Tuned voltage / pull-in above which the tuning is flagged (:data:`MAX_PULL_IN_FRACTION`).
    amplitude : float or None
        Drive dynamic amplitude (max − min)/2 of w_c [gap fraction] the tuning is for; None:
        linear tuning (frequencies at vanishing amplitude).
    backbone_frequency_hz : float
        Drive backbone frequency at ``amplitude`` at the tuned voltages [Hz] (NaN: linear).
    linear_tuning_v : float
        The tuned axis' voltage of the linear tuning [V] (NaN: linear).
    linear_phase_error_deg : float
        Sense phase error the linear tuning would leave at ``amplitude`` [deg]: the phase of
        the sense resonator (Q_S) driven at the drive backbone frequency of the linear
        tuning, relative to resonance (:func:`sense_phase_error_deg`; NaN: linear).
    """

    drive_dc_v: float
    sense_dc_v: float
    frequency_hz: float
    tuned_axis: str = "drive"
    pull_in_v: float = math.nan
    max_pull_in_fraction: float = MAX_PULL_IN_FRACTION
    amplitude: float | None = None
    backbone_frequency_hz: float = math.nan
    linear_tuning_v: float = math.nan
    linear_phase_error_deg: float = math.nan

    @property
    def tuned_voltage_v(self) -> float:
        """The DC voltage that was found [V] (drive or sense, :attr:`tuned_axis`)."""
        return self.drive_dc_v if self.tuned_axis == "drive" else self.sense_dc_v

    @property
    def pull_in_margin(self) -> float:
        """``pull_in_v / tuned_voltage_v`` (inf at 0 V; NaN without a pull-in voltage)."""
        v = self.tuned_voltage_v
        return self.pull_in_v / v if v > 0 else math.inf

    @property
    def warnings(self) -> list[str]:
        """Why the tuning is not usable as it is (empty: none)."""
        frac = self.tuned_voltage_v / self.pull_in_v if self.pull_in_v > 0 else math.nan
        if math.isfinite(frac) and frac > self.max_pull_in_fraction:
            return [f"the tuned {self.tuned_axis} DC {self.tuned_voltage_v:.6g} V is "
                    f"{100 * frac:.4g} % of its static pull-in {self.pull_in_v:.6g} V (above "
                    f"{100 * self.max_pull_in_fraction:g} %: pull-in margin "
                    f"{self.pull_in_margin:.6g} < {1 / self.max_pull_in_fraction:.4g})"]
        return []

    @property
    def success(self) -> bool:
        """False when the tuning is flagged (:attr:`warnings`)."""
        return not self.warnings

    @property
    def message(self) -> str:
        """"ok" or the warnings."""
        return "; ".join(self.warnings) or "ok"

    def to_dict(self) -> dict:
        """The ``beamgyro tune --json`` shape."""
        from beamgyro._core.serialize import jsonable

        return jsonable({
            "drive_dc_v": self.drive_dc_v, "sense_dc_v": self.sense_dc_v,
            "frequency_hz": self.frequency_hz, "tuned_axis": self.tuned_axis,
            "tuned_voltage_v": self.tuned_voltage_v, "pull_in_v": self.pull_in_v,
            "pull_in_margin": self.pull_in_margin,
            "max_pull_in_fraction": self.max_pull_in_fraction,
            "amplitude": self.amplitude, "backbone_frequency_hz": self.backbone_frequency_hz,
            "linear_tuning_v": self.linear_tuning_v,
            "linear_phase_error_deg": self.linear_phase_error_deg,
            "warnings": self.warnings, "success": self.success, "message": self.message})

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the matched voltages and frequency (0-d variables)."""
        import numpy as np

        from beamgyro._core.serialize import dataset, var

        amp = math.nan if self.amplitude is None else self.amplitude
        return dataset({
            "drive_dc_v": var((), self.drive_dc_v, "V", "drive DC voltage"),
            "sense_dc_v": var((), self.sense_dc_v, "V", "sense DC voltage"),
            "frequency_hz": var((), self.frequency_hz, "Hz", "matched natural frequency"),
            "tuned_voltage_v": var((), self.tuned_voltage_v, "V",
                                   "DC voltage of the tuned axis"),
            "pull_in_v": var((), self.pull_in_v, "V", "static pull-in of the tuned axis"),
            "max_pull_in_fraction": var((), self.max_pull_in_fraction, "1",
                                        "tuned voltage / pull-in above which it is flagged"),
            "pull_in_margin": var((), self.pull_in_margin, "1",
                                  "static pull-in / tuned DC voltage"),
            "amplitude": var((), amp, "1", "drive dynamic amplitude (gap fraction)"),
            "backbone_frequency_hz": var((), self.backbone_frequency_hz, "Hz",
                                         "drive backbone frequency at the amplitude"),
            "linear_tuning_v": var((), self.linear_tuning_v, "V",
                                   "tuned voltage of the linear tuning"),
            "linear_phase_error_deg": var((), self.linear_phase_error_deg, "deg",
                                          "sense phase error left by the linear tuning"),
            "warnings": var("warning", np.asarray(self.warnings, dtype=str), "",
                            "why the tuning is flagged")},
            attrs={"tuned_axis": self.tuned_axis, "success": self.success,
                   "message": self.message})


def sense_phase_error_deg(sense_hz: float, drive_hz: float, quality_factor: float) -> float:
    """Phase of the sense resonator driven at ``drive_hz``, relative to its resonance [deg].

    The sense mode x'' + (ω_s/Q) x' + ω_s² x = F e^{iωt} lags its force by
    90° + atan((ω_s² − ω²)/(ω ω_s/Q)); the second term is the phase error of a demodulation
    that assumes matched frequencies (positive when the sense is above the drive).

    Parameters
    ----------
    sense_hz : float
        Sense natural frequency f_s [Hz].
    drive_hz : float
        Frequency of the Coriolis force, the drive frequency f [Hz].
    quality_factor : float
        Sense quality factor Q_S.

    Returns
    -------
    float
        atan((f_s² − f²) / (f f_s / Q_S)) in degrees.
    """
    return math.degrees(math.atan2(sense_hz**2 - drive_hz**2,
                                   drive_hz * sense_hz / quality_factor))


def _frequency(device: Device, axis: str, volts: float, groups: NondimensionalModel) -> float:
    return float(natural_frequencies(device, axis, 1, volts, groups=groups).frequencies_hz[0])


def check_fixed_dc(device: Device, fixed_axis: str, fixed_dc: float, *,
                   groups: NondimensionalModel | None = None) -> float:
    """``fixed_dc`` if it lies in [0, static pull-in) of ``fixed_axis``, else DeviceError.

    Parameters
    ----------
    device : Device
        The device.
    fixed_axis : {"drive", "sense"}
        The axis whose DC voltage is given.
    fixed_dc : float
        Its DC voltage [V].
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.

    Returns
    -------
    float
        ``fixed_dc`` as a float.
    """
    fixed_dc = float(fixed_dc)
    vp_fixed = pull_in(device, fixed_axis, groups=groups).voltage_v
    if not (math.isfinite(fixed_dc) and 0 <= fixed_dc < vp_fixed):
        raise DeviceError(
            f"{fixed_axis}_dc = {fixed_dc!r}: must be in [0, {vp_fixed:.6g}) V (static pull-in)"
        )
    return fixed_dc


def tune_to(device: Device, axis: str, target_hz: float, fixed_dc: float,
            max_pull_in_fraction: float = MAX_PULL_IN_FRACTION, *,
            groups: NondimensionalModel | None = None) -> TuningResult:
    """DC voltage of ``axis`` whose exact DC-loaded frequency is ``target_hz``.

    The other axis keeps ``fixed_dc``. The one bracketed root find of every tuning (linear
    or at an amplitude).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}
        The tuned axis.
    target_hz : float
        The frequency to reach [Hz].
    fixed_dc : float
        DC voltage of the other axis [V].
    max_pull_in_fraction : float, optional
        Flag threshold (:data:`MAX_PULL_IN_FRACTION`).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed (computed once here
        otherwise, not once per frequency of the root find).

    Returns
    -------
    TuningResult
        Both voltages, ``frequency_hz`` = ``target_hz``, the tuned axis' pull-in.

    Raises
    ------
    DeviceError
        When the axis is already below the target at 0 V (DC tuning only lowers it).
    """
    fixed_axis = "sense" if axis == "drive" else "drive"
    groups = groups_of(device, groups)

    def f(v: float) -> float:
        return _frequency(device, axis, v, groups) - target_hz

    vp_tuned = pull_in(device, axis, groups=groups).voltage_v
    f0 = f(0.0)
    if f0 < 0:
        raise DeviceError(
            f"{fixed_axis}_dc = {fixed_dc:g} V: the {axis} axis is already softer "
            f"({f0 + target_hz:.6g} Hz < {target_hz:.6g} Hz at 0 V); DC tuning can only "
            "lower it")
    v = brentq(f, 0.0, vp_tuned * (1 - 1e-9), xtol=1e-12, rtol=1e-12)
    dd, sd = (v, fixed_dc) if axis == "drive" else (fixed_dc, v)
    return TuningResult(float(dd), float(sd), float(target_hz), axis, float(vp_tuned),
                        float(max_pull_in_fraction))


def _check_fraction(value: float) -> float:
    from beamgyro.device import check_number

    v = check_number("max_pull_in_fraction", value)
    if not 0.0 < v <= 1.0:
        raise DeviceError(f"max_pull_in_fraction = {value!r}: must be in (0, 1]")
    return v


def _tune(device: Device, fixed_axis: str, fixed_dc: float,
          max_pull_in_fraction: float, groups: NondimensionalModel | None) -> TuningResult:
    tuned_axis = "drive" if fixed_axis == "sense" else "sense"
    frac = _check_fraction(max_pull_in_fraction)
    groups = groups_of(device, groups)
    fixed_dc = check_fixed_dc(device, fixed_axis, fixed_dc, groups=groups)
    target = _frequency(device, fixed_axis, fixed_dc, groups)
    return tune_to(device, tuned_axis, target, fixed_dc, frac, groups=groups)


def tune_drive_dc(device: Device, sense_dc: float,
                  max_pull_in_fraction: float = MAX_PULL_IN_FRACTION, *,
                  groups: NondimensionalModel | None = None) -> TuningResult:
    """Drive DC voltage whose exact DC-loaded drive frequency equals the sense frequency.

    The thesis' matched operating points, e.g. 10.731 V for a sense DC of 3 V.

    Parameters
    ----------
    device : Device
        The device.
    sense_dc : float
        Sense DC voltage [V].
    max_pull_in_fraction : float, optional
        Tuned voltage / static pull-in above which the result is flagged (``success``
        False; :data:`MAX_PULL_IN_FRACTION`).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.

    Returns
    -------
    TuningResult
        Both DC voltages [V], the matched frequency [Hz], the drive pull-in and margin.

    Raises
    ------
    DeviceError
        When ``sense_dc`` is outside [0, V_P) or the drive axis is already softer than the
        sense axis at 0 V (DC tuning can only lower a frequency).
    """
    return _tune(device, "sense", sense_dc, max_pull_in_fraction, groups)


def tune_sense_dc(device: Device, drive_dc: float,
                  max_pull_in_fraction: float = MAX_PULL_IN_FRACTION, *,
                  groups: NondimensionalModel | None = None) -> TuningResult:
    """Sense DC voltage matching the sense frequency to the drive frequency at ``drive_dc``.

    Parameters
    ----------
    device : Device
        The device.
    drive_dc : float
        Drive DC voltage [V].
    max_pull_in_fraction : float, optional
        Tuned voltage / static pull-in above which the result is flagged
        (:data:`MAX_PULL_IN_FRACTION`).
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.

    Returns
    -------
    TuningResult
        Both DC voltages [V], the matched frequency [Hz], the sense pull-in and margin.
    """
    return _tune(device, "drive", drive_dc, max_pull_in_fraction, groups)
