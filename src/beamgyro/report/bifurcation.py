"""Report section of the bifurcation capability: fold loci with cusps, the operating map.

Both fold loci of the device in the (σ, V_AC) plane — perturbation (slow flow) and
shooting (full ROM) — with their cusps, and the operating map built from the slow-flow steady
states and the loci (coarse grid; the basin-integrity contours are left to
``beamgyro operating-map --basin-grid``, seconds per point). Results are shared through
:func:`beamgyro._core.memo.memo`.
"""

from __future__ import annotations

from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import THESIS_CASES, ReportValues, report_values
from beamgyro.rom.build import rom_at

__all__ = ["ORDER", "ROWS", "SECTIONS", "bifurcation_rows", "bifurcation_section"]

ORDER = 58

def _shooting_locus(rom: object, seed: float, sigma_range: tuple[float, float],
                    vac_max: float, window: tuple[float, float]) -> object:
    """The shooting locus seeded by the shooting section's memoised response at ``seed`` V
    (``window``: its σ range; the upper fold runs on towards the static saddle at large
    negative σ, which the figure does not need)."""
    from beamgyro.bifurcation import fold_locus
    from beamgyro.shooting import frequency_response

    fr = memo(frequency_response, rom, seed, tuple(sigma_range), ac_squared=True)
    return fold_locus(rom, "shooting", vac_max=vac_max, seed=seed, seed_response=fr,
                      ds_max=0.2, p1_range=tuple(window))


def _loci(rom: object, values: ReportValues | None = None) -> dict:
    """Both fold loci of the report (memoised: shared by the section and the rows; None: the
    thesis' cases)."""
    from beamgyro.bifurcation import fold_locus

    if values is None or values.thesis:
        seed, rng = THESIS_CASES["vacs"][-1], THESIS_CASES["sigma_range"]
        vmax, window = THESIS_CASES["locus_vac_max"], THESIS_CASES["locus_window"]
        if values is not None:
            seed, vmax = values.vacs[-1], values.locus_vac_max
        pert = memo(fold_locus, rom, "perturbation", ds_max=0.15)
    else:
        seed, rng = values.vacs[-1], values.sigma_range
        vmax, window = values.locus_vac_max, values.locus_window
        # seeded at the report's largest V_AC (above this device's onset), not at the
        # default seed (twice the slow flow's cusp, which may lie beyond contact)
        pert = memo(fold_locus, rom, "perturbation", ds_max=0.15, seed=seed,
                    vac_max=2 * seed)
    return {"perturbation": pert,
            "shooting": memo(_shooting_locus, rom, seed, rng, vmax, window)}


def bifurcation_section(device: Device, values: ReportValues | None = None) -> Section:
    """Fold loci (both methods), cusps, timings and the operating map.

    Parameters
    ----------
    device : Device
        The device of the report.
    values : ReportValues, optional
        The report's operating values (the seed V_AC and σ window of the shooting locus;
        default: derived from ``device``).

    Returns
    -------
    Section
        The report section: fold-locus and cusp tables and the locus and operating-map figures.
    """
    from beamgyro import plots
    from beamgyro.bifurcation import operating_map

    values = values or report_values(device)
    rom = rom_at(device)
    loci = _loci(rom, values)
    rows = []
    for m, r in loci.items():
        if r.cusps:
            for c in r.cusps:
                rows.append([m, fmt(c.p1, 6), fmt(c.p2, 6), fmt(c.drive_max, 4),
                             str(r.n_points), f"{r.seconds:.2f}"])
        else:
            rows.append([m, "—", "—", "—", str(r.n_points), f"{r.seconds:.2f}"])
    omap = operating_map(rom, grid=25, loci=dict(loci), shooting=True)
    frac = omap.region_fractions()
    sec = Section("Fold loci, cusps and the operating map")
    sec.blocks.append(
        "The folds (jump points) of the frequency-response, continued in two parameters with "
        "the minimally augmented system on the one continuation engine "
        "(`beamgyro fold-locus`, docs/bifurcation.md). Below the cusp the response is "
        "single-valued; the perturbation cusp is the onset of multi-valuedness (thesis §4.6"
        + (", 0.43 V" if values.thesis else f"; this device: {values.onset_vac_v:.4g} V")
        + "). Shooting curves end where the orbit reaches the electrode.")
    sec.blocks.append(Table(["method", "cusp σ [Hz]", "cusp V_AC [V]", "max w_c at the cusp",
                             "points", "time [s]"], rows))
    sec.blocks.append(("fold_loci", plots.fold_locus(loci)))
    sec.blocks.append(
        "Operating map (`beamgyro operating-map`): regions of the (σ, V_AC) plane from all "
        "slow-flow steady states and the drive contact limit "
        f"w_c = {omap.contact_limit:.4g}: "
        + ", ".join(f"{k} {100 * v:.0f} %" for k, v in frac.items())
        + " of the window shown. 'escape': a safe response coexists with one beyond contact.")
    sec.blocks.append(("operating_map", plots.operating_map(omap)))
    return sec


def bifurcation_rows() -> list[ReproductionRow]:
    """§4.6: the onset of multi-valuedness as the cusp of each method's fold locus.

    Returns
    -------
    list of ReproductionRow
        One row per method (perturbation, shooting): the cusp voltage on the thesis device.
    """
    loci = _loci(rom_at(Device.thesis()))
    rows = []
    for m, r in loci.items():
        v = round(r.cusps[0].p2, 4) if r.cusps else float("nan")
        if m == "perturbation":
            why = ("the thesis tried 0.13, 0.43, 0.73, 1.03 V and calls 0.43 V the onset; the "
                   "cusp located on the two-parameter fold locus equals the slow flow's "
                   f"onset (row above) ({100 * (v / 0.43 - 1):+.2f} %)")
        else:
            why = ("the thesis' onset is a multiple-scales number; the full ROM (exact force) "
                   "softens more at 0.3 gap than the second-order slow flow, so its cusp is "
                   f"lower ({100 * (v / 0.43 - 1):+.1f} %; docs/bifurcation.md)")
        rows.append(ReproductionRow(
            "§4.6", f"onset of multi-valuedness: cusp of the {m} fold locus "
            "(V_w = 10.731 V, V_v = 3 V)", 0.43, v, "V", why))
    return rows


SECTIONS = [bifurcation_section]
ROWS = [bifurcation_rows]
