"""Method options of the global-dynamics analyses (frozen, like ``ShootingOptions``).

The *problem* (model, V_AC, σ, initial condition, damping, the V_AC² term, the window) stays in
the functions' arguments; how it is solved (tolerances, sampling, grid, cycle caps,
checkpoints) is one options object per analysis. Every field can also be passed as a keyword
to the function, which overrides the options object (``None`` keeps it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar

__all__ = ["BasinOptions", "DynamicPullInOptions", "SimulationOptions", "ThresholdOptions"]

O = TypeVar("O")


@dataclass(frozen=True)
class SimulationOptions:
    """How :func:`~beamgyro.dynamics.simulate` integrates.

    Attributes
    ----------
    samples_per_cycle : int
        Output samples per forcing period (≥ 4).
    method : {"compiled", "DOP853"}
        "compiled" (numba DOP853) or "DOP853" (scipy ``solve_ivp``, reference path).
    rtol, atol : float
        Integrator tolerances.
    classify : bool
        Match the final state against the periodic attractors.
    contact : {"edge", "centre"}
        Contact point (:mod:`beamgyro.structure.contact`): the body's far edge (default) or its
        centre
        (the thesis' chapter-5 pull-in).
    """

    samples_per_cycle: int = 32
    method: Literal["compiled", "DOP853"] = "compiled"
    rtol: float = 1e-10
    atol: float = 1e-13
    classify: bool = True
    contact: Literal["edge", "centre"] = "edge"


@dataclass(frozen=True)
class BasinOptions:
    """How :func:`~beamgyro.dynamics.basin` samples and integrates.

    Attributes
    ----------
    grid : int or tuple of int
        N (N × N) or (n_wc, n_wcdot) initial conditions.
    cycles : int
        Cap on the forcing periods per trajectory.
    capture_radius : float or None
        Scaled distance for capture by an attractor (None: automatic).
    capture_cycles : int
        Periods a Poincaré point must stay inside the capture radius.
    rtol, atol : float
        Integrator tolerances.
    checkpoint : str or Path or None
        An npz file keeping finished rows (resumable), or None.
    contact : {"edge", "centre"}
        Contact point (:mod:`beamgyro.structure.contact`): the body's far edge (default) or its
        centre
        (the thesis' chapter-5 pull-in).
    """

    grid: int | tuple[int, int] = 200
    cycles: int = 100
    capture_radius: float | None = None
    capture_cycles: int = 3
    rtol: float = 1e-7
    atol: float = 1e-10
    checkpoint: str | Path | None = None
    contact: Literal["edge", "centre"] = "edge"


@dataclass(frozen=True)
class ThresholdOptions:
    """How :func:`~beamgyro.dynamics.threshold_velocity` searches.

    Attributes
    ----------
    cycles : int
        Forcing periods per run.
    tol : float
        Bisection tolerance (absolute, in the units of the bisected body-centre component).
    step : float or None
        Upward scan step before the bisection (None: bisect the bracket directly).
    contact : {"edge", "centre"}
        Contact point (:mod:`beamgyro.structure.contact`): the body's far edge (default) or its
        centre
        (the thesis' chapter-5 pull-in).
    """

    cycles: int = 3000
    tol: float = 1e-5
    step: float | None = None
    contact: Literal["edge", "centre"] = "edge"


@dataclass(frozen=True)
class DynamicPullInOptions:
    """How :func:`~beamgyro.dynamics.dynamic_pull_in` bisects.

    Attributes
    ----------
    rel_tol : float
        Bisection tolerance relative to the static pull-in voltage.
    max_periods : float
        Natural periods integrated per trial voltage.
    contact : {"edge", "centre"}
        Contact point (:mod:`beamgyro.structure.contact`): the body's far edge (default) or its
        centre
        (the thesis' chapter-5 pull-in).
    """

    rel_tol: float = 1e-8
    max_periods: float = 40.0
    contact: Literal["edge", "centre"] = "edge"


def resolve(cls: type[O], options: O | None, **overrides: Any) -> O:
    """``options`` (default ``cls()``) with the keywords that are not None applied."""
    base = cls() if options is None else options
    if not isinstance(base, cls):
        raise TypeError(f"options must be a {cls.__name__}, not {type(base).__name__}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    return dataclasses.replace(base, **changes) if changes else base
