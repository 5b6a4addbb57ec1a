"""Report sections and reproduction rows of the global-dynamics capability (thesis §5.6).

Figures 5.8-5.10 kinds (phase portraits, separatrices and safe basins: undamped-unforced,
damped-unforced, damped-forced) and 5.11-5.16 kinds (time histories: convergence to an orbit,
jumps between the small and the large orbit, dynamic pull-in), with the outcomes of the
thesis' initial conditions, our own threshold velocities (bisection) and the DC-step dynamic
pull-in. Grids are kept small (40 × 40, 30 cycles) so that the report stays fast.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device, DeviceError
from beamgyro.dynamics import (
    PeriodicAttractor,
    SimulationResult,
    basin,
    dynamic_pull_in,
    find_attractors,
    separatrix,
    simulate,
    threshold_velocity,
)
from beamgyro.report.base import ReproductionRow, Section, Table, contact_criterion, fmt
from beamgyro.report.values import THESIS_CASES, ReportValues, report_values
from beamgyro.rom.build import rom_at
from beamgyro.rom.reduced import ReducedOrderModel

__all__ = ["ORDER", "ROWS", "SECTIONS", "dynamics_rows", "jumps_section", "safe_basin_section"]

ORDER = 60

_GRID, _CYCLES = 40, 30          # report basins (CLI default 100 × 100 over 100 cycles)
_RUN = 1500                      # cycles of the time histories
_FOLD_THESIS_245 = 2.479         # §5.4: first force-response turning point at σ = −245 Hz [V]


def _rom(device: Device) -> ReducedOrderModel:
    return rom_at(device)


def _atts(device: Device, vac: float, sigma: float) -> list[PeriodicAttractor]:
    return memo(find_attractors, rom_at(device), vac, sigma, contact=contact_criterion(device))


def _run_sim(device: Device, vac: float, sigma: float, ic: tuple[float, ...],
             cycles: int) -> SimulationResult:
    return simulate(rom_at(device), vac, sigma, ic, cycles, samples_per_cycle=24,
                    attractors=_atts(device, vac, sigma), contact=contact_criterion(device))


def _sim(device: Device, vac: float, sigma: float, ic: Sequence[float],
         cycles: int = _RUN) -> SimulationResult:
    return memo(_run_sim, device, vac, sigma, tuple(float(v) for v in ic), cycles)


def _run_threshold(device: Device, vac: float, sigma: float, ic: tuple[float, ...],
                   lo: float, hi: float, step: float) -> Any:
    return threshold_velocity(rom_at(device), vac, sigma, ic, (lo, hi), step=step, tol=2e-5,
                              contact=contact_criterion(device),
                              attractors=_atts(device, vac, sigma))


def _threshold(device: Device, vac: float, sigma: float, ic: Sequence[float],
               lo: float, hi: float, step: float) -> Any:
    return memo(_run_threshold, device, vac, sigma, tuple(float(v) for v in ic), lo, hi, step)


def _orbit_name(atts: Sequence[PeriodicAttractor], k: int) -> str:
    """"small"/"large" by rank; a lone attractor by its size (max w_c above 0.4: large)."""
    a = atts[k]
    if len(atts) >= 2:
        size = "small" if k == 0 else ("large" if k == len(atts) - 1 else f"orbit {k}")
        return f"{size} orbit (max w_c {a.drive_amplitude:.3f})"
    size = "large" if a.drive_amplitude > 0.4 else "small"
    return f"{size} orbit (the only attractor, max w_c {a.drive_amplitude:.3f})"


def _outcome(sim: SimulationResult) -> str:
    if sim.outcome == "contact":
        return f"pull-in at cycle {sim.pull_in_cycle}"
    if sim.attractor is None:
        return f"bounded, not settled ({sim.classification})"
    return _orbit_name(sim.attractors, sim.attractor)


def _th_text(atts: Sequence[PeriodicAttractor], th: Any) -> str:
    def name(o: str) -> str:  # the outcome "contact" is the phenomenon pull-in in the prose
        if o == "contact":
            return "pull-in"
        return _orbit_name(atts, int(o.split()[1])).split(" (")[0] if o.startswith(
            "attractor") else o
    if not th.success:
        return f"— ({th.message})"
    return f"{th.value:.5f} ({name(th.outcome_below)} below, {name(th.outcome_above)} above)"


def _switch_cycle(sim: SimulationResult, atts: Sequence[PeriodicAttractor]) -> int | None:
    """Cycle after which the per-cycle max of w_c stays on the final orbit's side."""
    if sim.attractor is None or len(atts) < 2:
        return None
    spc = 24
    n = (len(sim.drive) - 1) // spc
    peaks = sim.drive[1: n * spc + 1].reshape(n, spc).max(axis=1)
    mid = 0.5 * (atts[0].drive_amplitude + atts[-1].drive_amplitude)
    side = peaks > mid if sim.attractor == len(atts) - 1 else peaks < mid
    wrong = np.flatnonzero(~side)
    return int(wrong[-1] + 2) if len(wrong) else 1


