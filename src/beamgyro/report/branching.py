"""Report section of branch switching (issue 13): period-doubling of the force-response.

The shooting force-response at the report's last σ (:mod:`beamgyro.report.values`; the
thesis device: σ = −245 Hz, the thesis' Fig. 5.5 case, where it has a period-doubling near
contact) with branch switching: at a period-doubling the section switches to the period-2T
branch, continues it, and reports its own period-doubling (the start of a cascade) and where
it reaches contact. No reproduction row: the thesis reports no period-doubling (its chapter 5
locates cyclic folds only), so there is no thesis number to compare with.
"""

from __future__ import annotations

import time

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.report.base import Section, Table, contact_criterion, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at
from beamgyro.shooting import force_response
from beamgyro.statics import contact_limit

__all__ = ["ORDER", "ROWS", "SECTIONS", "branching_rows", "branching_section"]

ORDER = 57


def _switched(device: Device, sigma_hz: float, vac_max: float):  # -> ResponseResult
    # coarse steps on the period-1 branch (the report's time budget); the PD location is the
    # same to 1e-6 V as with the default steps. On the thesis device the branch is followed
    # past the body-edge contact (its centre criterion, contact_criterion): the PD lies there
    if contact_criterion(device) == "centre":
        return memo(force_response, rom_at(device), sigma_hz, vac_max, switch=True, ds=0.1,
                    ds_max=0.5, contact="centre", contact_threshold=0.99)
    return memo(force_response, rom_at(device), sigma_hz, vac_max, switch=True, ds=0.1,
                ds_max=0.5)


def branching_section(device: Device, values: ReportValues | None = None) -> Section:
    """Period-doubling of the force-response, the switched period-2T branch and its PD.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (σ and the V_AC end; default: derived).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    sigma = values.sigmas[-1]
    t0 = time.perf_counter()
    res = _switched(device, sigma, values.switch_vac_max)
    lim = contact_limit(device, "drive").center_deflection
    pds = [p for p in res.special_points if p.kind == "period-doubling"]
    rows = []
    for p in res.special_points:
        if p.kind in ("period-doubling", "branch-point", "neimark-sacker", "contact"):
            ratio = "—" if p.frequency_ratio is None else fmt(p.frequency_ratio, 5)
            rows.append([p.kind, f"{p.period_multiple}T", fmt(p.parameter, 6),
                         fmt(p.drive_amplitude, 5), ratio])
    branches = Table(["branch", "period", "V_AC range [V]", "points", "stable points"],
                     [[str(i), f"{b.period_multiple}T",
                       f"{b.parameter.min():.4f} – {b.parameter.max():.4f}",
                       str(b.parameter.size), str(int(b.stable.sum()))]
                      for i, b in enumerate(res.branches)])
    title = "Branch switching: period doubling"
    if not pds:
        where = (f"No period-doubling on the force-response up to V_AC = "
                 f"{values.switch_vac_max:g} V.")
    else:
        beyond = [p for p in pds if p.drive_amplitude > lim]
        first = min(pds, key=lambda p: p.parameter)
        if first in beyond:
            title += " near contact"
        where = (f"{len(pds)} period-doubling{'s' if len(pds) > 1 else ''}; the first at "
                 f"V_AC = {first.parameter:.4g} V, max w_c {first.drive_amplitude:.4g} gap"
                 + (f", beyond the physical limit of the drive electrode (w_c = {lim:.4g}), "
                    "close to dynamic pull-in" if first in beyond else
                    f", below the physical limit of the drive electrode (w_c = {lim:.4g})")
                 + ".")
    blocks: list = [
        f"Shooting force-response at σ = {sigma:g} Hz with branch switching "
        "(`beamgyro force-response --method shooting --switch`, docs/branch_switching.md): "
        "at a period-doubling (a Floquet multiplier through −1) the period-2T orbits are "
        "started along the eigenvector of −1 on the 2T map and continued with the same "
        "engine; their own period-doublings are reported (the cascade). The thesis reports "
        "no period-doubling (chapter 5 locates cyclic folds), so there is no reproduction "
        f"row. {where}",
        branches,
        Table(["special point", "on branch", "V_AC [V]", "max w_c", "θ/2π"], rows)
        if rows else "No special points (period-doubling, branch point, Neimark-Sacker, "
        "contact) on the branches.",
        ("switched_branches", plots.switched_branches(
            res, title=f"σ = {sigma:g} Hz: period-doubling and the period-2T branch")),
        f"{res.message.split('; branch 0')[0] if not res.success else ''}"
        f"Computed in {res.seconds:.2f} s (section {time.perf_counter() - t0:.2f} s).",
    ]
    return Section(title, blocks)


def branching_rows() -> list:
    """No reproduction rows: the thesis gives no period-doubling voltage (see the module doc).

    Returns
    -------
    list of ReproductionRow
        Empty: the thesis gives no period-doubling number.
    """
    return []


SECTIONS = [branching_section]
ROWS = [branching_rows]
