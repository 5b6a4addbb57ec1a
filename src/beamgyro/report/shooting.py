"""Report sections and reproduction rows of the shooting capability (thesis chapter 5).

Figures 5.1-5.7 kinds: shooting frequency-responses compared with the perturbation solution
(or, for ROMs with more than one mode per axis, where the slow flow does not apply, with the
linear forced response of the ROM's linearisation, said so in the text), the force-response and
the steady-state orbits with their Floquet multipliers, at the report's V_AC and σ
(:mod:`beamgyro.report.values`; the thesis device: σ = −245 Hz, orbits at 0 and −190 Hz).
Reproduction rows: the chapter-5 turning point, cyclic fold and jump numbers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device, DeviceError
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.report.base import ReproductionRow, Section, Table, fmt
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.rom.response import ResponseBranch, ResponseResult
from beamgyro.shooting import force_response, frequency_response, linear_orbit, periodic_orbits
from beamgyro.statics import contact_limit

__all__ = ["ORDER", "ROWS", "SECTIONS", "shooting_rows", "shooting_section"]

ORDER = 50

_RANGE = (-300.0, 200.0)
_RANGE_DC = (-350.0, 150.0)


def _perturbation() -> Any:
    """The multiple-scales module (the reference method of Figs. 5.1-5.5)."""
    from beamgyro import perturbation

    return perturbation


def _linear_branch(rom: ReducedOrderModel, vac: float, lo: float, hi: float,
                   points: int = 161) -> ResponseBranch:
    """Linear forced response of the ROM's linearisation (small-V_AC reference)."""
    sig = np.linspace(lo, hi, points)
    d = np.empty(points)
    s = np.empty(points)
    nd = rom.n_drive
    for i, sg in enumerate(sig):
        _, s0, amp = linear_orbit(rom, float(sg), vac)
        d[i] = abs(rom.gamma @ amp[:nd])
        s[i] = abs(rom.chi @ amp[nd:])
    wc0, vc0 = rom.center_deflections(rom.static_equilibrium_cached)
    return ResponseBranch("sigma_hz", sig, wc0 + d, vc0 + s, d, s, np.ones(points, bool))


def _reference(rom: ReducedOrderModel, vac: float, lo: float, hi: float,
               ) -> tuple[ResponseResult | ResponseBranch | None, str]:
    pert = _perturbation()
    try:
        return memo(pert.frequency_response, rom, vac=vac, sigma_hz=(lo, hi)), "perturbation"
    except DeviceError:  # the slow flow is single-mode: use the linear reference instead
        return _linear_branch(rom, vac, lo, hi), "linearised"


def _saddle(rom: ReducedOrderModel) -> float:
    """Centre deflection of the single-mode static saddle at the drive DC (w(1−w)² = cβV²)."""
    k = float(rom.rate_stiffness()[0, 0])
    g = float(rom.gamma[0])
    c = g * g * float(rom.coefficients["beta_drive"]) * rom.drive_dc**2 / k
    roots = np.roots([1.0, -2.0, 1.0, -c])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and 1 / 3 < r.real < 1)
    return real[0] if real else math.nan


def _dc_range(device: Device, point: OperatingPoint, values: ReportValues
              ) -> tuple[float, float]:
    """σ window [Hz] of the equal-DC responses: the thesis' for the thesis device, else the
    slow flow's default window (which holds the shifted sense resonance) at the largest V_AC."""
    if values.thesis:
        return _RANGE_DC
    pert = _perturbation()
    try:
        lo, hi = pert.default_sigma_range(rom_at(device, point), values.vac_top)
    except DeviceError:
        return values.sigma_range
    return round(lo, 1), round(hi, 1)


def _fr(rom: ReducedOrderModel, vac: float, lo: float, hi: float, ac_squared: bool = True
        ) -> ResponseResult:
    """The shooting frequency-response, computed once (shared by sections and rows)."""
    return memo(frequency_response, rom, vac, (lo, hi), ac_squared=ac_squared)


def _family(device: Device, cases: dict[str, tuple[float, OperatingPoint]], lo: float,
            hi: float) -> tuple[dict, dict, str]:
    results, refs, kind = {}, {}, "linearised"
    for label, (vac, point) in cases.items():
        rom = rom_at(device, point)
        results[label] = _fr(rom, vac, lo, hi)
        ref, kind = _reference(rom, vac, lo, hi)
        refs[label] = ref
    return results, refs, kind