# ---------------------------------------------------------------------------------------------
# the thesis cases of §5.6.2
# ---------------------------------------------------------------------------------------------
def _lower_fold_245(device: Device) -> float | None:
    """Our first force-response turning point at σ = −245 Hz (shooting), if available."""
    from beamgyro.shooting import force_response

    try:
        fr = memo(force_response, rom_at(device), -245.0, 3.0, 0.0)
    except DeviceError:  # shooting does not apply to this device's model
        return None
    folds = sorted(fr.folds, key=lambda f: f.drive_amplitude)
    return float(folds[0].parameter) if folds else None


def _case_a(device: Device) -> dict:
    """V_AC = 1.2 V, σ = −132 Hz (Figs. 5.12-5.13); our small orbit exists from σ ≈ −134.7."""
    def run(device: Device) -> dict:
        out: dict[str, Any] = {}
        a135 = _atts(device, 1.2, -135.0)
        out["atts135"] = a135
        out["atts132"] = _atts(device, 1.2, -132.0)
        if len(a135) < 2:
            return out
        p = a135[0].poincare
        base = (float(p[0]), 0.0, float(p[2]), 0.0)
        out["base"] = base
        for sig in (-132.0, -135.0):
            out[sig] = {v: _sim(device, 1.2, sig, (base[0], v, base[2], 0.0))
                        for v in (0.0648, 0.0672)}
        th = _threshold(device, 1.2, -135.0, base, 0.0648, 0.3, 0.004)
        out["th"] = th
        if th.success:
            out["jump"] = _sim(device, 1.2, -135.0, (base[0], th.value + 0.0024, base[2], 0.0))
        return out
    return memo(run, device)


def _case_b(device: Device) -> dict:
    """V_AC = 0.52 V, σ = −132 Hz (Figs. 5.14-5.15)."""
    def run(device: Device) -> dict:
        out: dict[str, Any] = {"atts": _atts(device, 0.52, -132.0)}
        ic = (0.0286, 0.0, 0.0009, 0.0)
        out["sims"] = {v: _sim(device, 0.52, -132.0, (0.0286, v, 0.0009, 0.0))
                       for v in (0.4995, 0.4971)}
        out["lower"] = _threshold(device, 0.52, -132.0, ic, 0.30, 0.4971, 0.01)
        out["upper"] = _threshold(device, 0.52, -132.0, ic, 0.4971, 0.70, 0.005)
        if out["upper"].success:
            out["drop"] = _sim(device, 0.52, -132.0,
                               (0.0286, out["upper"].value + 0.0024, 0.0009, 0.0))
        return out
    return memo(run, device)


