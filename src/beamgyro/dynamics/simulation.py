"""Time histories of the reduced-order model with classification of the end state.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from beamgyro._core.interrupts import check, deferred, next_chunk
from beamgyro._core.result import Result
from beamgyro.device import DeviceError
from beamgyro.dynamics.attractors import PeriodicAttractor, _attractor_sets, _map, _Setup, _setup
from beamgyro.dynamics.options import SimulationOptions, resolve
from beamgyro.dynamics.system import (
    _kernels,
    _rest_state,
    body_center,
    reference_rhs,
    state_from_body_center,
)
from beamgyro.numerics import status as istatus
from beamgyro.rom.reduced import ReducedOrderModel


# ---------------------------------------------------------------------------------------------
# time histories
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class SimulationResult(Result):
    """Long-time integration from one initial condition (thesis Figs. 5.11-5.16).

    Attributes
    ----------
    vac_v, sigma_hz, damped, initial : inputs (initial in body-centre coordinates).
    period : forcing period T in nondimensional time.
    t : nondimensional time t̂ of the samples; ``cycles`` = t̂/T.
    drive, drive_velocity, sense, sense_velocity : w_c, ẇ_c, v_c, v̇_c (gap fractions and
        nondimensional velocities).
    poincare : (k, 4) body-centre state at t̂ = kT.
    outcome : "bounded" or "contact" (the electrode was reached: pull-in).
    pull_in_cycle : forcing cycle (1-based) in which contact happened, else None.
    pull_in_time, pull_in_time_s : time of contact, t̂ and seconds (None without contact).
    contact_axis : "drive" or "sense", the axis that reached the electrode, else None.
    final_drive_amplitude, final_sense_amplitude : max of w_c, v_c over the last full period.
    final_drive_dynamic_amplitude, final_sense_dynamic_amplitude : (max − min)/2 of w_c, v_c
        over the last full period (None at contact or before a full period).
    attractor : index into ``attractors`` of the orbit it settled on (None: not settled or
        none known).
    attractor_distance : scaled distance of the last Poincaré point to the nearest
        attractor (None when not classified).
    attractors : the orbits classified against.
    classification : the outcome in words (settled on attractor k, bounded, contact).
    method : "compiled" or "DOP853".
    success, message : False with the reason when the integrator failed or the run was
        interrupted; contact is an outcome (``success`` True).
    seconds : wall-clock time of the call [s].
    ac_squared : whether the V_AC² term of V_w² was kept.
    """

    vac_v: float
    sigma_hz: float
    damped: bool
    initial: np.ndarray
    period: float
    t: np.ndarray
    drive: np.ndarray
    drive_velocity: np.ndarray
    sense: np.ndarray
    sense_velocity: np.ndarray
    poincare: np.ndarray
    outcome: Literal["bounded", "contact"]
    pull_in_cycle: int | None
    pull_in_time: float | None
    pull_in_time_s: float | None
    contact_axis: str | None
    final_drive_amplitude: float | None
    final_sense_amplitude: float | None
    final_drive_dynamic_amplitude: float | None
    final_sense_dynamic_amplitude: float | None
    attractor: int | None
    attractor_distance: float | None
    attractors: list[PeriodicAttractor]
    classification: str
    method: str
    success: bool
    message: str
    seconds: float = 0.0
    ac_squared: bool = True

    @property
    def cycles(self) -> np.ndarray:
        """Time in forcing periods."""
        return self.t / self.period

    def to_dict(self, series: bool = True) -> dict:
        """The ``beamgyro simulate --json`` shape."""
        out: dict[str, Any] = {
            "outcome": self.outcome, "pull_in_cycle": self.pull_in_cycle,
            "pull_in_time": self.pull_in_time, "pull_in_time_s": self.pull_in_time_s,
            "contact_axis": self.contact_axis,
            "final_drive_amplitude": self.final_drive_amplitude,
            "final_sense_amplitude": self.final_sense_amplitude,
            "final_drive_dynamic_amplitude": self.final_drive_dynamic_amplitude,
            "final_sense_dynamic_amplitude": self.final_sense_dynamic_amplitude,
            "attractor": self.attractor, "attractor_distance": self.attractor_distance,
            "attractors": [a.to_attractor_dict() for a in self.attractors],
            "classification": self.classification,
            "vac_v": self.vac_v, "sigma_hz": self.sigma_hz, "damped": self.damped,
            "initial": self.initial.tolist(), "period": self.period, "method": self.method,
            "success": self.success, "message": self.message, "seconds": self.seconds,
            "ac_squared": self.ac_squared,
        }
        if series:
            out |= {"t": self.t.tolist(), "drive": self.drive.tolist(),
                    "sense": self.sense.tolist(), "drive_velocity": self.drive_velocity.tolist(),
                    "sense_velocity": self.sense_velocity.tolist()}
        return out

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: the time series along ``t_hat`` (with coordinate ``cycle``), the
        Poincaré points along ``poincare_cycle``, the attractors along ``attractor``.

        Body-centre displacements are gap fractions, velocities and t̂ nondimensional (t̂ =
        t/κ). Values that are None (no pull-in, not settled) are NaN or omitted from attrs.
        """
        from beamgyro._core.serialize import PHASE, dataset, label, var

        t = "t_hat"
        gap = "(gap fraction)"
        vel = "(per unit nondimensional time)"
        data = {
            "drive": var(t, self.drive, "1", f"body-centre drive displacement w_c {gap}"),
            "drive_velocity": var(t, self.drive_velocity, "1", f"dw_c/dt_hat {vel}"),
            "sense": var(t, self.sense, "1", f"body-centre sense displacement v_c {gap}"),
            "sense_velocity": var(t, self.sense_velocity, "1", f"dv_c/dt_hat {vel}"),
            "poincare": var(("poincare_cycle", "component"), self.poincare.reshape(-1, 4), "1",
                            "body-centre state at t_hat = k T"),
            "initial": var("component", self.initial, "1", "initial body-centre state"),
            "vac_v": var((), self.vac_v, "V", "AC drive amplitude V_AC"),
            "sigma_hz": var((), self.sigma_hz, "Hz",
                            "detuning sigma from the effective drive frequency"),
            "period": var((), self.period, "1", "forcing period in nondimensional time"),
            "final_drive_amplitude": var((), self.final_drive_amplitude, "1",
                                         f"max of w_c over the last period {gap}"),
            "final_sense_amplitude": var((), self.final_sense_amplitude, "1",
                                         f"max of v_c over the last period {gap}"),
            "final_drive_dynamic_amplitude": var((), self.final_drive_dynamic_amplitude, "1",
                                                 f"(max - min)/2 of w_c, last period {gap}"),
            "final_sense_dynamic_amplitude": var((), self.final_sense_dynamic_amplitude, "1",
                                                 f"(max - min)/2 of v_c, last period {gap}"),
            "pull_in_time": var((), self.pull_in_time, "1",
                                "nondimensional time of contact (NaN: none)"),
            "pull_in_time_s": var((), self.pull_in_time_s, "s", "time of contact (NaN: none)"),
            "attractor_distance": var((), self.attractor_distance, "1",
                                      "scaled distance of the last Poincare point to the "
                                      "attractor (NaN: none)"),
            **attractor_variables(self.attractors),
        }
        coords = {
            t: var(t, self.t, "1", "nondimensional time t_hat = t/kappa"),
            "cycle": var(t, self.cycles, "1", "time in forcing periods"),
            "poincare_cycle": var("poincare_cycle", np.arange(len(self.poincare)), "1",
                                  "forcing period k of the Poincare section"),
            "component": label("component", PHASE, "body-centre state component"),
        }
        return dataset(data, coords, attrs={
            "outcome": self.outcome, "pull_in_cycle": self.pull_in_cycle,
            "contact_axis": self.contact_axis, "attractor": self.attractor,
            "classification": self.classification, "method": self.method,
            "damped": self.damped, "success": self.success, "message": self.message,
            "seconds": self.seconds, "ac_squared": self.ac_squared})