def _ref_note(kind: str) -> str:
    if kind == "perturbation":
        return ("Circles: the perturbation (multiple-scales) solution, "
                "`beamgyro.perturbation.frequency_response`.")
    return ("Circles: the linear forced response of the ROM's linearisation about the static "
            "equilibrium (the small-V_AC limit of both methods) — the perturbation module was not "
            "available when this report was built, so it stands in for the multiple-scales "
            "solution.")


def _fold_table(results: dict[str, ResponseResult]) -> Table:
    rows = []
    for label, res in results.items():
        peak = max((float(np.nanmax(b.drive_amplitude)) for b in res.branches), default=math.nan)
        folds = "; ".join(f"{f.parameter:.2f} Hz @ {f.drive_amplitude:.4f}" for f in res.folds)
        other = "; ".join(f"{p.kind} {p.parameter:.2f}" for p in res.special_points)
        rows.append([label, fmt(peak, 4), folds or "—", other or "—",
                     str(res.n_points), f"{res.seconds:.2f}"])
    return Table(["case", "max w_c on the branch", "cyclic folds (σ, w_c)", "other points",
                  "points", "time [s]"], rows)


def _peak(obj: ResponseResult | ResponseBranch) -> tuple[float, float]:
    brs = obj.branches if isinstance(obj, ResponseResult) else [obj]
    best = (math.nan, -math.inf)
    for b in brs:
        a = np.asarray(b.drive_amplitude, dtype=float)
        ok = np.asarray(b.stable, dtype=bool) & np.isfinite(a)
        if np.any(ok):
            i = int(np.argmax(np.where(ok, a, -np.inf)))
            if a[i] > best[1]:
                best = (float(b.parameter[i]), float(a[i]))
    return best


def _compare_table(results: dict[str, ResponseResult], refs: dict, kind: str) -> Table:
    rows = []
    for label, res in results.items():
        (s1, a1), (s2, a2) = _peak(res), _peak(refs[label])
        rows.append([label, f"{a1:.4f} at {s1:.1f} Hz", f"{a2:.4f} at {s2:.1f} Hz",
                     f"{100 * (a2 - a1) / a1:+.2f} %"])
    return Table(["case", "shooting: largest stable w_c", f"{kind}: largest stable w_c",
                  "difference"], rows)