def _case_c(device: Device) -> dict:
    """V_AC = 2.4 V (Fig. 5.16): σ = −245 Hz (text: Fig. 5.5a) and −132 Hz (caption)."""
    def run(device: Device) -> dict:
        out: dict[str, Any] = {}
        vs = (0.0744, 0.0756, 0.0768)
        for sig in (-245.0, -132.0):
            out[sig] = {v: _sim(device, 2.4, sig, (0.2786, v, 0.0008, 0.0)) for v in vs}
            out[("atts", sig)] = _atts(device, 2.4, sig)
        fold = _lower_fold_245(device)
        out["fold"] = fold
        if fold is None:
            return out
        veq = round(2.4 * fold / _FOLD_THESIS_245, 4)
        out["veq"] = veq
        out["atts_eq"] = _atts(device, veq, -245.0)
        ic = (0.2786, 0.0, 0.0008, 0.0)
        out["eq"] = {v: _sim(device, veq, -245.0, (0.2786, v, 0.0008, 0.0)) for v in vs}
        th1 = _threshold(device, veq, -245.0, ic, 0.0744, 0.2, 0.0005)
        out["th1"] = th1
        if not th1.success:
            return out
        # above the first threshold the outcomes interleave finely: sample a window as wide
        # as the thesis' 0.0744 ... 0.0768
        window = np.linspace(th1.value + 1e-5, th1.value + 0.0024, 25)
        runs = [simulate(_rom(device), veq, -245.0, (0.2786, float(v), 0.0008, 0.0), _RUN,
                         samples_per_cycle=4, classify=False, contact=contact_criterion(device))
                for v in window]
        out["window"] = (window, runs)
        picks = [th1.value - 0.0012]
        pulled = [v for v, r in zip(window, runs, strict=True) if r.outcome == "contact"]
        bounded = [v for v, r in zip(window, runs, strict=True) if r.outcome != "contact"]
        picks += bounded[:1] + pulled[:1]
        out["fig"] = [_sim(device, veq, -245.0, (0.2786, float(v), 0.0008, 0.0))
                      for v in picks]
        return out
    return memo(run, device)


# ---------------------------------------------------------------------------------------------
# safe basins (§5.6.1)
# ---------------------------------------------------------------------------------------------
def _forced_name(forcing: tuple[float, float]) -> str:
    return f"damped-forced (V_AC = {forcing[0]:g} V, σ = {forcing[1]:g} Hz)"


def _basins(device: Device, forcing: tuple[float, float] = THESIS_CASES["basin_forcing"]
            ) -> dict:
    """Separatrices, the three basins, their right limits and the DC-step dynamic pull-in;
    ``forcing``: (V_AC [V], σ [Hz]) of the damped-forced basin."""
    def run(device: Device, forcing: tuple[float, float]) -> dict:
        rom = _rom(device)
        con = contact_criterion(device)
        sep = separatrix(rom)
        sepd = separatrix(rom, damped=True)
        vac_f, sig_f = forcing
        forced = _forced_name(forcing)
        cases = {
            "undamped-unforced": basin(rom, 0.0, 0.0, damped=False, grid=_GRID, cycles=_CYCLES,
                                       contact=con),
            "damped-unforced": basin(rom, 0.0, 0.0, grid=_GRID, cycles=_CYCLES, contact=con),
            forced: basin(rom, vac_f, sig_f, grid=_GRID, cycles=_CYCLES, contact=con),
        }
        rest = float(rom.center_deflections(rom.static_equilibrium_cached)[1])
        right = {}
        for name, (vac, sig, damped) in {
                "damped-unforced": (0.0, 0.0, True),
                forced: (vac_f, sig_f, True)}.items():
            start = 0.5 * (sep.center[0] + sep.saddle[0])
            right[name] = threshold_velocity(
                rom, vac, sig, (start, 0.0, rest, 0.0), (start, 0.999),
                component=0, step=0.02, tol=1e-5, damped=damped, contact=con)
        dpi = {d: dynamic_pull_in(rom, damped=d, contact=con) for d in (False, True)}
        return {"sep": sep, "sepd": sepd, "basins": cases, "right": right, "dpi": dpi}
    return memo(run, device, tuple(forcing))


