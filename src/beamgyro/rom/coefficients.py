"""The ROM's numeric coefficients from the generated coefficient function (no sympy when warm).

:func:`numeric_evaluator` loads the coefficient function generated from the derivation
(:mod:`beamgyro.rom.derive`) from the disk cache (:mod:`beamgyro._core.codecache`; sympy is
imported only when the cache is cold), and :func:`numeric_coefficients` evaluates the structured
coefficients of a device from its modal quantities (:func:`beamgyro.rom.numeric.modal_quantities`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from beamgyro._core import codecache
from beamgyro.rom.names import AXES, OMEGA_PAIRS
from beamgyro.rom.numeric import _make_evaluator

if TYPE_CHECKING:  # pragma: no cover
    from beamgyro.rom.derive import DerivedEquations

__all__ = ["numeric_coefficients", "numeric_evaluator"]


# --------------------------------------------------------------------------------------------
# Generated-code cache: the numeric coefficient function generated from the derivation is
# stored (beamgyro._core.codecache), keyed by the hash of the derivation's source (derive.py) and
# the
# sympy version, so that a new process (every CLI call) skips the symbolic derivation and does
# not import sympy. Delete the cache directory (or set BEAMGYRO_NO_CACHE=1) to regenerate; an
# unreadable, stale or altered file is regenerated.
# --------------------------------------------------------------------------------------------
_DERIVATION_SOURCES = (Path(__file__).with_name("derive.py"),
                       Path(__file__).with_name("kinematics.py"),
                       Path(__file__).with_name("names.py"))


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
        from beamgyro.rom.derive import _numeric_function, derive_equations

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
        from beamgyro.rom.derive import _numeric_function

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