def attractor_variables(attractors: Sequence[PeriodicAttractor]) -> dict[str, tuple]:
    """Dataset variables of a list of attractors along dimension ``attractor`` (``attractor_*``).

    The Poincaré point is also along ``component``.

    Parameters
    ----------
    attractors : sequence of PeriodicOrbit
        The attractors (index = position along ``attractor``).

    Returns
    -------
    dict
        Variable name (``attractor_poincare``, ``attractor_period``, ...) to its
        :func:`beamgyro._core.serialize.var` tuple (``attractor_source`` a label).
    """
    from beamgyro._core.serialize import label, var

    a = list(attractors)
    gap = "(gap fraction)"
    return {
        "attractor_poincare": var(("attractor", "component"),
                                  np.array([x.poincare for x in a]).reshape(len(a), 4), "1",
                                  "body-centre state of the attractor at the Poincare section"),
        "attractor_period": var("attractor", np.array([x.period for x in a], dtype=int), "1",
                                "period in forcing periods"),
        "attractor_drive_amplitude": var("attractor", [x.drive_amplitude for x in a], "1",
                                         f"max of w_c over the orbit {gap}"),
        "attractor_sense_amplitude": var("attractor", [x.sense_amplitude for x in a], "1",
                                         f"max of v_c over the orbit {gap}"),
        "attractor_drive_dynamic_amplitude": var(
            "attractor", [x.drive_dynamic_amplitude for x in a], "1",
            f"(max - min)/2 of w_c {gap}"),
        "attractor_sense_dynamic_amplitude": var(
            "attractor", [x.sense_dynamic_amplitude for x in a], "1",
            f"(max - min)/2 of v_c {gap}"),
        "attractor_max_multiplier": var(
            "attractor", [float(np.max(np.abs(x.multipliers))) for x in a], "1",
            "largest Floquet multiplier modulus"),
        "attractor_stable": var("attractor", np.array([bool(x.stable) for x in a], dtype=bool),
                                "1", "all Floquet multipliers inside the unit circle"),
        "attractor_source": label("attractor", [x.source for x in a], "how it was found"),
    }


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or int(value) != value or int(value) < lo:
        raise DeviceError(f"{name} = {value!r}: must be an integer >= {lo}")
    return int(value)