def shooting_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 5.1-5.7 kinds: shooting vs reference responses, force-response, orbits.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (V_AC, σ, rates, DC voltages; default: derived).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    vacs = values.vacs
    lo, hi = values.sigma_range
    op = device.operation
    lim = contact_limit(device, "drive").center_deflection
    rom = rom_at(device)
    hl = {"physical limit": lim, "static saddle": _saddle(rom)}
    blocks: list = [
        "Periodic orbits of the full single-mode ROM (exact electrostatic force with its V_AC² "
        "and Ω² terms) by shooting on P(x) = Φ_T(x) − x (eq. 1.6) with the variational "
        "equations (compiled, 8th-order fixed-step Runge-Kutta in the forcing phase), "
        "continued in σ and V_AC with the one continuation engine; stability from the Floquet "
        "multipliers (eigenvalues of the monodromy matrix). Solid black: stable; dashed red: "
        "unstable; ×: cyclic folds (a multiplier through +1). Amplitudes are max w_c, v_c over "
        "the period (static part included). σ is in Hz (the thesis prints \"kHz\").",
    ]
    # Fig 5.1: matched frequencies
    cases = {f"V_AC = {v:g} V": (v, OperatingPoint()) for v in vacs}
    res51, ref51, kind = _family(device, cases, lo, hi)
    blocks += [
        f"**Fig. 5.1 kind** — V_w = {op.drive_dc:g} V, V_v = {op.sense_dc:g} V, "
        f"Ω = {op.rotation_rate_deg_s:g} °/s, Q = {op.quality_factor_drive:g}. "
        + _ref_note(kind),
        ("fig5_1_frequency_response_shooting",
         plots.shooting_response(res51, ref51, reference_label=kind, hlines=hl)),
        _fold_table(res51),
        _compare_table(res51, ref51, kind),
    ]
    # Fig 5.2: increasing rate
    cases = {f"Ω = {r:g} °/s": (vacs[0], OperatingPoint(rate_deg_s=r)) for r in values.rates}
    res52, ref52, kind = _family(device, cases, lo, hi)
    blocks += [
        f"**Fig. 5.2 kind** — V_AC = {vacs[0]:g} V, increasing rotation rate.",
        ("fig5_2_frequency_response_rate",
         plots.shooting_response(res52, ref52, reference_label=kind, hlines=hl)),
        _compare_table(res52, ref52, kind),
    ]
    # Figs 5.3/5.4: matched DC voltages
    res54: dict = {}
    for fig, dc in (("5_3", op.sense_dc), ("5_4", op.drive_dc)):
        matched = OperatingPoint(drive_dc=dc, sense_dc=dc)
        cases = {f"V_w = V_v = {dc:g} V, V_AC = {v:g} V": (v, matched) for v in vacs}
        res, ref, kind = _family(device, cases, *_dc_range(device, matched, values))
        rom_dc = rom_at(device, matched)
        blocks += [
            f"**Fig. {fig.replace('_', '.')} kind** — matched DC voltages V_w = V_v = {dc:g} V "
            f"(the sense resonance lies at σ ≈ "
            f"{rom_dc.effective_frequencies_hz()[1] - rom_dc.effective_frequencies_hz()[0]:.1f}"
            " Hz).",
            (f"fig{fig}_frequency_response_matched_dc",
             plots.shooting_response(res, ref, reference_label=kind,
                                     hlines={"physical limit": lim,
                                             "static saddle": _saddle(rom_dc)})),
            _fold_table(res),
            _compare_table(res, ref, kind),
        ]
        if dc == op.drive_dc:
            res54 = res
    # Fig 5.5: force response
    sig5 = values.sigmas[-1]
    vmax = values.force_vac_max
    fres = memo(force_response, rom, sig5, vac_max=vmax, ac_squared=True)
    pert = _perturbation()
    slabel = f"σ = {sig5:g} Hz".replace("-", "−")
    try:
        fref = {slabel: memo(pert.force_response, rom, sig5, vac_max=vmax)}
    except DeviceError:  # single-mode slow flow only
        fref = None
    folds = "; ".join(f"{f.parameter:.4g} V @ {f.drive_amplitude:.4f}" for f in fres.folds)
    blocks += [
        f"**Fig. 5.5 kind** — force-response at {slabel} (V_AC swept 0 → {vmax:g} V through "
        f"the turning points): turning points {folds or '—'}."
        + ("" if fref else " (No perturbation reference: the slow flow is single-mode.)"),
        ("fig5_5_force_response", plots.shooting_response(
            {slabel: fres}, fref, reference_label="perturbation", hlines=hl)),
    ]
    # Figs 5.6 / 5.7: orbits at the report's orbit σ (thesis: 0 and −190 Hz)
    s_orb = values.orbit_sigmas
    s_text = " and ".join(f"{x:g}" for x in s_orb).replace("-", "−")
    for fig, family, dc in (("5_6", res51, None), ("5_7", res54, op.drive_dc)):
        panels = {}
        for label, res in family.items():
            vac = res.fixed["vac_v"]
            r_ = rom_at(device, OperatingPoint(drive_dc=dc, sense_dc=dc)) if dc else rom
            for sg in s_orb:
                panels[f"{label}, σ = {sg:g} Hz"] = periodic_orbits(r_, sg, vac,
                                                                    response=res).orbits
        blocks += [
            f"**Fig. {fig.replace('_', '.')} kind** — steady-state orbits v_c vs w_c "
            + ("(matched frequencies)" if dc is None else f"(matched DC {dc:g} V)")
            + f" at σ = {s_text} Hz; stable solid, unstable dashed.",
            (f"fig{fig}_orbits", plots.orbit_portraits(panels)),
        ]
        if fig == "5_6":
            top = f"V_AC = {vacs[-1]:g} V"
            mult = {k: v for k, v in panels.items()
                    if k == f"{top}, σ = {s_orb[-1]:g} Hz"}
            n_orb = sum(len(v) for v in mult.values())
            blocks += [
                f"Floquet multipliers of the {n_orb} orbit{'s' if n_orb != 1 else ''} at "
                f"σ = {s_orb[-1]:g} Hz, {top} (stable: all inside the unit circle; an unstable "
                "orbit has one real multiplier > 1), and the largest modulus along the "
                f"{top} branch (it crosses 1 at the folds).".replace("-", "−"),
                ("fig5_floquet_multipliers", plots.floquet_diagram(mult, res51[top])),
            ]
    return Section("Periodic orbits by shooting: Floquet stability and cyclic folds "
                   "(thesis chapter 5)", blocks)


