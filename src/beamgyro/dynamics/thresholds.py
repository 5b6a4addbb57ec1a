"""Thresholds: jumps between orbits, dynamic pull-in from an initial condition and under a DC step.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import DeviceError
from beamgyro.dynamics.attractors import PeriodicAttractor, _attractor_sets, _Setup, _setup
from beamgyro.dynamics.options import DynamicPullInOptions, ThresholdOptions, resolve
from beamgyro.dynamics.simulation import _check_int
from beamgyro.dynamics.system import (
    _BODY,
    _kernels,
    axis_oscillator,
    compiled_model,
    forcing_model,
    state_from_body_center,
)
from beamgyro.numerics import status as istatus
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.structure.groups import check_axis


# ---------------------------------------------------------------------------------------------
# thresholds (jumps between orbits, dynamic pull-in from an initial condition)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class ThresholdResult(Result):
    """Initial-velocity threshold between two outcomes, found by bisection.

    ``value`` separates ``outcome_below`` (at ``bracket[0]``) from ``outcome_above``
    (at ``bracket[1]``) to ``tolerance``; outcomes are "contact" (pull-in) or "attractor k".

    Attributes
    ----------
    component : name of the bisected body-centre component ("w_c", "w_c_dot", "v_c" or
        "v_c_dot").
    value : the threshold (NaN when none was found) [gap fraction or nondimensional velocity].
    bracket : final (lower, upper) bracket.
    outcome_below, outcome_above : outcomes at the lower and upper ends ("contact",
        "attractor k" or "undecided").
    tolerance : bisection tolerance.
    evaluations : number of runs.
    success, message : False with the reason when the outcome does not change in the bracket or
        a third outcome appears; True and "ok" otherwise.
    """

    component: str
    value: float
    bracket: tuple[float, float]
    outcome_below: str
    outcome_above: str
    tolerance: float
    evaluations: int
    success: bool
    message: str

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return dataclasses.asdict(self)

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: threshold and bracket (``bound`` lower/upper); outcomes in attrs.

        Components are body-centre values: gap fractions or nondimensional velocities."""
        from beamgyro._core.serialize import dataset, label, var

        return dataset(
            {"value": var((), self.value, "1", f"threshold of {self.component}"),
             "bracket": var("bound", self.bracket, "1", "final bisection bracket"),
             "tolerance": var((), self.tolerance, "1", "bisection tolerance")},
            coords={"bound": label("bound", ("lower", "upper"), "bracket end")},
            attrs={"component": self.component, "outcome_below": self.outcome_below,
                   "outcome_above": self.outcome_above, "evaluations": self.evaluations,
                   "success": self.success, "message": self.message})


def _outcome(st: _Setup, x0: np.ndarray, cycles: int, atts: Sequence[PeriodicAttractor],
             radius: float) -> str:
    k = _kernels()
    att_states = (np.ascontiguousarray(np.array([a.state for a in atts])) if atts
                  else np.zeros((0, x0.size)))
    lab, _, _, final, _, near, _, _ = k.basin_batch(
        x0[None, :].copy(), 0.0, st.period, cycles, st.model, 1e-10, 1e-13, 10**8, att_states,
        st.scale, radius, 3, 0.0, 1)
    if lab[0] == -1:
        return "contact"
    if lab[0] >= 0:
        return f"attractor {lab[0]}"
    return "undecided"


