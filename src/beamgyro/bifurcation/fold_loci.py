"""Fold loci: two-parameter continuation of the folds (jumps) of the forced response, cusps.

The folds of a frequency-response (σ swept at fixed V_AC) move with V_AC; in the (σ, V_AC)
plane they trace the *fold locus*, two curves (the upper fold, where the resonant branch
ends, and the lower fold, where the small-amplitude branch ends) meeting at the *cusp*, below
which the response is single-valued. :func:`fold_locus` computes it for the slow flow
(perturbation, thesis ch. 4) or for the full ROM's periodic orbits (shooting, ch. 5):

1. a one-parameter branch in p1 at a seed value of p2 is continued by the one engine and its
   special points of kind ``"fold"`` are taken as starting points (perturbation: the slow
   flow's branches from every steady state at the window's low end; shooting: the
   frequency-/force-response sweep of :mod:`beamgyro.shooting.response`);
2. from each fold not yet on a traced curve, the curve of folds is continued in both
   directions with the minimally augmented system
   (:func:`beamgyro.continuation.fold_curves.continue_fold_curve`); it passes through the cusp;
3. cusps are the sign changes of the normal-form coefficient along the curve
   (``docs/bifurcation.md``).

Parameter pairs (p1 swept on the seed branch, p2 the locus parameter): ``("sigma", "vac")``
(default), ``("vac", "drive_dc")`` at fixed σ, ``("sigma", "q")`` at fixed V_AC. A shooting
curve ends where its orbit reaches the electrode (``contact_threshold`` of the gap): the
upper fold of the thesis device lies beyond contact above about 1 V.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro._core.serialize import jsonable
from beamgyro.bifurcation.families import PARAMETERS, Family, canonical_parameter, family
from beamgyro.continuation import continue_branch
from beamgyro.continuation.fold_curves import continue_fold_curve
from beamgyro.device import DeviceError, check_number

__all__ = ["Cusp", "FoldBranch", "FoldLocusResult", "fold_locus", "parse_parameters"]

PAIRS = (("sigma", "vac"), ("vac", "drive_dc"), ("sigma", "q"))


@dataclass(frozen=True, eq=False, repr=False)
class FoldBranch(Result):
    """One continued curve of folds.

    Attributes
    ----------
    parameters : names (p1, p2).
    p1, p2 : parameter values along the curve (units of :data:`~.families.PARAMETERS`).
    drive_max, sense_max : max over a period of w_c (v_c) at each fold [gap fraction].
    cusp_test : normal-form test function (changes sign at a cusp).
    states : the fold states (method's variables).
    message : how the curve's runs ended.
    """

    parameters: tuple[str, str]
    p1: np.ndarray
    p2: np.ndarray
    drive_max: np.ndarray
    sense_max: np.ndarray
    cusp_test: np.ndarray
    states: np.ndarray
    message: str

    def turning_points(self, exclude: list[Cusp] | None = None) -> list[tuple[float, float]]:
        """Extrema of p2 along the curve that are not cusps: (p1, p2) by a parabola through
        the three points around each discrete extremum (the locus turns in p2 there: beyond
        it, in p2, this fold no longer exists)."""
        out = []
        d = np.diff(self.p2)
        for i in range(d.size - 1):
            if d[i] * d[i + 1] >= 0:
                continue
            j = i + 1
            if exclude and any(abs(self.p1[j] - c.p1) <= 3 * abs(self.p1[j + 1] - self.p1[j - 1])
                               + 1e-12 and abs(self.p2[j] - c.p2) <= 3 * (abs(d[i]) + abs(d[j]))
                               + 1e-12 for c in exclude):
                continue
            # parabola in the point index through (j-1, j, j+1)
            y0, y1, y2 = self.p2[j - 1], self.p2[j], self.p2[j + 1]
            den = y0 - 2 * y1 + y2
            t = 0.5 * (y0 - y2) / den if den != 0 else 0.0
            t = max(-1.0, min(1.0, t))
            p2 = y1 + 0.25 * (y2 - y0) * t + 0.5 * den * t * t
            x0, x1, x2 = self.p1[j - 1], self.p1[j], self.p1[j + 1]
            p1 = x1 + 0.5 * (x2 - x0) * t + 0.5 * (x0 - 2 * x1 + x2) * t * t
            out.append((float(p1), float(p2)))
        return out

    def to_dict(self) -> dict:
        """``{key1: [...], key2: [...], "drive_max": [...], "sense_max": [...]}``."""
        k1, k2 = (PARAMETERS[n].key for n in self.parameters)
        return jsonable({k1: self.p1, k2: self.p2, "drive_max": self.drive_max,
                         "sense_max": self.sense_max})


@dataclass(frozen=True)
class Cusp:
    """A cusp of the fold locus: parameters, amplitude there, normal-form test value.

    Attributes
    ----------
    parameters : names (p1, p2).
    p1, p2 : parameter values at the cusp (units of :data:`~.families.PARAMETERS`).
    drive_max : max over a period of w_c at the cusp [gap fraction].
    cusp_test : value of the normal-form test function there (≈ 0).
    """

    parameters: tuple[str, str]
    p1: float
    p2: float
    drive_max: float
    cusp_test: float

    def to_dict(self) -> dict:
        """``{key1: p1, key2: p2, "drive_max": ...}``."""
        k1, k2 = (PARAMETERS[n].key for n in self.parameters)
        return jsonable({k1: self.p1, k2: self.p2, "drive_max": self.drive_max})


@dataclass(frozen=True, eq=False, repr=False)
class FoldLocusResult(Result):
    """Fold locus of one method in one parameter pair (``beamgyro fold-locus``).

    Attributes
    ----------
    method : "perturbation" or "shooting".
    parameters : names (p1, p2).
    branches : the continued curves of folds.
    cusps : the cusps located on them.
    fixed : values of the other family parameters (by JSON key: ``sigma_hz``, ``vac_v``,
        ...).
    seed : the seed branch: ``{"parameter", "value", "folds"}`` (p2's key, its value, the
        number of folds found on it).
    success, message : False when interrupted, when no curve was traced or when a curve
        failed (not by contact); the message summarises the curves.
    seconds : wall time [s].
    n_evaluations : evaluations of the method's residual and Jacobian.
    extra : further results (``"onset"``: the perturbation onset of multi-valuedness,
        :func:`~beamgyro.perturbation.multivaluedness_onset`).
    """

    method: str
    parameters: tuple[str, str]
    branches: list[FoldBranch]
    cusps: list[Cusp]
    fixed: dict[str, float]
    seed: dict[str, float]
    success: bool
    message: str
    seconds: float = 0.0
    n_evaluations: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Points over all curves."""
        return int(sum(b.p1.size for b in self.branches))

    @property
    def turning_points(self) -> list[tuple[float, float]]:
        """(p1, p2) where a curve turns in p2 without a cusp (e.g. where the shooting upper
        fold stops existing: above it the resonant branch reaches contact instead)."""
        return [tp for b in self.branches for tp in b.turning_points(self.cusps)]

    def to_dict(self) -> dict:
        """``{"branches": [...], "cusps": [...], "method", "parameters", "fixed", ...}``."""
        return jsonable({
            "branches": [b.to_dict() for b in self.branches],
            "cusps": [c.to_dict() for c in self.cusps],
            "turning_points": [dict(zip((PARAMETERS[n].key for n in self.parameters), tp,
                                        strict=True)) for tp in self.turning_points],
            "method": self.method,
            "parameters": [PARAMETERS[n].key for n in self.parameters],
            "fixed": self.fixed, "seed": self.seed, "success": self.success,
            "message": self.message, "n_points": self.n_points, "seconds": self.seconds,
            "n_evaluations": self.n_evaluations,
        })

    def to_xarray(self):  # -> xarray.Dataset
        """Every curve along ``point`` (coordinate ``branch``), cusps along ``cusp``."""
        from beamgyro._core.serialize import dataset, var

        k1, k2 = (PARAMETERS[n] for n in self.parameters)
        br = self.branches

        def cat(get: Callable[[FoldBranch], np.ndarray]) -> np.ndarray:
            return np.concatenate([get(b) for b in br]) if br else np.zeros(0)

        data = {
            k1.key: var("point", cat(lambda b: b.p1), k1.unit, k1.long_name),
            k2.key: var("point", cat(lambda b: b.p2), k2.unit, k2.long_name),
            "drive_max": var("point", cat(lambda b: b.drive_max), "1",
                             "max over a period of w_c at the fold (gap fraction)"),
            "sense_max": var("point", cat(lambda b: b.sense_max), "1",
                             "max over a period of v_c at the fold (gap fraction)"),
            "cusp_test": var("point", cat(lambda b: b.cusp_test), "1",
                             "normal-form coefficient test (zero at a cusp)"),
            f"cusp_{k1.key}": var("cusp", [c.p1 for c in self.cusps], k1.unit, k1.long_name),
            f"cusp_{k2.key}": var("cusp", [c.p2 for c in self.cusps], k2.unit, k2.long_name),
            "cusp_drive_max": var("cusp", [c.drive_max for c in self.cusps], "1",
                                  "max of w_c at the cusp (gap fraction)"),
        }
        for k, v in self.fixed.items():
            p = PARAMETERS.get(canonical_parameter(k)) if _known(k) else None
            data[f"fixed_{k}"] = var((), v, p.unit if p else "1", f"{k} (fixed)")
        coords = {"branch": var("point", cat(lambda b: np.full(b.p1.size, br.index(b))), "1",
                                "curve index")}
        return dataset(data, coords, attrs={
            "kind": "fold locus", "method": self.method,
            "parameters": ",".join(self.parameters), "success": self.success,
            "message": self.message, "seconds": self.seconds})


def _near_curve(Z: np.ndarray, z: np.ndarray, tol: float) -> bool:
    """Is ``z`` within ``tol`` of the polyline ``Z`` (rows: points)?"""
    if Z.shape[0] == 1:
        return bool(np.linalg.norm(Z[0] - z) < tol)
    a, dz = Z[:-1], np.diff(Z, axis=0)
    dd = np.einsum("ij,ij->i", dz, dz)
    t = np.clip(np.einsum("ij,ij->i", z - a, dz) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return bool(np.min(np.linalg.norm(a + t[:, None] * dz - z, axis=1)) < tol)


def _known(name: str) -> bool:
    try:
        canonical_parameter(name)
    except DeviceError:
        return False
    return True


def parse_parameters(text: str | tuple[str, str]) -> tuple[str, str]:
    """``"sigma,vac"`` -> ("sigma", "vac"); only the pairs of :data:`PAIRS` (DeviceError).

    Parameters
    ----------
    text : str or tuple of str
        A comma list or a pair of parameter names or aliases (``"vac,vdc"``).

    Returns
    -------
    tuple of str
        The canonical pair, one of :data:`PAIRS`.
    """
    items = text.split(",") if isinstance(text, str) else list(text)
    names = tuple(canonical_parameter(s, "parameters") for s in items)
    if names not in PAIRS:
        raise DeviceError(f"parameters = {text!r}: must be one of "
                          + ", ".join(",".join(p).replace("drive_dc", "vdc") for p in PAIRS))
    return names  # type: ignore[return-value]


# -------------------------------------------------------------------------------------------
# seeds: folds of a one-parameter branch
# -------------------------------------------------------------------------------------------
def _perturbation_seeds(fam: Family, lo: float, hi: float, p2: float, scale: float,
                        ) -> list[tuple[np.ndarray, float]]:
    """Folds on the slow flow's branches in p1 (from every steady state at both ends)."""
    residual, jacobian = fam.one_parameter(np.array([p2]))
    seeds: list[tuple[np.ndarray, float]] = []
    traced: list[np.ndarray] = []
    for p_start, d in ((lo, +1), (hi, -1)):
        if seeds:
            break  # folds found from the low end already
        for u0 in fam.states(np.array([p_start, p2])):  # type: ignore[attr-defined]
            z0 = np.append(u0, p_start / scale)
            if any(np.min(np.linalg.norm(Z - z0, axis=1)) < 1e-3 for Z in traced):
                continue
            res = continue_branch(residual, u0, p_start, jacobian=jacobian,
                                  stability=fam.stability, ds=0.02, ds_max=0.1, ds_min=1e-9,
                                  direction=d, p_min=lo, p_max=hi, max_steps=4000,
                                  tol=1e-11, parameter_scale=scale)
            if res.n_points:
                traced.append(np.column_stack([res.u, res.parameter / scale]))
            seeds += [(sp.u, float(sp.parameter)) for sp in res.folds]
    return seeds


def _shooting_seeds(fam: Family, p1: str, lo: float, hi: float, p2_value: float,
                    scale: float, progress: Any) -> list[tuple[np.ndarray, float]]:
    """Cyclic folds of the shooting sweep in p1 (σ or V_AC) at the seed value of p2 (from
    one end of the window; from the other end too when the first branch has none)."""
    from beamgyro.shooting.flow import RomFlow
    from beamgyro.shooting.response import sweep_branches

    vals = fam.values(np.array([lo if p1 == "sigma" else fam.base["sigma"], p2_value]))
    base_flow = fam.model(vals)
    if p1 == "sigma":
        flow = RomFlow(base_flow.d, "sigma_hz", vals["vac"], fam.opts)  # type: ignore[attr-defined]
        start_high = True
    else:
        flow = RomFlow(base_flow.d, "vac_v", vals["sigma"], fam.opts)  # type: ignore[attr-defined]
        start_high = False
    one_sided = dataclasses.replace(fam.opts, two_sided=False)  # type: ignore[attr-defined]
    seeds: list[tuple[np.ndarray, float]] = []
    for high in (start_high, not start_high):
        branches, _ = sweep_branches(flow, lo, hi, one_sided, scale, 0.02, 0.08, progress, high)
        seeds = [(np.asarray(sp["state"]), float(sp["parameter"])) for br in branches
                 for sp in br.folds]
        if seeds:
            break
    return seeds


def _response_seeds(fam: Family, res: Any, pair: tuple[str, str]
                    ) -> list[tuple[np.ndarray, float]]:
    """Seeds from the folds of a computed response (the nearest stored branch point)."""
    key = PARAMETERS[pair[0]].key
    if res.method != fam.method:
        raise DeviceError(f"seed_response: a {res.method} response; the locus method is "
                          f"{fam.method}")
    out = []
    for f in res.folds:
        best = None
        for b in res.branches:
            if b.parameter_name != key or not b.parameter.size:
                continue
            if fam.method == "shooting":
                states = np.asarray(b.extra["state"], dtype=float)
            else:
                states = np.column_stack([b.extra[k] for k in ("x_q", "y_q", "x_p", "y_p")]
                                         ) / fam.U  # type: ignore[attr-defined]
            d = (np.abs(b.parameter - f.parameter) / max(abs(f.parameter), 1.0)
                 + np.abs(b.drive_amplitude - f.drive_amplitude))
            i = int(np.nanargmin(d))
            if best is None or d[i] < best[0]:
                best = (float(d[i]), states[i], float(b.parameter[i]))
        if best is not None:
            out.append((best[1], best[2]))
    return out


# -------------------------------------------------------------------------------------------
# defaults
# -------------------------------------------------------------------------------------------
def _defaults(rom: Any, pair: tuple[str, str], vac_max: float | None, sigma_hz: float | None,
              vac: float | None, p2_range: tuple[float, float] | None
              ) -> dict[str, Any]:
    from beamgyro._core.memo import memo
    from beamgyro.perturbation import default_sigma_range, multivaluedness_onset

    on = memo(multivaluedness_onset, rom)  # shared with the report's perturbation section
    v_on = on.vac_v if on.success and math.isfinite(on.vac_v) else 0.5
    vmax = check_number("vac_max", vac_max) if vac_max is not None else 4.0 * v_on
    if not vmax > 0:
        raise DeviceError(f"vac_max = {vac_max!r}: must be > 0 V")
    op = rom.device.operation
    f_q = float(rom.effective_frequencies_hz()[0])
    bw = f_q / op.quality_factor_drive
    out: dict[str, Any] = {"onset": on}
    if pair == ("sigma", "vac"):
        lo, hi = default_sigma_range(rom, vmax)
        lo = max(lo, -0.9 * f_q)
        out |= {"p1_range": (lo, hi), "p2_range": p2_range or (0.0, vmax),
                "seed": min(2.0 * v_on, vmax), "scales": (bw, 0.5), "sigma": None,
                "vac": None}
    elif pair == ("vac", "drive_dc"):
        from beamgyro.statics import pull_in

        vpi = pull_in(rom.device, "drive", method="exact", groups=rom.groups,
                      rate_rad_s=op.rotation_rate).voltage_v
        s = check_number("sigma_hz", sigma_hz) if sigma_hz is not None else (
            2.0 * on.sigma_hz if on.success and math.isfinite(on.sigma_hz) else -2 * bw)
        out |= {"p1_range": (0.0, vmax),
                "p2_range": p2_range or (0.3 * op.drive_dc, min(0.98 * vpi, 1.5 * op.drive_dc)),
                "seed": op.drive_dc, "scales": (0.5, 0.5), "sigma": s, "vac": None}
    else:  # ("sigma", "q")
        v = check_number("vac", vac) if vac is not None else min(2.0 * v_on, vmax)
        lo, hi = default_sigma_range(rom, v)
        lo = max(lo, -0.9 * f_q)
        q0 = op.quality_factor_drive
        out |= {"p1_range": (lo, hi), "p2_range": p2_range or (0.05 * q0, 5.0 * q0),
                "seed": q0, "scales": (bw, 0.25 * q0), "sigma": None, "vac": v}
    return out


# -------------------------------------------------------------------------------------------
# public API
# -------------------------------------------------------------------------------------------
def fold_locus(
    rom: Any,
    method: str = "perturbation",
    parameters: str | tuple[str, str] = ("sigma", "vac"),
    *,
    vac_max: float | None = None,
    sigma_hz: float | None = None,
    vac: float | None = None,
    p2_range: tuple[float, float] | None = None,
    p1_range: tuple[float, float] | None = None,
    seed: float | None = None,
    seed_response: Any = None,
    max_steps: int = 600,
    amplitude_cap: float = 1.0,
    progress: Callable[[int, float], object] | None = None,
    central: bool | None = None,
    reuse: float | None = None,
    ds_max: float = 0.08,
    **options: Any,
) -> FoldLocusResult:
    """Fold locus (both folds and the cusp) of the forced response in a parameter pair.

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM at its operating point (one mode per axis for ``method="perturbation"``).
    method : {"perturbation", "shooting"}, optional
        "perturbation" (slow flow) or "shooting" (full ROM periodic orbits).
    parameters : str or tuple of str, optional
        ("sigma", "vac") (default), ("vac", "drive_dc") or ("sigma", "q"), or the same as a
        comma list ("vac,vdc").
    vac_max : float, optional
        Largest V_AC [V] (default: 4 × the perturbation onset of multi-valuedness).
    sigma_hz : float, optional
        Fixed detuning [Hz] of the ("vac", "drive_dc") locus (default: twice the
        perturbation cusp's σ).
    vac : float, optional
        Fixed V_AC [V] of the ("sigma", "q") locus (default: twice the onset).
    p2_range : tuple of float, optional
        Bounds of the locus parameter p2 (defaults: V_AC in [0, vac_max]; V_DC in [0.3, 1.5]
        × the device's, below 0.98 of static pull-in; Q in [0.05, 5] × the device's).
    p1_range : tuple of float, optional
        Bounds of p1 (default: the perturbation σ window at ``vac_max``; V_AC in [0,
        vac_max]).
    seed : float, optional
        Value of p2 of the seed branch (default: twice the onset V_AC; the device's V_DC;
        the device's Q).
    seed_response : ResponseResult, optional
        A one-parameter response of the same method and ROM already computed (a
        ``ResponseResult`` in p1 at p2 = ``seed``, e.g. memoised by a report): its folds
        seed the curves instead of a new seed branch (the branch point next to each fold is
        the start; the first correction puts it on the fold).
    max_steps : int, optional
        Continuation steps per direction.
    amplitude_cap : float, optional
        Perturbation curves stop where the drive amplitude reaches this many gaps (the slow
        flow knows no electrode).
    progress : callable, optional
        ``progress(step, p2)`` after every point of a curve; KeyboardInterrupt ends the run
        with the curves so far (``success`` False, message "interrupted").
    central : bool, optional
        Central differences for the second derivatives (default: perturbation yes, shooting
        no).
    reuse : float, optional
        Scaled radius of Jacobian-border reuse in the corrector (default: 0 for the
        perturbation locus in V_AC, 0.001 otherwise: shooting, or a new slow flow per value
        of an operating-point parameter;
        :func:`~beamgyro.continuation.fold_curves.continue_fold_curve`).
    ds_max : float, optional
        Largest continuation step (scaled arclength; larger: fewer, coarser points).
    **options
        :class:`~beamgyro.shooting.ShootingOptions` fields (shooting).

    Returns
    -------
    FoldLocusResult
        Curves of (p1, p2, drive_max) and the cusps.
    """
    t0 = time.perf_counter()
    pair = parse_parameters(parameters)
    d = _defaults(rom, pair, vac_max, sigma_hz, vac, p2_range)
    lo1, hi1 = d["p1_range"] if p1_range is None else (
        check_number("p1_range[0]", p1_range[0]), check_number("p1_range[1]", p1_range[1]))
    if not lo1 < hi1:
        raise DeviceError(f"p1_range = {p1_range!r}: must be increasing")
    lo2, hi2 = (check_number("p2_range[0]", d["p2_range"][0]),
                check_number("p2_range[1]", d["p2_range"][1]))
    if not lo2 < hi2:
        raise DeviceError(f"p2_range = {d['p2_range']!r}: must be increasing")
    p2_seed = check_number("seed", seed) if seed is not None else float(d["seed"])
    if not lo2 <= p2_seed <= hi2:
        raise DeviceError(f"seed = {p2_seed:g}: must lie in the p2 range [{lo2:g}, {hi2:g}]")
    s1, s2 = d["scales"]
    if central is None:
        central = method == "perturbation"
    if reuse is None:
        # reuse the border derivatives where an evaluation is expensive: shooting, or a new
        # slow flow per value of an operating-point parameter
        reuse = 0.0 if method == "perturbation" and pair[1] == "vac" else 1e-3
    fam = family(rom, method, pair, vac=d["vac"] if d["vac"] is not None else p2_seed
                 if pair[1] == "vac" else None, sigma_hz=d["sigma"], **options)
    fixed = {PARAMETERS[k].key: v for k, v in fam.base.items() if k not in pair}
    interrupted = False
    slo, shi = lo1, hi1
    if pair == ("sigma", "vac"):  # the seed branch needs only the window at its own V_AC
        from beamgyro.perturbation import default_sigma_range

        slo, shi = default_sigma_range(rom, p2_seed)
        slo, shi = max(slo, lo1), min(shi, hi1)
    try:
        if seed_response is not None:
            seeds = _response_seeds(fam, seed_response, pair)
        elif method == "perturbation":
            seeds = _perturbation_seeds(fam, slo, shi, p2_seed, s1)
        else:
            seeds = _shooting_seeds(fam, pair[0], slo, shi, p2_seed, s1, None)
        if (not seeds and seed is None and seed_response is None and pair[1] == "vac"
                and p2_seed < hi2):
            # no fold at the default seed voltage (this method's cusp lies higher): try
            # the top of the range, with the σ window at that voltage
            from beamgyro.perturbation import default_sigma_range

            p2_seed = hi2
            fam.base["vac"] = p2_seed
            slo, shi = default_sigma_range(rom, p2_seed)
            slo, shi = max(slo, lo1), min(shi, hi1)
            seeds = (_perturbation_seeds(fam, slo, shi, p2_seed, s1) if method ==
                     "perturbation" else _shooting_seeds(fam, pair[0], slo, shi, p2_seed, s1,
                                                         None))
    except KeyboardInterrupt:
        seeds, interrupted = [], True
    cap = float(amplitude_cap)
    branches: list[FoldBranch] = []
    cusps: list[Cusp] = []
    notes: list[str] = []
    zsets: list[np.ndarray] = []
    ok = True

    def prog(step: int, u: np.ndarray, p: np.ndarray) -> None:
        if progress is not None:
            progress(step, float(p[1]))

    for u0, p1_0 in seeds:
        if interrupted:
            break
        z0 = np.append(u0, [p1_0 / s1, p2_seed / s2])
        if any(_near_curve(Z, z0, 1e-2) for Z in zsets):
            continue  # this fold is on a curve already traced (the other side of the cusp)
        fam.contacts = 0
        fc = continue_fold_curve(
            fam.evaluate, u0, (p1_0, p2_seed), scales=(s1, s2), p1_bounds=(lo1, hi1),
            p2_bounds=(lo2, hi2),
            u_bounds=lambda u, p: fam.bounded(u, p, cap),
            ds=0.02, ds_min=1e-6, ds_max=ds_max, max_steps=max_steps, tol=1e-10,
            central=central, reuse=reuse, progress=prog)
        if any(r.message == "interrupted" for r in fc.runs):
            interrupted = True
        if fc.n_points == 0:
            notes.append(f"fold at {pair[0]} = {p1_0:.6g}: {fc.message}")
            continue
        msg = fc.message
        if not fc.success and fam.contacts > 0 and not interrupted:
            msg += f" (the curve reaches contact / the model's limit: {fam.last_contact})"
        elif not fc.success:
            ok = False
        amps = fam.amplitude_arrays(fc.u, fc.parameters)
        dmax, smax = amps["drive_max"], amps["sense_max"]
        branches.append(FoldBranch(pair, fc.parameters[:, 0].copy(), fc.parameters[:, 1].copy(),
                                   dmax, smax, fc.cusp_test.copy(), fc.u.copy(), msg))
        zsets.append(np.column_stack([fc.u, fc.parameters[:, 0] / s1, fc.parameters[:, 1] / s2]))
        for c in fc.cusps:
            if any(abs(c.parameters[0] - q.p1) < 1e-6 * s1 and abs(c.parameters[1] - q.p2)
                   < 1e-6 * s2 for q in cusps):
                continue
            a = fam.amplitudes(c.u, c.parameters)["drive_max"]
            cusps.append(Cusp(pair, float(c.parameters[0]), float(c.parameters[1]), float(a),
                              float(c.cusp_test)))
    if interrupted:
        message, ok = "interrupted", False
    elif not seeds:
        message = (f"no fold on the seed branch at {pair[1]} = {p2_seed:.6g} "
                   f"({pair[0]} in [{lo1:.6g}, {hi1:.6g}]): the response is single-valued "
                   "there; raise the seed / vac_max")
    else:
        message = (f"{len(branches)} curve(s), {sum(b.p1.size for b in branches)} points, "
                   f"{len(cusps)} cusp(s)")
        if notes:
            message += "; " + "; ".join(notes)
        for i, b in enumerate(branches):
            message += f"; curve {i}: {b.message}"
    seed_info = {"parameter": PARAMETERS[pair[1]].key, "value": p2_seed, "folds": len(seeds)}
    return FoldLocusResult(method, pair, branches, cusps, fixed, seed_info, ok and bool(
        branches), message, time.perf_counter() - t0, fam.n_evaluations,
        {"onset": d["onset"]})
