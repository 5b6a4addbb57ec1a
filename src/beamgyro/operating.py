"""Deprecated: moved to :mod:`beamgyro.rom.build`, :mod:`beamgyro.device.operating_point`
and :mod:`beamgyro._core.memo` (docs/architecture.md); this path is removed in beamgyro 0.3."""

from beamgyro._core.deprecation import moved

__getattr__, __dir__ = moved(__name__, "beamgyro.rom.build", {
    "OperatingPoint": "beamgyro.device.operating_point",
    "device_at": "beamgyro.device.operating_point",
    "memo": "beamgyro._core.memo",
})
