"""Deprecated: moved to :mod:`beamgyro.gyro.electronics`
(docs/architecture.md); this path is removed in beamgyro 0.3."""

from beamgyro._core.deprecation import moved

__getattr__, __dir__ = moved(__name__, 'beamgyro.gyro.electronics')