# ------------------------------------------------------------------------------------------
# reproduction rows
# ------------------------------------------------------------------------------------------
def _thesis_numbers(ac_squared: bool) -> dict[str, float]:
    dev = Device.thesis()
    rom = rom_at(dev)
    out: dict[str, float] = {}
    fres = memo(force_response, rom, -245.0, vac_max=5.0, ac_squared=ac_squared)
    # the first turning point from V_AC = 0 is the fold of the lower branch (smallest w_c)
    first = min(fres.folds, key=lambda f: f.drive_amplitude) if fres.folds else None
    out["vac_turn"] = first.parameter if first else math.nan
    out["amp_turn"] = first.drive_amplitude if first else math.nan
    fr = _fr(rom, 1.2, *_RANGE, ac_squared=ac_squared)
    fold = fr.folds[0] if fr.folds else None
    out["sigma_fold"] = fold.parameter if fold else math.nan
    out["drive_fold"] = fold.drive_amplitude if fold else math.nan
    out["sense_fold"] = fold.sense_amplitude if fold else math.nan
    for tag, sg in (("at_fold", out["sigma_fold"]), ("at_thesis", -132.81)):
        if not math.isfinite(sg):
            continue
        orbs = periodic_orbits(rom, sg, 1.2, response=fr, ac_squared=ac_squared).orbits
        if orbs:
            out[f"small_{tag}"] = orbs[0].drive_max
            out[f"small_sense_{tag}"] = orbs[0].sense_max
            out[f"large_{tag}"] = orbs[-1].drive_max
            out[f"large_sense_{tag}"] = orbs[-1].sense_max
    return out


