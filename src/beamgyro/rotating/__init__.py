"""The gyroscope under rotation: rotating-frame modal frequencies, the instability band, the
FM scale factor and calibration (:mod:`.frequencies`, re-exported here)."""

from beamgyro.rotating.frequencies import *  # noqa: F403 - the package's public API
from beamgyro.rotating.frequencies import __all__ as __all__
