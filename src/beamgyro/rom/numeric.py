"""Numeric side of the reduced-order model derivation: no sympy here.

:mod:`beamgyro.rom.derive` derives the equations symbolically and generates the numeric
coefficient function; this module holds what a run needs without the derivation: the modal
integrals (:func:`modal_quantities`) and the small matrix helpers, re-exported by
:mod:`beamgyro.rom.derive` under the same names. The generated coefficient function, loaded
from the disk cache, and its evaluation are :mod:`beamgyro.rom.coefficients`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from beamgyro.rom.names import _LINEAR_NAMES, _QUADRATIC_NAMES, _TIP_NAMES, AXES, OMEGA_PAIRS
from beamgyro.structure.modes import gauss_legendre

__all__ = [
    "AXES",
    "OMEGA_PAIRS",
    "electrostatic_force_vector",
    "gyroscopic_matrix",
    "modal_quantities",
    "rate_accel_matrix",
    "rate_force_vector",
    "stiffness_matrix",
]


ShapeFunction = Callable[..., np.ndarray]

# --------------------------------------------------------------------------------------------
# Modal quantities
# --------------------------------------------------------------------------------------------
def _as_list(shapes: ShapeFunction | Sequence[ShapeFunction]) -> list[ShapeFunction]:
    if callable(shapes):
        return [shapes]
    return list(shapes)


def modal_quantities(
    drive_shapes: ShapeFunction | Sequence[ShapeFunction],
    sense_shapes: ShapeFunction | Sequence[ShapeFunction],
    e_hat: float,
    n_quad: int = 200,
) -> dict[str, float]:
    """Numeric modal integrals and tip values needed by the derived equations.

    Parameters
    ----------
    drive_shapes, sense_shapes : callable or sequence of callables
        Mode shapes ``shape(x, derivative=0) -> ndarray`` on x̂ ∈ [0, 1] (derivatives 0..3).
        A single callable means one mode.
    e_hat : float
        Nondimensional eccentricity ê = e/L (used for ``gamma_i``/``chi_j`` and stored as
        ``"e_hat"``).
    n_quad : int, optional
        Number of Gauss-Legendre nodes on [0, 1].

    Returns
    -------
    dict[str, float]
        Keys (1-based indices): ``Gamma_i_j``, ``Gammap_i_j``, ``Gammapp_i_j``, ``Lambda_i_j``,
        ``Lambdap_i_j``, ``Lambdapp_i_j`` (i <= j), ``Pi_i_j``, ``Pip_i_j``, ``Xpsi_i``,
        ``Xphi_j``, ``Dpsi_i``, ``Dphi_j``, ``psi1_i``, ``dpsi1_i``, ``phi1_j``, ``dphi1_j``,
        plus the conveniences ``gamma_i``, ``chi_j`` and ``e_hat``.
    """
    drive, sense = _as_list(drive_shapes), _as_list(sense_shapes)
    x, w = gauss_legendre(int(n_quad))
    one = np.array([1.0])
    fam = {"psi": drive, "phi": sense}
    vals = {
        (f, d): [np.asarray(s(x, d), dtype=float) for s in fam[f]]
        for f in fam
        for d in (0, 1, 2)
    }
    out: dict[str, float] = {}
    for (fa, fb), base in _QUADRATIC_NAMES.items():
        na, nb = len(fam[fa[0]]), len(fam[fb[0]])
        for i in range(na):
            for j in range(nb):
                if fa == fb and i > j:
                    continue
                out[f"{base}_{i + 1}_{j + 1}"] = float(np.sum(w * vals[fa][i] * vals[fb][j]))
    for (power, fa), base in _LINEAR_NAMES.items():
        for i, f in enumerate(vals[fa], start=1):
            out[f"{base}_{i}"] = float(np.sum(w * x**power * f))
    for (f, d), base in _TIP_NAMES.items():
        for i, s in enumerate(fam[f], start=1):
            out[f"{base}_{i}"] = float(np.asarray(s(one, d), dtype=float).reshape(-1)[0])
    for i in range(1, len(drive) + 1):
        out[f"gamma_{i}"] = out[f"psi1_{i}"] + e_hat * out[f"dpsi1_{i}"]
    for j in range(1, len(sense) + 1):
        out[f"chi_{j}"] = out[f"phi1_{j}"] + e_hat * out[f"dphi1_{j}"]
    out["e_hat"] = float(e_hat)
    return out


# --------------------------------------------------------------------------------------------
# Numeric coefficients
# --------------------------------------------------------------------------------------------
def _make_evaluator(func: Callable[..., Any], names: list[str], arg_names: list[str]
                    ) -> Callable[[Mapping[str, float]], dict[str, np.ndarray]]:
    def evaluate(values: Mapping[str, float]) -> dict[str, np.ndarray]:
        res = func(*[values[n] for n in arg_names])
        return {n: np.array(v, dtype=float) for n, v in zip(names, res, strict=True)}

    return evaluate

# --------------------------------------------------------------------------------------------
# Small numeric helpers
# --------------------------------------------------------------------------------------------
def _pair_products(omega: Sequence[float]) -> dict[str, float]:
    o = dict(zip(AXES, (float(v) for v in omega), strict=True))
    return {pr: o[pr[0]] * o[pr[1]] for pr in OMEGA_PAIRS}


def stiffness_matrix(coeffs: Mapping[str, Any], omega: Sequence[float]) -> np.ndarray:
    """K + K_Ω(Ω̂) for a rate vector ``omega = (Ω̂x, Ω̂y, Ω̂z)``.

    Parameters
    ----------
    coeffs : mapping
        The ROM's numeric coefficients.
    omega : sequence of float
        Nondimensional rate vector (Ω̂x, Ω̂y, Ω̂z).

    Returns
    -------
    ndarray
        The (n, n) stiffness.
    """
    prod = _pair_products(omega)
    k = np.array(coeffs["stiffness"], dtype=float)
    for pr, val in prod.items():
        k = k + val * coeffs["rate_stiffness_terms"][pr]
    return k


def gyroscopic_matrix(coeffs: Mapping[str, Any], omega: Sequence[float]) -> np.ndarray:
    """Σ_k Ω̂_k G_k.

    Parameters
    ----------
    coeffs : mapping
        The ROM's numeric coefficients.
    omega : sequence of float
        Nondimensional rate vector (Ω̂x, Ω̂y, Ω̂z).

    Returns
    -------
    ndarray
        The (n, n) matrix multiplying ṡ.
    """
    return sum(
        (float(o) * coeffs["gyroscopic"][k] for k, o in zip(AXES, omega, strict=True)),
        np.zeros_like(coeffs["mass"]),
    )


def rate_accel_matrix(coeffs: Mapping[str, Any], omega_dot: Sequence[float]) -> np.ndarray:
    """Σ_k Ω̂̇_k R_k.

    Parameters
    ----------
    coeffs : mapping
        The ROM's numeric coefficients.
    omega_dot : sequence of float
        Nondimensional angular acceleration dΩ̂/dt̂.

    Returns
    -------
    ndarray
        The (n, n) matrix multiplying s.
    """
    return sum(
        (float(o) * coeffs["rate_accel"][k] for k, o in zip(AXES, omega_dot, strict=True)),
        np.zeros_like(coeffs["mass"]),
    )


def rate_force_vector(
    coeffs: Mapping[str, Any], omega: Sequence[float], omega_dot: Sequence[float]
) -> np.ndarray:
    """Coordinate-independent generalized force f_rate(Ω̂, Ω̂̇) (needs ``rate_force_terms``).

    Parameters
    ----------
    coeffs : mapping
        The ROM's numeric coefficients (with ``rate_force_terms``).
    omega : sequence of float
        Nondimensional rate vector.
    omega_dot : sequence of float
        Its derivative dΩ̂/dt̂.

    Returns
    -------
    ndarray
        The (n,) force.
    """
    terms = coeffs["rate_force_terms"]
    prod = _pair_products(omega)
    f = sum((val * terms[pr] for pr, val in prod.items()), np.zeros(coeffs["mass"].shape[0]))
    for k, od in zip(AXES, omega_dot, strict=True):
        f = f + float(od) * terms[f"{k}_dot"]
    return f


def electrostatic_force_vector(
    coeffs: Mapping[str, Any], s: np.ndarray, v_w: float, v_v: float
) -> np.ndarray:
    """Exact electrostatic generalized force for the coordinate vector ``s = (q, p)``.

    Parameters
    ----------
    coeffs : mapping
        The ROM's numeric coefficients.
    s : ndarray
        Coordinates (q, p) [gap].
    v_w : float
        Drive voltage (nondimensional, as in the coefficients).
    v_v : float
        Sense voltage.

    Returns
    -------
    ndarray
        The (n,) generalized force.
    """
    nd = int(coeffs["n_drive"])
    s = np.asarray(s, dtype=float)
    g, c = coeffs["gamma_drive"], coeffs["gamma_sense"]
    fq = coeffs["beta_drive"] * v_w**2 * g / (1.0 - g @ s[:nd]) ** 2
    fp = coeffs["beta_sense"] * v_v**2 * c / (1.0 - c @ s[nd:]) ** 2
    return np.concatenate([fq, fp])