def _classify(st: _Setup, x_end: np.ndarray, atts: Sequence[PeriodicAttractor],
              radius: float) -> tuple[int | None, float | None]:
    if not atts:
        return None, None
    best, best_d = None, math.inf
    for j, a in enumerate(atts):
        its = [a.state]
        for _ in range(a.period_multiple - 1):
            its.append(_map(st, its[-1][None, :], 1, 1e-12, 1e-15)[0][0])
        d = float(np.min(np.sqrt(np.sum((st.scale * (np.array(its) - x_end)) ** 2, axis=1))))
        if d < best_d:
            best, best_d = j, d
    return (best if best_d < radius else None), best_d


def _simulate_compiled(st: _Setup, x0: np.ndarray, cycles: int, spc: int, rtol: float,
                       atol: float) -> tuple[np.ndarray, np.ndarray, int, int, float, bool]:
    """The compiled run in chunks of samples (:func:`beamgyro._core.interrupts.next_chunk`), bit for
    bit ``simulate_one``. Returns (times, states, n_filled, status, t_stop, interrupted);
    a SIGINT stops it between chunks with the samples so far."""
    k = _kernels()
    times, states, y, f, status, h_abs = k.simulate_start(x0, 0.0, st.period, cycles, spc,
                                                          st.model)
    if status != istatus.OK:
        return times, states, 1, status, 0.0, False
    n_samples = cycles * spc + 1
    dt = st.period / spc
    t, steps_left, nf, chunk = 0.0, 10**9, 1, spc
    try:
        with deferred():
            while nf < n_samples:
                check()
                k1 = min(n_samples, nf + chunk)
                t_call = time.perf_counter()
                nf, status, t, h_abs, steps_left = k.simulate_span(
                    y, f, t, h_abs, steps_left, nf, k1, 0.0, dt, times, states, st.model,
                    rtol, atol)
                chunk = next_chunk(chunk, time.perf_counter() - t_call, lo=spc)
                if status != istatus.OK:
                    break
            check()
    except KeyboardInterrupt:
        return times, states, nf, status, float(times[nf - 1]), True
    return times, states, nf, status, t, False