def safe_basin_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 5.8-5.10: separatrices, basins, safe-basin numbers, DC-step dynamic pull-in.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (the forcing of the damped-forced basin; default:
        derived from ``device``).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    d = _basins(device, values.basin_forcing)
    vac_f, sig_f = values.basin_forcing
    q = f"Q = {values.quality_factor_drive:g}"
    sep, sepd, b = d["sep"], d["sepd"], d["basins"]
    names = list(b)
    fig58 = plots.phase_portrait(sep, b[names[0]], energy_levels=6,
                                 title="Fig. 5.8 kind: undamped-unforced (sense at rest)")
    fig59 = plots.phase_portrait(sepd, b[names[1]],
                                 title=f"Fig. 5.9 kind: damped-unforced, {q}")
    fig510 = plots.phase_portrait(sep, b[names[2]],
                                  title=f"Fig. 5.10 kind: damped-forced, V_AC = {vac_f:g} V,\n"
                                  f"σ = {sig_f:g} Hz (— unforced homoclinic orbit)")
    rows = []
    for name, res in b.items():
        r = d["right"].get(name)
        rl = f"{r.value:.4f}" if r is not None and r.success else (
            f"{sep.saddle[0]:.4f} (= w_S, energy)" if name == names[0] else "—")
        rows.append([name, fmt(res.safe_fraction, 4), fmt(res.safe_area_ratio, 4),
                     ", ".join(fmt(x, 4) for x in res.integrity), rl])
    dpi = d["dpi"]
    dp_rows = [[("undamped" if not k else f"damped ({q})"), fmt(v.voltage_v, 7),
                fmt(v.static_pull_in_v, 7), fmt(v.ratio, 7)] for k, v in dpi.items()]
    return Section("Global dynamics: separatrices, safe basins, dynamic pull-in (thesis §5.6.1)", [
        "Drive plane (w_c, ẇ_c), body-centre coordinates: w_c in gap fractions, ẇ_c in "
        "nondimensional time t̂ = t/κ (the thesis' units). The separatrix uses the drive "
        "equation alone with the sense at rest (the gyroscopic coupling vanishes then): the "
        "centre C / focus F and the saddle S are the single-mode static equilibria, the "
        "homoclinic orbit through S is the level set E(w_c, ẇ_c) = E(S) of the exact energy "
        "E = ½ m ẇ_c² + ½ k w_c² − β V_w²/(1 − w_c) (computed, not traced), and the damped "
        "basin boundary is the stable manifold of S (backward integration). The basins are "
        "from the full 2-DOF ROM (compiled batched DOP853, sense starting at rest at its "
        f"static position), {_GRID} × {_GRID} initial conditions over {_CYCLES} forcing "
        "cycles (CLI default 100 × 100 over 100): red = pull-in (w_c reaches 1), blue = "
        "bounded / attracted.",
        Table(["separatrix (undamped)", "value"], [
            ["centre C, w_C", fmt(sep.center[0], 6)], ["saddle S, w_S", fmt(sep.saddle[0], 6)],
            ["left turning point w_L", fmt(sep.left_turning_point, 6)],
            ["largest velocity on the homoclinic orbit (at C)", fmt(sep.max_velocity, 6)],
            ["area inside the homoclinic orbit", fmt(sep.area, 6)],
            ["saddle eigenvalues", ", ".join(fmt(float(e.real), 5)
                                             for e in sep.saddle_eigenvalues)]]),
        ("fig5_8_undamped_unforced", fig58),
        ("fig5_9_damped_unforced", fig59),
        ("fig5_10_damped_forced", fig510),
        Table(["case", "safe fraction of the window", "safe area / homoclinic area",
               "integrity (LIM)", "right limit on ẇ_c(0) = 0"], rows),
        "Integrity (local integrity measure): radius of the largest disk around the attractor "
        "(velocity scaled by Ω̂_e) free of pull-in points, divided by w_S − w_C. "
        + _basin_comparison(b, names),
        "DC step (from rest, undeflected) on the drive, sense at rest: the smallest step "
        "voltage that reaches contact, by bisection on the full ROM. Undamped, the "
        "single-mode model is a parallel-plate oscillator: V_dyn / V_static = sqrt(27/32) = "
        f"{math.sqrt(27 / 32):.6f}.",
        Table(["DC step", "dynamic pull-in [V]", "single-mode static pull-in [V]", "ratio"],
              dp_rows),
    ])


