"""Periodic attractors: Poincaré points of long runs, Newton-refined fixed points, classification.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro.device import DeviceError
from beamgyro.dynamics.separatrices import separatrix
from beamgyro.dynamics.system import (
    _kernels,
    _rest_state,
    _scale,
    body_center,
    compiled_model,
    forcing_frequency,
    forcing_model,
    state_from_body_center,
)
from beamgyro.numerics import status as istatus
from beamgyro.numerics.newton import (
    MapContact,
    NewtonOptions,
    finite_difference_map,
    solve_period_map,
)
from beamgyro.numerics.orbit import PeriodicOrbit
from beamgyro.rom.linear import forced_response, steady_state
from beamgyro.rom.reduced import ReducedOrderModel

# ---------------------------------------------------------------------------------------------
# attractors
# ---------------------------------------------------------------------------------------------
PeriodicAttractor = PeriodicOrbit
"""Former name of an attractor (now :class:`~beamgyro.numerics.orbit.PeriodicOrbit` with
``source`` "shooting" or "poincare" and ``period_multiple`` the number of forcing periods)."""


@dataclass
class _Setup:
    rom: ReducedOrderModel
    vac: float
    sigma_hz: float
    damped: bool
    omega_e: float
    period: float
    model: np.ndarray
    scale: np.ndarray
    ac_squared: bool = True
    contact: str = "edge"


def _setup(rom: ReducedOrderModel, vac: float | None, sigma_hz: float, damped: bool,
           ac_squared: bool = True, contact: str = "edge") -> _Setup:
    r = forcing_model(rom, vac, damped)
    om = forcing_frequency(r, sigma_hz)
    return _Setup(r, float(r.drive_ac), float(sigma_hz), bool(damped), om, 2 * math.pi / om,
                  compiled_model(r, om, ac_squared, contact), _scale(r, om), bool(ac_squared),
                  contact)


def _map(st: _Setup, X: np.ndarray, periods: int, rtol: float, atol: float
         ) -> tuple[np.ndarray, np.ndarray]:
    k = _kernels()
    X1, status, _ = k.advance_batch(np.ascontiguousarray(X, dtype=float), 0.0,
                                    periods * st.period, st.model, rtol, atol, 10**7)
    return X1, status


def _refine(st: _Setup, x: np.ndarray, periods: int, max_iter: int = 20
            ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Newton on P^m(x) − x (P: one-period Poincaré map) with a finite-difference Jacobian.

    The one period-map Newton (:func:`beamgyro.numerics.newton.solve_period_map`) with residual
    backtracking in body-centre gap fractions. Returns (x, multipliers, converged). Used only
    to sharpen Poincaré points found by long integration and from linear-response guesses.
    """
    def batch(X: np.ndarray) -> np.ndarray:
        X1, status = _map(st, X, periods, 1e-12, 1e-15)
        if np.any(status != istatus.OK):
            raise MapContact(istatus.describe(int(status[status != istatus.OK][0])))
        return X1

    opts = NewtonOptions(tol=1e-10, max_iter=max_iter, max_step=0.1, backtrack="residual",
                         residual_tol=1e-11, accept_tol=1e-8)
    res = solve_period_map(finite_difference_map(batch, 1e-6 / st.scale), x, opts,
                           scale=st.scale)
    mult = (np.linalg.eigvals(res.jacobian) if res.jacobian is not None
            else np.full(x.size, np.nan))
    return res.x, mult, res.success


