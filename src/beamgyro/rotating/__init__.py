"""The gyroscope under rotation: rotating-frame modal frequencies, the instability band, the
FM scale factor and calibration (:mod:`.frequencies`, re-exported here)."""

from beamgyro.rotating.frequencies import (
    CharacteristicPolynomial,
    FrequencyResult,
    FrequencySweep,
    InstabilityBand,
    ScaleFactor,
    TuningResult,
    characteristic_polynomial,
    frequency_sweep,
    instability_band,
    modal_frequencies,
    rate_from_split,
    scale_factor,
    split_from_rate,
    tune_drive_dc,
    tune_sense_dc,
)

__all__ = [
    "CharacteristicPolynomial",
    "FrequencyResult",
    "FrequencySweep",
    "InstabilityBand",
    "ScaleFactor",
    "TuningResult",
    "characteristic_polynomial",
    "frequency_sweep",
    "instability_band",
    "modal_frequencies",
    "rate_from_split",
    "scale_factor",
    "split_from_rate",
    "tune_drive_dc",
    "tune_sense_dc",
]