def _basin_comparison(b: dict, names: list[str]) -> str:
    """How well the undamped-unforced basin approximates the damped-forced one (computed)."""
    und, forced = b[names[0]], b[names[2]]
    ratio = forced.safe_area_ratio / und.safe_area_ratio if und.safe_area_ratio else math.nan
    if not math.isfinite(ratio):
        return ""
    trend = "widen" if ratio > 1 else "shrink"
    return (f"The damped-forced safe area is {ratio:.3f} × the undamped-unforced one: damping "
            f"and the forcing {trend} the safe basin by {100 * abs(ratio - 1):.1f} %"
            + (" (the thesis: the undamped-unforced case is a very good approximation)."
               if abs(ratio - 1) < 0.1 else "."))


def _jumps_of_device(device: Device, values: ReportValues) -> Section:
    """Fig. 5.11 kind at the report's largest V_AC and orbit σ: the attractors there and
    long runs from beside each (a device other than the thesis one)."""
    vac, sigma = values.vacs[-1], values.orbit_sigmas[-1]
    q = max(values.quality_factor_drive, values.quality_factor_sense)
    cycles = int(min(max(_RUN, 3 * q), 30000))  # at least 3 Q cycles: the transient decays
    title = "Jumps and dynamic pull-in (thesis §5.6.2 kind)"
    blocks: list = [
        f"Long-time integration of the full ROM (compiled DOP853) at V_AC = {vac:g} V, "
        f"σ = {sigma:g} Hz (the report's largest V_AC and the σ of its orbit figures) over "
        f"{cycles} forcing cycles (at least 3 Q), from 0.03 gap beside each periodic attractor "
        "at forcing phase 0 (shooting orbits plus long runs); the final state is matched to "
        "the attractors. The thesis' own initial conditions (Figs. 5.12-5.16) belong to the "
        "thesis device (`beamgyro report` of it)."]
    try:
        atts = _atts(device, vac, sigma)
    except DeviceError as exc:
        blocks.append(f"Not computed for this device: {exc}")
        return Section(title, blocks)
    if not atts:
        blocks.append("No periodic attractor found there.")
        return Section(title, blocks)
    sims, titles, rows = [], [], []
    for k, a in enumerate(atts):
        p = a.poincare
        sim = _sim(device, vac, sigma, (float(p[0]) + 0.03, float(p[1]), float(p[2]), 0.0),
                   cycles)
        sims.append(sim)
        outcome = _outcome(sim)
        titles.append(f"start 0.03 beside the {_orbit_name(atts, k).split(' (')[0]}: "
                      f"{outcome}")
        rows.append([_orbit_name(atts, k), f"{float(p[0]):.4f}", outcome])
    blocks += [Table(["attractor", "w_c at phase 0", "run from w_c + 0.03"], rows),
               ("fig5_11_large_orbit", plots.time_histories(sims, titles))]
    return Section(title, blocks)