def shooting_rows() -> list[ReproductionRow]:
    """§5.4 first turning point, §5.6.2 cyclic fold and jump, §5.3.1 agreement.

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
    full = _thesis_numbers(True)
    nv = _thesis_numbers(False)
    dev = Device.thesis()
    rom = rom_at(dev)
    fq = rom.effective_frequencies_hz()[0]
    shift = {v: rom_at(dev, OperatingPoint(drive_dc=math.sqrt(rom.drive_dc**2 + v * v / 2)))
             .effective_frequencies_hz()[0] - fq for v in (1.2, 2.4)}
    vc_static = float(rom.center_deflections(rom.static_equilibrium_cached)[1])
    v2 = ("ours: exact model, whose V_AC² cos² term of the electrostatic force adds a static "
          f"load β V_AC²/2 (drive frequency {shift[1.2]:+.2f} Hz at 1.2 V, "
          f"{shift[2.4]:+.2f} Hz at 2.4 V); without it (ac_squared=False, the reading that "
          "reproduces chapter 5, docs/errata_shooting.md) ")
    rows = [
        ReproductionRow("§5.4 (Fig. 5.5)", "first force-response turning point V_AC, "
                        "σ = −245 Hz (shooting)", 2.479, round(full["vac_turn"], 4), "V",
                        v2 + f"we get {nv['vac_turn']:.4f} V."),
        ReproductionRow("§5.4 (Fig. 5.5)", "w_c at that turning point (shooting)", 0.336,
                        round(full["amp_turn"], 4), "gap",
                        f"without the V_AC² term: {nv['amp_turn']:.4f} (ours is max w_c over "
                        "the period, static part included)."),
        ReproductionRow("§5.6.2", "cyclic fold σ, V_AC = 1.2 V (lower branch, jump up)",
                        -132.81, round(full["sigma_fold"], 3), "Hz",
                        v2 + f"the located fold is at {nv['sigma_fold']:.3f} Hz; the thesis "
                        "value lies 0.55 Hz before it on the lower branch — a last computed "
                        "point rather than the fold itself (see the next row). σ printed in "
                        "\"kHz\" means Hz."),
        ReproductionRow("§5.6.2", "drive w_c at the cyclic fold (V_AC = 1.2 V)", 0.2756,
                        round(full["drive_fold"], 4), "gap",
                        "ours at our located fold. Without the V_AC² term, the small stable "
                        f"orbit at the thesis' σ = −132.81 Hz has w_c,max = "
                        f"{nv.get('small_at_thesis', math.nan):.4f} (at the fold itself "
                        f"{nv['drive_fold']:.4f}): near a fold w_c varies like "
                        "√(σ_fold − σ), so the printed value is that of σ = −132.81 Hz."),
        ReproductionRow("§5.6.2", "sense v_c at the cyclic fold", 0.0008,
                        round(full["sense_fold"], 5), "gap",
                        "printed to one significant digit; v_c,max is the static "
                        f"χ p_s = {vc_static:.6f} plus the Coriolis-driven part (without the "
                        "V_AC² term: "
                        f"{nv['sense_fold']:.5f})."),
        ReproductionRow("§5.6.2", "drive w_c after the jump (upper stable orbit at the fold)",
                        0.6115, round(full.get("large_at_fold", math.nan), 4), "gap",
                        "upper orbit at our fold σ; without the V_AC² term at σ = −132.81 Hz: "
                        f"{nv.get('large_at_thesis', math.nan):.4f}."),
        ReproductionRow("§5.6.2", "sense v_c after the jump", 0.0010,
                        round(full.get("large_sense_at_fold", math.nan), 5), "gap",
                        "printed to one significant digit."),
    ]
    rows += _perturbation_rows()
    return rows


def _perturbation_rows() -> list[ReproductionRow]:
    pert = _perturbation()
    dev = Device.thesis()
    rom = rom_at(dev)
    rows = []
    try:
        pf = memo(pert.force_response, rom, -245.0, vac_max=6.0)
        f0 = min(pf.folds, key=lambda f: f.drive_amplitude) if pf.folds else None
        rows.append(ReproductionRow(
            "§5.4", "first turning point V_AC, multiple scales (σ = −245 Hz)", 4.096,
            round(f0.parameter, 4) if f0 else math.nan, "V",
            f"perturbation module; w_c there {f0.drive_amplitude:.4f} (thesis 0.502)"
            if f0 else "no turning point found by the perturbation module"))
    except Exception as exc:  # noqa: BLE001
        rows.append(ReproductionRow("§5.4", "first turning point, multiple scales", 4.096,
                                    "n/a", "V", f"perturbation force_response failed: {exc}"))
    try:
        sh = _fr(rom, 0.7, *_RANGE)
        pr = memo(pert.frequency_response, rom, vac=0.7, sigma_hz=_RANGE)
        amp = _agreement_limit(sh, pr)
        amp5 = _agreement_limit(sh, pr, 0.05)
        rows.append(ReproductionRow(
            "§5.3.1", "perturbation agrees with shooting (within 2 %) on the upper stable "
            "branch up to w_c (V_AC = 0.7 V)", 0.60, round(amp, 3), "gap",
            "largest w_c of a stable shooting orbit where a perturbation point at the same σ "
            f"differs by < 2 % (< 5 %: {amp5:.3f}); the thesis does not define 'agree' "
            "(read from Fig. 5.1(c))"))
    except Exception as exc:  # noqa: BLE001
        rows.append(ReproductionRow("§5.3.1", "perturbation ≈ shooting below", 0.60, "n/a",
                                    "gap", f"comparison failed: {exc}"))
    return rows


def _agreement_limit(sh: ResponseResult, pr: ResponseResult, rel: float = 0.02) -> float:
    """Largest stable shooting amplitude where a perturbation point agrees within ``rel``."""
    best = 0.0
    pts = [(np.asarray(b.parameter), np.asarray(b.drive_amplitude)) for b in pr.branches]
    for b in sh.branches:
        for s, a, st in zip(b.parameter, b.drive_amplitude, b.stable, strict=True):
            if not st or not math.isfinite(a):
                continue
            near = []
            for ps, pa in pts:
                k = np.argsort(np.abs(ps - s))[:4]
                near += [pa[j] for j in k if abs(ps[j] - s) < 2.0]
            if near and min(abs(x - a) for x in near) <= rel * a:
                best = max(best, float(a))
    return best


SECTIONS = [shooting_section]
ROWS = [shooting_rows]
