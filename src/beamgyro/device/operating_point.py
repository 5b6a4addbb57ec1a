"""The operating point of a device: the overrides a command was given (voltages, rate, Q).

:class:`OperatingPoint` holds the overrides (``None`` keeps the device's value) and applies
them to a :class:`~beamgyro.device.Device` (validated). Whether the point is inside the
model's validity is :func:`beamgyro.structure.validity.check_operating_point`; the ROM at a
point is :func:`beamgyro.rom.build.rom_at`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from beamgyro.device.device import Device

__all__ = ["OperatingPoint", "device_at"]


@dataclass(frozen=True)
class OperatingPoint:
    """Operating-point overrides; ``None`` keeps the device's value.

    Voltages in V, ``rate_deg_s`` in deg/s (about the beam axis), quality factors
    dimensionless. ``quality_factor`` sets both axes; ``quality_factor_drive`` /
    ``quality_factor_sense`` override it per axis.

    Attributes
    ----------
    drive_dc, sense_dc, drive_ac : float or None
        DC voltages of both axes and the AC drive amplitude [V].
    rate_deg_s : float or None
        Base rotation rate about the beam axis [deg/s].
    quality_factor, quality_factor_drive, quality_factor_sense : float or None
        Q of both axes, or per axis.

    Examples
    --------
    >>> from beamgyro.device import Device
    >>> OperatingPoint(drive_dc=8.0).apply(Device.thesis()).operation.drive_dc
    8.0
    """

    drive_dc: float | None = None
    sense_dc: float | None = None
    drive_ac: float | None = None
    rate_deg_s: float | None = None
    quality_factor: float | None = None
    quality_factor_drive: float | None = None
    quality_factor_sense: float | None = None

    def changes(self) -> dict[str, Any]:
        """The overrides as :class:`~beamgyro.device.Operation` field changes."""
        out: dict[str, Any] = {}
        for name in ("drive_dc", "sense_dc", "drive_ac"):
            val = getattr(self, name)
            if val is not None:
                out[name] = val
        if self.rate_deg_s is not None:
            out["rotation_rate"] = f"{self.rate_deg_s} deg/s"
        if self.quality_factor is not None:
            out["quality_factor_drive"] = self.quality_factor
            out["quality_factor_sense"] = self.quality_factor
        if self.quality_factor_drive is not None:
            out["quality_factor_drive"] = self.quality_factor_drive
        if self.quality_factor_sense is not None:
            out["quality_factor_sense"] = self.quality_factor_sense
        return out

    def apply(self, device: Device) -> Device:
        """``device`` at this operating point (the device itself when nothing is overridden)."""
        if not isinstance(device, Device):
            raise TypeError(f"device must be a Device, not {type(device).__name__}")
        ch = self.changes()
        return device.with_operation(**ch) if ch else device


def device_at(device: Device, point: OperatingPoint | None = None) -> Device:
    """``device`` with the overrides of ``point`` (validated; bad values raise DeviceError).

    Parameters
    ----------
    device : Device
        The device.
    point : OperatingPoint, optional
        The overrides (None: none).

    Returns
    -------
    Device
        ``device`` itself when nothing is overridden, else a validated copy.
    """
    return device if point is None else point.apply(device)
