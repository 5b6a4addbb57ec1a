"""The one contact criterion: the far edge of the body reaching the electrode.

The rigid body hangs from the beam tip x̂ = 1 and reaches ê beyond its centre of mass (the
centre lies ê = e/L beyond the tip, the body is L_M = 2e long; :attr:`beamgyro.device.Device.
eccentricity`). It moves rigidly with the beam tip: a point at distance ŝ ∈ [0, 2ê] beyond the
tip is displaced w(1) + ŝ w'(1). The electrostatic force acts at the centre of mass,
w_c = w(1) + ê w'(1); the point of the body nearest the electrode, for a deflection towards it
(w'(1) > 0), is the far edge

    w_edge = w(1) + 2ê w'(1)      (gap fractions; :func:`edge_deflection`),

and the body strikes the electrode when w_edge reaches the gap, w_edge = 1. With the tilt the
body edge touches before its centre does: at w_c = w_c / w_edge < 1 of the gap (0.881 on the
thesis device, 0.775 on a 600 µm beam with a 300 µm body). This one formula gives

* the static contact limit (:func:`beamgyro.statics.contact_limit`) from the exact static shape
  of the structure (:attr:`beamgyro.structure.equilibrium.StaticStructure.tip_ratio` = w_edge /
  w_c);
* the edge coefficients of an N-mode ROM (:func:`edge_coefficients`): w_edge = e·q with
  e_i = ψ_i(1) + 2ê ψ_i'(1), beside the centre factors γ_i = ψ_i(1) + ê ψ_i'(1) (w_c = γ·q),
  and the same for the sense axis; for one mode per axis the edge touches at
  w_c = γ₁/e₁ (:func:`centre_at_contact`);
* every dynamic analysis: the packed model carries the coefficients of the contact point
  (:func:`beamgyro.numerics.packed.pack`, ``contact``), so the compiled simulation, basins,
  period maps (shooting) and the closed-loop gyroscope stop at the same edge contact; the
  responses flag or cut their branches where it is reached.

The body-centre criterion (``criterion="centre"``: w_c = 1, the parallel-plate singularity,
the thesis' chapter-5 definition of pull-in) remains available for the thesis' safe-basin and
jump rows (docs/robustness.md); it is never the default.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np

__all__ = [
    "CRITERIA",
    "Criterion",
    "centre_at_contact",
    "check_criterion",
    "edge_coefficients",
    "edge_deflection",
]

Criterion = Literal["edge", "centre"]
CRITERIA: tuple[str, ...] = ("edge", "centre")
"""The contact criteria: ``"edge"`` (the body's far edge reaches the electrode; the default
everywhere) and ``"centre"`` (the body centre reaches it: the thesis' chapter-5 pull-in)."""


def check_criterion(criterion: str) -> Criterion:
    """``criterion`` if it is one of :data:`CRITERIA`, else ValueError.

    Parameters
    ----------
    criterion : str
        ``"edge"`` or ``"centre"``.

    Returns
    -------
    str
        The criterion.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"contact criterion = {criterion!r}: must be 'edge' or 'centre'")
    return criterion  # type: ignore[return-value]


def edge_deflection(beam_end: float | np.ndarray, beam_slope: float | np.ndarray,
                    eccentricity: float) -> float | np.ndarray:
    """Deflection of the body's far edge, w(1) + 2ê w'(1) (the one contact formula).

    Parameters
    ----------
    beam_end : float or ndarray
        Deflection w(1) of the beam tip (gap fractions, or per unit force / modal coordinate).
    beam_slope : float or ndarray
        Slope w'(1) of the beam tip (same units per beam length L).
    eccentricity : float
        Eccentricity ê = e/L, the distance from the beam tip to the body's centre of mass
        (half the body length L_M/2, over L; 0 for a tip point mass).

    Returns
    -------
    float or ndarray
        w(1) + 2ê w'(1), in the units of ``beam_end``.
    """
    return beam_end + 2.0 * eccentricity * beam_slope


def edge_coefficients(shapes: Sequence[Callable[..., float]], eccentricity: float) -> np.ndarray:
    """Edge deflection per unit modal coordinate, e_i = ψ_i(1) + 2ê ψ_i'(1), of each shape.

    Parameters
    ----------
    shapes : sequence of ModeShape
        Mode shapes callable as ``shape(x, derivative)``
        (:class:`beamgyro.structure.modes.ModeShape`).
    eccentricity : float
        Eccentricity ê = e/L.

    Returns
    -------
    ndarray
        One coefficient per shape: w_edge = Σ e_i q_i (gap fractions).
    """
    return np.array([float(edge_deflection(s(1.0), s(1.0, 1), eccentricity)) for s in shapes])


def centre_at_contact(centre_factor: float, edge_factor: float) -> float:
    """Body-centre deflection [gap] at which the edge touches, for one shape: min(1, c/e).

    Parameters
    ----------
    centre_factor : float
        Centre deflection per unit coordinate (γ₁, or the static w_c per unit force).
    edge_factor : float
        Edge deflection per unit coordinate (e₁, or the static w_edge per unit force).

    Returns
    -------
    float
        The centre deflection at edge contact (1 when the edge never leads the centre).
    """
    return min(1.0, float(centre_factor) / float(edge_factor)) if edge_factor > 0 else 1.0
