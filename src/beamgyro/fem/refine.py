"""Mesh refinement study of the FE frequencies: Richardson extrapolation and error estimate.

Each mesh level halves every cell edge (:mod:`beamgyro.fem.mesh`). For a quantity f_h with
error C h^p, three levels give the observed order

    p = log₂((f₀ − f₁) / (f₁ − f₂)),

the extrapolated value f_∞ = f₂ + (f₂ − f₁) / (2^p − 1) and the error estimate abs(f₂ − f_∞) of
the finest level. Two levels take an assumed order :data:`ASSUMED_ORDER`. Quadratic elements
would give p = 4 for eigenvalues of a smooth problem; the clamped root (where the clamp
prevents the Poisson contraction) and the re-entrant corners of the beam-body joint are stress
singularities, and the observed order on the thesis device and on bare beams is ≈ 1.5-1.6
(docs/fem.md), so the two-level estimate assumes 1.5.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device
from beamgyro.fem.modal import FemModesResult, ModalOptions, fem_modes

__all__ = [
    "ASSUMED_ORDER",
    "RefinementEstimate",
    "modes_with_estimate",
    "refinement_study",
    "richardson",
]

#: convergence order assumed by two-level estimates (observed on the thesis device: 1.5)
ASSUMED_ORDER = 1.5


def richardson(values: Sequence[float], order: float | None = None) -> tuple[float, float, float]:
    """Richardson extrapolation of values on meshes refined by 2 each.

    Gives (extrapolated value, error estimate of the last value, order). Three or more
    values: the observed order of the last three (``order`` ignored); two values: ``order``
    (default :data:`ASSUMED_ORDER`). An order that cannot be observed (no monotone
    convergence) gives the last value and the last difference as the estimate.

    Parameters
    ----------
    values : sequence of float
        The quantity on consecutive levels, coarse to fine (at least two).
    order : float or None, optional
        Convergence order p of a two-value estimate (None: :data:`ASSUMED_ORDER`).

    Returns
    -------
    extrapolated : float
        f_∞ (the last value when the order cannot be observed).
    error : float
        Error estimate abs(f_last − f_∞) of the last value (abs of the last difference when
        the order cannot be observed).
    order : float
        The order used: observed, assumed, or NaN when it cannot be observed.

    Raises
    ------
    ValueError
        With fewer than two values.
    """
    v = [float(x) for x in values]
    if len(v) < 2:
        raise ValueError("richardson needs at least two values")
    if len(v) >= 3:
        d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
        if d1 != 0 and d2 != 0 and d1 * d2 > 0 and abs(d2) < abs(d1):
            p = math.log2(d1 / d2)
        else:
            return v[-1], abs(v[-1] - v[-2]), float("nan")
    else:
        p = ASSUMED_ORDER if order is None else float(order)
    ext = v[-1] + (v[-1] - v[-2]) / (2.0**p - 1.0)
    return ext, abs(v[-1] - ext), p


@dataclass(frozen=True, eq=False, repr=False)
class RefinementEstimate(Result):
    """Frequencies of the first drive and sense bending modes on nested meshes.

    Attributes
    ----------
    levels, dofs : mesh levels and their unknowns.
    drive_hz, sense_hz : first bending frequency per level [Hz].
    drive_extrapolated_hz, sense_extrapolated_hz : Richardson values [Hz].
    drive_error_hz, sense_error_hz : error estimates of the finest level [Hz].
    drive_order, sense_order : observed (3 levels) or assumed (2 levels) order.
    observed : True when the order was observed (three levels).
    error_level : the level whose error the estimates give (the finest unless asked).
    """

    levels: tuple[int, ...]
    dofs: tuple[int, ...]
    drive_hz: tuple[float, ...]
    sense_hz: tuple[float, ...]
    drive_extrapolated_hz: float
    sense_extrapolated_hz: float
    drive_error_hz: float
    sense_error_hz: float
    drive_order: float
    sense_order: float
    observed: bool
    error_level: int = -1

    def relative_error(self, axis: str) -> float:
        """Estimated relative discretisation error of the finest level of ``axis``."""
        if axis == "drive":
            return self.drive_error_hz / self.drive_extrapolated_hz
        return self.sense_error_hz / self.sense_extrapolated_hz

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"levels": list(self.levels), "dofs": list(self.dofs),
                "drive_hz": list(self.drive_hz), "sense_hz": list(self.sense_hz),
                "drive_extrapolated_hz": self.drive_extrapolated_hz,
                "sense_extrapolated_hz": self.sense_extrapolated_hz,
                "drive_error_hz": self.drive_error_hz, "sense_error_hz": self.sense_error_hz,
                "drive_relative_error": self.relative_error("drive"),
                "sense_relative_error": self.relative_error("sense"),
                "drive_order": self.drive_order, "sense_order": self.sense_order,
                "order_observed": self.observed, "error_level": self.error_level}


def estimate_from(results: Sequence[FemModesResult], level: int | None = None
                  ) -> RefinementEstimate:
    """The estimate from modal results on consecutive levels (coarse to fine); the errors are
    those of ``level`` (default: the finest), abs(f_level − f_∞)."""
    d = [r.drive_frequency_hz for r in results]
    s = [r.sense_frequency_hz for r in results]
    levels = tuple(r.level for r in results)
    de, derr, dp = richardson(d)
    se, serr, sp = richardson(s)
    if level is not None and level != levels[-1]:
        i = levels.index(level)
        derr, serr = abs(d[i] - de), abs(s[i] - se)
    return RefinementEstimate(levels, tuple(r.dofs for r in results), tuple(d), tuple(s),
                              de, se, derr, serr, dp, sp, len(results) >= 3,
                              levels[-1] if level is None else level)


def refinement_study(device: Device, options: ModalOptions | None = None,
                     levels: Sequence[int] = (0, 1, 2),
                     progress: Callable[[str], None] | None = None
                     ) -> tuple[RefinementEstimate, list[FemModesResult]]:
    """Modal analyses on ``levels`` (consecutive, coarse to fine) and their estimate.

    On KeyboardInterrupt the analyses finished so far are kept: the exception carries them as
    ``partial`` (a list) when fewer than two levels were done, else the estimate from those
    done is returned.

    Parameters
    ----------
    device : Device
        The device.
    options : ModalOptions or None, optional
        Modal settings; their mesh level is replaced by each of ``levels`` (None: the default
        :class:`ModalOptions`).
    levels : sequence of int, optional
        Two or more consecutive mesh levels, coarse to fine.
    progress : callable or None, optional
        Called with a short status text.

    Returns
    -------
    estimate : RefinementEstimate
        Richardson estimate from the levels done (errors of the finest one).
    results : list of FemModesResult
        The modal result of each level done, coarse to fine.

    Raises
    ------
    ValueError
        When ``levels`` are not two or more consecutive integers.
    """
    options = options or ModalOptions()
    levels = [int(lv) for lv in levels]
    if len(levels) < 2 or np.any(np.diff(levels) != 1):
        raise ValueError("levels must be two or more consecutive integers")
    results: list[FemModesResult] = []
    try:
        for lv in levels:
            results.append(fem_modes(device, options.at_level(lv), progress=progress))
    except KeyboardInterrupt as exc:
        if len(results) < 2:
            exc.partial = results  # type: ignore[attr-defined]
            raise
    return estimate_from(results), results


def modes_with_estimate(device: Device, options: ModalOptions | None = None,
                        study: bool = False,
                        progress: Callable[[str], None] | None = None) -> FemModesResult:
    """The modal result at ``options.mesh.level`` with its refinement estimate attached.

    The estimate uses the levels (L − 1, L) with the assumed order, or (L − 2, L − 1, L) with
    the observed order when ``study``; levels below 0 are replaced by the next finer ones. The
    error estimates are those of the result's level.

    Parameters
    ----------
    device : Device
        The device.
    options : ModalOptions or None, optional
        Modal settings at the result's level (None: the default :class:`ModalOptions`).
    study : bool, optional
        True: three levels and the observed order; False: two levels and the assumed order.
    progress : callable or None, optional
        Called with a short status text.

    Returns
    -------
    FemModesResult
        The result at ``options.mesh.level`` with ``refinement`` set to the
        :class:`RefinementEstimate`.
    """
    options = options or ModalOptions()
    lv = options.mesh.level
    n = 3 if study else 2
    lo = max(0, lv - n + 1)
    levels = list(range(lo, lo + n))
    _, results = refinement_study(device, options, levels, progress)
    main = next((r for r in results if r.level == lv), None)
    if main is None:  # interrupted before the result's level was done
        raise KeyboardInterrupt
    est = estimate_from(results, lv)
    return dataclasses.replace(main, refinement=est)