def threshold_velocity(rom: ReducedOrderModel, vac: float | None, sigma_hz: float,
                       initial: Sequence[float], bracket: tuple[float, float], *,
                       component: int = 1, damped: bool = True,
                       attractors: Sequence[PeriodicAttractor] | None = None,
                       ac_squared: bool = True, options: ThresholdOptions | None = None,
                       cycles: int | None = None, tol: float | None = None,
                       step: float | None = None,
                       contact: Literal["edge", "centre"] | None = None) -> ThresholdResult:
    """First change of outcome of one initial body-centre component (default ẇ_c(0)).

    The other components are ``initial``. The outcome of a run is contact (pull-in) or capture by an
    attractor (compiled runs of up to ``cycles`` periods; "undecided" counts as an outcome).
    With ``step`` the bracket is first scanned upward from ``bracket[0]`` in steps of
    ``step`` to the first change (basin boundaries near pull-in are finely interleaved);
    the change is then bisected to ``tol``. ``options`` (:class:`ThresholdOptions`) holds
    ``cycles``, ``tol`` and ``step``; the keywords override it.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    vac : float or None
        AC drive amplitude V_AC [V] (None: the model's).
    sigma_hz : float
        Detuning σ [Hz] from the drive frequency.
    initial : sequence of float
        Body-centre initial condition (w_c, ẇ_c, v_c, v̇_c); the ``component`` entry is varied.
    bracket : tuple of float
        Increasing (lower, upper) values of the component.
    component : int, optional
        Index 0..3 of the varied component (default 1: ẇ_c).
    damped : bool, optional
        False: the undamped model.
    attractors : sequence of PeriodicAttractor, optional
        Attractors that capture runs (default: :func:`find_attractors`).
    ac_squared : bool, optional
        Keep the V_AC² cos² term of V_w² (the exact model).
    options : ThresholdOptions, optional
        Method options (defaults when None).
    cycles : int, optional
        Overrides ``options.cycles``.
    tol : float, optional
        Overrides ``options.tol``.
    step : float, optional
        Overrides ``options.step``.
    contact : {"edge", "centre"}, optional
        Overrides ``options.contact`` (the contact point of the outcome "contact").

    Returns
    -------
    ThresholdResult
        The threshold, its final bracket and the outcomes on either side.
    """
    opts = resolve(ThresholdOptions, options, cycles=cycles, tol=tol, step=step,
                   contact=contact)
    cycles, tol, step = opts.cycles, opts.tol, opts.step
    st = _setup(rom, vac, sigma_hz, damped, ac_squared, opts.contact)
    component = _check_int("component", component, 0)
    if component > 3:
        raise ValueError(f"component = {component}: must be 0..3 (w_c, ẇ_c, v_c, v̇_c)")
    atts, radius = _attractor_sets(st, attractors)
    init = [float(v) for v in initial]

    def run(val: float) -> str:
        ic = list(init)
        ic[component] = val
        return _outcome(st, state_from_body_center(st.rom, ic), cycles, atts, radius)

    a, b = float(bracket[0]), float(bracket[1])
    if not a < b:
        raise ValueError(f"bracket = {bracket}: must be increasing")
    oa = run(a)
    n = 1
    name = _BODY[component]
    if step is not None:
        if not step > 0:
            raise ValueError(f"step = {step!r}: must be > 0")
        x = a
        while True:
            x_next = min(x + step, b)
            o = run(x_next)
            n += 1
            if o != oa:
                a, b, ob = x, x_next, o
                break
            x = x_next
            if x >= b:
                return ThresholdResult(name, float("nan"), (float(bracket[0]), b), oa, oa,
                                       tol, n, False, f"outcome {oa!r} throughout the bracket")
    else:
        ob = run(b)
        n += 1
        if oa == ob:
            return ThresholdResult(name, float("nan"), (a, b), oa, ob, tol, n, False,
                                   f"no change of outcome in the bracket ({oa})")
    while b - a > tol:
        mid = 0.5 * (a + b)
        om = run(mid)
        n += 1
        if om == oa:
            a = mid
        elif om == ob:
            b = mid
        else:
            return ThresholdResult(name, mid, (a, b), oa, ob, tol, n, False,
                                   f"third outcome {om!r} at {mid:.8g}")
    return ThresholdResult(name, 0.5 * (a + b), (a, b), oa, ob, tol, n, True, "ok")


# ---------------------------------------------------------------------------------------------
# dynamic pull-in under a DC step
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class DynamicPullInResult(Result):
    """Smallest DC step voltage [V] on ``axis`` that reaches contact (from rest, undeflected).

    ``static_pull_in_v`` is the static pull-in of the same model (:func:`beamgyro.statics.pull_in`
    with ``method="single-mode"``, or ``"galerkin"`` with the model's N modes, at the model's
    rotation rate) and ``ratio`` their quotient: sqrt(27/32) ≈ 0.918559 for the undamped
    parallel-plate oscillator.

    Attributes
    ----------
    axis, damped : the inputs.
    voltage_v : dynamic pull-in voltage [V] (NaN when not bracketed).
    static_pull_in_v : static pull-in voltage of the same model [V].
    ratio : voltage_v / static_pull_in_v.
    tolerance_v : final bisection bracket width [V].
    contact_time : nondimensional time of contact at the upper end of the final bracket.
    success, message : False when the pull-in could not be bracketed in
        [0.5, 1.001] × static_pull_in_v; True and "ok" otherwise.
    """

    axis: str
    damped: bool
    voltage_v: float
    static_pull_in_v: float
    ratio: float
    tolerance_v: float
    contact_time: float
    success: bool
    message: str

    def to_dict(self) -> dict:
        """The ``beamgyro dynamic-pull-in --json`` shape."""
        return dataclasses.asdict(self)

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the dynamic and static pull-in voltages (0-d variables)."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"voltage_v": var((), self.voltage_v, "V", "dynamic pull-in DC step voltage"),
             "static_pull_in_v": var((), self.static_pull_in_v, "V",
                                     "static pull-in voltage of the same model"),
             "ratio": var((), self.ratio, "1", "dynamic / static pull-in voltage"),
             "tolerance_v": var((), self.tolerance_v, "V", "bisection tolerance"),
             "contact_time": var((), self.contact_time, "1",
                                 "nondimensional time of contact just above the threshold")},
            attrs={"axis": self.axis, "damped": self.damped, "success": self.success,
                   "message": self.message})


