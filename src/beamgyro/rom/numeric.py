"""Numeric side of the reduced-order model derivation: no sympy here.

:mod:`beamgyro.rom.derive` derives the equations symbolically and generates the numeric
coefficient function; this module holds what a run needs without the derivation: the modal
integrals (:func:`modal_quantities`), the generated coefficient function loaded from the disk
cache (:func:`numeric_evaluator`, mechanism in :mod:`beamgyro.codecache`; sympy is imported only
when the cache is cold), :func:`numeric_coefficients` and the small matrix helpers. Everything
is re-exported by :mod:`beamgyro.rom.derive` under the same names.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import codecache
from ..codecache import cache_directory
from ..modes import gauss_legendre

if TYPE_CHECKING:  # pragma: no cover
    from .derive import DerivedEquations

__all__ = [
    "AXES",
    "OMEGA_PAIRS",
    "cache_directory",
    "electrostatic_force_vector",
    "gyroscopic_matrix",
    "modal_quantities",
    "numeric_coefficients",
    "numeric_evaluator",
    "rate_accel_matrix",
    "rate_force_vector",
    "stiffness_matrix",
]

AXES: tuple[str, str, str] = ("x", "y", "z")
"""Labels of the base-frame rotation-rate components."""

OMEGA_PAIRS: tuple[str, ...] = ("xx", "yy", "zz", "xy", "xz", "yz")
"""Labels of the quadratic rate monomials Ω̂_aΩ̂_b used by the ``*_terms`` dictionaries."""

ShapeFunction = Callable[..., np.ndarray]

# --------------------------------------------------------------------------------------------
# Modal-integral naming (shared with the derivation)
# --------------------------------------------------------------------------------------------
# A "factor" is (family, derivative) with family "psi" (drive) or "phi" (sense).
_QUADRATIC_NAMES = {
    (("psi", 0), ("psi", 0)): "Gamma",
    (("psi", 1), ("psi", 1)): "Gammap",
    (("psi", 2), ("psi", 2)): "Gammapp",
    (("phi", 0), ("phi", 0)): "Lambda",
    (("phi", 1), ("phi", 1)): "Lambdap",
    (("phi", 2), ("phi", 2)): "Lambdapp",
    (("psi", 0), ("phi", 0)): "Pi",
    (("psi", 1), ("phi", 1)): "Pip",
}
_LINEAR_NAMES = {
    (1, ("psi", 0)): "Xpsi",
    (1, ("phi", 0)): "Xphi",
    (0, ("psi", 1)): "Dpsi",
    (0, ("phi", 1)): "Dphi",
}
_TIP_NAMES = {("psi", 0): "psi1", ("psi", 1): "dpsi1", ("phi", 0): "phi1", ("phi", 1): "dphi1"}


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
# Generated-code cache: the numeric coefficient function generated from the derivation is
# stored (beamgyro.codecache), keyed by the hash of the derivation's source (derive.py) and the
# sympy version, so that a new process (every CLI call) skips the symbolic derivation and does
# not import sympy. Delete the cache directory (or set BEAMGYRO_NO_CACHE=1) to regenerate; an
# unreadable, stale or altered file is regenerated.
# --------------------------------------------------------------------------------------------
_DERIVATION_SOURCES = (Path(__file__).with_name("derive.py"),
                       Path(__file__).with_name("kinematics.py"))


def _cache_key(n_drive: int, n_sense: int) -> str:
    return codecache.derivation_key(list(_DERIVATION_SOURCES), "rom", n_drive, n_sense)


def _cache_name(n_drive: int, n_sense: int) -> str:
    return f"rom_coefficients_{n_drive}x{n_sense}"


@functools.lru_cache(maxsize=8)
def numeric_evaluator(n_drive: int = 1, n_sense: int = 1
                      ) -> tuple[Callable[[Mapping[str, float]], dict[str, np.ndarray]], list[str]]:
    """The numeric coefficient function of ``derive_equations(n_drive, n_sense)``.

    Loaded from the generated-code cache when present and trusted, else derived, lambdified
    and cached.

    Parameters
    ----------
    n_drive, n_sense : int, optional
        Modes per axis.

    Returns
    -------
    tuple
        ``(evaluate, arg_names)`` as used by :func:`numeric_coefficients`.
    """
    def build() -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
        from .derive import _numeric_function, derive_equations

        derived = derive_equations(n_drive, n_sense)
        _numeric_function(derived)
        func, names, arg_names = derived._cache["numeric_raw"]
        return ({"coefficients": func}, {"coefficients": "numpy"},
                {"names": list(names), "arg_names": list(arg_names)})

    funcs, data = codecache.cached(_cache_name(n_drive, n_sense),
                                   _cache_key(n_drive, n_sense), build)
    names, arg_names = list(data["names"]), list(data["arg_names"])
    return _make_evaluator(funcs["coefficients"], names, arg_names), arg_names


def numeric_coefficients(
    derived: DerivedEquations | tuple[int, int],
    quantities: Mapping[str, float],
    params: Mapping[str, float],
) -> dict[str, Any]:
    """Evaluate the structured coefficients numerically.

    Parameters
    ----------
    derived : DerivedEquations or (n_drive, n_sense)
        Output of :func:`derive_equations`, or the mode counts: then the generated-code cache
        (:func:`numeric_evaluator`) is used and no symbolic work is done when it is warm.
    quantities : mapping
        Modal quantities (output of :func:`modal_quantities`).  If it holds ``"e_hat"`` it must
        agree with ``params["e_hat"]``.
    params : mapping
        ``alpha, delta, M_hat, e_hat, J_xi, J_eta, J_zeta, r, beta_w, beta_v`` and the damping
        coefficients ``c_q_i``, ``c_p_j``.  ``g_hat`` (= g_w/L) is optional: it is needed only
        for the dimensional-to-modal scaling of the Ω-induced constant forces.

    Returns
    -------
    dict
        ``mass``, ``damping``, ``stiffness`` : (n, n) arrays; ``gyroscopic`` and ``rate_accel``:
        dicts ``{"x","y","z"}`` -> (n, n); ``rate_stiffness_terms``: dict over
        :data:`OMEGA_PAIRS` -> (n, n) with K_Ω = Σ Ω̂_aΩ̂_b K_ab; ``rate_force_terms_scaled``:
        dict over :data:`OMEGA_PAIRS` and ``"x_dot","y_dot","z_dot"`` -> (n,) giving ĝ·f_rate;
        ``rate_force_terms`` (only if ``g_hat`` is given): the same divided by ĝ;
        ``gamma_drive``, ``gamma_sense`` (vectors γ, χ); ``beta_drive``, ``beta_sense``;
        ``row_scale`` (1 for q rows, 1/r² for p rows); ``n_drive``, ``n_sense``.
        Ordering of the coordinates: ``(q_1..q_Nd, p_1..p_Ns)``.
    """
    if isinstance(derived, tuple):
        n_drive, n_sense = derived
        evaluate, arg_names = numeric_evaluator(n_drive, n_sense)
    else:
        from .derive import _numeric_function

        n_drive, n_sense = derived.n_drive, derived.n_sense
        evaluate, arg_names = _numeric_function(derived)
    if "e_hat" in quantities and "e_hat" in params:
        if not np.isclose(float(quantities["e_hat"]), float(params["e_hat"])):
            raise ValueError("quantities['e_hat'] differs from params['e_hat']")
    values: dict[str, float] = {}
    values.update({k: float(v) for k, v in quantities.items()})
    values.update({k: float(v) for k, v in params.items()})
    missing = [n for n in arg_names if n not in values]
    if missing:
        raise KeyError(f"missing quantities/parameters: {missing}")
    raw = evaluate(values)
    out: dict[str, Any] = {
        "mass": raw["mass"],
        "damping": raw["damping"],
        "stiffness": raw["stiffness"],
        "gyroscopic": {k: raw[f"gyroscopic_{k}"] for k in AXES},
        "rate_accel": {k: raw[f"rate_accel_{k}"] for k in AXES},
        "rate_stiffness_terms": {pr: raw[f"rate_stiffness_{pr}"] for pr in OMEGA_PAIRS},
        "gamma_drive": raw["gamma_drive"].reshape(-1),
        "gamma_sense": raw["gamma_sense"].reshape(-1),
        "beta_drive": float(params["beta_w"]),
        "beta_sense": float(params["beta_v"]),
        "row_scale": raw["row_scale"].reshape(-1),
        "n_drive": n_drive,
        "n_sense": n_sense,
    }
    scaled = {pr: raw[f"rate_force_{pr}"].reshape(-1) for pr in OMEGA_PAIRS}
    scaled.update({f"{k}_dot": raw[f"rate_force_{k}_dot"].reshape(-1) for k in AXES})
    out["rate_force_terms_scaled"] = scaled
    if "g_hat" in params:
        g = float(params["g_hat"])
        out["rate_force_terms"] = {k: v / g for k, v in scaled.items()}
    return out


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
