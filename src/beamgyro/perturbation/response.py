"""Frequency- and force-response of the slow flow: all branches, stability, folds (thesis 4.3–4.6).

Every branch is traced with the one continuation engine (:func:`beamgyro.continuation.
continue_branch`) on the Cartesian slow flow (eqs. 4.46–4.50) with its Jacobian (4.51) for
stability. Branches are seeded and audited with *all* steady states of the slow flow, which the
normal-form polynomial gives exactly at any σ and V_AC
(:meth:`~beamgyro.perturbation.modulation.SlowFlow.steady_states`): the parameter range is
scanned, and any steady state not lying on a traced branch (an isolated branch, or a part of
the curve that left the range and came back) starts a new continuation in both directions.

Amplitudes follow :mod:`beamgyro.rom.response`: the largest body-centre deflection over a forcing
period of the reconstructed second-order solution (eqs. 4.39–4.40, static part included) and
(max − min)/2.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from beamgyro.continuation import continue_branch
from beamgyro.continuation.options import ContinuationOptions, embeds_continuation
from beamgyro.device import DeviceError, check_number
from beamgyro.perturbation.modulation import SlowFlow
from beamgyro.rom.response import ResponseBranch, ResponsePoint, ResponseResult, assess_validity

__all__ = [
    "PerturbationOptions",
    "default_sigma_range",
    "default_vac_max",
    "force_response",
    "frequency_response",
]

Progress = Callable[[int, float, np.ndarray], object] | None

PERTURBATION_CONTINUATION = ContinuationOptions(ds=0.01, ds_min=1e-9, ds_max=0.04,
                                                max_steps=4000, tol=1e-11)
"""The multiple-scales continuation defaults (the parameter scale is the swept range)."""
_FLAT = ("ds", "ds_min", "ds_max", "max_steps", "tol")


@embeds_continuation(PERTURBATION_CONTINUATION, _FLAT)
@dataclass(frozen=True)
class PerturbationOptions:
    """Numerical options of the multiple-scales responses (like ``ShootingOptions``).

    Pass one as ``options=`` to :func:`frequency_response` / :func:`force_response`; keyword
    arguments of the same names override its fields (``frequency_response(rom, options=o,
    tol=1e-12)``), and keywords alone work as before.

    Attributes
    ----------
    scan_points : parameter samples of the steady-state audit (all steady states there).
    continuation : the continuation settings
        (:class:`~beamgyro.continuation.options.ContinuationOptions`), also accepted as flat
        keywords and read back as attributes: ``ds``, ``ds_min``, ``ds_max`` (arclength
        steps scaled by the parameter range; 0.01, 1e-9, 0.04), ``max_steps`` (per branch,
        4000), ``tol`` (Newton tolerance of the continuation, 1e-11).
    max_branches : most branches traced.
    form : slow-flow derivation, "taylor" or "multiplied" (:mod:`.modulation`).
    samples : phases per forcing period for the amplitudes.
    """

    scan_points: int = 61
    continuation: ContinuationOptions = field(
        default_factory=lambda: PERTURBATION_CONTINUATION)
    max_branches: int = 8
    form: str = "taylor"
    samples: int = 48


_OPTION_NAMES = tuple(f.name for f in fields(PerturbationOptions)) + _FLAT


def _options(options: PerturbationOptions | None, overrides: dict[str, Any]
             ) -> PerturbationOptions:
    """``options`` (default: the defaults) with the keyword ``overrides`` applied."""
    unknown = set(overrides) - set(_OPTION_NAMES)
    if unknown:
        name = sorted(unknown)[0]
        raise DeviceError(f"{name} = {overrides[name]!r}: unknown option (known: "
                          f"{', '.join(sorted(_OPTION_NAMES))})")
    if options is None:
        options = PerturbationOptions()
    elif not isinstance(options, PerturbationOptions):
        raise DeviceError(f"options = {options!r}: must be a PerturbationOptions")
    return replace(options, **overrides) if overrides else options


# ---------------------------------------------------------------------------------------
# continuation problem
# ---------------------------------------------------------------------------------------
class _Problem:
    """Scaled residual/Jacobian of the slow flow for the continuation engine.

    u_hat = u / U, residual = f / (U r) with r the drive half-bandwidth, so both are O(1);
    eigenvalues of the scaled Jacobian are those of eq. 4.51 divided by r > 0.
    """

    def __init__(self, sf: SlowFlow, kind: str, fixed: float, U: float) -> None:
        self.sf, self.kind, self.fixed, self.U = sf, kind, fixed, U
        self.r = max(abs(sf.normal_form(1.0)["lambda"][0].real), 1e-300)

    def _sv(self, p: float) -> tuple[float, float]:
        return (p, self.fixed) if self.kind == "sigma" else (self.fixed, p)

    def residual(self, uh: np.ndarray, p: float) -> np.ndarray:
        s, v = self._sv(p)
        return self.sf.cartesian(self.U * uh, s, v) / (self.U * self.r)

    def jacobian(self, uh: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        s, v = self._sv(p)
        u = self.U * uh
        ju = self.sf.jacobian(u, s, v) / self.r
        jp = (self.sf.d_sigma_hz(u, s, v) if self.kind == "sigma" else self.sf.d_vac(u, s, v))
        return ju, jp / (self.U * self.r)

    @staticmethod
    def stability(uh: np.ndarray, p: float, ju: np.ndarray) -> np.ndarray:
        return np.linalg.eigvals(ju)


@dataclass
class _Branch:
    u: np.ndarray          # scaled states (n, 4)
    p: np.ndarray
    stable: np.ndarray
    specials: list[tuple[str, float, np.ndarray]]
    message: str
    success: bool


def _run(problem: _Problem, uh0: np.ndarray, p0: float, lo: float, hi: float,
         direction: int, opts: PerturbationOptions, progress: Progress, offset: int
         ) -> Any:
    def prog(step: int, p: float, uh: np.ndarray) -> None:
        if progress is not None:
            progress(offset + step, p, problem.U * uh)

    return continue_branch(
        problem.residual, uh0, p0, jacobian=problem.jacobian, stability=problem.stability,
        direction=direction, p_min=lo, p_max=hi, progress=prog,
        **opts.continuation.engine_keywords(0.01, 0.04, hi - lo),
    )


def _as_branch(res: Any) -> _Branch:
    specials = [(sp.kind, float(sp.parameter), np.asarray(sp.u)) for sp in res.special_points]
    stable = res.stable if res.stable is not None else np.zeros(len(res.parameter), bool)
    return _Branch(res.u, res.parameter, stable, specials, res.message, res.success)


def _join(back: _Branch, fwd: _Branch) -> _Branch:
    """Backward run reversed + forward run (both start at the same point)."""
    return _Branch(
        np.concatenate([back.u[::-1], fwd.u[1:]]), np.concatenate([back.p[::-1], fwd.p[1:]]),
        np.concatenate([back.stable[::-1], fwd.stable[1:]]), back.specials[::-1] + fwd.specials,
        f"{back.message}; {fwd.message}", back.success and fwd.success)


def _covered(branches: list[_Branch], p: float, uh: np.ndarray, tol: float,
             pscale: float) -> bool:
    """Is (p, uh) within ``tol`` of a traced branch (distance to its segments, scaled)?"""
    z = np.append(uh, p / pscale)
    for b in branches:
        Z = np.column_stack([b.u, b.p / pscale])
        if Z.shape[0] == 1:
            if np.linalg.norm(Z[0] - z) < tol:
                return True
            continue
        a, d = Z[:-1], np.diff(Z, axis=0)
        dd = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("ij,ij->i", z - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - z, axis=1)
        if float(np.min(dist)) < tol:
            return True
    return False


def _trace_all(problem: _Problem, scan: list[tuple[float, list[np.ndarray]]], lo: float,
               hi: float, opts: PerturbationOptions, progress: Progress
               ) -> tuple[list[_Branch], str]:
    """Continue from the first scan state, then from every steady state not yet covered."""
    branches: list[_Branch] = []
    tried: list[tuple[float, np.ndarray]] = []
    offset = 0
    seeds = [(p, u) for p, us in scan for u in us]
    interrupted = False
    for p0, uh0 in seeds:
        if len(branches) >= opts.max_branches:
            break
        if _covered(branches, p0, uh0, 1e-2, hi - lo):
            continue
        if any(abs(p0 - pt) < 1e-12 and np.linalg.norm(uh0 - ut) < 1e-6 for pt, ut in tried):
            continue
        tried.append((p0, uh0))
        fwd = _as_branch(_run(problem, uh0, p0, lo, hi, +1, opts, progress, offset))
        offset += fwd.p.size
        if fwd.message == "interrupted":
            branches.append(fwd)
            interrupted = True
            break
        if fwd.p.size and p0 > lo and "closed loop" not in fwd.message:
            back = _as_branch(_run(problem, uh0, p0, lo, hi, -1, opts, progress, offset))
            offset += back.p.size
            if back.p.size:
                fwd = _join(back, fwd)
            if back.message == "interrupted":
                branches.append(fwd)
                interrupted = True
                break
        if fwd.p.size:
            branches.append(fwd)
    return branches, ("interrupted" if interrupted else "ok")


# ---------------------------------------------------------------------------------------
# result assembly
# ---------------------------------------------------------------------------------------
def _result(sf: SlowFlow, kind: str, branches: list[_Branch], U: float, fixed: dict[str, float],
            status: str, t0: float, samples: int) -> ResponseResult:
    pname = "sigma_hz" if kind == "sigma" else "vac_v"
    out: list[ResponseBranch] = []
    folds: list[ResponsePoint] = []
    special: list[ResponsePoint] = []
    for b in branches:
        u = U * b.u
        amp = sf.amplitudes(u, samples)
        out.append(ResponseBranch(
            parameter_name=pname, parameter=np.asarray(b.p, float),
            drive_amplitude=amp["drive_amplitude"], sense_amplitude=amp["sense_amplitude"],
            drive_dynamic_amplitude=amp["drive_dynamic_amplitude"],
            sense_dynamic_amplitude=amp["sense_dynamic_amplitude"],
            stable=np.asarray(b.stable, bool),
            extra={"x_q": u[:, 0], "y_q": u[:, 1], "x_p": u[:, 2], "y_p": u[:, 3]},
        ))
        for k, p, uh in b.specials:
            a = sf.amplitudes(U * uh[None, :], samples)
            pt = ResponsePoint(pname, float(p), float(a["drive_amplitude"][0]),
                               float(a["sense_amplitude"][0]), k)
            target = folds if k == "fold" else special
            if not any(abs(q.parameter - pt.parameter) <= 1e-9 * max(1.0, abs(pt.parameter))
                       and abs(q.drive_amplitude - pt.drive_amplitude) <= 1e-7 and q.kind == k
                       for q in target):
                target.append(pt)
    folds.sort(key=lambda f: f.parameter)
    n_pts = sum(b.p.size for b in branches)
    ok = status == "ok" and bool(branches) and all(b.success for b in branches)
    if status != "ok":
        msg = status
    elif not branches:
        msg = "no steady state found"
    else:
        msg = (f"{len(branches)} branch(es), {n_pts} points, {len(folds)} fold(s)")
        bad = [b.message for b in branches if not b.success]
        if bad:
            msg += "; continuation stopped early: " + bad[0]
    # outside the model's validity (body-edge contact: success False; beyond the amplitude
    # bound of the expansion or near pull-in: warnings): the curve is computed and flagged
    return assess_validity(ResponseResult(
        kind="frequency-response" if kind == "sigma" else "force-response",
        method="perturbation", branches=out, folds=folds, fixed=fixed, success=ok,
        message=msg, special_points=special, seconds=time.perf_counter() - t0,
    ), sf.rom, weak_nonlinearity=True)


def _fixed(sf: SlowFlow) -> dict[str, float]:
    op = sf.rom.device.operation
    return {"drive_dc_v": op.drive_dc, "sense_dc_v": op.sense_dc,
            "rate_deg_s": op.rotation_rate_deg_s, "quality_factor_drive": op.quality_factor_drive,
            "quality_factor_sense": op.quality_factor_sense,
            "drive_frequency_hz": sf.frequency_hz, "sense_detuning_hz": sf.detuning_hz[1]}


def default_sigma_range(rom_or_flow: Any, vac: float | None = None) -> tuple[float, float]:
    """A σ window [Hz] that holds the resonance(s): the backbone peak ± 4 bandwidths.

    Uses the normal form: the drive peak lies at σ ≈ δ_q + K ρ_max (ρ_max = 4|F|²/h², K the
    backbone slope), the sense resonance at δ_p, the Coriolis split at ±|κ_qp κ_pq|^{1/2}.

    Parameters
    ----------
    rom_or_flow : ReducedOrderModel or SlowFlow
        The model (a single-mode ROM) or its slow flow.
    vac : float, optional
        AC drive voltage V_AC [V] (default: the device's).

    Returns
    -------
    tuple of float
        ``(lo, hi)`` [Hz].
    """
    sf = rom_or_flow if isinstance(rom_or_flow, SlowFlow) else SlowFlow(rom_or_flow, vac)
    v = sf.vac if vac is None else float(vac)
    nf = sf.normal_form(1.0)
    hz = sf.rom.groups.hz_from_nondim(1.0)
    h = abs(nf["lambda"][0].real)
    rho = 4 * abs(nf["force"][0] * v) ** 2 / h**2
    peak = (nf["lambda"][0].imag + (nf["nu"][0] / 4).imag * rho) * hz
    peak = max(peak, -0.2 * sf.frequency_hz)
    split = math.sqrt(abs(nf["kappa"][0] * nf["kappa"][1])) * hz
    bw = 2 * h * hz
    d = sf.detuning_hz
    lo = min(peak, d[0], d[1]) - split - 4 * bw
    hi = max(peak, d[0], d[1]) + split + 4 * bw
    return float(lo), float(hi)


def _delegate(name: str, *args: Any, **kwargs: Any) -> ResponseResult:
    from beamgyro import shooting

    return getattr(shooting, name)(*args, **kwargs)


# ---------------------------------------------------------------------------------------
# public API
def _scan_and_trace(sf: SlowFlow, kind: str, other: float, lo: float, hi: float,
                    fixed: dict[str, float], opts: PerturbationOptions, progress: Any,
                    t0: float) -> ResponseResult:
    """Every steady state on a parameter grid, then continuation of all branches through them.

    ``kind`` is "sigma" (σ swept, ``other`` = V_AC) or "vac" (V_AC swept, ``other`` = σ).
    """
    def candidates(p: float) -> list[np.ndarray]:
        return sf.steady_candidates(p, other) if kind == "sigma" else sf.steady_candidates(other, p)

    try:
        scan_p = np.linspace(lo, hi, int(opts.scan_points))
        raw = [(float(p), candidates(float(p))) for p in scan_p]
    except KeyboardInterrupt:
        return _result(sf, kind, [], 1.0, fixed, "interrupted", t0, opts.samples)
    U = max((float(np.max(np.abs(u))) for _, us in raw for u in us), default=0.0) or 1e-12
    scan = [(p, [u / U for u in us]) for p, us in raw]
    problem = _Problem(sf, kind, other, U)
    branches, status = _trace_all(problem, scan, lo, hi, opts, progress)
    return _result(sf, kind, branches, U, fixed, status, t0, opts.samples)


# ---------------------------------------------------------------------------------------
def frequency_response(
    rom: Any,
    vac: float | None = None,
    sigma_hz: tuple[float, float] | None = None,
    method: str = "perturbation",
    progress: Progress = None,
    options: PerturbationOptions | None = None,
    **overrides: Any,
) -> ResponseResult:
    """Frequency-response near primary resonance by multiple scales (thesis §4.4, Figs. 4.2-4.5).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis (operating point: DC voltages, rate, Q).
    vac : float, optional
        AC drive amplitude V_AC [V] (None -> ``rom.drive_ac``).
    sigma_hz : tuple of float, optional
        The (lo, hi) detuning window [Hz] from the effective drive frequency
        (None -> :func:`default_sigma_range`).
    method : {"perturbation", "shooting"}, optional
        This module, or :func:`beamgyro.shooting.frequency_response`.
    progress : callable, optional
        ``progress(point_index, sigma_hz, u)`` after every continued point; it may raise
        KeyboardInterrupt, which returns the partial result.
    options : PerturbationOptions, optional
        Numerical options (None: the defaults).
    **overrides
        :class:`PerturbationOptions` fields, overriding ``options``: ``scan_points``
        (61; σ samples of the steady-state audit), ``ds``, ``ds_min``, ``ds_max``,
        ``max_steps``, ``tol`` (continuation), ``max_branches`` (8), ``form`` ("taylor" |
        "multiplied"), ``samples`` (48; phases per period for the amplitudes). With
        ``method="shooting"`` they are the shooting options instead.

    Returns
    -------
    ResponseResult
        All branches (stable and unstable) with drive/sense amplitudes [gap fraction], folds
        (jump points) and other special points of the slow flow ("hopf": the steady state
        loses stability to a modulated response; "stability": a branch point).
    """
    if method == "shooting":
        if options is not None:
            raise DeviceError(f"options = {options!r}: PerturbationOptions apply to method "
                              "'perturbation'; pass shooting options as keywords")
        return _delegate("frequency_response", rom, vac=vac, sigma_hz=sigma_hz,
                         progress=progress, **overrides)
    if method != "perturbation":
        raise DeviceError(f"method = {method!r}: must be 'perturbation' or 'shooting'")
    t0 = time.perf_counter()
    opts = _options(options, overrides)
    sf = SlowFlow(rom, vac, opts.form)
    v = sf.vac
    if sigma_hz is None:
        lo, hi = default_sigma_range(sf, v)
    else:
        lo = check_number("sigma_hz[0]", sigma_hz[0])
        hi = check_number("sigma_hz[1]", sigma_hz[1])
        if not lo < hi:
            raise DeviceError(f"sigma_hz = {sigma_hz!r}: need sigma_min < sigma_max")
    fixed = {"vac_v": v} | _fixed(sf)
    if v == 0.0:  # no forcing: the static equilibrium is the only steady state
        br = _Branch(np.zeros((2, 4)), np.array([lo, hi]), np.ones(2, bool), [], "ok", True)
        return _result(sf, "sigma", [br], 1.0, fixed, "ok", t0, opts.samples)
    return _scan_and_trace(sf, "sigma", v, lo, hi, fixed, opts, progress, t0)


def force_response(
    rom: Any,
    sigma_hz: float,
    vac_max: float | None = None,
    vac_min: float = 0.0,
    progress: Progress = None,
    options: PerturbationOptions | None = None,
    **overrides: Any,
) -> ResponseResult:
    """Force-response: V_AC swept at fixed detuning σ [Hz] (thesis §4.5, Fig. 4.6).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.
    sigma_hz : float
        Detuning from the effective drive frequency [Hz].
    vac_max, vac_min : float, optional
        The V_AC range [V]. ``vac_max=None``: 1.25 × the largest fold voltage at this σ
        (from the normal form), or 3 × ``rom.drive_ac`` (at least 1 V) without folds.
    progress : callable, optional
        As in :func:`frequency_response`.
    options : PerturbationOptions, optional
        As in :func:`frequency_response` (``scan_points`` samples V_AC).
    **overrides
        As in :func:`frequency_response`.

    Returns
    -------
    ResponseResult
        With ``parameter_name = "vac_v"`` and the fold (jump) voltages in ``folds``.
    """
    t0 = time.perf_counter()
    opts = _options(options, overrides)
    sigma = check_number("sigma_hz", sigma_hz)
    sf = SlowFlow(rom, None, opts.form)
    vmin = check_number("vac_min", vac_min)
    if vmin < 0:
        raise DeviceError(f"vac_min = {vac_min!r}: must be >= 0")
    if vac_max is None:
        vmax = default_vac_max(sf, sigma)
    else:
        vmax = check_number("vac_max", vac_max)
    if not vmax > vmin:
        raise DeviceError(f"vac_max = {vac_max!r}: must be greater than vac_min = {vmin:g}")
    fixed = {"sigma_hz": sigma} | _fixed(sf)
    return _scan_and_trace(sf, "vac", sigma, vmin, vmax, fixed, opts, progress, t0)


def _physical(sf: SlowFlow, sp_: dict[str, Any], r: float, cap: float) -> bool:
    """First-order drive centre amplitude γ sqrt(ρ_q) at r is below ``cap`` [gap]."""
    return sf.gamma[0] * math.sqrt(max(sp_["rho_q"](r), 0.0)) <= cap


def _fold_voltages(sf: SlowFlow, sigma_hz: float, cap: float = 2.0) -> list[float]:
    """Fold (jump) voltages of the force-response at σ: V² = Q(r*)/c at Q'(r*) = 0.

    Critical points whose drive amplitude exceeds ``cap`` gaps are ignored (the polynomial has
    unphysical ones at huge sense amplitudes).
    """
    sp_ = sf.steady_polynomial(sigma_hz, 1.0)
    Q, c = sp_["Q"], sp_["rhs_per_volt2"]
    out = []
    for r in _positive_real_roots(Q.deriv()):
        val = Q(r)
        if val > 0 and _physical(sf, sp_, r, cap):
            out.append(math.sqrt(val / c))
    return sorted(out)


def default_vac_max(rom_or_flow: Any, sigma_hz: float) -> float:
    """Default upper V_AC [V] of a force-response at σ: 1.25 × its largest fold voltage.

    Without folds at this σ: 3 × ``rom.drive_ac`` (at least 1 V).

    Parameters
    ----------
    rom_or_flow : ReducedOrderModel or SlowFlow
        The model (a single-mode ROM) or its slow flow.
    sigma_hz : float
        Detuning σ [Hz] from the drive frequency.

    Returns
    -------
    float
        The upper V_AC [V].
    """
    sf = rom_or_flow if isinstance(rom_or_flow, SlowFlow) else SlowFlow(rom_or_flow)
    folds = _fold_voltages(sf, float(sigma_hz))
    return 1.25 * max(folds) if folds else max(1.0, 3.0 * float(sf.rom.drive_ac))


def _positive_real_roots(poly: np.polynomial.Polynomial, rel: float = 1e-7) -> list[float]:
    coef = np.trim_zeros(np.asarray(poly.coef, dtype=float), "b")
    if coef.size < 2:
        return []
    roots = np.polynomial.polynomial.polyroots(coef / np.max(np.abs(coef)))
    return sorted(float(r.real) for r in roots
                  if r.real > 0 and abs(r.imag) <= rel * max(abs(r), 1e-12))