def dynamic_pull_in(rom: ReducedOrderModel, axis: str = "drive", *, damped: bool = True,
                    options: DynamicPullInOptions | None = None, rel_tol: float | None = None,
                    max_periods: float | None = None,
                    contact: Literal["edge", "centre"] | None = None) -> DynamicPullInResult:
    """Dynamic pull-in under a DC step on ``axis`` (other axis at its static equilibrium).

    The axis starts undeflected at rest (s = 0, ṡ = 0) and its DC voltage steps to V at
    t̂ = 0 (no AC). Bisection on V for contact within ``max_periods`` natural periods, with the
    full ROM integrated by the compiled DOP853 (damped unless ``damped=False``).
    ``options`` (:class:`DynamicPullInOptions`) holds ``rel_tol`` and ``max_periods``; the
    keywords override it.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    axis : {"drive", "sense"}, optional
        The stepped axis.
    damped : bool, optional
        False: the undamped model.
    options : DynamicPullInOptions, optional
        Method options (defaults when None).
    rel_tol : float, optional
        Overrides ``options.rel_tol``.
    max_periods : float, optional
        Overrides ``options.max_periods``.
    contact : {"edge", "centre"}, optional
        Overrides ``options.contact``: contact is the body's far edge (default) or its centre
        reaching the gap (:mod:`beamgyro.structure.contact`).

    Returns
    -------
    DynamicPullInResult
        The dynamic pull-in voltage beside the static one.
    """
    from beamgyro.statics import pull_in

    opts = resolve(DynamicPullInOptions, options, rel_tol=rel_tol, max_periods=max_periods,
                   contact=contact)
    rel_tol, max_periods = opts.rel_tol, opts.max_periods

    axis = check_axis(axis)
    rom = forcing_model(rom, 0.0, damped)
    n, nd = rom.n_dof, rom.n_drive
    other = "sense" if axis == "drive" else "drive"
    x0 = np.zeros(2 * n)
    osc_o = axis_oscillator(rom, other)
    if n == 2:  # one mode per axis: the single-mode statics
        static = pull_in(rom.device, axis, method="single-mode", groups=rom.groups,
                         rate_rad_s=rom.device.operation.rotation_rate).voltage_v
        eq = osc_o.equilibria()
        if len(eq) < 1:
            raise DeviceError(f"{other} DC voltage = {osc_o.voltage:g} V: beyond static pull-in")
        if other == "sense":
            x0[nd] = eq[0] / rom.chi[0]
        else:
            x0[0] = eq[0] / rom.gamma[0]
    else:  # N modes: the N-mode (Galerkin) static pull-in and equilibrium of the other axis
        modes = rom.n_drive if axis == "drive" else rom.n_sense
        static = pull_in(rom.device, axis, method="galerkin", groups=rom.groups,
                         n_modes=modes, rate_rad_s=rom.device.operation.rotation_rate).voltage_v
        unloaded = rom.with_operation(**{f"{axis}_dc": 0.0})
        s_o = unloaded.static_equilibrium()  # DeviceError beyond the other axis' pull-in
        block = slice(nd, n) if other == "sense" else slice(0, nd)
        x0[block] = s_o[block]
    osc = axis_oscillator(rom, axis)
    t_end = max_periods * 2 * math.pi * math.sqrt(osc.mass / osc.stiffness)
    k = _kernels()

    def contact(volts: float) -> tuple[bool, float]:
        # check=False on purpose: the bisection brackets the dynamic pull-in between half and
        # 1.001 times the ROM's own static pull-in, which lies above the exact structure's
        # (the validity check's bound); a step to such a voltage is the question asked (does
        # the motion reach the gap?), not an operating point the analysis starts from
        r = forcing_model(rom.with_operation(check=False, **{f"{axis}_dc": volts}), None,
                          damped)
        model = compiled_model(r, 0.0, contact=opts.contact)
        _, status, t_stop = k.advance_batch(x0[None, :].copy(), 0.0, t_end, model, 1e-11,
                                            1e-14, 10**8)
        return istatus.is_contact(status[0]), float(t_stop[0])

    lo, hi = 0.5 * static, 1.001 * static
    c_lo, _ = contact(lo)
    c_hi, t_hi = contact(hi)
    if c_lo or not c_hi:
        return DynamicPullInResult(axis, damped, float("nan"), static, float("nan"), 0.0,
                                   float("nan"), False, "could not bracket the dynamic pull-in")
    while hi - lo > rel_tol * static:
        mid = 0.5 * (lo + hi)
        c, t_c = contact(mid)
        if c:
            hi, t_hi = mid, t_c
        else:
            lo = mid
    v = 0.5 * (lo + hi)
    return DynamicPullInResult(axis, damped, v, static, v / static, hi - lo, t_hi, True, "ok")