def jumps_section(device: Device, values: ReportValues | None = None) -> Section:
    """Figs. 5.11-5.16: time histories, jumps between the orbits and dynamic pull-in.

    The thesis' cases (initial conditions of Figs. 5.11-5.16) for the thesis device; for any
    other device the attractors at the report's largest V_AC and orbit σ and runs from beside
    each.

    Parameters
    ----------
    device : Device
        The device.
    values : ReportValues, optional
        The report's operating values (default: derived from ``device``).

    Returns
    -------
    Section
        The report section.
    """
    values = values or report_values(device)
    if not values.thesis:
        return _jumps_of_device(device, values)
    blocks: list = [
        "Long-time integration of the full ROM (compiled DOP853, rtol 1e-10) from body-centre "
        "initial conditions at forcing phase 0; the final state is matched to the periodic "
        "orbits at (σ, V_AC) (shooting orbits from beamgyro.shooting, plus any other "
        "attractor found by long runs; ○ in the phase planes). Velocities nondimensional. "
        "Where the thesis does not state the initial displacement (Figs. 5.12-5.13) we start "
        "from the small stable orbit's point at forcing phase 0 with v̇_c(0) = 0."]
    try:
        a, b_, c = _case_a(device), _case_b(device), _case_c(device)
    except DeviceError as exc:
        blocks.append(f"Not computed for this device: {exc}")
        return Section("Jumps and dynamic pull-in (thesis §5.6.2)", blocks)
    # Fig. 5.11 kind
    a190 = _atts(device, 1.2, -190.0)
    if a190:
        big = a190[-1].poincare
        s511 = _sim(device, 1.2, -190.0, (float(big[0]) + 0.03, float(big[1]),
                                          float(big[2]), 0.0), 600)
        blocks.append(("fig5_11_large_orbit", plots.time_histories(
            [s511], ["Fig. 5.11 kind: V_AC = 1.2 V, σ = −190 Hz, start 0.03 beside the large "
                     f"orbit: {_outcome(s511)}"])))
    if "th" in a:
        sims = [a[-135.0][0.0648]] + ([a["jump"]] if "jump" in a else [])
        titles = [f"Fig. 5.12 kind: V_AC = 1.2 V, σ = −135 Hz, ẇ_c(0) = 0.0648: "
                  f"{_outcome(sims[0])}"]
        if "jump" in a:
            titles.append(f"Fig. 5.13 kind: ẇ_c(0) = {a['th'].value + 0.0024:.4f} (our "
                          f"threshold + 0.0024): {_outcome(a['jump'])}, settled after "
                          f"≈ {_switch_cycle(a['jump'], a['atts135'])} cycles")
        blocks.append(("fig5_12_13_jump_up", plots.time_histories(sims, titles)))
    sims = [b_["sims"][0.4995]] + ([b_["drop"]] if "drop" in b_ else [])
    titles = [f"Fig. 5.14 kind: V_AC = 0.52 V, σ = −132 Hz, ẇ_c(0) = 0.4995: "
              f"{_outcome(sims[0])}"]
    if "drop" in b_:
        titles.append(f"Fig. 5.15 kind: ẇ_c(0) = {b_['upper'].value + 0.0024:.4f} (our "
                      f"threshold + 0.0024): {_outcome(b_['drop'])} after "
                      f"≈ {_switch_cycle(b_['drop'], b_['atts'])} cycles")
    blocks.append(("fig5_14_15_drop", plots.time_histories(sims, titles)))
    if "fig" in c:
        blocks.append(("fig5_16_pull_in", plots.time_histories(c["fig"], [
            f"Fig. 5.16 kind: V_AC = {c['veq']} V, σ = −245 Hz, ẇ_c(0) = "
            f"{s.initial[1]:.4f}: {_outcome(s)}" for s in c["fig"]])))
    blocks.append(Table(["case", "thesis", "ours"], [
        [r.where + ": " + r.quantity, str(r.thesis), str(r.ours)] for r in _jump_rows(device)]))
    return Section("Jumps and dynamic pull-in (thesis §5.6.2)", blocks)