def _orbit_samples(st: _Setup, x: np.ndarray, periods: int, samples: int = 64
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(t̂, body-centre samples) over ``periods`` forcing periods from x (adaptive DOP853)."""
    k = _kernels()
    times, states, nf, status, _ = k.simulate_one(np.ascontiguousarray(x), 0.0, st.period,
                                                  periods, samples, st.model, 1e-11, 1e-14,
                                                  10**7)
    return times[:nf], body_center(st.rom, states[:nf])


def _make_attractor(st: _Setup, x: np.ndarray, periods: int, mult: np.ndarray,
                    source: str = "poincare") -> PeriodicOrbit:
    t, orb = _orbit_samples(st, x, periods)
    w, v = orb[:, 0], orb[:, 2]
    mult = np.asarray(mult)
    if np.all(np.isfinite(mult)):
        mult = mult[np.argsort(-np.abs(mult), kind="stable")]
    stable = bool(np.all(np.isfinite(mult)) and np.max(np.abs(mult)) < 1.0)
    f_q = float(st.rom.effective_frequencies_hz()[0])
    return PeriodicOrbit(
        state=x.copy(), center_state=body_center(st.rom, x), sigma_hz=st.sigma_hz,
        vac_v=st.vac, frequency_hz=f_q + st.sigma_hz, period=periods * st.period,
        multipliers=mult, monodromy=None, stable=stable, t=t, samples=orb,
        drive_max=float(w.max()), drive_min=float(w.min()), sense_max=float(v.max()),
        sense_min=float(v.min()), message=f"{source} attractor", period_multiple=int(periods),
        source=source)


def _linear_response_seeds(st: _Setup, factors: Sequence[float]) -> list[np.ndarray]:
    """States at t̂ = 0 on scaled copies of the linearised drive response ellipse."""
    rom = st.rom
    x0 = _rest_state(rom)
    if st.vac == 0:
        return [x0]
    h = forced_response(rom, st.omega_e, st.vac)
    return [steady_state(h, st.omega_e, x0[: rom.n_dof], a) for a in factors]


_WINDOW_GRID = 200.0  # Hz: response windows end on odd multiples of 100 Hz


def _response_window(sigma_hz: float) -> tuple[float, float]:
    """σ window of the shooting frequency-response the orbits at σ are read from.

    :func:`beamgyro.shooting.periodic_orbits`' own default (σ ± 400 Hz, at least [−400, 300]
    Hz) widened outward to the next odd multiples of 100 Hz, so that the attractor searches
    of one model and V_AC at nearby σ continue one response instead of one each (e.g. every
    σ in [−300, −100) Hz reads [−700, 300] Hz). Every crossing of σ is still refined by
    Newton at fixed σ, so the orbits are those of the default window to the solver's
    tolerance.
    """
    def snap(x: float, up: bool) -> float:
        k = (x - _WINDOW_GRID / 2) / _WINDOW_GRID
        return (math.ceil(k) if up else math.floor(k)) * _WINDOW_GRID + _WINDOW_GRID / 2

    return min(snap(sigma_hz - 400.0, False), -400.0), max(snap(sigma_hz + 400.0, True), 300.0)


def _shooting_attractors(st: _Setup) -> list[PeriodicAttractor] | None:
    """Orbits from :func:`beamgyro.shooting.periodic_orbits` at (σ, V_AC).

    The frequency-response they lie on is computed once per (model, V_AC, window of
    :func:`_response_window`) and shared (:func:`beamgyro._core.memo.memo`). None when
    shooting does not apply to this model (it raises DeviceError, e.g. options it does not
    support); the caller then finds the attractors by long integration.
    """
    from beamgyro import shooting
    from beamgyro._core.memo import memo

    try:
        resp = memo(shooting.frequency_response, st.rom, st.vac, _response_window(st.sigma_hz),
                    ac_squared=st.ac_squared)
        res = shooting.periodic_orbits(st.rom, st.sigma_hz, vac=st.vac, response=resp,
                                       ac_squared=st.ac_squared)
    except DeviceError:
        return None
    out = []
    for orb in getattr(res, "orbits", []):
        x = np.asarray(getattr(orb, "state", None), dtype=float)
        if x.shape != (2 * st.rom.n_dof,) or not np.all(np.isfinite(x)):
            continue
        mult = np.asarray(getattr(orb, "multipliers", np.full(x.size, np.nan)))
        out.append(_make_attractor(st, x, 1, mult, "shooting"))
    return out


def _dedupe(st: _Setup, found: list[tuple[np.ndarray, int, np.ndarray]], tol: float
            ) -> list[tuple[np.ndarray, int, np.ndarray]]:
    """Merge Poincaré points closer than ``tol`` (scaled), including iterates of period-m orbits."""
    out: list[tuple[np.ndarray, int, np.ndarray, np.ndarray]] = []
    for x, per, mult in found:
        dup = False
        for _y, pq, _, iterates in out:
            if pq == per and np.min(np.max(np.abs(st.scale * (iterates - x)), axis=1)) < tol:
                dup = True
                break
        if not dup:
            its = [x]
            for _ in range(per - 1):
                its.append(_map(st, its[-1][None, :], 1, 1e-12, 1e-15)[0][0])
            out.append((x, per, mult, np.array(its)))
    return [(x, p, m) for x, p, m, _ in out]


def find_attractors(rom: ReducedOrderModel, vac: float | None = None, sigma_hz: float = 0.0,
                    *, damped: bool = True, seeds: Sequence[Sequence[float]] | None = None,
                    max_cycles: int = 3000, max_period: int = 4, include_unstable: bool = False,
                    use_shooting: bool = True, ac_squared: bool = True,
                    contact: str = "edge") -> list[PeriodicAttractor]:
    """Periodic attractors of the forced model at (σ [Hz], V_AC [V]), smallest drive first.

    (1) The primary orbits: from :func:`beamgyro.shooting.periodic_orbits` when that module
    is available (``use_shooting``), otherwise Newton on the Poincaré map started from scaled
    copies of the linear-response ellipse (finds the small, unstable and large primary
    orbits when Newton converges from there); (2) in both cases also long compiled
    runs (≤ ``max_cycles`` periods) from ``seeds`` (body-centre initial conditions; default:
    rest plus a 5×5 grid — 3×3 when shooting gave the primary orbits — inside the unforced
    separatrix) until their Poincaré points repeat with a period m ≤ ``max_period``; an end
    point that is not next to a known orbit is Newton-refined. Points are
    deduplicated (shooting orbits first) and classified by their Floquet multipliers; unstable
    orbits are kept only with ``include_unstable``. Undamped models have no attractors
    (returns []). Results are cached per model and (σ, V_AC) within the process.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    vac : float, optional
        AC drive amplitude V_AC [V] (None: the model's).
    sigma_hz : float, optional
        Detuning σ [Hz] from the drive frequency.
    damped : bool, optional
        False: the undamped model (no attractors).
    seeds : sequence of sequence of float, optional
        Body-centre initial conditions (w_c, ẇ_c, v_c, v̇_c) of the long runs (default: rest
        plus a grid inside the unforced separatrix).
    max_cycles : int, optional
        Cap on the forcing periods of each long run.
    max_period : int, optional
        Largest period m (in forcing periods) of a detected Poincaré cycle.
    include_unstable : bool, optional
        Also return the unstable orbits found.
    use_shooting : bool, optional
        Take the primary orbits from :func:`beamgyro.shooting.periodic_orbits`.
    ac_squared : bool, optional
        Keep the V_AC² cos² term of V_w² (the exact model).
    contact : {"edge", "centre"}, optional
        Contact point of the integrations (:mod:`beamgyro.structure.contact`).

    Returns
    -------
    list of PeriodicOrbit
        The attractors, stable ones first, each group by increasing drive amplitude.
    """
    st = _setup(rom, vac, sigma_hz, damped, ac_squared, contact)
    if not damped:
        return []
    key = _cache_key(st, seeds, max_cycles, max_period, use_shooting)
    if key in _ATTRACTOR_CACHE:
        _ATTRACTOR_CACHE.move_to_end(key)
        atts = _ATTRACTOR_CACHE[key]
    else:
        atts = _find_attractors(st, seeds, max_cycles, max_period, use_shooting)
        _ATTRACTOR_CACHE[key] = atts
        while len(_ATTRACTOR_CACHE) > _ATTRACTOR_CACHE_SIZE:
            _ATTRACTOR_CACHE.popitem(last=False)
    atts = [a for a in atts if a.stable or include_unstable]
    return sorted(atts, key=lambda a: (not a.stable, a.drive_amplitude))


_ATTRACTOR_CACHE_SIZE = 64
_ATTRACTOR_CACHE: OrderedDict[str, list[PeriodicAttractor]] = OrderedDict()
"""Attractor sets by (model, forcing, search options); bounded, least recently used first."""


def _cache_key(st: _Setup, seeds: Any, max_cycles: int, max_period: int, use_shooting: bool
               ) -> str:
    r = st.rom
    payload = json.dumps({
        "device": r.device.model_dump_json(), "modes": [r.n_drive, r.n_sense],
        "damping": r.damping.tolist(), "sigma": st.sigma_hz, "seeds": None if seeds is None
        else np.asarray(seeds, dtype=float).tolist(), "cycles": max_cycles,
        "period": max_period, "shooting": use_shooting, "ac2": st.ac_squared,
        "vac": st.vac, "contact": st.contact}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def _find_attractors(st: _Setup, seeds: Any, max_cycles: int, max_period: int,
                     use_shooting: bool) -> list[PeriodicAttractor]:
    k = _kernels()
    from_shooting = _shooting_attractors(st) if use_shooting and st.vac > 0 else None
    found: list[tuple[np.ndarray, int, np.ndarray]] = []
    if from_shooting is None:
        for x in _linear_response_seeds(st, (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)):
            if body_center(st.rom, x)[0] >= 0.95:
                continue
            xr, mult, ok = _refine(st, x, 1)
            if ok:
                found.append((xr, 1, mult))
    if seeds is None:
        sep = separatrix(st.rom, "drive")
        rest = body_center(st.rom, _rest_state(st.rom))
        k_grid = 5 if from_shooting is None else 3  # fewer when shooting gave the primaries
        ws = np.linspace(sep.left_turning_point, sep.saddle[0], k_grid + 2)[1:-1]
        vs = np.linspace(-sep.max_velocity, sep.max_velocity, k_grid + 2)[1:-1]
        X = [_rest_state(st.rom)] + [state_from_body_center(st.rom, (w, v, rest[2], 0.0))
                                     for w in ws for v in vs]
    else:
        X = [state_from_body_center(st.rom, s) for s in seeds]
    X = np.ascontiguousarray(np.array(X))
    lab, cyc, _, final, per, _, _, status = k.basin_batch(
        X, 0.0, st.period, int(max_cycles), st.model, 1e-10, 1e-13, 10**7,
        np.zeros((0, X.shape[1])), st.scale, 0.0, 1, 1e-6, int(max_period))
    known = [(a.state, a.period_multiple, a.multipliers) for a in (from_shooting or [])]
    for i in range(len(X)):
        if lab[i] in (-2, -3):
            # ends next to an orbit already known: nothing new to refine
            near = [y for y, _, _ in known + found
                    if np.max(np.abs(st.scale * (y - final[i]))) < 2e-3]
            if near:
                continue
            p = int(per[i]) if lab[i] == -3 else 1
            xr, mult, ok = _refine(st, final[i], p)
            if ok:
                found.append((xr, p, mult))
    uniq = _dedupe(st, known + found, 1e-6)
    atts = list(from_shooting or [])
    atts += [_make_attractor(st, x, p, m) for x, p, m in uniq
             if not any(x is kx for kx, _, _ in known)]
    return atts


def _capture_radius(st: _Setup, atts: Sequence[PeriodicAttractor],
                    others: Sequence[PeriodicAttractor] = ()) -> float:
    """Default capture radius: ¼ of the smallest distance between orbits, at most 0.02."""
    pts = [a.poincare for a in atts] + [a.poincare for a in others]
    r = 0.02
    for i in range(len(atts)):
        for j in range(len(pts)):
            if i != j:
                d = np.hypot.reduce(np.array(pts[i] - pts[j]) * np.array(
                    [1, 1 / st.omega_e, 1, 1 / st.omega_e]))
                r = min(r, 0.25 * float(d))
    return r


def _attractor_sets(st: _Setup, attractors: Sequence[PeriodicAttractor] | None
                    ) -> tuple[list[PeriodicAttractor], float]:
    """Stable attractors (given, or found) and the default capture radius.

    The radius also keeps clear of the unstable orbits found beside the attractors.
    """
    if attractors is not None:
        atts = list(attractors)
        return atts, _capture_radius(st, atts)
    if not st.damped:
        return [], 0.0
    allo = find_attractors(st.rom, None, st.sigma_hz, damped=True, include_unstable=True,
                           ac_squared=st.ac_squared, contact=st.contact)
    atts = [a for a in allo if a.stable]
    return atts, _capture_radius(st, atts, [a for a in allo if not a.stable])