def simulate(rom: ReducedOrderModel, vac: float | None = None, sigma_hz: float = 0.0,
             initial: Sequence[float] | None = None, cycles: int = 200, *,
             damped: bool = True, attractors: Sequence[PeriodicAttractor] | None = None,
             ac_squared: bool = True, options: SimulationOptions | None = None,
             samples_per_cycle: int | None = None,
             method: Literal["compiled", "DOP853"] | None = None, rtol: float | None = None,
             atol: float | None = None, classify: bool | None = None,
             contact: Literal["edge", "centre"] | None = None) -> SimulationResult:
    """Integrate the ROM for ``cycles`` forcing periods from a body-centre initial condition.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model (operating point, damping).
    vac : float, optional
        AC drive amplitude [V] (None: the model's); ``vac=0`` unforced.
    sigma_hz : float, optional
        Detuning σ [Hz] from the effective drive frequency.
    initial : sequence of float, optional
        The values (w_c, ẇ_c, v_c, v̇_c) at t̂ = 0 (gap fractions, nondimensional velocities);
        default: the static equilibrium at rest.
    cycles : int, optional
        Forcing periods to integrate; stops early at contact (pull-in).
    damped : bool, optional
        False: the undamped model (no classification against attractors).
    attractors : sequence of PeriodicOrbit, optional
        Orbits to classify the final state against (default: :func:`find_attractors`
        when ``classify`` and the motion is damped and bounded).
    ac_squared : bool, optional
        Keep the V_AC² term of V_w² (exact model); False: the thesis' chapter-5
        reading (:func:`reference_rhs`).
    options : SimulationOptions, optional
        Sampling, method, tolerances, classification (defaults when None); the keywords below
        override its fields.
    samples_per_cycle : int, optional
        Overrides ``options.samples_per_cycle`` (output samples per forcing period, ≥ 4).
    method : {"compiled", "DOP853"}, optional
        Overrides ``options.method``: "compiled" (numba DOP853) or "DOP853" (scipy
        ``solve_ivp`` with ``rom.rhs`` and ``rom.contact_events()``; reference path).
    rtol, atol : float, optional
        Override the integrator tolerances of ``options``.
    classify : bool, optional
        Overrides ``options.classify`` (match the final state against the attractors).
    contact : {"edge", "centre"}, optional
        Overrides ``options.contact``: the run stops when the body's far edge (default, the
        one criterion of :mod:`beamgyro.structure.contact`) or its centre reaches the gap.

    Returns
    -------
    SimulationResult
        The time series and Poincaré points in body-centre coordinates. Contact is the outcome
        "contact", with the cycle it happened in (``success`` stays True; it is False only when
        the integrator fails or the run is interrupted). A SIGINT (:mod:`beamgyro._core.interrupts`)
        stops the compiled run between chunks of about 0.15 s: the result keeps the samples so
        far, ``success`` False and a message starting with "interrupted".
    """
    t_start = time.perf_counter()
    opts = resolve(SimulationOptions, options, samples_per_cycle=samples_per_cycle,
                   method=method, rtol=rtol, atol=atol, classify=classify, contact=contact)
    method, rtol, atol, classify = opts.method, opts.rtol, opts.atol, opts.classify
    samples_per_cycle = opts.samples_per_cycle
    st = _setup(rom, vac, sigma_hz, damped, ac_squared, opts.contact)
    cycles = _check_int("cycles", cycles, 1)
    spc = _check_int("samples_per_cycle", samples_per_cycle, 4)
    x0 = _rest_state(st.rom) if initial is None else state_from_body_center(st.rom, initial)
    init_bc = body_center(st.rom, x0)
    contact_axis = None
    if method == "compiled":
        times, states, nf, status, t_stop, stopped = _simulate_compiled(
            st, x0, cycles, spc, rtol, atol)
        times, states = times[:nf], states[:nf]
        if istatus.is_contact(status):
            contact_axis = "drive" if status == istatus.DRIVE_CONTACT else "sense"
        ok = status == istatus.OK or istatus.is_contact(status)
        msg = "ok" if ok else f"{istatus.describe(status)} at t̂ = {t_stop:.6g}"
        if stopped:
            ok = False
            msg = (f"interrupted at t̂ = {t_stop:.6g} (cycle {t_stop / st.period:.4g} of "
                   f"{cycles}); the samples so far are kept")
    elif method == "DOP853":
        from scipy.integrate import solve_ivp  # the reference path only (0.25 s import)

        t_eval = np.arange(cycles * spc + 1) * (st.period / spc)
        events = st.rom.contact_events(criterion=opts.contact)
        at_start = [ev(0.0, x0) <= 0.0 for ev in events]  # starts at or beyond contact
        if any(at_start):  # as the compiled path: the one sample, contact at t̂ = 0
            contact_axis = "drive" if at_start[0] else "sense"
            times, states, status_ok, msg = np.zeros(1), x0[None, :].copy(), True, "ok"
        else:
            sol = solve_ivp(reference_rhs(st.rom, ac_squared), (0.0, t_eval[-1]), x0,
                            method="DOP853", t_eval=t_eval, args=(st.omega_e,), rtol=rtol,
                            atol=atol, events=events)
            times, states = sol.t, sol.y.T
            for axis, te, ye in zip(("drive", "sense"), sol.t_events, sol.y_events,
                                    strict=True):
                if len(te):
                    contact_axis = axis
                    times = np.append(times, te[0])
                    states = np.vstack([states, ye[0]])
            status_ok, msg = sol.status >= 0, ("ok" if sol.status >= 0 else sol.message)
        t_stop = float(times[-1])
        ok = bool(status_ok)
    else:
        raise DeviceError(f"method = {method!r}: must be 'compiled' or 'DOP853'")
    bc = body_center(st.rom, states)
    pulled = contact_axis is not None
    n_full = (len(times) - 1) // spc if not pulled else (len(times) - 2) // spc
    poincare = bc[: n_full * spc + 1: spc]
    fa = fs = fda = fsa = None
    att_idx = att_d = None
    atts: list[PeriodicAttractor] = list(attractors) if attractors is not None else []
    classification = "contact" if pulled else "bounded"
    if not pulled and n_full >= 1:
        last = bc[(n_full - 1) * spc: n_full * spc + 1]
        fa, fs = float(last[:, 0].max()), float(last[:, 2].max())
        fda = float(0.5 * (last[:, 0].max() - last[:, 0].min()))
        fsa = float(0.5 * (last[:, 2].max() - last[:, 2].min()))
        if classify and damped:
            atts, radius = _attractor_sets(st, attractors)
            att_idx, att_d = _classify(st, states[n_full * spc], atts, radius)
            if att_idx is not None:
                a = atts[att_idx]
                classification = (f"settled on attractor {att_idx} (period "
                                  f"{a.period_multiple}, drive amplitude "
                                  f"{a.drive_amplitude:.4g}, {a.source})")
            elif att_d is not None:
                classification = (f"bounded, not yet within {radius:.3g} of an attractor "
                                  f"(nearest at {att_d:.3g})")
        elif not damped:
            classification = "bounded (undamped: no attractor)"
    cyc = None
    tpi = tpis = None
    if pulled:
        tpi = t_stop
        cyc = int(math.floor(t_stop / st.period)) + 1
        tpis = float(st.rom.groups.seconds_from_nondim(t_stop))
    return SimulationResult(
        vac_v=st.vac, sigma_hz=st.sigma_hz, damped=damped, initial=init_bc, period=st.period,
        t=np.asarray(times), drive=bc[:, 0], drive_velocity=bc[:, 1], sense=bc[:, 2],
        sense_velocity=bc[:, 3], poincare=poincare,
        outcome="contact" if pulled else "bounded", pull_in_cycle=cyc, pull_in_time=tpi,
        pull_in_time_s=tpis, contact_axis=contact_axis, final_drive_amplitude=fa,
        final_sense_amplitude=fs, final_drive_dynamic_amplitude=fda,
        final_sense_dynamic_amplitude=fsa, attractor=att_idx, attractor_distance=att_d,
        attractors=atts, classification=classification, method=method, success=bool(ok),
        message=msg, seconds=time.perf_counter() - t_start, ac_squared=st.ac_squared)