# ---------------------------------------------------------------------------------------------
# reproduction rows
# ---------------------------------------------------------------------------------------------
def _jump_rows(device: Device) -> list[ReproductionRow]:
    a, b_, c = _case_a(device), _case_b(device), _case_c(device)
    rows: list[ReproductionRow] = []
    no_small = ("our frequency-response fold for V_AC = 1.2 V is at σ ≈ −134.7 Hz (thesis "
                "−132.81 Hz): at σ = −132 Hz our small orbit no longer exists (the thesis' "
                "own fold also lies left of −132, by 0.8 Hz), so every start goes to the "
                "large orbit. At σ = −135 Hz, just inside our bistable band, ")
    if "base" in a:
        for v, thesis in ((0.0648, "small orbit"), (0.0672, "jump to the large orbit")):
            rows.append(ReproductionRow(
                "§5.6.2 Figs. 5.12-5.13", f"V_AC = 1.2 V, σ = −132 Hz, ẇ_c(0) = {v}",
                thesis, _outcome(a[-132.0][v]), "",
                no_small + f"the same start gives: {_outcome(a[-135.0][v])}. Initial "
                f"displacement not printed: ours is the small orbit's point at phase 0, "
                f"w_c(0) = {a['base'][0]:.4f}, v_c(0) = {a['base'][2]:.5f}, v̇_c(0) = 0."))
        rows.append(ReproductionRow(
            "§5.6.2 Figs. 5.12-5.13", "threshold ẇ_c(0), small → large orbit (V_AC = 1.2 V)",
            "between 0.0648 and 0.0672", _th_text(a["atts135"], a["th"]), "",
            "ours at σ = −135 Hz (bisection on our model); the threshold depends on the "
            "distance to the fold, which differs from the thesis'."))
    sims, atts = b_["sims"], b_["atts"]
    for v, thesis in ((0.4995, "stays on the large orbit"),
                      (0.4971, "drops to the small orbit after ≈ 500 cycles")):
        rows.append(ReproductionRow(
            "§5.6.2 Figs. 5.14-5.15", f"V_AC = 0.52 V, σ = −132 Hz, (0.0286, {v}, 0.0009, 0)",
            thesis, _outcome(sims[v]), "",
            "our large-orbit basin along this line is ẇ_c(0) ∈ "
            f"({b_['lower'].value:.4f}, {b_['upper'].value:.4f}); both thesis starts lie "
            "inside it (our force-response upper fold at σ = −132 Hz is ≈ 0.500 V, so 0.52 V "
            "is close to it as in the thesis)."
            if b_["lower"].success and b_["upper"].success else ""))
    if b_["upper"].success:
        drop = b_.get("drop")
        rows.append(ReproductionRow(
            "§5.6.2 Fig. 5.15", "threshold ẇ_c(0), large → small orbit (V_AC = 0.52 V)",
            "between 0.4971 and 0.4995", _th_text(atts, b_["upper"]), "",
            f"lower edge of our large-orbit band: {_th_text(atts, b_['lower'])}. "
            + (f"0.0024 beyond the upper edge the motion stays near the large orbit and drops "
               f"to the small one after ≈ {_switch_cycle(drop, atts)} cycles (thesis ≈ 500)."
               if drop is not None else "")))
    for sig, where in ((-245.0, "text (Fig. 5.5a)"), (-132.0, "caption")):
        for v, thesis in ((0.0744, "small orbit"), (0.0756, "large orbit"),
                          (0.0768, "pull-in after ≈ 170 cycles")):
            expl = ""
            if sig == -245.0 and v == 0.0744:
                fold = c.get("fold")
                expl = (f"σ = −245 Hz from the text ('near the lower bifurcation point of the "
                        f"force-response plot of Figure 5.5(a)'). Our lower force-response fold "
                        f"there is {fold:.4f} V vs the thesis' 2.479 V, so at 2.4 V our small "
                        "orbit no longer exists (thesis: 3 % below its fold) and the starts "
                        "end on the large orbit or pull in — the boundary between the two is "
                        "finely interleaved. See the rows at the equivalent V_AC below."
                        if fold is not None else "")
            if sig == -132.0 and v == 0.0744:
                expl = ("the caption's σ = −132 Hz (repeated from Fig. 5.15, docs/"
                        "errata_dynamics.md): far above our lower fold at −132 Hz "
                        "(≈ 1.17 V), only the large orbit exists.")
            rows.append(ReproductionRow(
                "§5.6.2 Fig. 5.16", f"V_AC = 2.4 V, σ = {sig:g} Hz ({where}), ẇ_c(0) = {v}"
                .replace("-", "−"),
                thesis, _outcome(c[sig][v]), "", expl))
    if "veq" in c:
        eq = c["eq"]
        rows.append(ReproductionRow(
            "§5.6.2 Fig. 5.16", f"equivalent V_AC = {c['veq']} V (= 2.4 V × our/thesis fold "
            "voltage), σ = −245 Hz: ẇ_c(0) = 0.0744 / 0.0756 / 0.0768",
            "small / large / pull-in", " / ".join(_outcome(eq[v]).split(" (")[0]
                                                 for v in (0.0744, 0.0756, 0.0768)), "",
            "same distance below the lower fold as the thesis' 2.4 V; the thresholds follow."))
        if c.get("th1") is not None and c["th1"].success:
            atts = c["atts_eq"]
            rows.append(ReproductionRow(
                "§5.6.2 Fig. 5.16", f"first outcome change of ẇ_c(0) above 0.0744 at "
                f"V_AC = {c['veq']} V, σ = −245 Hz", "small → large in (0.0744, 0.0756)",
                _th_text(atts, c["th1"]), "", "scan (step 5e-4) and bisection on our model."))
        if "window" in c:
            window, runs = c["window"]
            pc = sorted(r.pull_in_cycle for r in runs if r.outcome == "contact")
            n_large = sum(1 for r in runs if r.outcome != "contact")
            rows.append(ReproductionRow(
                "§5.6.2 Fig. 5.16", f"above that threshold (25 starts in a 0.0024 window, "
                f"V_AC = {c['veq']} V)", "large orbit at 0.0756, pull-in after ≈ 170 cycles "
                "at 0.0768", f"{len(pc)} pull in (cycles {pc[0]}–{pc[-1]}), {n_large} bounded"
                if pc else f"none pull in, {n_large} bounded", "",
                "the pull-in and large-orbit basins interleave at the 1e-4 scale here (an "
                "eroded basin boundary), so single velocities are not reproducible between "
                "models; the mixture of outcomes and the pull-in after one to a few hundred "
                "cycles are."))
    return rows


