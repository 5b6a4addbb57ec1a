"""MTN curves against V_AC and the summary the CLI prints (Figs. 6.2-6.3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import check_number
from beamgyro.noise.labels import to_dataset
from beamgyro.noise.linear import DEFAULT_TEMPERATURE_K, _jsonable, linear_mtn
from beamgyro.noise.nonlinear import (
    _perturbation,
    _slow_flows,
    nonlinear_mtn,
    periodic_orbit_noise,
    single_valued_vac_max,
)


class NoiseSummary(Result, dict):
    """The result of :func:`noise_summary`: the ``beamgyro noise --json`` dictionary.

    A dict, JSON-ready, with :meth:`to_dict` and :meth:`to_xarray` (and the short repr,
    ``to_json`` and ``save`` of :class:`~beamgyro._core.result.Result`; equality stays a
    dict's).
    """

    def to_dict(self) -> dict:
        """The JSON dictionary (a plain copy)."""
        return _jsonable(dict(self))

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset (units in each variable's ``attrs["units"]``, netCDF-safe)."""
        return to_dataset(self, title="mechanical-thermal noise summary (beamgyro noise)")


# =============================================================================================
# curves and summaries (Figs. 6.2-6.3, CLI)
# =============================================================================================
@dataclass(frozen=True, eq=False, repr=False)
class MTNCurve(Result):
    """MTNΩ vs V_AC (Figs. 6.2-6.3): linear and nonlinear, physical and thesis conventions.

    Attributes
    ----------
    vac_v : AC amplitudes [V].
    linear_deg_s, nonlinear_deg_s : physical MTNΩ [°/s] (NaN where not computed).
    linear_thesis_deg_s, nonlinear_thesis_deg_s : thesis convention [°/s].
    vac_single_valued_max_v : onset of multi-valuedness [V] (NaN if unknown).
    label : operating-point label.
    message : notes ("ok" when there are none).
    """

    vac_v: np.ndarray
    linear_deg_s: np.ndarray
    nonlinear_deg_s: np.ndarray
    linear_thesis_deg_s: np.ndarray
    nonlinear_thesis_deg_s: np.ndarray
    vac_single_valued_max_v: float
    label: str
    message: str

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: the four MTNΩ curves along ``vac`` [V]."""
        arrays = ("linear_deg_s", "nonlinear_deg_s", "linear_thesis_deg_s",
                  "nonlinear_thesis_deg_s")
        return to_dataset(self.__dict__, dims=dict.fromkeys(arrays, "vac"),
                          coords={"vac": "vac_v"}, title="MTN vs V_AC (Figs. 6.2-6.3)")


def mtn_vs_vac(rom: Any, vac_v: Sequence[float] | np.ndarray | None = None, *,
               points: int = 12, vac_max_v: float | None = None, nonlinear: bool = True,
               sigma_hz: float = 0.0, temperature_k: float = DEFAULT_TEMPERATURE_K,
               bandwidth_hz: float | None = None, label: str = "") -> MTNCurve:
    """MTNΩ vs V_AC up to the onset of multi-valuedness (Figs. 6.2-6.3 kind).

    ``vac_v`` explicit, or ``points`` values in (0, V_max] with V_max = ``vac_max_v`` or the
    onset of multi-valuedness (:func:`single_valued_vac_max`; 1 V when unknown).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    vac_v : sequence of float or ndarray, optional
        AC amplitudes [V] (default: ``points`` values up to V_max).
    points : int, optional
        Number of V_AC values when ``vac_v`` is not given.
    vac_max_v : float, optional
        Largest V_AC [V] (default: the onset of multi-valuedness).
    nonlinear : bool, optional
        Also compute the nonlinear (slow-flow) MTNΩ (one mode per axis only; NaN otherwise);
        without ``vac_v`` and ``vac_max_v`` it also sets V_max to the onset of
        multi-valuedness.
    sigma_hz : float, optional
        Excitation detuning from the effective drive frequency f_q [Hz].
    temperature_k : float, optional
        T [K] (default 298.15 K).
    bandwidth_hz : float, optional
        Noise bandwidth around the carrier [Hz] (default f_S0/Q_S, eq. 4.53).
    label : str, optional
        Curve label (default: the device name).

    Returns
    -------
    MTNCurve
        Linear and nonlinear MTNΩ [°/s] at each V_AC, physical and thesis conventions.
    """
    notes: list[str] = []
    vmax = math.nan
    if vac_v is None:
        if vac_max_v is None and nonlinear:
            vmax, note = single_valued_vac_max(rom)
            if not math.isfinite(vmax):
                notes.append(note)
        elif vac_max_v is not None:
            vmax = check_number("vac_max_v", vac_max_v, positive=True)
        top = vmax if math.isfinite(vmax) else (vac_max_v or 1.0)
        vac = np.linspace(top / points, top, points)
    else:
        vac = np.asarray(vac_v, dtype=float)
    lin = [linear_mtn(rom, vac_v=float(v), sigma_hz=sigma_hz, temperature_k=temperature_k,
                      bandwidth_hz=bandwidth_hz) for v in vac]
    nl_phys = np.full(vac.size, np.nan)
    nl_th = np.full(vac.size, np.nan)
    pert = _perturbation() if nonlinear else None
    if pert is not None and rom.n_drive == 1 and rom.n_sense == 1:
        flows = _slow_flows(pert, rom, float(vac[-1]), "taylor")  # V_AC is passed per call
        for i, v in enumerate(vac):
            res = nonlinear_mtn(rom, vac_v=float(v), sigma_hz=sigma_hz,
                                temperature_k=temperature_k, bandwidth_hz=bandwidth_hz,
                                _flows=flows)
            nl_phys[i], nl_th[i] = res.mtn_deg_s, res.mtn_thesis_deg_s
    return MTNCurve(vac, np.array([r.mtn_deg_s for r in lin]), nl_phys,
                    np.array([r.mtn_thesis_deg_s for r in lin]), nl_th, vmax,
                    label or rom.device.name, "; ".join(notes) or "ok")


def contact_problem(rom: Any, drive_amplitude: float | None, what: str) -> str | None:
    """Why a drive motion of ``drive_amplitude`` is outside the model's validity, or None.

    It is outside when the static centre deflection plus the amplitude reaches the physical
    contact limit (:func:`beamgyro.statics.contact_limit`; the tip strikes the electrode,
    thesis 3.2.1).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (its device and rotation rate).
    drive_amplitude : float or None
        Drive amplitude abs(w_c) [gap fraction] about the static equilibrium (None or NaN: no
        check).
    what : str
        Name of the analysis, the start of the message (e.g. ``"linear"``).

    Returns
    -------
    str or None
        The reason, or None when the motion stays below the contact limit.
    """
    from beamgyro.statics import contact_limit, static_deflection

    if drive_amplitude is None or not math.isfinite(drive_amplitude):
        return None
    dev = rom.device
    rate = dev.operation.rotation_rate_deg_s
    lim = contact_limit(dev, "drive", rate).center_deflection
    static = static_deflection(dev, "drive", rate_deg_s=rate).center_deflection
    if static + abs(drive_amplitude) < lim:
        return None
    return (f"{what} drive amplitude {abs(drive_amplitude):.4g} gap (about the static "
            f"deflection {static:.4g}) reaches the contact limit w_c = {lim:.4g}: the "
            "structure would strike the electrode; these noise figures are outside the "
            "model's validity")


def noise_summary(rom: Any, *, vac_v: float | None = None, sigma_hz: float = 0.0,
                  temperature_k: float = DEFAULT_TEMPERATURE_K,
                  bandwidth_hz: float | None = None, nonlinear: bool = True) -> NoiseSummary:
    """The ``beamgyro noise --json`` dictionary (linear, nonlinear, ARW, V_AC bound).

    ``arw_deg_per_sqrt_h`` is the linear analysis' ARW (linearisation about the static
    equilibrium, first harmonic of the AC force); ``arw_nonlinear_deg_per_sqrt_h`` the ARW of
    the full nonlinear ROM, linearised about its periodic orbit (:func:`periodic_orbit_noise`:
    what ``simulate_noise(model="nonlinear")`` realises); ``arw_nonlinear_slow_flow_deg_per_
    sqrt_h`` the one implied by the thesis' slow-flow MTNΩ (``mtn_nonlinear_deg_s``, §6.4),
    a few % high near the onset of multi-valuedness (docs/errata_noise.md).

    ``success`` is False (and ``message`` says why) when the drive motion of the linear
    analysis, or the periodic orbit of the nonlinear one, reaches the electrode
    (:func:`contact_problem`): the figures are then outside the model's validity.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    vac_v : float, optional
        AC amplitude [V] (default: the ROM's).
    sigma_hz : float, optional
        Excitation detuning from the effective drive frequency f_q [Hz].
    temperature_k : float, optional
        T [K] (default 298.15 K).
    bandwidth_hz : float, optional
        Noise bandwidth around the carrier [Hz] (default f_S0/Q_S, eq. 4.53).
    nonlinear : bool, optional
        Also run the nonlinear analyses (slow flow, periodic orbit, onset of
        multi-valuedness); False leaves their keys None.

    Returns
    -------
    NoiseSummary
        The JSON-ready dictionary.
    """
    lin = linear_mtn(rom, vac_v=vac_v, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     bandwidth_hz=bandwidth_hz)
    messages = [] if lin.success else [lin.message]
    problems = [p for p in [contact_problem(rom, lin.drive_amplitude, "linear")] if p]
    nl_val = nl_th = vmax = arw_sf = None
    arw_orb = mtn_orb = drive_orb = None
    if nonlinear:
        nl = nonlinear_mtn(rom, vac_v=lin.vac_v, sigma_hz=sigma_hz,
                           temperature_k=temperature_k, bandwidth_hz=bandwidth_hz)
        if nl.success:
            nl_val, nl_th, arw_sf = nl.mtn_deg_s, nl.mtn_thesis_deg_s, nl.arw_deg_per_sqrt_h
        if nl.message != "ok":
            messages.append(f"nonlinear: {nl.message}")
        orb = periodic_orbit_noise(rom, vac_v=lin.vac_v, sigma_hz=sigma_hz,
                                   temperature_k=temperature_k, bandwidth_hz=bandwidth_hz)
        if orb.success:
            arw_orb, mtn_orb = orb.arw_deg_per_sqrt_h, orb.mtn_deg_s
            drive_orb = orb.drive_amplitude
        if orb.message != "ok":
            messages.append(f"nonlinear (periodic orbit): {orb.message}")
        if orb.outcome == "contact" or "contact" in orb.message:
            problems.append("the periodic orbit reaches the electrode (contact)")
        vm, note = single_valued_vac_max(rom)
        vmax = vm if math.isfinite(vm) else None
        if note != "ok":
            messages.append(note)
    else:
        messages.append("nonlinear analysis skipped (--no-nonlinear)")
    return NoiseSummary(_jsonable({
        "mtn_linear_deg_s": lin.mtn_deg_s,
        "mtn_nonlinear_deg_s": nl_val,
        "rate_noise_density_deg_s_per_sqrt_hz": lin.rate_noise_density_deg_s_per_sqrt_hz,
        "arw_deg_per_sqrt_h": lin.arw_deg_per_sqrt_h,
        "arw_nonlinear_deg_per_sqrt_h": arw_orb,
        "arw_nonlinear_slow_flow_deg_per_sqrt_h": arw_sf,
        "mtn_nonlinear_periodic_orbit_deg_s": mtn_orb,
        "drive_amplitude_nonlinear": drive_orb,
        "vac_single_valued_max_v": vmax,
        "convention": "physical (fluctuation-dissipation at the body centre)",
        "mtn_linear_thesis_convention_deg_s": lin.mtn_thesis_deg_s,
        "mtn_nonlinear_thesis_convention_deg_s": nl_th,
        "thesis_factor": lin.thesis_factor,
        "mtn_closed_form_deg_s": lin.mtn_closed_form_deg_s,
        "vac_v": lin.vac_v,
        "sigma_hz": lin.sigma_hz,
        "excitation_hz": lin.excitation_hz,
        "temperature_k": lin.temperature_k,
        "bandwidth_hz": lin.bandwidth_hz,
        "drive_amplitude": lin.drive_amplitude,
        "drive_phase_rad": lin.drive_phase_rad,
        "noise_force_rms_n": lin.noise_force_rms_n,
        "coriolis_force_n_per_deg_s": lin.coriolis_force_n_per_deg_s,
        "sense_time_constant_s": lin.sense_time_constant_s,
        "success": not problems and lin.success,
        "message": "; ".join(problems + messages) or "ok",
    }))
