"""A forced response continued in an operating-point field: rate, DC voltages or Q.

At fixed forcing (σ [Hz] from the effective drive frequency at each parameter value, V_AC
[V]) the steady response — slow-flow steady states (perturbation) or periodic orbits of the
full ROM (shooting) — is continued by the one engine in the rotation rate [deg/s], the drive
or sense DC voltage [V] or the quality factor of both axes, with its stability and folds
(e.g. the drive amplitude against Ω up to the rotation instability, or the jump in V_DC).
The ROM at each value is the base ROM at that operating point (:mod:`.families`); both ends of
the range are checked first by :func:`beamgyro.rom.build.rom_at` (the one validity check).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from beamgyro.bifurcation.families import PARAMETERS, Family, canonical_parameter, family
from beamgyro.continuation import continue_branch
from beamgyro.device import DeviceError, check_number
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.rom.build import rom_at
from beamgyro.rom.response import ResponseBranch, ResponsePoint, ResponseResult, assess_validity

__all__ = ["OPERATING_PARAMETERS", "parameter_response"]

#: the parameters a response can be continued in
OPERATING_PARAMETERS = ("rate", "drive_dc", "sense_dc", "q")


def _rom_at_value(rom: Any, name: str, value: float, label: str) -> Any:
    field = PARAMETERS[name].field
    try:
        return rom_at(rom.device, OperatingPoint(**{field: value}),  # type: ignore[arg-type]
                      n_modes=(rom.n_drive, rom.n_sense))
    except DeviceError as exc:
        raise DeviceError(f"{label} = {value:g} ({PARAMETERS[name].key}): {exc}") from None


def _seeds(fam: Family, p0: float, sigma: float, vac: float) -> list[np.ndarray]:
    if fam.method == "perturbation":
        return fam.states(np.array([p0]))  # type: ignore[attr-defined]
    from beamgyro.shooting.orbits import start_orbit

    flow = fam.model(fam.values(np.array([p0])))
    flow.fixed = vac
    x0, _ = start_orbit(flow, sigma, fam.opts)  # type: ignore[attr-defined]
    return [] if x0 is None else [x0]


def _covered(branches: list[Any], u: np.ndarray, p: float, scale: float) -> bool:
    z = np.append(u, p / scale)
    for res in branches:
        Z = np.column_stack([res.u, res.parameter / scale])
        if np.min(np.linalg.norm(Z - z, axis=1)) < 1e-3:
            return True
    return False


def parameter_response(
    rom: Any,
    parameter: str,
    start: float,
    stop: float,
    *,
    sigma_hz: float = 0.0,
    vac: float | None = None,
    method: str = "shooting",
    max_steps: int = 600,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    **options: Any,
) -> ResponseResult:
    """The response at fixed (σ, V_AC) continued in ``parameter`` from ``start`` to ``stop``.

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM (its device's operating point gives the other fields).
    parameter : str
        "rate" [deg/s], "drive_dc" / "sense_dc" [V] or "q" (both axes), or an alias of
        :func:`~beamgyro.bifurcation.families.canonical_parameter`.
    start, stop : float
        The parameter range (either order), in the parameter's unit.
    sigma_hz : float, optional
        Detuning [Hz] from the effective drive frequency (at every parameter value).
    vac : float, optional
        AC drive amplitude [V] (default: the ROM's).
    method : {"shooting", "perturbation"}, optional
        "shooting" (full ROM) or "perturbation" (slow flow).
    max_steps : int, optional
        Continuation steps per branch.
    progress : callable, optional
        ``progress(step, value, u)`` after every point; KeyboardInterrupt returns the
        partial result.
    **options
        :class:`~beamgyro.shooting.ShootingOptions` fields (shooting).

    Returns
    -------
    ResponseResult
        ``kind="parameter-response"``, branches with ``parameter_name`` the parameter's key
        (``rate_deg_s``, ``drive_dc_v``, ``sense_dc_v``, ``quality_factor``), amplitudes
        [gap], stability, folds (jumps in the parameter), ``fixed`` the forcing. Shooting
        branches that reach the electrode end with a ``"contact"`` special point.
    """
    t0 = time.perf_counter()
    name = canonical_parameter(parameter, "parameter")
    if name not in OPERATING_PARAMETERS:
        raise DeviceError(f"parameter = {parameter!r}: must be one of "
                          f"{', '.join(OPERATING_PARAMETERS)} (σ and V_AC have their own "
                          "responses)")
    a = check_number("start", start)
    b = check_number("stop", stop)
    if a == b:
        raise DeviceError(f"stop = {stop!r}: must differ from start = {start!r}")
    sigma = check_number("sigma_hz", sigma_hz)
    rom_a = _rom_at_value(rom, name, a, "--from")
    rom_b = _rom_at_value(rom, name, b, "--to")
    v = check_number("vac", rom.drive_ac if vac is None else vac)
    if v < 0:
        raise DeviceError(f"vac = {v!r}: must be >= 0 V")
    from beamgyro.structure.validity import check_forcing_frequency

    check_forcing_frequency(rom_a, sigma, "--sigma")
    fam = family(rom_a, method, (name,), vac=v, sigma_hz=sigma, **options)
    if fam.method == "perturbation":  # state unit: the larger linear peak of the two ends
        other = family(rom_b, method, (name,), vac=v, sigma_hz=sigma)
        fam.U = max(fam.U, other.U)  # type: ignore[attr-defined]
    key = PARAMETERS[name].key
    lo, hi = min(a, b), max(a, b)
    scale = (hi - lo) / 4.0
    residual, jacobian = fam.one_parameter()
    results = []
    notes = []
    failures: list[str] = []
    interrupted = False
    try:
        seeds = _seeds(fam, a, sigma, v)
    except KeyboardInterrupt:
        seeds, interrupted = [], True
    offset = 0
    for u0 in seeds:
        if interrupted or _covered(results, u0, a, scale):
            continue

        def prog(step: int, p: float, u: np.ndarray, off: int = offset) -> None:
            if progress is not None:
                progress(off + step, p, u)

        fam.contacts = 0
        res = continue_branch(residual, u0, a, jacobian=jacobian, stability=fam.stability,
                              stability_kind=fam.stability_kind, ds=0.02, ds_min=1e-7,
                              ds_max=0.08, direction=1 if b > a else -1, p_min=lo, p_max=hi,
                              max_steps=max_steps, tol=1e-10, progress=prog,
                              parameter_scale=scale, detect_loops=False)
        offset += res.n_points
        if res.message == "interrupted":
            interrupted = True
        if res.n_points:
            results.append(res)
            notes.append(_note(res, fam))
        else:
            failures.append(res.message)
    return _assemble(fam, results, notes, key, sigma, v, interrupted, t0, bool(seeds),
                     failures)


def _note(res: Any, fam: Family) -> tuple[str, bool, bool]:
    """(message, success, contact) of one engine run."""
    if res.message == "interrupted":
        return "interrupted", False, False
    if not res.success and fam.contacts > 0:
        p = float(res.parameter[-1])
        return (f"contact / no equilibrium beyond {p:.8g} ({fam.last_contact})", True, True)
    return res.message, bool(res.success), False


def _assemble(fam: Family, results: list[Any], notes: list[tuple[str, bool, bool]], key: str,
              sigma: float, vac: float, interrupted: bool, t0: float, seeded: bool,
              failures: list[str]) -> ResponseResult:
    branches, folds, others = [], [], []
    for res, (_, _, hit) in zip(results, notes, strict=True):
        P = res.parameter[:, None]
        amp = fam.amplitude_arrays(res.u, P)
        mu = None
        if fam.stability_kind == "discrete" and res.eigenvalues:
            mu = np.array([float(np.max(np.abs(e))) for e in res.eigenvalues])
        branches.append(ResponseBranch(
            parameter_name=key, parameter=res.parameter.copy(),  # type: ignore[arg-type]
            drive_amplitude=amp["drive_max"], sense_amplitude=amp["sense_max"],
            drive_dynamic_amplitude=0.5 * (amp["drive_max"] - amp["drive_min"]),
            sense_dynamic_amplitude=0.5 * (amp["sense_max"] - amp["sense_min"]),
            stable=np.asarray(res.stable, bool), multipliers_abs_max=mu,
            extra={"state": res.u.copy()}))
        for sp in res.special_points:
            a = fam.amplitudes(sp.u, np.array([sp.parameter]))
            kind = "branch-point" if sp.kind == "stability" else sp.kind
            pt = ResponsePoint(key, float(sp.parameter), a["drive_max"], a["sense_max"],  # type: ignore[arg-type]
                               kind)
            (folds if sp.kind == "fold" else others).append(pt)
        if hit:
            others.append(ResponsePoint(key, float(res.parameter[-1]),  # type: ignore[arg-type]
                                        float(amp["drive_max"][-1]),
                                        float(amp["sense_max"][-1]), "contact"))
    ok = bool(branches) and all(n[1] for n in notes) and not interrupted
    if interrupted:
        msg = "interrupted"
    elif not seeded:
        msg = "no steady response found at the start value to continue from"
    elif not results:
        msg = "the continuation did not start: " + "; ".join(failures)
    else:
        msg = "; ".join(f"branch {i}: {n[0]}" for i, n in enumerate(notes))
    fixed = {"sigma_hz": sigma, "vac_v": vac}
    fixed |= {PARAMETERS[k].key: val for k, val in fam.base.items()
              if k not in ("sigma", "vac") and k not in fam.free}
    # the one validity check (body-edge contact, the multiple-scales amplitude bound)
    return assess_validity(ResponseResult("parameter-response", fam.method, branches,  # type: ignore[arg-type]
                                          folds, fixed, ok, msg, others,
                                          time.perf_counter() - t0),
                           fam.rom, weak_nonlinearity=fam.method == "perturbation")