def dynamics_rows() -> list[ReproductionRow]:
    """§5.6.1 safe basin and §5.6.2 jump / pull-in outcomes (thesis device).

    Returns
    -------
    list of ReproductionRow
        The rows of the thesis device.
    """
    device = Device.thesis()
    d = _basins(device)
    sep = d["sep"]
    forced = d["basins"][_forced_name(THESIS_CASES["basin_forcing"])]
    r = d["right"][_forced_name(THESIS_CASES["basin_forcing"])]
    und = d["basins"]["undamped-unforced"]
    rows = [
        ReproductionRow("§5.6.1 Fig. 5.10", "right limit of the damped-forced safe basin "
                        "(ẇ_c(0) = 0) vs the static saddle w_S", "slightly away from w_S",
                        f"{r.value:.4f} vs w_S = {sep.saddle[0]:.4f}" if r.success else "—",
                        "gap", "V_AC = 0.3 V, σ = 500 Hz (\"kHz\" printed), Q = 400; "
                        "bisection on w_c(0) with the compiled integrator."),
        ReproductionRow("§5.6.1 Figs. 5.8-5.10", "undamped-unforced basin approximates the "
                        "damped-forced safe basin", "very good approximation",
                        f"safe area ratio {forced.safe_area_ratio / und.safe_area_ratio:.4f}",
                        "", f"{_GRID} × {_GRID} grids over {_CYCLES} cycles; area inside the "
                        f"homoclinic orbit {sep.area:.4f}."),
    ]
    return rows + _jump_rows(device)


SECTIONS = [safe_basin_section, jumps_section]
ROWS = [dynamics_rows]
