"""Deprecated: moved to :mod:`beamgyro.rom.reduced`
(docs/architecture.md); this path is removed in beamgyro 0.3."""

from beamgyro._core.deprecation import moved

__getattr__, __dir__ = moved(__name__, 'beamgyro.rom.reduced')
